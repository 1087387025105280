#version 460
// ReBLUR-style blur and post-blur (one shader, two dispatches): a rotated
// Poisson-disk blur whose radius follows the hit-distance factor and the
// specular lobe, and shrinks as the history grows (the history already
// averages many frames, counted on past its cap). The post-blur's output is
// next frame's history, which makes the blur recurrent; when TAA follows, the
// blur's output is the history and the post-blur is the displayed frame's
// alone (ReblurSettings::taa_post_blur_radius_scale).
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/reblur_common.glsl"

layout(set = 0, binding = 20) uniform texture2D in_diff;
layout(set = 0, binding = 21) uniform texture2D in_spec;
layout(set = 0, binding = 22) uniform texture2D in_viewz;
layout(set = 0, binding = 23) uniform texture2D in_normal_roughness;
layout(set = 0, binding = 24) uniform texture2D data;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff;
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;

// pass_kind of the post-blur when its output is the displayed frame's alone.
const uint DISPLAY_POST_BLUR = 4u;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    float z = load_view_z(in_viewz, p);
    vec4 cd = load_signal(in_diff, p);
    if (z >= VIEWZ_SKY) {
        imageStore(out_diff, p, f16_round(cd));
        if (DENOISE_SPECULAR) {
            imageStore(out_spec, p, f16_round(load_signal(in_spec, p)));
        }
        return;
    }
    vec4 nr = load_normal_roughness(in_normal_roughness, p);
    vec3 x = world_position(p, z);
    vec2 len = max(texelFetch(sampler2D(data, nearest_clamp), p, 0).xy, vec2(1.0));
    vec2 shrink = 1.0 / sqrt(len);
    // The blurs that feed the history fade out over the second half of its
    // cap, so a static pixel ends up as the temporal mean of its own samples:
    // a recurrent blur that never stops compounds frame after frame into the
    // converged image (MetalRoughSpheresNoTextures, 256², HDR-FLIP after 16 /
    // 32 / 64 frames 0.069 / 0.061 / 0.060 without the fade; TAA alone
    // 0.070 / 0.055 / 0.048). Faded over the whole cap, young histories lost
    // too much (Cornell box, 128², 16 frames, against Mitsuba 0.0995 -> 0.1018).
    if (rc.pass_kind != DISPLAY_POST_BLUR) {
        float half_cap = 0.5 * rc.max_accumulated_frames;
        shrink *= clamp((rc.max_accumulated_frames - len) / half_cap, 0.0, 1.0);
    }
    // The kernel turns every frame where the result is accumulated; the
    // display-only post-blur keeps one rotation per pixel, as nothing but TAA
    // would average its turning (static frame-to-frame change, 64² Cornell
    // box: 0.95 % turning, 0.72 % fixed; same HDR-FLIP).
    uint seed = rc.pass_kind == DISPLAY_POST_BLUR ? 0x9e3779b9u : rc.frame_index * 3u + rc.pass_kind;
    float angle = hash_pixel(p, seed) * 6.2831853;

    float hd = hit_dist_world(cd.w, z, 1.0);
    float rd = rc.max_blur_radius * rc.radius_scale * hit_distance_factor(hd, z) * shrink.x;
    rd = max(rd, rc.min_blur_radius);
    vec4 d = poisson_blur(in_diff, in_viewz, in_normal_roughness, p, x, nr, z, rd, false, angle);
    imageStore(out_diff, p, f16_round(d));

    if (DENOISE_SPECULAR) {
        vec4 cs = load_signal(in_spec, p);
        float lobe = min(specular_lobe_tan(nr.w), 1.0);
        float hs = hit_dist_world(cs.w, z, nr.w);
        float rs = rc.max_blur_radius * rc.radius_scale * hit_distance_factor(hs, z) * lobe * shrink.y;
        rs = max(rs, rc.min_blur_radius * smoothstep(0.0, 0.25, nr.w));
        vec4 s = poisson_blur(in_spec, in_viewz, in_normal_roughness, p, x, nr, z, rs, true, angle);
        imageStore(out_spec, p, f16_round(s));
    }
}
