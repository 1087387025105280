// Display transforms, written from their published formulas: ACES fitted
// (Stephen Hill's fit of the RRT + sRGB ODT), AgX (Troy Sobotka's AgX with
// the widely used polynomial contrast fit), Khronos PBR Neutral (the Khronos
// specification), Reinhard (x / (1 + x)) and clip. Input: linear Rec.709
// scene radiance times exposure; output: linear display values in [0, 1].
#ifndef TONEMAP_GLSL
#define TONEMAP_GLSL

#define TONEMAP_CLIP 0u
#define TONEMAP_ACES 1u
#define TONEMAP_AGX 2u
#define TONEMAP_NEUTRAL 3u
#define TONEMAP_REINHARD 4u

vec3 tonemap_aces(vec3 c) {
    // Column-major: sRGB → ACES AP1-ish input, and back.
    const mat3 aces_in = mat3(0.59719, 0.07600, 0.02840, 0.35458, 0.90834, 0.13383, 0.04823, 0.01566, 0.83777);
    const mat3 aces_out = mat3(1.60475, -0.10208, -0.00327, -0.53108, 1.10813, -0.07276, -0.07367, -0.00605, 1.07602);
    vec3 v = aces_in * c;
    vec3 a = v * (v + 0.0245786) - 0.000090537;
    vec3 b = v * (0.983729 * v + 0.4329510) + 0.238081;
    return clamp(aces_out * (a / b), 0.0, 1.0);
}

vec3 agx_contrast(vec3 x) {
    vec3 x2 = x * x;
    vec3 x4 = x2 * x2;
    return 15.5 * x4 * x2 - 40.14 * x4 * x + 31.96 * x4 - 6.868 * x2 * x + 0.4298 * x2 + 0.1191 * x - 0.00232;
}

vec3 tonemap_agx(vec3 c) {
    const mat3 inset = mat3(0.842479062253094, 0.0423282422610123, 0.0423756549057051,
                            0.0784335999999992, 0.878468636469772, 0.0784336,
                            0.0792237451477643, 0.0791661274605434, 0.879142973793104);
    const mat3 outset = mat3(1.19687900512017, -0.0528968517574562, -0.0529716355144438,
                             -0.0980208811401368, 1.15190312990417, -0.0980434501171241,
                             -0.0990297440797205, -0.0989611768448433, 1.15107367264116);
    const float min_ev = -12.47393, max_ev = 4.026069;
    vec3 v = inset * max(c, vec3(0.0));
    v = clamp(log2(max(v, vec3(1e-10))), min_ev, max_ev);
    v = (v - min_ev) / (max_ev - min_ev);
    v = agx_contrast(v);
    // The contrast curve's output is display-encoded (gamma 2.2): linearise.
    v = outset * v;
    return clamp(pow(max(v, vec3(0.0)), vec3(2.2)), 0.0, 1.0);
}

vec3 tonemap_neutral(vec3 c) {
    const float start_compression = 0.8 - 0.04;
    const float desaturation = 0.15;
    float x = min(c.r, min(c.g, c.b));
    float offset = x < 0.08 ? x - 6.25 * x * x : 0.04;
    c -= offset;
    float peak = max(c.r, max(c.g, c.b));
    if (peak < start_compression) {
        return clamp(c, 0.0, 1.0);
    }
    const float d = 1.0 - start_compression;
    float new_peak = 1.0 - d * d / (peak + d - start_compression);
    c *= new_peak / peak;
    float g = 1.0 - 1.0 / (desaturation * (peak - new_peak) + 1.0);
    return clamp(mix(c, vec3(new_peak), g), 0.0, 1.0);
}

vec3 tonemap(vec3 c, uint op) {
    c = max(c, vec3(0.0));
    if (op == TONEMAP_ACES) {
        return tonemap_aces(c);
    } else if (op == TONEMAP_AGX) {
        return tonemap_agx(c);
    } else if (op == TONEMAP_NEUTRAL) {
        return tonemap_neutral(c);
    } else if (op == TONEMAP_REINHARD) {
        return c / (1.0 + c);
    }
    return clamp(c, 0.0, 1.0);
}

float srgb_oetf(float v) {
    return v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1.0 / 2.4) - 0.055;
}

#endif
