#version 460
// ReBLUR-style temporal stabilization: a second, longer history of the
// output, reprojected like the main one, clamped to the mean ± k·σ of this
// frame's 3x3 neighbourhood (YCoCg) so it cannot lag; the clamp's pull is the
// anti-lag signal that shortens the stabilized history where lighting changed.
// Its length can be held under a fraction of the main history's, so that it
// does not keep the first, blurriest outputs
// (ReblurSettings::stabilized_history_fraction).
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/reblur_common.glsl"

layout(set = 0, binding = 20) uniform texture2D cur_diff;
layout(set = 0, binding = 21) uniform texture2D cur_spec;
layout(set = 0, binding = 22) uniform texture2D in_mv;
layout(set = 0, binding = 23) uniform texture2D in_viewz;
layout(set = 0, binding = 24) uniform texture2D in_normal_roughness;
layout(set = 0, binding = 25) uniform texture2D prev_stab_diff;
layout(set = 0, binding = 26) uniform texture2D prev_stab_spec;
layout(set = 0, binding = 27) uniform texture2D prev_viewz;
layout(set = 0, binding = 28) uniform texture2D prev_normal;
layout(set = 0, binding = 29) uniform texture2D data; // main history lengths (diffuse, specular)
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff;
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;
layout(set = 0, binding = 5, rgba16f) uniform writeonly image2D stab_diff; // rgb + stabilized length
layout(set = 0, binding = 6, rgba16f) uniform writeonly image2D stab_spec;

// Clamps the reprojected history to this frame's neighbourhood and blends.
vec4 stabilize(vec4 c, vec4 hist, bool valid, vec3 mean, vec3 sigma, float main_len, out float len) {
    if (!valid) {
        len = 1.0;
        return c;
    }
    vec3 lo = mean - rc.antilag_sigma * sigma, hi = mean + rc.antilag_sigma * sigma;
    vec3 clamped = clamp(hist.rgb, lo, hi);
    // Anti-lag: the further the history sat outside the box, the shorter it gets.
    float pull = abs(hist.x - clamped.x) / max(sigma.x, 1e-4 * max(mean.x, 1e-4));
    len = min(hist.w / (1.0 + pull * pull) + 1.0, rc.max_stabilized_frames);
    if (rc.stabilized_history_fraction > 0.0) {
        len = min(len, max(1.0, rc.stabilized_history_fraction * main_len));
    }
    return vec4(mix(clamped, c.rgb, 1.0 / len), c.w);
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    float z = load_view_z(in_viewz, p);
    vec4 cd = load_signal(cur_diff, p);
    vec4 cs = vec4(0.0);
    if (DENOISE_SPECULAR) {
        cs = load_signal(cur_spec, p);
    }
    if (z >= VIEWZ_SKY) {
        imageStore(out_diff, p, f16_round(cd));
        imageStore(stab_diff, p, f16_round(vec4(cd.rgb, 0.0)));
        if (DENOISE_SPECULAR) {
            imageStore(out_spec, p, f16_round(cs));
            imageStore(stab_spec, p, f16_round(vec4(cs.rgb, 0.0)));
        }
        return;
    }
    vec4 nr = load_normal_roughness(in_normal_roughness, p);
    vec3 mv = load_motion(in_mv, p);
    vec3 x = world_position(p, z);

    // Neighbourhood moments over surface pixels.
    vec3 m1d = vec3(0.0), m2d = vec3(0.0), m1s = vec3(0.0), m2s = vec3(0.0);
    float n = 0.0;
    for (int y = -1; y <= 1; ++y) {
        for (int xo = -1; xo <= 1; ++xo) {
            ivec2 q = clamp(p + ivec2(xo, y), ivec2(0), ivec2(rc.size) - 1);
            if (load_view_z(in_viewz, q) >= VIEWZ_SKY) {
                continue;
            }
            vec3 a = load_signal(cur_diff, q).rgb;
            m1d += a;
            m2d += a * a;
            if (DENOISE_SPECULAR) {
                vec3 b = load_signal(cur_spec, q).rgb;
                m1s += b;
                m2s += b * b;
            }
            n += 1.0;
        }
    }
    m1d /= n; m2d /= n; m1s /= n; m2s /= n;
    vec3 sd = sqrt(max(m2d - m1d * m1d, vec3(0.0)));
    vec3 ss = sqrt(max(m2s - m1s * m1s, vec3(0.0)));

    vec4 hd = vec4(0.0), hs = vec4(0.0);
    bool vd = false, vs = false;
    if (rc.reset == 0u) {
        vec2 uv = (vec2(p) + 0.5) / vec2(rc.size);
        Taps t = reprojection_taps(uv + mv.xy, x, nr.xyz, z, prev_viewz, prev_normal, true);
        if (t.sum > 1e-3) {
            hd = gather_taps(prev_stab_diff, t);
            vd = true;
        }
        float va = virtual_motion_amount(nr.w);
        Taps ts = t;
        if (DENOISE_SPECULAR && va > 0.5) {
            ts = reprojection_taps(virtual_prev_uv(x, hit_dist_world(cs.w, z, nr.w)), x, nr.xyz, z, prev_viewz, prev_normal, false);
        } else if (t.from_neighbour) {
            ts.sum = 0.0; // the specular history is never a neighbour's (see reprojection_taps)
        }
        if (DENOISE_SPECULAR && ts.sum > 1e-3) {
            hs = gather_taps(prev_stab_spec, ts);
            vs = true;
        }
    }
    float ld, ls;
    vec2 main_len = min(texelFetch(sampler2D(data, nearest_clamp), p, 0).xy, vec2(rc.max_accumulated_frames));
    vec4 od = stabilize(cd, hd, vd, m1d, sd, main_len.x, ld);
    imageStore(out_diff, p, f16_round(od));
    imageStore(stab_diff, p, f16_round(vec4(od.rgb, ld)));
    if (DENOISE_SPECULAR) {
        vec4 os = stabilize(cs, hs, vs, m1s, ss, main_len.y, ls);
        imageStore(out_spec, p, f16_round(os));
        imageStore(stab_spec, p, f16_round(vec4(os.rgb, ls)));
    }
}
