#version 460
// ReBLUR's pre-pass (include/denoise_prepass.glsl): its signals carry the
// normalized hit distance, decoded to world units.
#include "include/reblur_common.glsl"

float prepass_hit_dist(float packed, float z, float roughness) {
    return hit_dist_world(packed, z, roughness);
}
const uint PREPASS_SEED_SCALE = 3u;

#include "include/denoise_prepass.glsl"
