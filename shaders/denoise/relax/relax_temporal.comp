#version 460
// RELAX-style temporal accumulation (SVGF, Schied et al. 2017): reproject the
// history through the motion vectors (specular also through the virtual
// image's motion, blended by roughness) with per-tap plane-distance and normal
// tests, blend with 1/(history length), accumulate luminance moments. A fast
// history (a few frames) is kept beside the slow one; the history-clamp pass
// holds the slow one to it, so lighting changes do not lag.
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
layout(set = 0, binding = 30) uniform texture2D prev_fast_diff;
layout(set = 0, binding = 31) uniform texture2D prev_fast_spec;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff;   // rgb + history length
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;   // rgb + history length
layout(set = 0, binding = 5, rgba16f) uniform writeonly image2D out_moments; // diff m1, m2, spec m1, m2
layout(set = 0, binding = 6, r32f) uniform writeonly image2D out_viewz;     // this frame's guides, for the next
layout(set = 0, binding = 7, rgb10_a2) uniform writeonly image2D out_normal; // IN_NORMAL_ROUGHNESS, as packed
layout(set = 0, binding = 8, rgba16f) uniform writeonly image2D out_fast_diff; // rgb + fast length
layout(set = 0, binding = 9, rgba16f) uniform writeonly image2D out_fast_spec;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    vec4 d = load_signal(in_diff, p);
    vec4 s = vec4(0.0);
    if (DENOISE_SPECULAR) {
        s = load_signal(in_spec, p);
    }
    float z = load_view_z(in_viewz, p);
    vec4 nr = load_normal_roughness(in_normal_roughness, p);
    vec3 mv = load_motion(in_mv, p);
    imageStore(out_viewz, p, vec4(z));
    // Kept in the input's own 10:10:10:2 packing (half an RGBA16F texel);
    // readers decode it as they decode the input.
    imageStore(out_normal, p, texelFetch(sampler2D(in_normal_roughness, nearest_clamp), p, 0));
    float ld = luma(d.rgb), ls = luma(s.rgb);

    vec4 hd = vec4(0.0), hs = vec4(0.0), fd = vec4(0.0), fs = vec4(0.0);
    vec2 md = vec2(0.0), ms = vec2(0.0);
    vec2 len = vec2(0.0); // diffuse, specular
    if (rc.reset == 0u && z < VIEWZ_SKY) {
        vec3 x = world_position(p, z);
        vec2 uv = (vec2(p) + 0.5) / vec2(rc.size);
        Taps t = reprojection_taps(uv + mv.xy, x, nr.xyz, z, prev_viewz, prev_normal);
        vec4 hs_surface = vec4(0.0), fs_surface = vec4(0.0);
        vec2 ms_surface = vec2(0.0);
        if (t.sum > 1e-3) {
            hd = gather_taps(prev_diff, t);
            fd = gather_taps(prev_fast_diff, t);
            vec4 m = gather_taps(prev_moments, t);
            md = m.xy;
            ms_surface = m.zw;
            if (DENOISE_SPECULAR) {
                hs_surface = gather_taps(prev_spec, t);
                fs_surface = gather_taps(prev_fast_spec, t);
            }
            len.x = hd.w;
        }
        // Specular: blend in the virtual image's history by roughness.
        float va = virtual_motion_amount(nr.w);
        float len_surface = hs_surface.w;
        hs = hs_surface;
        fs = fs_surface;
        ms = ms_surface;
        len.y = len_surface * (1.0 - va);
        if (DENOISE_SPECULAR && va > 0.0) {
            Taps tv = reprojection_taps(virtual_prev_uv(x, s.w), x, nr.xyz, z, prev_viewz, prev_normal);
            if (tv.sum > 1e-3) {
                vec4 hv = gather_taps(prev_spec, tv);
                vec4 fv = gather_taps(prev_fast_spec, tv);
                vec2 mvv = gather_taps(prev_moments, tv).zw;
                if (len_surface > 0.0) {
                    hs = mix(hs_surface, hv, va);
                    fs = mix(fs_surface, fv, va);
                    ms = mix(ms_surface, mvv, va);
                    len.y = mix(len_surface, hv.w, va);
                } else {
                    hs = hv;
                    fs = fv;
                    ms = mvv;
                    len.y = hv.w * va;
                }
            }
        }
    }
    vec2 fast_len = min(vec2(fd.w, fs.w) + 1.0, vec2(rc.max_fast_accumulated_frames));
    len = min(len + 1.0, vec2(rc.max_accumulated_frames));
    fast_len = min(fast_len, len);
    vec2 a = 1.0 / len, af = 1.0 / fast_len;
    imageStore(out_diff, p, f16_round(vec4(mix(hd.rgb, d.rgb, a.x), len.x)));
    imageStore(out_fast_diff, p, f16_round(vec4(mix(fd.rgb, d.rgb, af.x), fast_len.x)));
    if (DENOISE_SPECULAR) {
        imageStore(out_spec, p, f16_round(vec4(mix(hs.rgb, s.rgb, a.y), len.y)));
        imageStore(out_fast_spec, p, f16_round(vec4(mix(fs.rgb, s.rgb, af.y), fast_len.y)));
    }
    imageStore(out_moments, p, f16_round(vec4(mix(md, vec2(ld, ld * ld), a.x), mix(ms, vec2(ls, ls * ls), a.y))));
}
