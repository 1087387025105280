#version 460
// RELAX-style temporal accumulation (SVGF, Schied et al. 2017): reproject the
// history through the motion vectors with per-tap plane-distance and normal
// tests, blend with 1/(history length + 1), accumulate luminance moments.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/relax_common.glsl"

layout(set = 0, binding = 20) uniform texture2D in_diff;
layout(set = 0, binding = 21) uniform texture2D in_spec;
layout(set = 0, binding = 22) uniform texture2D in_mv;
layout(set = 0, binding = 23) uniform texture2D in_viewz;
layout(set = 0, binding = 24) uniform texture2D in_normal_roughness;
layout(set = 0, binding = 25) uniform texture2D prev_diff;
layout(set = 0, binding = 26) uniform texture2D prev_spec;
layout(set = 0, binding = 27) uniform texture2D prev_moments;
layout(set = 0, binding = 28) uniform texture2D prev_viewz;
layout(set = 0, binding = 29) uniform texture2D prev_normal;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff;   // rgb + history length
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;   // rgb + history length
layout(set = 0, binding = 5, rgba16f) uniform writeonly image2D out_moments; // diff m1, m2, spec m1, m2
layout(set = 0, binding = 6, r32f) uniform writeonly image2D out_viewz;     // this frame's guides, for the next
layout(set = 0, binding = 7, rgba16f) uniform writeonly image2D out_normal;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    vec4 d = load_signal(in_diff, p);
    vec4 s = load_signal(in_spec, p);
    float z = load_view_z(in_viewz, p);
    vec4 nr = load_normal_roughness(in_normal_roughness, p);
    vec3 n = nr.xyz;
    vec3 mv = load_motion(in_mv, p);
    imageStore(out_viewz, p, vec4(z));
    imageStore(out_normal, p, nr);
    float ld = luma(d.rgb), ls = luma(s.rgb);

    vec3 hd = vec3(0.0), hs = vec3(0.0);
    vec4 hm = vec4(0.0);
    float hlen = 0.0, wsum = 0.0;
    if (rc.reset == 0u && z < 1e5) {
        vec2 uv_prev = (vec2(p) + 0.5) / vec2(rc.size) + mv.xy;
        vec2 pos = uv_prev * vec2(rc.size) - 0.5;
        ivec2 base = ivec2(floor(pos));
        vec2 f = pos - vec2(base);
        vec3 x = world_position(p, z);
        for (int k = 0; k < 4; ++k) {
            ivec2 q = base + ivec2(k & 1, k >> 1);
            if (!inside(q)) {
                continue;
            }
            float w = ((k & 1) == 1 ? f.x : 1.0 - f.x) * ((k >> 1) == 1 ? f.y : 1.0 - f.y);
            float pz = load_view_z(prev_viewz, q);
            vec3 pn = texelFetch(sampler2D(prev_normal, nearest_clamp), q, 0).xyz;
            // Disocclusion: the tap lies off this surface's plane (a plane-distance
            // test, so jitter and slanted surfaces keep their history), or faces elsewhere.
            float plane = abs(dot(n, prev_world_position(q, pz) - x));
            if (pz >= 1e5 || plane > rc.depth_threshold * max(z, 1e-3) || dot(pn, n) < 0.9) {
                continue;
            }
            vec4 pd = texelFetch(sampler2D(prev_diff, nearest_clamp), q, 0);
            vec4 ps = texelFetch(sampler2D(prev_spec, nearest_clamp), q, 0);
            hd += w * pd.rgb;
            hs += w * ps.rgb;
            hm += w * texelFetch(sampler2D(prev_moments, nearest_clamp), q, 0);
            hlen += w * pd.w;
            wsum += w;
        }
    }
    float len = 0.0;
    if (wsum > 1e-3) {
        hd /= wsum;
        hs /= wsum;
        hm /= wsum;
        len = hlen / wsum;
    }
    len = min(len + 1.0, rc.max_accumulated_frames);
    float a = 1.0 / len;
    vec3 cd = mix(hd, d.rgb, a);
    vec3 cs = mix(hs, s.rgb, a);
    vec4 m = mix(hm, vec4(ld, ld * ld, ls, ls * ls), a);
    imageStore(out_diff, p, vec4(cd, len));
    imageStore(out_spec, p, vec4(cs, len));
    imageStore(out_moments, p, m);
}
