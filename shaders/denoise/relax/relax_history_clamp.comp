#version 460
// RELAX-style history clamping: the slow history is held within the fast
// history's 3x3 mean ± k·σ (per channel), so it follows lighting changes
// within a few frames instead of lagging for its full length.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/relax_common.glsl"

layout(set = 0, binding = 20) uniform texture2D slow_diff;
layout(set = 0, binding = 21) uniform texture2D slow_spec;
layout(set = 0, binding = 22) uniform texture2D fast_diff;
layout(set = 0, binding = 23) uniform texture2D fast_spec;
layout(set = 0, binding = 24) uniform texture2D viewz;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff;
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;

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
    vec3 sigma = sqrt(max(m2 / n - m1 * m1, vec3(0.0)));
    vec3 k = rc.history_clamp_sigma * sigma;
    return vec4(clamp(h.rgb, m1 - k, m1 + k), h.w);
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    imageStore(out_diff, p, f16_round(clamp_to_fast(slow_diff, fast_diff, p)));
    if (DENOISE_SPECULAR) {
        imageStore(out_spec, p, f16_round(clamp_to_fast(slow_spec, fast_spec, p)));
    }
}
