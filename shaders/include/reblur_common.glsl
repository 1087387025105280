// Shared by the ReBLUR-style passes (written from Zhdan, "ReBLUR: A
// Hierarchical Recurrent Denoiser", Ray Tracing Gems II ch. 49): constants and
// hit-distance decoding; reprojection and the blur are in denoise_filters.glsl.
// Signals are REBLUR-packed: YCoCg radiance, normalized hit distance in w.
#ifndef REBLUR_COMMON_GLSL
#define REBLUR_COMMON_GLSL

#include "denoise_camera.glsl"

layout(set = 1, binding = 2) uniform ReblurConstants {
    uvec2 size;
    uint frame_index;
    uint reset;                // 1: ignore history (first frame, camera cut)
    float max_accumulated_frames;
    float history_fix_frames;
    float max_blur_radius;     // pixels
    float min_blur_radius;
    float diff_prepass_radius;
    float spec_prepass_radius;
    float plane_distance;      // relative plane-distance tolerance
    float max_stabilized_frames;
    float antilag_sigma;       // neighbourhood clamp width, standard deviations
    float hit_a;
    float hit_b;
    float hit_c;
    float radius_scale;        // per pass: blur 1, post-blur its own
    uint pass_kind;            // 0 pre-pass, 1 blur, 2 post-blur, 3 keep-history of the output, 4 display-only post-blur
    float lobe_angle_fraction;
    float roughness_fraction;
    float stabilized_history_fraction; // stabilized history cap, a fraction of the main history's length
    float pad0;
    float pad1;
    float pad2;
    DENOISE_CAMERA_FIELDS
} rc;

#include "denoise_common.glsl"

#define DENOISE_PLANE_DISTANCE rc.plane_distance
#define DENOISE_LOBE_ANGLE_FRACTION rc.lobe_angle_fraction
#define DENOISE_ROUGHNESS_FRACTION rc.roughness_fraction
#include "denoise_filters.glsl"

// World-space hit distance from REBLUR's normalized one (inverse of the
// front end's reblur_norm_hit_dist, same A, B, C).
float hit_dist_world(float norm_hit, float view_z, float roughness) {
    float smc = (1.0 - exp2(-200.0 * roughness * roughness)) * sqrt(roughness);
    return clamp(norm_hit, 0.0, 1.0) * (rc.hit_a + abs(view_z) * rc.hit_b) * mix(rc.hit_c, 1.0, smc);
}

#endif
