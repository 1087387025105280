// NRD's front-end encodings and our demodulation factors (written from the
// documented formulas; no NRD code). Shared by the real-time trace pass, the
// composition pass and the encoding test kernel.
#ifndef NRD_ENCODING_GLSL
#define NRD_ENCODING_GLSL

// Passes without the frame uniforms (the display pass) define
// NRD_ENCODING_NO_FRAME and get the frame-independent decoders only.
#ifndef NRD_ENCODING_NO_FRAME
#include "frame.glsl"
#endif

#define NRD_INF 1e6
#define FP16_MAX 65504.0

float nrd_sign(float x) {
    return x >= 0.0 ? 1.0 : -1.0;
}

// NRD 4.17 R10G10B10A2 packing: octahedral normal in a rotated frame, linear
// roughness in Z's magnitude (normal z's sign in Z's sign), 2-bit material ID.
vec4 pack_normal_roughness(vec3 n, float roughness, float material_id) {
    n /= abs(n.x) + abs(n.y) + abs(n.z);
    float y0 = n.y * 0.5 + 0.5;
    float x = n.x * 0.5 + y0;
    float y = y0 - n.x * 0.5;
    float z = 0.5 * nrd_sign(n.z) * max(roughness, 1.5 / 512.0) + 0.5;
    return vec4(x, y, z, clamp(material_id / 3.0, 0.0, 1.0));
}

// Returns the unit normal; roughness and material ID through out parameters.
vec3 unpack_normal_roughness(vec4 p, out float roughness, out float material_id) {
    float t = 2.0 * p.z - 1.0;
    vec3 n = vec3(p.x - p.y, p.x + p.y - 1.0, 0.0);
    n.z = nrd_sign(t) * (1.0 - abs(n.x) - abs(n.y));
    roughness = abs(t);
    material_id = floor(p.w * 3.0 + 0.5);
    return normalize(n);
}

#ifndef NRD_ENCODING_NO_FRAME
// REBLUR's normalized hit distance (v4.17 form), r = linear roughness (1 for diffuse).
float reblur_norm_hit_dist(float hit_t, float view_z, float r) {
    float smc = (1.0 - exp2(-200.0 * r * r)) * sqrt(r);
    float f = (frame.hit_dist_a + abs(view_z) * frame.hit_dist_b) * mix(frame.hit_dist_c, 1.0, smc);
    return clamp(hit_t / f, 0.0, 1.0);
}
#endif

vec3 rgb_to_ycocg(vec3 c) {
    return vec3((c.r + 2.0 * c.g + c.b) * 0.25, (c.r - c.b) * 0.5, (-c.r + 2.0 * c.g - c.b) * 0.25);
}

vec3 ycocg_to_rgb(vec3 c) {
    float t = c.x - c.z;
    return max(vec3(t + c.y, c.x + c.z, t - c.y), vec3(0.0));
}

// NaN/Inf to 0 and clamp to the fp16 range, as NRD's front end's sanitize.
vec3 sanitize_radiance(vec3 c) {
    bvec3 bad = bvec3(isnan(c.x) || isinf(c.x), isnan(c.y) || isinf(c.y), isnan(c.z) || isinf(c.z));
    return clamp(vec3(bad.x ? 0.0 : c.x, bad.y ? 0.0 : c.y, bad.z ? 0.0 : c.z), 0.0, FP16_MAX);
}

// A packed signal's radiance: REBLUR packs YCoCg, RELAX plain RGB.
vec3 signal_radiance(vec4 s, bool reblur_packing) {
    return reblur_packing ? ycocg_to_rgb(s.rgb) : s.rgb;
}

#ifndef NRD_ENCODING_NO_FRAME
vec4 pack_signal(vec3 radiance, float hit_t, float view_z, float roughness) {
    radiance = sanitize_radiance(radiance);
    if ((frame.signal_flags & SIGNAL_REBLUR_PACKING) != 0u) {
        return vec4(rgb_to_ycocg(radiance), reblur_norm_hit_dist(hit_t, view_z, roughness));
    }
    return vec4(radiance, clamp(hit_t, 0.0, FP16_MAX));
}

vec3 unpack_signal_radiance(vec4 s) {
    return signal_radiance(s, (frame.signal_flags & SIGNAL_REBLUR_PACKING) != 0u);
}
#endif

// Split-sum environment BRDF, analytic fit (Karis 2014, "Physically Based
// Shading on Mobile"): the fraction of light a GGX specular lobe reflects.
// The fit's scale and bias (A, B): the environment BRDF of F0 is F0 A + B.
vec2 environment_brdf_scale_bias(float n_dot_v, float roughness) {
    const vec4 c0 = vec4(-1.0, -0.0275, -0.572, 0.022);
    const vec4 c1 = vec4(1.0, 0.0425, 1.04, -0.04);
    vec4 r = roughness * c0 + c1;
    float a004 = min(r.x * r.x, exp2(-9.28 * n_dot_v)) * r.x + r.y;
    return vec2(-1.04, 1.04) * a004 + r.zw;
}

vec3 environment_brdf(vec3 f0, float n_dot_v, float roughness) {
    vec2 ab = environment_brdf_scale_bias(n_dot_v, roughness);
    return clamp(f0 * ab.x + ab.y, 0.0, 1.0);
}

// Demodulation factors: diffuse by albedo, specular by the environment BRDF,
// each floored so that division is safe (0.1 % and 2 %). Composition multiplies by the same
// factors computed from the same (quantized) G-buffer values. `layers` is the
// LAYER_FACTORS G-buffer: x transmission, y clearcoat, z clearcoat roughness.
// Transmitted light (base colour times 1 - F, a share x of the dielectric) is
// in the specular signal, so its factor joins the specular one and leaves the
// diffuse one; a coat reflects its own environment BRDF and dims the rest by
// one minus it. Without layers (all 0) this is the base's factors exactly.
void material_factors(vec3 base_color, float metalness, float roughness, float n_dot_v, vec3 layers,
                      out vec3 diffuse_factor, out vec3 specular_factor) {
    float nv = max(n_dot_v, 0.0);
    vec3 f0 = mix(vec3(0.04), base_color, metalness);
    // One fit for the base's reflection and, at the dielectric's F0, its transmission.
    vec2 ab = environment_brdf_scale_bias(nv, roughness);
    vec3 fenv = clamp(f0 * ab.x + ab.y, 0.0, 1.0);
    vec3 dielectric = base_color * (1.0 - metalness);
    vec3 transmitted = layers.x * dielectric * (1.0 - clamp(0.04 * ab.x + ab.y, 0.0, 1.0));
    float coat = layers.y * environment_brdf(vec3(0.04), nv, layers.z).x;
    // A small floor: the diffuse radiance is proportional to the albedo, so
    // dividing by it leaves irradiance (flat across textures) down to ~0.1 %.
    diffuse_factor = mix(vec3(0.001), vec3(1.0), dielectric * (1.0 - layers.x) * (1.0 - coat));
    specular_factor = mix(vec3(0.02), vec3(1.0), clamp((fenv + transmitted) * (1.0 - coat) + coat, 0.0, 1.0));
}

vec3 srgb_encode3(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, greaterThan(c, vec3(0.0031308)));
}

vec3 srgb_decode3(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), greaterThan(c, vec3(0.04045)));
}

// What an RGBA8_UNORM / A2B10G10R10 store-and-load returns, so that the trace
// pass demodulates with exactly the values composition will read.
vec4 quantize_unorm8(vec4 v) {
    return floor(clamp(v, 0.0, 1.0) * 255.0 + 0.5) / 255.0;
}

vec4 quantize_rgb10a2(vec4 v) {
    vec4 c = clamp(v, 0.0, 1.0);
    return vec4(floor(c.xyz * 1023.0 + 0.5) / 1023.0, floor(c.w * 3.0 + 0.5) / 3.0);
}

#endif
