// Bindings and constants of the frame's last passes (TAA, tonemapping).
#ifndef POST_GLSL
#define POST_GLSL

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D in_composed;
layout(set = 0, binding = 1, rgba16f) uniform readonly image2D in_mv;
layout(set = 0, binding = 2, r32f) uniform readonly image2D in_viewz;
layout(set = 0, binding = 3, rgba32f) uniform readonly image2D taa_history; // rgb + view Z
layout(set = 0, binding = 4, rgba32f) uniform image2D taa_out;               // rgb + view Z
layout(set = 0, binding = 5, rgba8) uniform writeonly image2D final_out;      // sRGB-encoded
layout(set = 0, binding = 6, r32f) uniform image2D taa_flicker;               // luma variance over time

layout(push_constant, std430) uniform PostConstants {
    uvec2 size;
    vec2 jitter;          // this frame's sub-pixel offset, pixels
    uint flags;           // POST_TAA, POST_RESET
    uint tonemapper;
    float exposure;       // linear multiplier
    float taa_blend;      // weight of the current frame once the history is valid
    float clip_gamma;     // variance-clipping box half-width, in standard deviations
    float flicker_sigma;  // its widening by the pixel's own luma deviation over time
    float flicker_floor;  // relative deviation that does not widen it
} pc;

#define POST_TAA 1u
#define POST_RESET 2u

bool post_inside(ivec2 p) {
    return all(greaterThanEqual(p, ivec2(0))) && all(lessThan(p, ivec2(pc.size)));
}

vec3 rgb_to_ycocg_post(vec3 c) {
    return vec3((c.r + 2.0 * c.g + c.b) * 0.25, (c.r - c.b) * 0.5, (-c.r + 2.0 * c.g - c.b) * 0.25);
}

vec3 ycocg_to_rgb_post(vec3 c) {
    float t = c.x - c.z;
    return vec3(t + c.y, c.x + c.z, t - c.y);
}

vec3 finite_or_zero(vec3 c) {
    return (any(isnan(c)) || any(isinf(c))) ? vec3(0.0) : c;
}

#endif
