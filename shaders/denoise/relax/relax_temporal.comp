#version 460
// RELAX-style temporal accumulation (SVGF, Schied et al. 2017): reproject the
// history through the motion vectors (specular also through the virtual
// image's motion, blended by roughness) with per-tap plane-distance and normal
// tests, blend with 1/(history length). The luminance's variance is
// accumulated beside (its first moment is the history's own luminance, as in
// NRD's RELAX, which keeps only the second). A fast history (a few frames) is
// kept beside the slow one; the history-clamp pass holds the slow one to it,
// so lighting changes do not lag.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/relax_common.glsl"

layout(set = 0, binding = 20) uniform texture2D in_diff;
layout(set = 0, binding = 21) uniform texture2D in_spec;
layout(set = 0, binding = 22) uniform texture2D in_mv;
layout(set = 0, binding = 23) uniform texture2D in_viewz;
layout(set = 0, binding = 24) uniform texture2D in_normal_roughness;
layout(set = 0, binding = 25) uniform texture2D prev_diff;
layout(set = 0, binding = 26) uniform texture2D prev_spec;
layout(set = 0, binding = 27) uniform texture2D prev_viewz;
layout(set = 0, binding = 28) uniform texture2D prev_normal;
layout(set = 0, binding = 29) uniform texture2D prev_fast_diff; // rgb + luminance variance
layout(set = 0, binding = 30) uniform texture2D prev_fast_spec;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff;   // rgb + history length
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;   // rgb + history length
layout(set = 0, binding = 5, rgba16f) uniform writeonly image2D out_fast_diff; // rgb + luminance variance
layout(set = 0, binding = 6, rgba16f) uniform writeonly image2D out_fast_spec;

// The luminance variance after blending `l` into a history of luminance `m`
// and variance `v` with weight `a` (an exponential Welford update: the same
// as blending both raw moments, without the f16 cancellation of m2 - m1²).
float blend_variance(float v, float m, float l, float a) {
    float d = l - m;
    return (1.0 - a) * (v + a * d * d);
}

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
    float ld = luma(d.rgb), ls = luma(s.rgb);
    if (sky_keeps_history(z, mv)) {
        imageStore(out_diff, p, load_signal(prev_diff, p));
        imageStore(out_fast_diff, p, load_signal(prev_fast_diff, p));
        if (DENOISE_SPECULAR) {
            imageStore(out_spec, p, load_signal(prev_spec, p));
            imageStore(out_fast_spec, p, load_signal(prev_fast_spec, p));
        }
        return;
    }

    vec4 hd = vec4(0.0), hs = vec4(0.0), fd = vec4(0.0), fs = vec4(0.0);
    vec2 len = vec2(0.0); // diffuse, specular
    if (rc.reset == 0u && z < VIEWZ_SKY) {
        vec3 x = world_position(p, z);
        vec2 uv = (vec2(p) + 0.5) / vec2(rc.size);
        Taps t = reprojection_taps(uv + mv.xy, x, nr.xyz, z, prev_viewz, prev_normal, true);
        vec4 hs_surface = vec4(0.0), fs_surface = vec4(0.0);
        if (t.sum > 1e-3) {
            hd = gather_taps(prev_diff, t);
            fd = gather_taps(prev_fast_diff, t);
            len.x = hd.w;
            // The specular history is never a neighbour's (see reprojection_taps).
            if (DENOISE_SPECULAR && !t.from_neighbour) {
                hs_surface = gather_taps(prev_spec, t);
                fs_surface = gather_taps(prev_fast_spec, t);
            }
        }
        // Specular: blend in the virtual image's history by roughness.
        float va = virtual_motion_amount(nr.w);
        float len_surface = hs_surface.w;
        hs = hs_surface;
        fs = fs_surface;
        len.y = len_surface * (1.0 - va);
        if (DENOISE_SPECULAR && va > 0.0) {
            Taps tv = reprojection_taps(virtual_prev_uv(x, s.w), x, nr.xyz, z, prev_viewz, prev_normal, false);
            if (tv.sum > 1e-3) {
                vec4 hv = gather_taps(prev_spec, tv);
                vec4 fv = gather_taps(prev_fast_spec, tv);
                if (len_surface > 0.0) {
                    hs = mix(hs_surface, hv, va);
                    fs = mix(fs_surface, fv, va);
                    len.y = mix(len_surface, hv.w, va);
                } else {
                    hs = hv;
                    fs = fv;
                    len.y = hv.w * va;
                }
            }
        }
    }
    len = min(len + 1.0, vec2(rc.max_accumulated_frames));
    // The fast history's own length is the slow one's, capped.
    vec2 fast_len = min(len, vec2(rc.max_fast_accumulated_frames));
    vec2 a = 1.0 / len, af = 1.0 / fast_len;
    // A new history (len 1) has the variance of nothing: 0, as its moments were.
    float vd = blend_variance(fd.w, luma(hd.rgb), ld, a.x);
    imageStore(out_diff, p, f16_round(vec4(mix(hd.rgb, d.rgb, a.x), len.x)));
    imageStore(out_fast_diff, p, f16_round(vec4(mix(fd.rgb, d.rgb, af.x), vd)));
    if (DENOISE_SPECULAR) {
        float vs = blend_variance(fs.w, luma(hs.rgb), ls, a.y);
        imageStore(out_spec, p, f16_round(vec4(mix(hs.rgb, s.rgb, a.y), len.y)));
        imageStore(out_fast_spec, p, f16_round(vec4(mix(fs.rgb, s.rgb, af.y), vs)));
    }
}
