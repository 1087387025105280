// Shared by the RELAX-style passes: their constant block, then the common
// denoiser helpers (include/denoise_common.glsl).
#ifndef RELAX_COMMON_GLSL
#define RELAX_COMMON_GLSL

#include "denoise_camera.glsl"

layout(set = 1, binding = 2) uniform RelaxConstants {
    uvec2 size;
    uint step;          // a-trous step (1, 2, 4, ...)
    uint reset;         // 1: ignore history (first frame, camera cut)
    float max_accumulated_frames;
    float phi_luminance;
    float phi_normal;
    float depth_threshold;
    float variance_history_threshold;
    float max_fast_accumulated_frames;
    float roughness_fraction;
    float history_clamp_sigma;
    float diff_prepass_radius; // pixels (scaled to the render size)
    float spec_prepass_radius;
    float lobe_angle_fraction;
    uint frame_index;
    float history_fix_frames;
    float history_fix_stride;  // pixels (scaled to the render size)
    float pad0;
    float pad1;
    DENOISE_CAMERA_FIELDS
} rc;

#include "denoise_common.glsl"

#define DENOISE_PLANE_DISTANCE rc.depth_threshold
#define DENOISE_LOBE_ANGLE_FRACTION rc.lobe_angle_fraction
#define DENOISE_ROUGHNESS_FRACTION rc.roughness_fraction
#include "denoise_filters.glsl"

#endif
