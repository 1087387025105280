// KHR_materials_iridescence: the Fresnel reflectance of a thin dielectric
// film on the base (Belcour and Barla 2017, "A Practical Extension to
// Microfacet Theory for the Modeling of Varying Iridescence", in the form the
// extension specifies). The film's two interfaces give an Airy series of
// reflections; summed over the visible spectrum, each order m contributes a
// cosine of its optical path difference weighted by the Fourier transform of
// the CIE colour matching functions, which the paper fits with Gaussians.
// Orders above 2 are below a percent for real films and are dropped.
#ifndef IRIDESCENCE_GLSL
#define IRIDESCENCE_GLSL

#include "common.glsl"

// Normal-incidence reflectance between media of IOR a and b.
float ior_to_f0(float a, float b) {
    float r = (a - b) / (a + b);
    return r * r;
}

vec3 ior_to_f0(vec3 a, float b) {
    vec3 r = (a - b) / (a + b);
    return r * r;
}

// The real IOR (against air) whose normal-incidence reflectance is f0.
vec3 f0_to_ior(vec3 f0) {
    vec3 s = sqrt(clamp(f0, 0.0, 0.9999));
    return (1.0 + s) / (1.0 - s);
}

// The spectral integral of one Airy order against the CIE 1931 matching
// functions, as linear Rec.709 RGB: order m's optical path difference opd (nm)
// and phase shift. Gaussian fits (mean, variance, weight per X, Y, Z lobe, X
// with a second lobe) of the matching functions' Fourier transforms, in SI
// units, from Belcour and Barla's supplemental material; normalised so that
// the Y lobe integrates to 1.
vec3 film_order_rgb(float opd, vec3 shift) {
    float phase = TWO_PI * opd * 1e-9;
    const vec3 weight = vec3(5.4856e-13, 4.4201e-13, 5.2481e-13);
    const vec3 mean = vec3(1.6810e+06, 1.7953e+06, 2.2084e+06);
    const vec3 variance = vec3(4.3278e+09, 9.3046e+09, 6.6121e+09);
    vec3 xyz = weight * sqrt(TWO_PI * variance) * cos(mean * phase + shift) * exp(-phase * phase * variance);
    xyz.x += 9.7470e-14 * sqrt(TWO_PI * 4.5282e+09) * cos(2.2399e+06 * phase + shift.x)
        * exp(-4.5282e+09 * phase * phase);
    xyz /= 1.0685e-7;
    const mat3 xyz_to_rec709 = mat3(3.2404542, -0.9692660, 0.0556434,
                                    -1.5371385, 1.8760108, -0.2040259,
                                    -0.4985314, 0.0415560, 1.0572252);
    return xyz_to_rec709 * xyz;
}

// Reflectance of a film of IOR film_ior and thickness_nm, seen from air at
// cosine cos1, over a base of normal-incidence reflectance base_f0 (its IOR
// taken as real, as the extension does for metals too).
vec3 thin_film_fresnel(float cos1, float film_ior, float thickness_nm, vec3 base_f0) {
    // A vanishing film is no film. (The extension blends the film's IOR to
    // air's there instead, but Schlick's form of an interface between equal
    // media is not zero at oblique views, so that leaves a film.)
    vec3 bare = fresnel_schlick(base_f0, cos1);
    float presence = smoothstep(0.0, 0.03, thickness_nm);
    if (presence <= 0.0) {
        return bare;
    }
    float eta2 = film_ior;
    float sin2_2 = (1.0 - cos1 * cos1) / (eta2 * eta2);
    float cos2_sq = 1.0 - sin2_2;
    if (cos2_sq <= 0.0) {
        return vec3(1.0); // total internal reflection inside the film
    }
    float cos2 = sqrt(cos2_sq);
    // Air-film interface (Schlick), its transmittance and phase shifts: pi on
    // reflection from the denser side.
    float r12 = fresnel_schlick_scalar(ior_to_f0(eta2, 1.0), cos1);
    float t121 = 1.0 - r12;
    float phi12 = eta2 < 1.0 ? PI : 0.0;
    float phi21 = PI - phi12;
    // Film-base interface at the refracted angle.
    vec3 base_ior = f0_to_ior(base_f0);
    vec3 f0_23 = ior_to_f0(base_ior, eta2);
    vec3 r23 = fresnel_schlick(f0_23, cos2);
    vec3 phi23 = mix(vec3(0.0), vec3(PI), lessThan(base_ior, vec3(eta2)));
    float opd = 2.0 * eta2 * thickness_nm * cos2;
    vec3 phi = phi21 + phi23;
    // The Airy series: the incoherent sum (order 0) plus two interference
    // orders. (The extension's sample code bounds r12 r23 below by 1e-5, which
    // leaves a vanishing film 0.007 brighter than the bare base; 0 is exact.)
    vec3 r123 = clamp(r12 * r23, 0.0, 0.9999);
    vec3 rs = t121 * t121 * r23 / (1.0 - r123);
    vec3 f = r12 + rs;
    vec3 cm = rs - t121;
    for (int m = 1; m <= 2; ++m) {
        cm *= sqrt(r123);
        f += cm * 2.0 * film_order_rgb(float(m) * opd, float(m) * phi);
    }
    // Out-of-gamut spectra give negative Rec.709 components.
    return mix(bare, max(f, vec3(0.0)), presence);
}

#endif
