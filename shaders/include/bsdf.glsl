// The glTF 2.0 metallic-roughness BRDF (spec appendix B): Lambert diffuse and
// GGX specular with separable Smith masking-shadowing and Schlick Fresnel,
//   f = (1-m)(1-F_d) base/pi + ((1-m) F_d + m F_m) D G / (4 |n.l| |n.v|),
// F_d = s * Schlick(F0), F_m = Schlick(base), alpha = roughness^2, where s is
// KHR_materials_specular's specularFactor (1 by default; 0 leaves pure Lambert)
// and F0 = ((ior - 1)/(ior + 1))^2 * specularColorFactor (0.04 by default;
// KHR_materials_ior). With a coloured F0 the diffuse keeps 1 - max(F_d), as the
// extension's albedo scaling has it.
// Sampling picks the diffuse (cosine) or specular (GGX visible normals) lobe
// and returns the pdf of the mixture, so any direction is weighted correctly.
#ifndef BSDF_GLSL
#define BSDF_GLSL

#include "common.glsl"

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

float schlick_weight(float cos_theta) {
    float m = clamp(1.0 - cos_theta, 0.0, 1.0);
    float m2 = m * m;
    return m2 * m2 * m;
}

struct BsdfParams {
    vec3 base_color;
    float metallic;
    float alpha;
    float specular; // KHR_materials_specular specularFactor
    vec3 f0;        // dielectric F0 (KHR_materials_ior, specularColorFactor)
};

// The dielectric layer's Fresnel term, weighted by the specular factor.
vec3 dielectric_fresnel(BsdfParams p, float fw) {
    return p.specular * (p.f0 + (1.0 - p.f0) * fw);
}


// Probability of choosing the specular lobe, from the lobes' approximate albedos.
float specular_probability(BsdfParams p, float n_dot_v) {
    float fw = schlick_weight(n_dot_v);
    vec3 f_d = dielectric_fresnel(p, fw);
    vec3 f_spec = mix(f_d, p.base_color + (1.0 - p.base_color) * fw, p.metallic);
    float spec = luminance(f_spec);
    float diff = (1.0 - p.metallic) * luminance(p.base_color) * (1.0 - max3(f_d));
    if (spec <= 0.0) {
        return 0.0;
    }
    if (diff <= 0.0) {
        return 1.0;
    }
    return clamp(spec / (spec + diff), 0.1, 0.9);
}

// Visible-normal sampling of GGX (Heitz 2018), in the local frame (z = normal).
vec3 sample_ggx_vndf(vec3 v_local, float alpha, vec2 u) {
    vec3 vh = normalize(vec3(alpha * v_local.x, alpha * v_local.y, v_local.z));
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
    return normalize(vec3(alpha * nh.x, alpha * nh.y, max(0.0, nh.z)));
}

vec3 sample_cosine_hemisphere(vec2 u) {
    float r = sqrt(u.x);
    float phi = TWO_PI * u.y;
    return vec3(r * cos(phi), r * sin(phi), sqrt(max(0.0, 1.0 - u.x)));
}

// The two lobes separately (real-time mode splits the signal at the primary hit).
void bsdf_eval_split(BsdfParams p, vec3 n, vec3 v, vec3 l, out vec3 f_diffuse, out vec3 f_specular) {
    f_diffuse = vec3(0.0);
    f_specular = vec3(0.0);
    float n_dot_l = dot(n, l);
    float n_dot_v = dot(n, v);
    if (n_dot_l <= 0.0 || n_dot_v <= 0.0) {
        return;
    }
    vec3 h = normalize(v + l);
    float v_dot_h = max(dot(v, h), 0.0);
    float n_dot_h = max(dot(n, h), 0.0);
    float fw = schlick_weight(v_dot_h);
    vec3 f_d = dielectric_fresnel(p, fw);
    vec3 f_m = p.base_color + (1.0 - p.base_color) * fw;
    float spec = ggx_d(n_dot_h, p.alpha) * smith_g1(n_dot_v, p.alpha) * smith_g1(n_dot_l, p.alpha)
        / (4.0 * n_dot_l * n_dot_v);
    f_diffuse = (1.0 - p.metallic) * (1.0 - max3(f_d)) * p.base_color * INV_PI;
    f_specular = ((1.0 - p.metallic) * f_d + p.metallic * f_m) * spec;
}

// Pdf of the cosine (diffuse-lobe) sampler alone.
float pdf_diffuse_lobe(vec3 n, vec3 l) {
    return max(dot(n, l), 0.0) * INV_PI;
}

// Pdf of the GGX visible-normal (specular-lobe) sampler alone.
float pdf_specular_lobe(BsdfParams p, vec3 n, vec3 v, vec3 l) {
    float n_dot_l = dot(n, l);
    float n_dot_v = dot(n, v);
    if (n_dot_l <= 0.0 || n_dot_v <= 0.0) {
        return 0.0;
    }
    float n_dot_h = max(dot(n, normalize(v + l)), 0.0);
    return smith_g1(n_dot_v, p.alpha) * ggx_d(n_dot_h, p.alpha) / (4.0 * n_dot_v);
}

// Samples one lobe explicitly: `specular_lobe` picks VNDF, else cosine.
bool sample_lobe(BsdfParams p, vec3 n, vec3 v, bool specular_lobe, vec2 u, out vec3 l) {
    vec3 t, b;
    branchless_onb(n, t, b);
    vec3 v_local = vec3(dot(v, t), dot(v, b), dot(v, n));
    if (v_local.z <= 0.0) {
        return false;
    }
    vec3 l_local = specular_lobe ? reflect(-v_local, sample_ggx_vndf(v_local, p.alpha, u)) : sample_cosine_hemisphere(u);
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
    if (dot(n, l) <= 0.0 || n_dot_v <= 0.0) {
        return 0.0;
    }
    float p_spec = specular_probability(p, n_dot_v);
    return p_spec * pdf_specular_lobe(p, n, v, l) + (1.0 - p_spec) * pdf_diffuse_lobe(n, l);
}

// Samples a direction l; returns false when the sample is below the surface.
// `u_lobe` picks the lobe, `u` the direction within it.
bool bsdf_sample(BsdfParams p, vec3 n, vec3 v, float u_lobe, vec2 u, out vec3 l) {
    vec3 t, b;
    branchless_onb(n, t, b);
    vec3 v_local = vec3(dot(v, t), dot(v, b), dot(v, n));
    if (v_local.z <= 0.0) {
        return false;
    }
    float p_spec = specular_probability(p, v_local.z);
    vec3 l_local;
    if (u_lobe < p_spec) {
        vec3 h = sample_ggx_vndf(v_local, p.alpha, u);
        l_local = reflect(-v_local, h);
    } else {
        l_local = sample_cosine_hemisphere(u);
    }
    if (l_local.z <= 0.0) {
        return false;
    }
    l = normalize(l_local.x * t + l_local.y * b + l_local.z * n);
    return true;
}

#endif
