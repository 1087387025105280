#version 460
// The stand-in's spatial pass: a 3×3 blur of the history weighted by view-Z
// similarity, into OUT_DIFF/SPEC_RADIANCE_HITDIST; the history length goes
// into the outputs' alpha, as RELAX does.
#include "common.glsl"
layout(local_size_x = 16, local_size_y = 16) in;

layout(set = 0, binding = 20) uniform texture2D history_diff;
layout(set = 0, binding = 21) uniform texture2D history_spec;
layout(set = 0, binding = 22) uniform texture2D in_viewz;
layout(set = 0, binding = 23) uniform texture2D history_length;
layout(set = 0, binding = 24) uniform texture2D half_luminance;
layout(set = 0, binding = 3) uniform writeonly image2D out_diff;
layout(set = 0, binding = 4) uniform writeonly image2D out_spec;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = ivec2(resource_size());
    if (any(greaterThanEqual(p, size))) {
        return;
    }
    float z = texelFetch(in_viewz, p, 0).x;
    vec4 diff = vec4(0.0), spec = vec4(0.0);
    float total = 0.0;
    for (int dy = -1; dy <= 1; dy++) {
        for (int dx = -1; dx <= 1; dx++) {
            ivec2 q = clamp(p + ivec2(dx, dy), ivec2(0), size - 1);
            float zq = texelFetch(in_viewz, q, 0).x;
            float w = exp(-abs(zq - z) / (0.02 * abs(z) + 1e-3));
            diff += w * texelFetch(history_diff, q, 0);
            spec += w * texelFetch(history_spec, q, 0);
            total += w;
        }
    }
    float len = texelFetch(history_length, p, 0).x * 255.0;
    // Bound and sampled so the transient pool's downsampled size is exercised.
    float lum = textureLod(sampler2D(half_luminance, nearest_clamp), (vec2(p) + 0.5) / vec2(size), 0.0).x;
    imageStore(out_diff, p, vec4(diff.rgb / total, len + 0.0 * lum));
    imageStore(out_spec, p, vec4(spec.rgb / total, len));
}
