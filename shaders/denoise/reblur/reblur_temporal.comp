#version 460
// ReBLUR-style temporal accumulation: last frame's (post-blurred) history is
// reprojected through the surface motion (diffuse) and, for specular, also
// through the virtual image's motion, blended by roughness. Each tap must pass
// the plane-distance and normal tests; the per-pixel history length grows by
// one per frame up to the cap and restarts where the history is disoccluded.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/reblur_common.glsl"

layout(set = 0, binding = 20) uniform texture2D cur_diff;
layout(set = 0, binding = 21) uniform texture2D cur_spec;
layout(set = 0, binding = 22) uniform texture2D in_mv;
layout(set = 0, binding = 23) uniform texture2D in_viewz;
layout(set = 0, binding = 24) uniform texture2D in_normal_roughness;
layout(set = 0, binding = 25) uniform texture2D prev_diff;
layout(set = 0, binding = 26) uniform texture2D prev_spec;
layout(set = 0, binding = 27) uniform texture2D prev_data;
layout(set = 0, binding = 28) uniform texture2D prev_viewz;
layout(set = 0, binding = 29) uniform texture2D prev_normal;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff;
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;
layout(set = 0, binding = 5, rg16f) uniform writeonly image2D out_data;   // x: diffuse, y: specular frames since the history started

// Hit distances converge faster than radiance: they shape the blur, and a
// lagging hit distance would blur new detail.
const float HIT_DIST_MAX_FRAMES = 8.0;
// Largest integer an f16 holds exactly.
const float HISTORY_COUNT_MAX = 2048.0;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    float z = load_view_z(in_viewz, p);
    vec4 nr = load_normal_roughness(in_normal_roughness, p);
    vec3 mv = load_motion(in_mv, p);
    vec4 d = load_signal(cur_diff, p);
    vec4 s = vec4(0.0);
    if (DENOISE_SPECULAR) {
        s = load_signal(cur_spec, p);
    }
    if (z >= VIEWZ_SKY) {
        bool keep = sky_keeps_history(z, mv);
        imageStore(out_diff, p, f16_round(keep ? load_signal(prev_diff, p) : d));
        if (DENOISE_SPECULAR) {
            imageStore(out_spec, p, f16_round(keep ? load_signal(prev_spec, p) : s));
        }
        imageStore(out_data, p, f16_round(keep ? texelFetch(sampler2D(prev_data, nearest_clamp), p, 0) : vec4(0.0)));
        return;
    }
    vec3 x = world_position(p, z);
    vec2 uv = (vec2(p) + 0.5) / vec2(rc.size);
    vec4 hd = vec4(0.0), hs = vec4(0.0);
    vec2 len = vec2(0.0);
    if (rc.reset == 0u) {
        Taps t = reprojection_taps(uv + mv.xy, x, nr.xyz, z, prev_viewz, prev_normal, true);
        vec4 hs_surface = vec4(0.0);
        float len_surface = 0.0;
        if (t.sum > 1e-3) {
            hd = gather_taps(prev_diff, t);
            vec2 l = gather_taps(prev_data, t).xy;
            len.x = l.x;
            // The specular history is never a neighbour's (see reprojection_taps).
            if (DENOISE_SPECULAR && !t.from_neighbour) {
                hs_surface = gather_taps(prev_spec, t);
                len_surface = l.y;
            }
        }
        float va = virtual_motion_amount(nr.w);
        vec4 hs_virtual = vec4(0.0);
        float len_virtual = 0.0;
        if (DENOISE_SPECULAR && va > 0.0) {
            float hit = hit_dist_world(s.w, z, nr.w);
            Taps tv = reprojection_taps(virtual_prev_uv(x, hit), x, nr.xyz, z, prev_viewz, prev_normal, false);
            if (tv.sum > 1e-3) {
                hs_virtual = gather_taps(prev_spec, tv);
                len_virtual = gather_taps(prev_data, tv).y;
            }
        }
        if (len_surface > 0.0 && len_virtual > 0.0) {
            hs = mix(hs_surface, hs_virtual, va);
            len.y = mix(len_surface, len_virtual, va);
        } else if (len_virtual > 0.0) {
            hs = hs_virtual;
            len.y = len_virtual * va;
        } else {
            // The surface's history of a mirror-like reflection is the wrong image
            // once the camera moves: trust it by how rough the surface is.
            hs = hs_surface;
            len.y = len_surface * (1.0 - va);
        }
    }
    // The stored length counts on past the accumulation cap (to HISTORY_COUNT_MAX)
    // so that the blur radius, which shrinks with it, keeps shrinking on static
    // pixels; the blend weight stops at the cap. With the radius frozen at the
    // cap's, the recurrent blur compounds without end at a fixed radius (Cornell
    // box 128², reblur, 64 frames: HDR-FLIP 0.0804 capped, 0.0784 counting on).
    len = min(len + 1.0, vec2(HISTORY_COUNT_MAX));
    vec2 a = 1.0 / min(len, vec2(rc.max_accumulated_frames));
    vec2 ah = 1.0 / min(len, vec2(HIT_DIST_MAX_FRAMES));
    imageStore(out_diff, p, f16_round(vec4(mix(hd.rgb, d.rgb, a.x), mix(hd.w, d.w, ah.x))));
    if (DENOISE_SPECULAR) {
        imageStore(out_spec, p, f16_round(vec4(mix(hs.rgb, s.rgb, a.y), mix(hs.w, s.w, ah.y))));
    }
    imageStore(out_data, p, f16_round(vec4(len, 0.0, 0.0)));
}
