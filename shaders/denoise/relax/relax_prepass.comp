#version 460
// RELAX's pre-pass (include/denoise_prepass.glsl): its signals carry the hit
// distance in world units.
#include "include/relax_common.glsl"

float prepass_hit_dist(float packed, float z, float roughness) {
    return packed;
}
const uint PREPASS_SEED_SCALE = 1u;

#include "include/denoise_prepass.glsl"
