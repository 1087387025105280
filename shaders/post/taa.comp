#version 460
// Temporal anti-aliasing in HDR, before tonemapping. After a reset a pixel
// starts from its own jittered sample; disoccluded, from the current frame
// resolved at the pixel centre from its jittered 3x3 neighbourhood (a
// Blackman-Harris-like Gaussian of each sample's offset);
// with one it adds the pixel's own sample (see the blend); last frame's output
// is reprojected through the motion vectors (bilinear), rejected where its
// stored view Z disagrees with this surface's (disocclusion) or it falls off
// screen, and clipped towards the neighbourhood's YCoCg mean within ±γσ
// (variance clipping), the box widened by the pixel's own flicker over time
// (see there). The resolve and the blend are linear in radiance: a
// 1/(1 + luma) weight (Karis 2014) keeps fireflies out but pulls every pixel
// that flickers between a bright and a dark sample towards the dark one, and
// cost a directly seen light (the Cornell box's) about 7 % of the frame's
// energy; here weights and clipping decide how much history to keep, never
// which samples count, so the output's mean is the input's.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/post.glsl"

vec3 load_color(ivec2 q) {
    return finite_or_zero(imageLoad(in_composed, clamp(q, ivec2(0), ivec2(pc.size) - 1)).rgb);
}

// Last frame's output at a continuous pixel position, bilinear over taps
// whose stored view Z lies within this pixel's 3x3 depth range (±2 %): the
// range, not this sample's own depth, because last frame's sample sat at
// another sub-pixel offset, which on a slanted surface is another depth.
// w = 0 where no tap does (disocclusion).
vec4 history_at(vec2 pos, vec2 z_range) {
    vec2 f = pos - 0.5;
    ivec2 base = ivec2(floor(f));
    vec2 t = f - vec2(base);
    vec3 sum = vec3(0.0);
    float wsum = 0.0;
    for (int k = 0; k < 4; ++k) {
        ivec2 q = base + ivec2(k & 1, k >> 1);
        if (!post_inside(q)) {
            continue;
        }
        vec4 h = imageLoad(taa_history, q);
        float w = ((k & 1) == 1 ? t.x : 1.0 - t.x) * ((k >> 1) == 1 ? t.y : 1.0 - t.y);
        if (z_range.x < 1e5 && (h.w < z_range.x * 0.98 || h.w > z_range.y * 1.02)) {
            continue;
        }
        sum += w * finite_or_zero(h.rgb);
        wsum += w;
    }
    return vec4(wsum > 1e-3 ? sum / wsum : vec3(0.0), wsum);
}

// The jittered samples of the 3x3 neighbourhood resolved at the pixel centre
// (a Blackman-Harris-like Gaussian of each sample's offset): the output where
// there is no history to add this frame's own sample to.
vec3 gaussian_resolve(ivec2 p) {
    vec3 resolved = vec3(0.0);
    float wsum = 0.0;
    for (int y = -1; y <= 1; ++y) {
        for (int x = -1; x <= 1; ++x) {
            vec2 d = vec2(x, y) + pc.jitter;
            float w = exp(-2.29 * dot(d, d));
            resolved += w * load_color(p + ivec2(x, y));
            wsum += w;
        }
    }
    return resolved / wsum;
}

float luma(vec3 c) {
    return dot(c, vec3(0.2126, 0.7152, 0.0722));
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!post_inside(p)) {
        return;
    }
    float z = imageLoad(in_viewz, p).r;
    if (isnan(z) || isinf(z)) {
        z = 1e6;
    }
    if ((pc.flags & POST_TAA) == 0u) {
        imageStore(taa_out, p, vec4(load_color(p), z));
        return;
    }
    // The neighbourhood's moments in YCoCg and its depth range.
    vec3 m1 = vec3(0.0), m2 = vec3(0.0);
    vec2 z_range = vec2(z, z);
    for (int y = -1; y <= 1; ++y) {
        for (int x = -1; x <= 1; ++x) {
            ivec2 q = clamp(p + ivec2(x, y), ivec2(0), ivec2(pc.size) - 1);
            float qz = imageLoad(in_viewz, q).r;
            if (!(isnan(qz) || isinf(qz))) {
                z_range = vec2(min(z_range.x, qz), max(z_range.y, qz));
            }
            vec3 ycc = rgb_to_ycocg_post(load_color(p + ivec2(x, y)));
            m1 += ycc;
            m2 += ycc * ycc;
        }
    }
    m1 /= 9.0;
    vec3 sigma = sqrt(max(m2 / 9.0 - m1 * m1, vec3(0.0)));

    vec3 out_color;
    bool has_history = false;
    float flicker = 0.0;
    vec3 mv = imageLoad(in_mv, p).xyz;
    bool finite_mv = !(any(isnan(mv)) || any(isinf(mv)));
    if ((pc.flags & POST_RESET) == 0u && finite_mv) {
        vec2 uv_prev = (vec2(p) + 0.5) / vec2(pc.size) + mv.xy;
        vec4 h = history_at(uv_prev * vec2(pc.size), z_range + mv.z);
        if (h.w > 1e-3) {
            // Clip the history towards the mean, into the ±γσ box.
            vec3 hy = rgb_to_ycocg_post(h.rgb);
            // The box also holds what this pixel's own input has been over
            // time: a highlight or an edge smaller than a pixel that the
            // jitter finds one frame in many is far outside its neighbours'
            // box in the others, and clipping it there every frame took its
            // energy (glossy scene, 256², no denoiser: −7.9 % of the frame's
            // mean with the neighbourhood's box alone). Kept at the pixel,
            // not reprojected: where the history is rejected it restarts.
            float prev_flicker = imageLoad(taa_flicker, p).r;
            // A young denoiser history's frame-to-frame change (a fraction of
            // the luma) is what clipping is for: flicker_floor × luma is taken
            // off the flicker in quadrature (the host fades the floor out as
            // the history grows old; PostSettings::taa_flicker_floor_frames).
            float floor_luma = pc.flicker_floor * max(hy.x, 0.0);
            float flicker_ext = sqrt(max(prev_flicker - floor_luma * floor_luma, 0.0));
            vec3 ext = pc.clip_gamma * sigma + pc.flicker_sigma * flicker_ext + 1e-6;
            vec3 off = hy - m1;
            vec3 ratio = abs(off) / ext;
            float m = max(ratio.x, max(ratio.y, ratio.z));
            if (m > 1.0) {
                hy = m1 + off / m;
            }
            vec3 hist = max(ycocg_to_rgb_post(hy), vec3(0.0));
            // With a history, this frame adds its own sample only: the pixel's
            // jittered samples then average to its box-filtered integral, as
            // the reference's do, where the resolve's Gaussian over the 3x3
            // neighbours would blur every frame into the history.
            vec3 c = load_color(p);
            out_color = mix(hist, c, pc.taa_blend);
            has_history = true;
            // Exponential Welford update of the input's luma variance about the
            // (clipped) history.
            float d = rgb_to_ycocg_post(c).x - rgb_to_ycocg_post(hist).x;
            flicker = (1.0 - pc.taa_blend) * (prev_flicker + pc.taa_blend * d * d);
        }
    }
    if (!has_history) {
        // After a reset every pixel starts from its own sample: the history
        // then holds only the pixel's samples, which average to its box
        // integral. The 3x3 resolve is a blurred estimate that stayed in the
        // running mean at weight 1/n (after 16 frames 1/16 of every edge and
        // partly covered pixel still came from the neighbours: the Cornell
        // box's floor edge 40 % dark at 128²; HDR-FLIP against Mitsuba relax
        // 0.111 -> 0.106). A pixel disoccluded beside long histories still
        // gets the resolve, which matches their smoothness.
        out_color = (pc.flags & POST_RESET) != 0u ? load_color(p) : gaussian_resolve(p);
    }
    imageStore(taa_out, p, vec4(out_color, z));
    imageStore(taa_flicker, p, vec4(isnan(flicker) || isinf(flicker) ? 0.0 : flicker));
}
