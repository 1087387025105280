// One a-trous iteration (Dammertz et al. 2010, as in SVGF): a 5x5 B3-spline
// kernel at stride `step`, stopped by depth, normals and luminance relative
// to the local standard deviation; variance is filtered with w².
#ifndef RELAX_ATROUS_GLSL
#define RELAX_ATROUS_GLSL

#include "relax_common.glsl"

layout(set = 0, binding = 20) uniform texture2D in_diff; // rgb + variance
layout(set = 0, binding = 21) uniform texture2D in_spec;
layout(set = 0, binding = 22) uniform texture2D viewz;
layout(set = 0, binding = 23) uniform texture2D normals;

const float kernel[3] = float[](3.0 / 8.0, 1.0 / 4.0, 1.0 / 16.0);
// How far each tap's geometry weight moves towards its mirror image's (see
// atrous_pixel). 1 (fully symmetric) scored best against Mitsuba at 128² but
// slowed the recovery from a camera cut, where young histories lean on the
// spatial filter, past 2x the steady error 8 frames later (2.5x); 0.5 keeps
// most of the gain (2.0x).
const float MIRROR_WEIGHT = 0.5;

// Depth and normal weight of tap q for a pixel at view depth z with normal n
// (0 off the image and on the sky); qnr returns the tap's normal and roughness.
// The relative depth difference is widened with the stride (the plane-distance
// form over-blurs lighting gradients on large planes at this radius).
float geometry_weight(ivec2 q, float z, vec3 n, float plane_scale, out vec4 qnr) {
    qnr = vec4(0.0);
    if (!inside(q)) {
        return 0.0;
    }
    float qz = load_view_z(viewz, q);
    if (qz >= VIEWZ_SKY) {
        return 0.0;
    }
    qnr = load_normal_roughness(normals, q);
    return exp(-abs(qz - z) * plane_scale / float(rc.step)) * pow(max(dot(qnr.xyz, n), 0.0), rc.phi_normal);
}

// Filters pixel p; returns false (outputs untouched) outside the image. The
// specular result is 0 in the diffuse-only variant.
bool atrous_pixel(ivec2 p, out vec4 out_d, out vec4 out_s) {
    if (!inside(p)) {
        return false;
    }
    vec4 cd = texelFetch(sampler2D(in_diff, nearest_clamp), p, 0);
    vec4 cs = vec4(0.0);
    if (DENOISE_SPECULAR) {
        cs = texelFetch(sampler2D(in_spec, nearest_clamp), p, 0);
    }
    float z = load_view_z(viewz, p);
    if (z >= VIEWZ_SKY) {
        out_d = cd;
        out_s = cs;
        return true;
    }
    vec4 nr = load_normal_roughness(normals, p);
    vec3 n = nr.xyz;
    float plane_scale = 1.0 / (rc.depth_threshold * max(z, MIN_PLANE_DEPTH));
    float ld = luma(cd.rgb), ls = luma(cs.rgb);
    vec4 sum_d = vec4(0.0), sum_s = vec4(0.0);
    float wd_sum = 0.0, ws_sum = 0.0;
    for (int y = -2; y <= 2; ++y) {
        for (int x = -2; x <= 2; ++x) {
            ivec2 o = ivec2(x, y) * int(rc.step);
            ivec2 q = p + o;
            vec4 qnr;
            float g = geometry_weight(q, z, n, plane_scale, qnr);
            if (g <= 0.0) {
                continue;
            }
            // Half symmetric: a tap counts partly as much as its mirror image
            // through p does. Beside a crease or a contact the other surface's
            // taps drop out, and without their mirrors the kernel sits on the
            // open side of the plane and carries its light into the darkening
            // towards the corner (bright lines along the Cornell box's
            // corners); with them a gradient's two sides cancel.
            vec4 mnr;
            g = mix(g, min(g, geometry_weight(p - o, z, n, plane_scale, mnr)), MIRROR_WEIGHT);
            float w_geo = kernel[abs(x)] * kernel[abs(y)] * g;
            if (w_geo <= 0.0) {
                continue;
            }
            vec4 qd = texelFetch(sampler2D(in_diff, nearest_clamp), q, 0);
            // The luminance stop uses the larger of the two variances: a pixel
            // whose few samples were all black has no variance of its own and
            // would otherwise reject every neighbour and stay black.
            float sd = sqrt(max(max(cd.w, qd.w), 0.0)) * rc.phi_luminance + 1e-4;
            float wd = w_geo * exp(-abs(luma(qd.rgb) - ld) / sd);
            sum_d += vec4(wd * qd.rgb, wd * wd * qd.w);
            wd_sum += wd;
            if (DENOISE_SPECULAR) {
                vec4 qs = texelFetch(sampler2D(in_spec, nearest_clamp), q, 0);
                // Specular uses the geometric mean of the two variances: a
                // glint (a highlight the jitter finds in a few frames, its
                // variance huge) beside a pixel that misses it would accept
                // every neighbour under the larger one, and the filter spread
                // the glint's energy into them frame after frame, a bias the
                // history never averages out (DamagedHelmet, 256², HDR-FLIP
                // after 16 / 64 frames 0.067 / 0.049 with the larger variance,
                // 0.060 / 0.042 with this; TAA alone 0.060 / 0.042). The
                // smaller one alone made glossy spheres noisier.
                float ss = sqrt(sqrt(max(cs.w, 0.0) * max(qs.w, 0.0))) * rc.phi_luminance + 1e-4;
                // Specular also stops at roughness changes (relative to this pixel's roughness).
                float w_rough = clamp(1.0 - abs(qnr.w - nr.w) / (rc.roughness_fraction * max(nr.w, 0.05) + 0.01), 0.0, 1.0);
                float ws = w_geo * w_rough * exp(-abs(luma(qs.rgb) - ls) / ss);
                sum_s += vec4(ws * qs.rgb, ws * ws * qs.w);
                ws_sum += ws;
            }
        }
    }
    out_d = vec4(sum_d.rgb / wd_sum, sum_d.w / (wd_sum * wd_sum));
    out_s = DENOISE_SPECULAR ? vec4(sum_s.rgb / ws_sum, sum_s.w / (ws_sum * ws_sum)) : vec4(0.0);
    return true;
}

#endif
