#version 460
// RELAX-style history clamping: the slow history is held within the fast
// history's 3x3 mean ± k·σ (per channel), so it follows lighting changes
// within a few frames instead of lagging for its full length. The clamped
// history is the one kept for the next frame; this pass also keeps this
// frame's guides for it (the temporal pass, the only reader of last frame's,
// has run).
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/relax_common.glsl"

layout(set = 0, binding = 20) uniform texture2D slow_diff;
layout(set = 0, binding = 21) uniform texture2D slow_spec;
layout(set = 0, binding = 22) uniform texture2D fast_diff;
layout(set = 0, binding = 23) uniform texture2D fast_spec;
layout(set = 0, binding = 24) uniform texture2D viewz;
layout(set = 0, binding = 25) uniform texture2D normal_roughness;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D history_diff; // rgb + history length
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D history_spec;
layout(set = 0, binding = 5, r32f) uniform writeonly image2D history_viewz;
// IN_NORMAL_ROUGHNESS in its own 10:10:10:2 packing (half an RGBA16F texel);
// readers decode it as they decode the input.
layout(set = 0, binding = 6, rgb10_a2) uniform writeonly image2D history_normal;

vec4 clamp_to_fast(texture2D slow, texture2D fast, ivec2 p) {
    vec4 h = load_signal(slow, p);
    vec3 m1 = vec3(0.0), m2 = vec3(0.0);
    float n = 0.0;
    for (int y = -1; y <= 1; ++y) {
        for (int x = -1; x <= 1; ++x) {
            ivec2 q = clamp(p + ivec2(x, y), ivec2(0), ivec2(rc.size) - 1);
            if (load_view_z(viewz, q) >= VIEWZ_SKY) {
                continue;
            }
            vec3 f = load_signal(fast, q).rgb;
            m1 += f;
            m2 += f * f;
            n += 1.0;
        }
    }
    if (n == 0.0) {
        return h;
    }
    m1 /= n;
    vec3 sigma2 = max(m2 / n - m1 * m1, vec3(0.0));
    // The fast history is itself a mean of few frames: its own sampling noise
    // (the pixel's temporal variance over the fast length) widens the box.
    float v = max(load_signal(fast, p).w, 0.0) / rc.max_fast_accumulated_frames;
    vec3 k = rc.history_clamp_sigma * sqrt(sigma2 + v);
    return vec4(clamp(h.rgb, m1 - k, m1 + k), h.w);
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    float z = load_view_z(viewz, p);
    if (sky_keeps_guides(z)) {
        // A kept surface history (see sky_keeps_history) passes unclamped,
        // and the guides it was accumulated with stay.
        imageStore(history_diff, p, load_signal(slow_diff, p));
        if (DENOISE_SPECULAR) {
            imageStore(history_spec, p, load_signal(slow_spec, p));
        }
        return;
    }
    imageStore(history_diff, p, f16_round(clamp_to_fast(slow_diff, fast_diff, p)));
    if (DENOISE_SPECULAR) {
        imageStore(history_spec, p, f16_round(clamp_to_fast(slow_spec, fast_spec, p)));
    }
    imageStore(history_viewz, p, vec4(z));
    imageStore(history_normal, p, texelFetch(sampler2D(normal_roughness, nearest_clamp), p, 0));
}
