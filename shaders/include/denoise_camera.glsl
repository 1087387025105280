// The camera fields every built-in denoiser's constant block ends with
// (Rust: denoise::CameraConstants, std140).
#ifndef DENOISE_CAMERA_GLSL
#define DENOISE_CAMERA_GLSL

#define DENOISE_CAMERA_FIELDS \
    float tan_half_fov_y;     \
    float aspect;             \
    float camera_pad0;        \
    float camera_pad1;        \
    vec4 cam_position;        \
    vec4 cam_right;           \
    vec4 cam_up;              \
    vec4 cam_forward;         \
    vec4 prev_cam_position;   \
    vec4 prev_cam_right;      \
    vec4 prev_cam_up;         \
    vec4 prev_cam_forward;    \
    vec4 jitter; /* xy: this frame's sub-pixel offset (pixels), zw: last frame's */

#endif
