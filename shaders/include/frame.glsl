// Per-frame constants (binding 1), shared by every pass; layout mirrors
// src/render/frame.rs.
#ifndef FRAME_GLSL
#define FRAME_GLSL

#extension GL_EXT_scalar_block_layout : require

layout(set = 0, binding = 1, scalar) uniform FrameUniforms {
    vec3 cam_position;
    float tan_half_fov_y;
    vec3 cam_right;
    float aspect;
    vec3 cam_up;
    float env_intensity;
    vec3 cam_forward;
    float env_rotation;
    uvec2 image_size;
    uint max_bounces;
    uint seed;
    uint num_lights;
    uint num_emissive;
    uint env_width;
    uint env_height;
    float pixel_spread;
    uint flags;
    uint frame_index;
    uint psr_max_hops;
    // Real-time mode: the previous frame's camera, sub-pixel jitter (pixels,
    // in [-0.5, 0.5]) and REBLUR's hit-distance parameters.
    vec3 prev_cam_position;
    float prev_tan_half_fov_y;
    vec3 prev_cam_right;
    float prev_aspect;
    vec3 prev_cam_up;
    float hit_dist_a;
    vec3 prev_cam_forward;
    float hit_dist_b;
    vec2 jitter;
    float hit_dist_c;
    uint signal_flags;
    // Russian roulette starts after this many bounces.
    uint rr_start;
    // Self-intersection offsets near the origin scale with the scene (<= 1).
    float ray_offset_scale;
} frame;

// flags bits
#define FLAG_NO_ENV_LIGHT_SAMPLING 1u
#define FLAG_PIXEL_CENTRE 2u
#define FLAG_INDEPENDENT_SAMPLES 4u  // reference mode: white-noise samples instead of Owen-scrambled Sobol'

// signal_flags bits
#define SIGNAL_REBLUR_PACKING 1u  // YCoCg radiance + normalized hit distance (else RELAX: RGB + hitT)
#define SIGNAL_LOBE_CHOICE 2u     // one secondary path per pixel, lobe picked at random
#define SIGNAL_PSR 4u             // primary surface replacement through mirrors
#define SIGNAL_SOBOL 8u           // paths draw from a Sobol' sequence over the screen and frames (else white noise)

// Direction of the camera ray through a point of the image (in pixels).
vec3 camera_ray_dir(vec2 pixel_pos) {
    vec2 ndc = pixel_pos / vec2(frame.image_size) * 2.0 - 1.0;
    return normalize(frame.cam_forward
        + ndc.x * frame.tan_half_fov_y * frame.aspect * frame.cam_right
        - ndc.y * frame.tan_half_fov_y * frame.cam_up);
}

#endif
