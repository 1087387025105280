#version 460
// ReBLUR-style history fix: where the history is shorter than a few frames
// (disocclusion), the accumulated signal is replaced by a wide, sparse 5x5
// gather that prefers neighbours with longer histories, so newly revealed
// regions are not left with one frame's noise.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/reblur_common.glsl"

layout(set = 0, binding = 20) uniform texture2D in_diff;
layout(set = 0, binding = 21) uniform texture2D in_spec;
layout(set = 0, binding = 22) uniform texture2D in_viewz;
layout(set = 0, binding = 23) uniform texture2D in_normal_roughness;
layout(set = 0, binding = 24) uniform texture2D data;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff;
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;

vec4 fix_signal(texture2D src, ivec2 p, vec3 x, vec4 nr, float z, float len, bool specular, int channel) {
    vec4 c = load_signal(src, p);
    if (len >= rc.history_fix_frames) {
        return c;
    }
    float stride = max(1.0, rc.max_blur_radius * 0.2 * (rc.history_fix_frames - len + 1.0) / rc.history_fix_frames);
    float max_angle = lobe_angle(specular, nr.w);
    vec4 sum = c * len;
    float wsum = len;
    for (int y = -2; y <= 2; ++y) {
        for (int xo = -2; xo <= 2; ++xo) {
            ivec2 q = p + ivec2(round(vec2(xo, y) * stride));
            if ((xo == 0 && y == 0) || !inside(q)) {
                continue;
            }
            float qz = load_view_z(in_viewz, q);
            if (qz >= VIEWZ_SKY) {
                continue;
            }
            vec4 qnr = load_normal_roughness(in_normal_roughness, q);
            float w = plane_weight(nr.xyz, x, world_position(q, qz), z) * normal_weight(nr.xyz, qnr.xyz, max_angle);
            if (specular) {
                w *= clamp(1.0 - abs(qnr.w - nr.w) / (rc.roughness_fraction * max(nr.w, 0.05) + 0.01), 0.0, 1.0);
            }
            w *= texelFetch(sampler2D(data, nearest_clamp), q, 0)[channel];
            sum += w * load_signal(src, q);
            wsum += w;
        }
    }
    return wsum > 0.0 ? sum / wsum : c;
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    float z = load_view_z(in_viewz, p);
    if (z >= VIEWZ_SKY) {
        imageStore(out_diff, p, load_signal(in_diff, p));
        imageStore(out_spec, p, load_signal(in_spec, p));
        return;
    }
    vec4 nr = load_normal_roughness(in_normal_roughness, p);
    vec3 x = world_position(p, z);
    vec2 len = texelFetch(sampler2D(data, nearest_clamp), p, 0).xy;
    imageStore(out_diff, p, fix_signal(in_diff, p, x, nr, z, len.x, false, 0));
    imageStore(out_spec, p, fix_signal(in_spec, p, x, nr, z, len.y, true, 1));
}
