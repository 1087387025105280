// Shared by the RELAX-style passes (NRD binding convention: set 0 storage
// images from 3, sampled images from 20; set 1 samplers 0/1 and constants 2).
#ifndef RELAX_COMMON_GLSL
#define RELAX_COMMON_GLSL

layout(set = 1, binding = 0) uniform sampler nearest_clamp;
layout(set = 1, binding = 1) uniform sampler linear_clamp;
layout(set = 1, binding = 2) uniform RelaxConstants {
    uvec2 size;
    uint step;          // a-trous step (1, 2, 4, ...)
    uint reset;         // 1: ignore history (first frame, camera cut)
    float max_accumulated_frames;
    float phi_luminance;
    float phi_normal;
    float depth_threshold;
    float variance_history_threshold;
    float tan_half_fov_y;
    float aspect;
    float pad0;
    vec4 cam_position;
    vec4 cam_right;
    vec4 cam_up;
    vec4 cam_forward;
    vec4 prev_cam_position;
    vec4 prev_cam_right;
    vec4 prev_cam_up;
    vec4 prev_cam_forward;
} rc;

// World position of a pixel's sample from its view depth (unjittered centre).
vec3 world_position(ivec2 p, float view_z) {
    vec2 ndc = (vec2(p) + 0.5) / vec2(rc.size) * 2.0 - 1.0;
    vec3 d = rc.cam_forward.xyz + ndc.x * rc.tan_half_fov_y * rc.aspect * rc.cam_right.xyz
        - ndc.y * rc.tan_half_fov_y * rc.cam_up.xyz;
    return rc.cam_position.xyz + d * view_z;
}

float luma(vec3 c) {
    return dot(c, vec3(0.2126, 0.7152, 0.0722));
}

// NRD 4.17 R10G10B10A2 normal decode (see nrd_encoding.glsl).
vec3 decode_normal(vec4 p) {
    float t = 2.0 * p.z - 1.0;
    vec3 n = vec3(p.x - p.y, p.x + p.y - 1.0, 0.0);
    n.z = (t >= 0.0 ? 1.0 : -1.0) * (1.0 - abs(n.x) - abs(n.y));
    return normalize(n);
}

bool inside(ivec2 p) {
    return all(greaterThanEqual(p, ivec2(0))) && all(lessThan(p, ivec2(rc.size)));
}

// The same with last frame's camera.
vec3 prev_world_position(ivec2 p, float view_z) {
    vec2 ndc = (vec2(p) + 0.5) / vec2(rc.size) * 2.0 - 1.0;
    vec3 d = rc.prev_cam_forward.xyz + ndc.x * rc.tan_half_fov_y * rc.aspect * rc.prev_cam_right.xyz
        - ndc.y * rc.tan_half_fov_y * rc.prev_cam_up.xyz;
    return rc.prev_cam_position.xyz + d * view_z;
}

#endif
