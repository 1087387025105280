// The glTF 2.0 metallic-roughness BRDF (spec appendix B): Lambert diffuse and
// GGX specular with separable Smith masking-shadowing and Schlick Fresnel,
//   f = (1-m)(1-F_d) base/pi + ((1-m) F_d + m F_m) D G / (4 |n.l| |n.v|),
// F_d = s * Schlick(F0), F_m = Schlick(base), alpha = roughness^2, where s is
// KHR_materials_specular's specularFactor (1 by default; 0 leaves pure Lambert)
// and F0 = ((ior - 1)/(ior + 1))^2 * specularColorFactor (0.04 by default;
// KHR_materials_ior). With a coloured F0 the diffuse keeps 1 - max(F_d), as the
// extension's albedo scaling has it.
// KHR_materials_clearcoat layers a GGX coat of IOR 1.5 over all of it, with
// its own roughness and normal, weighted by the coat's Fresnel reflectance at
// the view angle (the extension's fresnel_coat):
//   f_coated = f (1 - c F_c(n_c.v)) + c F_c(n_c.v) D_c G_c / (4 |n_c.l| |n_c.v|).
// KHR_materials_transmission turns a share t of the dielectric base's diffuse
// lobe into a GGX transmission lobe of the same roughness, tinted by the base
// colour and weighted by 1 - F: thin-walled (the reflection lobe mirrored
// through the surface: no net refraction) or, with KHR_materials_volume,
// refracting at the relative IOR eta (Walter et al. 2007, in pbrt-v4's form;
// radiance scales by 1/eta^2), with total internal reflection on the way out.
// Sampling picks the diffuse (cosine) or the specular family (GGX visible
// normals of the base's specular lobe, of its transmission or of the coat)
// and returns the pdf of the mixture, so any direction is weighted correctly.
// Real-time mode's specular signal is that family, as NRD's specular signal
// may hold reflection and transmission alike.
// KHR_materials_sheen adds a Charlie sheen lobe (Estevez and Kulla 2017,
// Ashikhmin's visibility) under the coat, scaling the rest by
// min(1 - max(c) E(n.v), 1 - max(c) E(n.l)), E its directional albedo
// (a table build.rs integrates, read from a texture); it belongs to the diffuse family (cosine
// sampling covers it, and real-time mode puts it in the diffuse signal).
#ifndef BSDF_GLSL
#define BSDF_GLSL

#include "common.glsl"
#include "features.glsl"
#include "sheen_albedo.glsl"
#include "iridescence.glsl"

float ggx_d(float n_dot_h, float alpha) {
    float a2 = alpha * alpha;
    float d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

float smith_g1(float n_dot_x, float alpha) {
    float a2 = alpha * alpha;
    float c2 = n_dot_x * n_dot_x;
    return 2.0 * n_dot_x / (n_dot_x + sqrt(a2 + (1.0 - a2) * c2));
}

struct BsdfParams {
    vec3 base_color;
    float metallic;
    float alpha;
    float specular; // KHR_materials_specular specularFactor
    vec3 f0;        // dielectric F0 (KHR_materials_ior, specularColorFactor)
    float clearcoat; // coat weight, 0 = no coat
    float coat_alpha;
    vec3 coat_n;     // the coat's normal, facing the viewer
    float transmission; // share of the dielectric base that transmits
    bool volume;    // refracting (KHR_materials_volume), else thin-walled
    float eta;      // IOR beyond the surface over the IOR on the viewer's side
    vec3 sheen_color; // black: no sheen
    float sheen_roughness;
    float iridescence; // thin-film weight (0: none)
    float iridescence_ior;
    float iridescence_thickness; // nm
    float anisotropy; // KHR_materials_anisotropy strength (0: isotropic)
    vec3 aniso_t;     // its direction, roughly in the tangent plane
};

bool has_sheen(BsdfParams p) {
    return SC_SHEEN && max3(p.sheen_color) > 0.0;
}

// KHR_materials_anisotropy: the base's GGX lobes (reflection and
// transmission; not the coat's) have roughness alpha_t = mix(alpha, 1, s^2)
// along the anisotropy direction and alpha across it, s the strength:
// D = 1 / (pi at ab ((t.h/at)^2 + (b.h/ab)^2 + (n.h)^2)^2), and Smith's G1
// with Lambda's projected roughness sqrt(at^2 (t.x)^2 + ab^2 (b.x)^2). An
// isotropic lobe runs the isotropic code.
bool anisotropic(BsdfParams p) {
    return SC_ANISOTROPY && p.anisotropy > 0.0;
}

// The base lobe's tangent frame at shading normal n: the anisotropy
// direction projected onto n's plane, else any frame.
void base_frame(BsdfParams p, vec3 n, out vec3 t, out vec3 b) {
    if (anisotropic(p)) {
        vec3 tp = p.aniso_t - n * dot(n, p.aniso_t);
        if (dot(tp, tp) > 1e-12) {
            t = normalize(tp);
            b = cross(n, t);
            return;
        }
    }
    branchless_onb(n, t, b);
}

// (alpha along t, alpha along b) of the base lobe.
vec2 base_alphas(BsdfParams p) {
    float along = anisotropic(p) ? mix(p.alpha, 1.0, p.anisotropy * p.anisotropy) : p.alpha;
    return vec2(along, p.alpha);
}

// The base lobe's microfacet distribution at half vector h.
float base_d(BsdfParams p, vec3 n, vec3 h) {
    if (!anisotropic(p)) {
        return ggx_d(max(dot(n, h), 0.0), p.alpha);
    }
    float n_dot_h = dot(n, h);
    if (n_dot_h <= 0.0) {
        return 0.0;
    }
    vec3 t, b;
    base_frame(p, n, t, b);
    vec2 a = base_alphas(p);
    vec3 q = vec3(dot(t, h) / a.x, dot(b, h) / a.y, n_dot_h);
    float d = dot(q, q);
    return 1.0 / (PI * a.x * a.y * d * d);
}

// The base lobe's Smith masking of direction x (either side of the surface).
float base_g1(BsdfParams p, vec3 n, vec3 x) {
    float c = abs(dot(n, x));
    if (!anisotropic(p)) {
        return smith_g1(c, p.alpha);
    }
    vec3 t, b;
    base_frame(p, n, t, b);
    vec2 a = base_alphas(p);
    float xt = a.x * dot(t, x);
    float xb = a.y * dot(b, x);
    return 2.0 * c / (c + sqrt(xt * xt + xb * xb + c * c));
}

// The sheen lobe's directional albedo E(mu) at perceptual roughness r: the
// table build.rs integrates (mu = i/15, r = j/15), uploaded by the scene as a
// small texture (binding::SHEEN_ALBEDO in src/render/pipelines.rs),
// interpolated bilinearly from exact texels.
#define SHEEN_ALBEDO_BINDING 26
layout(set = 0, binding = SHEEN_ALBEDO_BINDING) uniform sampler2D sheen_albedo_table;

float sheen_albedo(float mu, float r) {
    float x = clamp(mu, 0.0, 1.0) * float(SHEEN_TABLE - 1);
    float y = clamp(r, 0.0, 1.0) * float(SHEEN_TABLE - 1);
    int x0 = min(int(x), SHEEN_TABLE - 2);
    int y0 = min(int(y), SHEEN_TABLE - 2);
    float fx = x - float(x0);
    float fy = y - float(y0);
    float e00 = texelFetch(sheen_albedo_table, ivec2(x0, y0), 0).r;
    float e10 = texelFetch(sheen_albedo_table, ivec2(x0 + 1, y0), 0).r;
    float e01 = texelFetch(sheen_albedo_table, ivec2(x0, y0 + 1), 0).r;
    float e11 = texelFetch(sheen_albedo_table, ivec2(x0 + 1, y0 + 1), 0).r;
    return mix(mix(e00, e10, fx), mix(e01, e11, fx), fy);
}

// The sheen lobe: colour x Charlie D x Ashikhmin's V (which holds 1/(4 n.l n.v)).
vec3 sheen_brdf(BsdfParams p, float n_dot_h, float n_dot_v, float n_dot_l) {
    float r = max(p.sheen_roughness, SHEEN_MIN_ROUGHNESS);
    float alpha = r * r;
    float sin2h = max(1.0 - n_dot_h * n_dot_h, 0.0);
    float d = (2.0 + 1.0 / alpha) * pow(sin2h, 0.5 / alpha) / TWO_PI;
    float vis = 1.0 / (4.0 * (n_dot_l + n_dot_v - n_dot_l * n_dot_v));
    return p.sheen_color * (d * vis);
}

// What the sheen leaves of the layers beneath it, at view and light cosines.
float sheen_scaling(BsdfParams p, float n_dot_v, float n_dot_l) {
    float c = max3(p.sheen_color);
    float e = max(sheen_albedo(n_dot_v, p.sheen_roughness), sheen_albedo(n_dot_l, p.sheen_roughness));
    return clamp(1.0 - c * e, 0.0, 1.0);
}

// Whether transmission refracts: a volume whose IOR differs from the other
// side's.
bool refracts(BsdfParams p) {
    return SC_VOLUME && p.volume && abs(p.eta - 1.0) > 1e-3;
}

// An index-matched interface: a volume whose IOR equals the other side's.
// Every microfacet then passes light straight on (the refraction formulas
// degenerate: the half vector of v and -v is zero) and reflects nothing (the
// exact Fresnel term is 0, where Schlick's would still reflect at grazing
// angles), whatever the roughness: the transmission lobe is a delta along -v,
// which the integrator follows itself (straight_transmittance); the lobes
// here leave it out.
bool index_matched(BsdfParams p) {
    return SC_VOLUME && p.volume && abs(p.eta - 1.0) <= 1e-3;
}

// The roughness (alpha) up to which a lobe is taken for a delta: perfect
// mirrors, smooth thin walls and smooth glass.
#define DELTA_ALPHA 2e-3

// The base's lobes are as narrow as a perfect mirror's (both alphas).
bool delta_base(BsdfParams p) {
    return max3(vec3(base_alphas(p), 0.0)) <= DELTA_ALPHA;
}

// A smooth thin wall (transmitting, not refracting, alpha at most that of a
// perfect mirror): its transmission lobe, the reflection lobe mirrored
// through the surface, is a delta along -v as well, followed by the
// integrator and by shadow rays (straight_transmittance) instead of sampled
// as a lobe of width 1e-3, which no light sample could reach.
bool smooth_thin_wall(BsdfParams p) {
    return SC_TRANSMISSION && p.transmission > 0.0 && !(SC_VOLUME && p.volume) && delta_base(p);
}

// Smooth glass: a dielectric that transmits all it does not reflect (no
// diffuse, no coat, no sheen), each lobe a delta or as narrow as a perfect
// mirror's, thin-walled or refracting: what is seen in and through it is as
// sharp as what lies behind. Real-time primary rays follow it (PSR).
bool smooth_glass(BsdfParams p) {
    return SC_TRANSMISSION && p.transmission >= 0.999 && p.metallic <= 0.0 && p.clearcoat <= 0.0 && !has_sheen(p)
        && delta_base(p);
}

// The transmission lobe is a delta straight on: index-matched interfaces and
// smooth thin walls. The lobes below leave it out.
bool straight_transmission(BsdfParams p) {
    return index_matched(p) || smooth_thin_wall(p);
}

// Schlick's Fresnel weight (1 - cos)^5 of the dielectric interface at the
// microfacet cosine cos_i on the viewer's side. Schlick's form takes the
// cosine in the less dense medium, so leaving a volume it uses the refracted
// angle; beyond the critical angle the weight is 1 (total internal reflection).
float dielectric_fresnel_weight(BsdfParams p, float cos_i) {
    if (refracts(p) && p.eta < 1.0) {
        float sin2_t = (1.0 - cos_i * cos_i) / (p.eta * p.eta);
        return sin2_t >= 1.0 ? 1.0 : schlick_weight(sqrt(1.0 - sin2_t));
    }
    return schlick_weight(cos_i);
}

// The share of light the coat reflects at view direction v (c F_c): the base
// layer is weighted by one minus it.
float coat_blend(BsdfParams p, vec3 v) {
    if (!SC_CLEARCOAT || p.clearcoat <= 0.0) {
        return 0.0;
    }
    return p.clearcoat * fresnel_schlick_scalar(CLEARCOAT_F0, max(dot(p.coat_n, v), 0.0));
}

// KHR_materials_iridescence: a Fresnel term f of a layer whose
// normal-incidence reflectance is base_f0, at microfacet cosine cos_h, with
// the thin film mixed in by its weight. The film is seen from outside only:
// inside a volume the bare interface's term is kept.
vec3 with_iridescence(BsdfParams p, vec3 f, float cos_h, vec3 base_f0) {
    if (!SC_IRIDESCENCE || p.iridescence <= 0.0 || (refracts(p) && p.eta < 1.0)) {
        return f;
    }
    vec3 film = thin_film_fresnel(cos_h, p.iridescence_ior, p.iridescence_thickness, base_f0);
    return mix(f, film, p.iridescence);
}

// The dielectric layer's Fresnel term at microfacet cosine cos_h (Schlick
// weight fw), weighted by the specular factor.
vec3 dielectric_fresnel(BsdfParams p, float fw, float cos_h) {
    if (index_matched(p)) {
        return vec3(0.0);
    }
    return p.specular * with_iridescence(p, p.f0 + (1.0 - p.f0) * fw, cos_h, p.f0);
}

// The metal's Fresnel term (Schlick with the base colour as F0).
vec3 metal_fresnel(BsdfParams p, float fw, float cos_h) {
    return with_iridescence(p, p.base_color + (1.0 - p.base_color) * fw, cos_h, p.base_color);
}


// Approximate albedos of the base's specular, diffuse and transmission lobes.
void base_lobe_albedos(BsdfParams p, float n_dot_v, out float spec, out float diff, out float trans) {
    float fw = schlick_weight(n_dot_v);
    vec3 f_d = dielectric_fresnel(p, fw, n_dot_v);
    vec3 f_spec = mix(f_d, metal_fresnel(p, fw, n_dot_v), p.metallic);
    spec = luminance(f_spec);
    diff = (1.0 - p.metallic) * luminance(p.base_color) * (1.0 - max3(f_d));
    trans = 0.0;
    if (SC_TRANSMISSION && p.transmission > 0.0) {
        trans = diff * p.transmission;
        diff *= 1.0 - p.transmission;
    }
    if (has_sheen(p)) {
        float e = sheen_albedo(n_dot_v, p.sheen_roughness);
        float k = clamp(1.0 - max3(p.sheen_color) * e, 0.0, 1.0);
        spec *= k;
        trans *= k;
        diff = diff * k + luminance(p.sheen_color) * e;
    }
}

// Probability of sampling the transmission lobe within the base's part of
// the specular family.
float transmission_probability(BsdfParams p, float n_dot_v) {
    if (!SC_TRANSMISSION || p.transmission <= 0.0 || straight_transmission(p)) {
        return 0.0;
    }
    float spec, diff, trans;
    base_lobe_albedos(p, n_dot_v, spec, diff, trans);
    if (trans <= 0.0) {
        return 0.0;
    }
    return spec <= 0.0 ? 1.0 : clamp(trans / (trans + spec), 0.1, 0.9);
}

// Probability of sampling the coat within the specular family.
float coat_probability(BsdfParams p, vec3 v, float n_dot_v) {
    float blend = coat_blend(p, v);
    if (blend <= 0.0) {
        return 0.0;
    }
    float spec, diff, trans;
    base_lobe_albedos(p, n_dot_v, spec, diff, trans);
    float base = (1.0 - blend) * (spec + trans);
    return base <= 0.0 ? 1.0 : clamp(blend / (blend + base), 0.1, 0.9);
}

// Probability of choosing the specular family (base specular lobe and coat)
// over the diffuse lobe, from the lobes' approximate albedos.
float specular_probability(BsdfParams p, vec3 v, float n_dot_v) {
    float spec, diff, trans;
    base_lobe_albedos(p, n_dot_v, spec, diff, trans);
    if (!straight_transmission(p)) {
        spec += trans;
    }
    float blend = coat_blend(p, v);
    if (blend > 0.0) {
        spec = (1.0 - blend) * spec + blend;
        diff *= 1.0 - blend;
    }
    if (spec <= 0.0) {
        return 0.0;
    }
    if (diff <= 0.0) {
        return 1.0;
    }
    return clamp(spec / (spec + diff), 0.1, 0.9);
}

// Visible-normal sampling of GGX (Heitz 2018), in the local frame (z = normal),
// with roughness a.x along x and a.y along y.
vec3 sample_ggx_vndf(vec3 v_local, vec2 a, vec2 u) {
    vec3 vh = normalize(vec3(a.x * v_local.x, a.y * v_local.y, v_local.z));
    float lensq = vh.x * vh.x + vh.y * vh.y;
    vec3 t1 = lensq > 0.0 ? vec3(-vh.y, vh.x, 0.0) * inversesqrt(lensq) : vec3(1.0, 0.0, 0.0);
    vec3 t2 = cross(vh, t1);
    float r = sqrt(u.x);
    float phi = TWO_PI * u.y;
    float s1 = r * cos(phi);
    float s2 = r * sin(phi);
    float s = 0.5 * (1.0 + vh.z);
    s2 = (1.0 - s) * sqrt(max(0.0, 1.0 - s1 * s1)) + s * s2;
    vec3 nh = s1 * t1 + s2 * t2 + sqrt(max(0.0, 1.0 - s1 * s1 - s2 * s2)) * vh;
    return normalize(vec3(a.x * nh.x, a.y * nh.y, max(0.0, nh.z)));
}

vec3 sample_cosine_hemisphere(vec2 u) {
    float r = sqrt(u.x);
    float phi = TWO_PI * u.y;
    return vec3(r * cos(phi), r * sin(phi), sqrt(max(0.0, 1.0 - u.x)));
}

// The coat's microfacet term D G / (4 |n_c.l| |n_c.v|), rescaled by
// (n_c.l)/(n.l) so that the caller's cosine with the base's normal n gives
// the coat's own cosine.
float coat_brdf(BsdfParams p, float n_dot_l, vec3 v, vec3 l) {
    float c_dot_l = dot(p.coat_n, l);
    float c_dot_v = dot(p.coat_n, v);
    if (c_dot_l <= 0.0 || c_dot_v <= 0.0) {
        return 0.0;
    }
    float c_dot_h = max(dot(p.coat_n, normalize(v + l)), 0.0);
    float d_g = ggx_d(c_dot_h, p.coat_alpha) * smith_g1(c_dot_v, p.coat_alpha) * smith_g1(c_dot_l, p.coat_alpha);
    return d_g / (4.0 * c_dot_v * n_dot_l);
}

// Pdf of reflecting v about a GGX visible normal of normal n and roughness alpha.
float pdf_ggx_reflection(vec3 n, float alpha, vec3 v, vec3 l) {
    float n_dot_l = dot(n, l);
    float n_dot_v = dot(n, v);
    if (n_dot_l <= 0.0 || n_dot_v <= 0.0) {
        return 0.0;
    }
    float n_dot_h = max(dot(n, normalize(v + l)), 0.0);
    return smith_g1(n_dot_v, alpha) * ggx_d(n_dot_h, alpha) / (4.0 * n_dot_v);
}

// Reflects v about a GGX visible normal in the frame (t, b, n) of roughness
// a (along t, along b): false below n's horizon.
bool reflect_about_visible_normal(vec3 n, vec3 t, vec3 b, vec2 a, vec3 v, vec2 u, out vec3 l) {
    vec3 v_local = vec3(dot(v, t), dot(v, b), dot(v, n));
    if (v_local.z <= 0.0) {
        return false;
    }
    vec3 l_local = reflect(-v_local, sample_ggx_vndf(v_local, a, u));
    if (l_local.z <= 0.0) {
        return false;
    }
    l = normalize(l_local.x * t + l_local.y * b + l_local.z * n);
    return true;
}

// Reflects v about an isotropic GGX visible normal of normal n.
bool sample_ggx_reflection(vec3 n, float alpha, vec3 v, vec2 u, out vec3 l) {
    vec3 t, b;
    branchless_onb(n, t, b);
    return reflect_about_visible_normal(n, t, b, vec2(alpha), v, u, l);
}

// The same for the base's (possibly anisotropic) lobe.
bool sample_base_reflection(BsdfParams p, vec3 n, vec3 v, vec2 u, out vec3 l) {
    vec3 t, b;
    base_frame(p, n, t, b);
    return reflect_about_visible_normal(n, t, b, base_alphas(p), v, u, l);
}

// Pdf of sample_base_reflection.
float pdf_base_reflection(BsdfParams p, vec3 n, vec3 v, vec3 l) {
    if (!anisotropic(p)) {
        return pdf_ggx_reflection(n, p.alpha, v, l);
    }
    float n_dot_l = dot(n, l);
    float n_dot_v = dot(n, v);
    if (n_dot_l <= 0.0 || n_dot_v <= 0.0) {
        return 0.0;
    }
    return base_g1(p, n, v) * base_d(p, n, normalize(v + l)) / (4.0 * n_dot_v);
}

// The half vector of a refraction from v into l at relative IOR eta, on
// v's side of n; false for a pair no microfacet refracts into each other.
bool refraction_half_vector(BsdfParams p, vec3 n, vec3 v, vec3 l, out vec3 h) {
    h = v + l * p.eta;
    if (dot(h, h) <= 0.0) {
        return false;
    }
    h = normalize(h);
    if (dot(h, n) < 0.0) {
        h = -h;
    }
    return dot(h, v) > 0.0 && dot(h, l) < 0.0;
}

// The transmission lobe for l beyond the surface (n.l < 0), without the coat:
// (1 - m) t (1 - F) base times the thin-walled or the refracting GGX BTDF.
vec3 transmission_btdf(BsdfParams p, vec3 n, vec3 v, vec3 l) {
    float n_dot_v = dot(n, v);
    float n_dot_l = dot(n, l);
    vec3 weight = (1.0 - p.metallic) * p.transmission * p.base_color;
    if (straight_transmission(p)) {
        return vec3(0.0);
    }
    if (!refracts(p)) {
        // Thin-walled: the reflection lobe at l mirrored to v's side.
        vec3 lm = l - 2.0 * n_dot_l * n;
        vec3 h = normalize(v + lm);
        float v_dot_h = max(dot(v, h), 0.0);
        vec3 f_d = dielectric_fresnel(p, schlick_weight(v_dot_h), v_dot_h);
        float d_g = base_d(p, n, h) * base_g1(p, n, v) * base_g1(p, n, l);
        return weight * (1.0 - max3(f_d)) * d_g / (4.0 * n_dot_v * -n_dot_l);
    }
    vec3 h;
    if (!refraction_half_vector(p, n, v, l, h)) {
        return vec3(0.0);
    }
    float v_dot_h = dot(v, h);
    float l_dot_h = dot(l, h);
    float fw = dielectric_fresnel_weight(p, v_dot_h);
    vec3 f_d = dielectric_fresnel(p, fw, v_dot_h);
    float denom = l_dot_h + v_dot_h / p.eta;
    denom *= denom;
    if (!(denom > 1e-12)) {
        return vec3(0.0);
    }
    float d_g = base_d(p, n, h) * base_g1(p, n, v) * base_g1(p, n, l);
    float btdf = d_g * abs(l_dot_h * v_dot_h) / (n_dot_v * -n_dot_l * denom);
    return weight * (1.0 - max3(f_d)) * btdf / (p.eta * p.eta);
}

// Pdf of sample_transmission.
float pdf_transmission(BsdfParams p, vec3 n, vec3 v, vec3 l) {
    float n_dot_l = dot(n, l);
    if (n_dot_l >= 0.0 || dot(n, v) <= 0.0 || straight_transmission(p)) {
        return 0.0;
    }
    if (!refracts(p)) {
        return pdf_base_reflection(p, n, v, l - 2.0 * n_dot_l * n);
    }
    vec3 h;
    if (!refraction_half_vector(p, n, v, l, h)) {
        return 0.0;
    }
    float n_dot_v = dot(n, v);
    float v_dot_h = dot(v, h);
    float denom = dot(l, h) + v_dot_h / p.eta;
    if (!(denom * denom > 1e-12)) {
        return 0.0;
    }
    float pdf_h = base_g1(p, n, v) * v_dot_h * base_d(p, n, h) / n_dot_v;
    return pdf_h * abs(dot(l, h)) / (denom * denom);
}

// The refraction of direction v (towards the viewer, dot(v, h) > 0) about
// the normal h at relative IOR eta (beyond over the viewer's side); false in
// total internal reflection.
bool refract_about(vec3 v, vec3 h, float eta, out vec3 l) {
    float cos_i = dot(v, h);
    float sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if (sin2_t >= 1.0) {
        return false;
    }
    l = normalize(-v / eta + (cos_i / eta - sqrt(1.0 - sin2_t)) * h);
    return true;
}

// Samples the transmission lobe: a GGX visible normal, then the mirrored
// reflection (thin-walled) or the refraction about it; false on total
// internal reflection or when the result is not beyond the surface.
bool sample_transmission(BsdfParams p, vec3 n, vec3 v, vec2 u, out vec3 l) {
    if (straight_transmission(p)) {
        return false;
    }
    if (!refracts(p)) {
        vec3 lr;
        if (!sample_base_reflection(p, n, v, u, lr)) {
            return false;
        }
        l = lr - 2.0 * dot(n, lr) * n;
        return dot(n, l) < 0.0;
    }
    vec3 t, b;
    base_frame(p, n, t, b);
    vec3 v_local = vec3(dot(v, t), dot(v, b), dot(v, n));
    if (v_local.z <= 0.0) {
        return false;
    }
    vec3 h_local = sample_ggx_vndf(v_local, base_alphas(p), u);
    vec3 h = normalize(h_local.x * t + h_local.y * b + h_local.z * n);
    float cos_i = dot(v, h);
    if (cos_i <= 0.0) {
        return false;
    }
    if (!refract_about(v, h, p.eta, l)) {
        return false;
    }
    return dot(n, l) < 0.0;
}

// What a straight transmission (index-matched interface or smooth thin wall)
// passes straight on along -v (its delta lobe, weighted as the other lobes
// weigh it): (1 - m) t base (1 - F(n.v)), under the coat and the sheen; the
// index-matched interface's F is 0. Zero for any other surface.
vec3 straight_transmittance(BsdfParams p, vec3 n, vec3 v) {
    if (!SC_TRANSMISSION || p.transmission <= 0.0 || !straight_transmission(p)) {
        return vec3(0.0);
    }
    float n_dot_v = max(dot(n, v), 0.0);
    vec3 f_d = dielectric_fresnel(p, schlick_weight(n_dot_v), n_dot_v);
    vec3 t = (1.0 - p.metallic) * p.transmission * p.base_color * (1.0 - max3(f_d)) * (1.0 - coat_blend(p, v));
    if (has_sheen(p)) {
        t *= sheen_scaling(p, n_dot_v, n_dot_v);
    }
    return t;
}

// The probability of following a surface's straight-on
// transmittance `straight` (> 0) rather than its other lobes: its luminance
// against their albedos (the specular family's and the coat's, and with
// `with_diffuse` the diffuse lobe's); 1 exactly when nothing else reflects.
float straight_probability(BsdfParams p, vec3 n, vec3 v, vec3 straight, bool with_diffuse) {
    float spec, diff, trans;
    base_lobe_albedos(p, max(dot(n, v), 0.0), spec, diff, trans);
    float rest = spec + (with_diffuse ? diff : 0.0) + coat_blend(p, v);
    return rest > 0.0 ? luminance(straight) / (luminance(straight) + rest) : 1.0;
}

// The two lobes separately (real-time mode splits the signal at the primary hit).
void bsdf_eval_split(BsdfParams p, vec3 n, vec3 v, vec3 l, out vec3 f_diffuse, out vec3 f_specular) {
    f_diffuse = vec3(0.0);
    f_specular = vec3(0.0);
    float n_dot_l = dot(n, l);
    float n_dot_v = dot(n, v);
    if (n_dot_v <= 0.0) {
        return;
    }
    if (n_dot_l <= 0.0) {
        if (SC_TRANSMISSION && p.transmission > 0.0 && n_dot_l < 0.0) {
            f_specular = transmission_btdf(p, n, v, l) * (1.0 - coat_blend(p, v));
            if (has_sheen(p)) {
                f_specular *= sheen_scaling(p, n_dot_v, -n_dot_l);
            }
        }
        return;
    }
    vec3 h = normalize(v + l);
    float v_dot_h = max(dot(v, h), 0.0);
    float n_dot_h = max(dot(n, h), 0.0);
    float fw = schlick_weight(v_dot_h);
    vec3 f_m = metal_fresnel(p, fw, v_dot_h);
    if (refracts(p)) {
        fw = dielectric_fresnel_weight(p, v_dot_h);
    }
    vec3 f_d = dielectric_fresnel(p, fw, v_dot_h);
    float spec = base_d(p, n, h) * base_g1(p, n, v) * base_g1(p, n, l) / (4.0 * n_dot_l * n_dot_v);
    f_diffuse = (1.0 - p.metallic) * (1.0 - max3(f_d)) * p.base_color * INV_PI;
    if (SC_TRANSMISSION && p.transmission > 0.0) {
        f_diffuse *= 1.0 - p.transmission;
    }
    f_specular = ((1.0 - p.metallic) * f_d + p.metallic * f_m) * spec;
    if (has_sheen(p)) {
        float scale = sheen_scaling(p, n_dot_v, n_dot_l);
        f_diffuse = f_diffuse * scale + sheen_brdf(p, n_dot_h, n_dot_v, n_dot_l);
        f_specular *= scale;
    }
    float blend = coat_blend(p, v);
    if (blend > 0.0) {
        f_diffuse *= 1.0 - blend;
        f_specular = f_specular * (1.0 - blend) + blend * coat_brdf(p, n_dot_l, v, l);
    }
}

// Pdf of the cosine (diffuse-lobe) sampler alone.
float pdf_diffuse_lobe(vec3 n, vec3 l) {
    return max(dot(n, l), 0.0) * INV_PI;
}

// Pdf of the specular-family sampler alone: the base's GGX lobe, mixed with
// the coat's where there is one.
float pdf_specular_lobe(BsdfParams p, vec3 n, vec3 v, vec3 l) {
    float pdf = pdf_base_reflection(p, n, v, l);
    float q_t = transmission_probability(p, max(dot(n, v), 0.0));
    if (q_t > 0.0) {
        pdf = mix(pdf, pdf_transmission(p, n, v, l), q_t);
    }
    float q = coat_probability(p, v, max(dot(n, v), 0.0));
    if (q > 0.0) {
        pdf = mix(pdf, pdf_ggx_reflection(p.coat_n, p.coat_alpha, v, l), q);
    }
    return pdf;
}

// Samples one lobe explicitly: `specular_lobe` picks the specular family
// (VNDF of the base lobe or, with the coat's probability, of the coat; u.x
// is reused for the choice), else cosine.
bool sample_lobe(BsdfParams p, vec3 n, vec3 v, bool specular_lobe, vec2 u, out vec3 l) {
    if (specular_lobe) {
        float q = coat_probability(p, v, max(dot(n, v), 0.0));
        if (q > 0.0) {
            if (u.x < q) {
                if (!sample_ggx_reflection(p.coat_n, p.coat_alpha, v, vec2(u.x / q, u.y), l)) {
                    return false;
                }
                // The base's cosine (n.l) multiplies every lobe.
                return dot(n, l) > 0.0;
            }
            u.x = min((u.x - q) / (1.0 - q), 1.0 - 1e-7);
        }
        float q_t = transmission_probability(p, max(dot(n, v), 0.0));
        if (q_t > 0.0) {
            if (u.x < q_t) {
                return sample_transmission(p, n, v, vec2(u.x / q_t, u.y), l);
            }
            u.x = min((u.x - q_t) / (1.0 - q_t), 1.0 - 1e-7);
        }
        return sample_base_reflection(p, n, v, u, l);
    }
    vec3 t, b;
    branchless_onb(n, t, b);
    if (dot(v, n) <= 0.0) {
        return false;
    }
    vec3 l_local = sample_cosine_hemisphere(u);
    if (l_local.z <= 0.0) {
        return false;
    }
    l = normalize(l_local.x * t + l_local.y * b + l_local.z * n);
    return true;
}

// The full BSDF. All vectors in world space; n is the shading normal, v points away from the surface.
vec3 bsdf_eval(BsdfParams p, vec3 n, vec3 v, vec3 l) {
    vec3 fd, fs;
    bsdf_eval_split(p, n, v, l, fd, fs);
    return fd + fs;
}

// Pdf of bsdf_sample: the lobe mixture.
float bsdf_pdf(BsdfParams p, vec3 n, vec3 v, vec3 l) {
    float n_dot_v = dot(n, v);
    bool beyond = dot(n, l) <= 0.0;
    if (n_dot_v <= 0.0 || (beyond && !(SC_TRANSMISSION && p.transmission > 0.0))) {
        return 0.0;
    }
    float p_spec = specular_probability(p, v, n_dot_v);
    return p_spec * pdf_specular_lobe(p, n, v, l) + (1.0 - p_spec) * pdf_diffuse_lobe(n, l);
}

// Samples a direction l; returns false when the sample is below the surface.
// `u_lobe` picks the lobe, `u` the direction within it.
bool bsdf_sample(BsdfParams p, vec3 n, vec3 v, float u_lobe, vec2 u, out vec3 l) {
    if (dot(v, n) <= 0.0) {
        return false;
    }
    return sample_lobe(p, n, v, u_lobe < specular_probability(p, v, dot(v, n)), u, l);
}

#endif
