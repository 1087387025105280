#version 460
// The BSDF's sampling routines against its own pdfs, on the GPU code itself
// (tests/sampling.rs): draws directions from the lobe mixture or one lobe,
// or evaluates the pdfs and the BSDF on a grid of directions, for the CPU's
// chi-square and consistency checks; or evaluates the thin-film Fresnel term
// (KHR_materials_iridescence) over film thicknesses.
layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

#include "include/bsdf.glsl"

layout(set = 0, binding = 3, std430) writeonly buffer Outputs { vec4 outputs[]; };
layout(push_constant) uniform Push {
    uint count;
    uint mode;
    uint seed;
    uint phi_cells;  // eval modes: the grid is (count / phi_cells) cos-theta cells × phi_cells
    float base_color;
    float metallic;
    float alpha;
    float specular;
    float cos_theta_v;
    float clearcoat;
    float coat_alpha;
    float transmission;
    float eta; // > 0: a volume of this relative IOR, else thin-walled
    float sheen; // grey sheen colour
    float sheen_roughness;
    float iridescence;
    float iridescence_ior;
    float iridescence_thickness; // nm; MODE_THIN_FILM: the largest of the sweep
    float anisotropy;
    float aniso_rotation; // the direction's angle from +x in the tangent plane
} pc;

#define MODE_SAMPLE_MIXTURE 0u
#define MODE_SAMPLE_DIFFUSE 1u
#define MODE_SAMPLE_SPECULAR 2u
#define MODE_EVAL_PDFS 3u
#define MODE_EVAL_RECIPROCITY 4u
#define MODE_EVAL_PDFS_BELOW 5u // MODE_EVAL_PDFS on the lower hemisphere (transmission)
#define MODE_THIN_FILM 6u // thin_film_fresnel at cos_theta_v, thickness i/(count-1) of the largest

float u01(uint x) {
    return float(pcg_hash(x) >> 8) * (1.0 / 16777216.0);
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) {
        return;
    }
    BsdfParams p;
    p.base_color = vec3(pc.base_color);
    p.metallic = pc.metallic;
    p.alpha = pc.alpha;
    p.specular = pc.specular;
    p.f0 = vec3(0.04);
    vec3 n = vec3(0.0, 0.0, 1.0);
    p.clearcoat = pc.clearcoat;
    p.coat_alpha = pc.coat_alpha;
    p.coat_n = n;
    p.transmission = pc.transmission;
    p.volume = pc.eta > 0.0;
    p.eta = pc.eta > 0.0 ? pc.eta : 1.0;
    p.sheen_color = vec3(pc.sheen);
    p.sheen_roughness = pc.sheen_roughness;
    p.iridescence = pc.iridescence;
    p.iridescence_ior = pc.iridescence_ior;
    p.iridescence_thickness = pc.iridescence_thickness;
    p.anisotropy = pc.anisotropy;
    p.aniso_t = vec3(cos(pc.aniso_rotation), sin(pc.aniso_rotation), 0.0);
    if (pc.mode == MODE_THIN_FILM) {
        float d = pc.iridescence_thickness * float(i) / float(max(pc.count, 2u) - 1u);
        outputs[i] = vec4(thin_film_fresnel(pc.cos_theta_v, pc.iridescence_ior, d, vec3(pc.base_color)), d);
        return;
    }
    vec3 v = vec3(sqrt(max(0.0, 1.0 - pc.cos_theta_v * pc.cos_theta_v)), 0.0, pc.cos_theta_v);
    if (pc.mode <= MODE_SAMPLE_SPECULAR) {
        uint h = pcg_hash(i * 3u + pc.seed * 0x9e3779b9u);
        float u_lobe = u01(h);
        vec2 u = vec2(u01(h + 1u), u01(h + 2u));
        vec3 l;
        bool ok = pc.mode == MODE_SAMPLE_MIXTURE ? bsdf_sample(p, n, v, u_lobe, u, l)
                                                 : sample_lobe(p, n, v, pc.mode == MODE_SAMPLE_SPECULAR, u, l);
        if (!ok) {
            outputs[i] = vec4(0.0);
            return;
        }
        // The weight a path carries: f·cos/pdf of the mixture (luminance).
        float pdf = bsdf_pdf(p, n, v, l);
        float w = pdf > 0.0 ? luminance(bsdf_eval(p, n, v, l)) * abs(l.z) / pdf : -1.0;
        outputs[i] = vec4(l, w);
        return;
    }
    // A direction at the centre of grid cell i: cos theta, then phi.
    uint phi_cells = max(pc.phi_cells, 1u);
    uint cos_cells = pc.count / phi_cells;
    float c = (float(i / phi_cells) + 0.5) / float(cos_cells);
    float phi = TWO_PI * (float(i % phi_cells) + 0.5) / float(phi_cells);
    float s = sqrt(max(0.0, 1.0 - c * c));
    vec3 l = vec3(s * cos(phi), s * sin(phi), pc.mode == MODE_EVAL_PDFS_BELOW ? -c : c);
    if (pc.mode == MODE_EVAL_PDFS || pc.mode == MODE_EVAL_PDFS_BELOW) {
        outputs[i] = vec4(bsdf_pdf(p, n, v, l), pdf_diffuse_lobe(n, l), pdf_specular_lobe(p, n, v, l),
                          luminance(bsdf_eval(p, n, v, l)) * c);
    } else {
        outputs[i] = vec4(luminance(bsdf_eval(p, n, v, l)), luminance(bsdf_eval(p, n, l, v)), 0.0, 0.0);
    }
}
