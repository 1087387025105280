// Scene resources (descriptor set 0) and surface reconstruction at a hit.
// Shared by both tracing backends; layouts mirror src/render/scene_gpu.rs.
#ifndef SCENE_GLSL
#define SCENE_GLSL

#extension GL_EXT_scalar_block_layout : require
#extension GL_EXT_nonuniform_qualifier : require

#include "common.glsl"
#include "features.glsl"
#include "frame.glsl"

struct Vertex {
    vec3 position;
    vec3 normal;
    vec2 uv0;
    vec2 uv1;
    vec4 tangent;
};

struct GeometryRecord {
    uint vertex_offset;
    uint index_offset;
    uint material;
    int light_offset; // first emissive-triangle entry, or -1
};

struct InstanceRecord {
    mat4 object_to_world;
    mat4 normal_to_world; // inverse transpose, as mat4 for alignment-free access
    mat4 prev_object_to_world; // last frame's transform, for motion vectors
    uint geometry_base;
    uint pad0;
    uint pad1;
    uint pad2;
};

#define ALPHA_OPAQUE 0u
#define ALPHA_MASK 1u
#define ALPHA_BLEND 2u
#define MAT_DOUBLE_SIDED 1u
#define MAT_UNLIT 2u
#define MAT_VOLUME 4u

// Texture slots (TextureSlot in src/render/scene_gpu.rs).
#define SLOT_BASE 0
#define SLOT_MR 1
#define SLOT_NORMAL 2
#define SLOT_EMISSIVE 3
#define SLOT_SPECULAR 4
#define SLOT_SPECULAR_COLOR 5
#define SLOT_CLEARCOAT 6
#define SLOT_CLEARCOAT_ROUGHNESS 7
#define SLOT_CLEARCOAT_NORMAL 8
#define SLOT_TRANSMISSION 9
#define SLOT_SHEEN_COLOR 10
#define SLOT_SHEEN_ROUGHNESS 11
#define SLOT_IRIDESCENCE 12
#define SLOT_IRIDESCENCE_THICKNESS 13
#define SLOT_ANISOTROPY 14
#define TEXTURE_SLOTS 15

struct MaterialRecord {
    vec4 base_color;
    vec3 emissive;
    float metallic;
    float roughness;
    float normal_scale;
    float alpha_cutoff;
    uint alpha_mode;
    uint flags;
    float specular;
    int tex[TEXTURE_SLOTS];      // texture index per slot, -1 = none
    uint texcoord[TEXTURE_SLOTS]; // texcoord set per slot
    float xform[6 * TEXTURE_SLOTS]; // row-major 2x3 per slot
    vec3 specular_color; // specularColorFactor; F0 = its product with ((eta - 1)/(eta + 1))^2
    float clearcoat;    // KHR_materials_clearcoat factor, 0 = no coat
    float clearcoat_roughness;
    float clearcoat_normal_scale;
    float transmission; // KHR_materials_transmission factor
    float ior;          // KHR_materials_ior; 0: a Fresnel term of exactly 1
    vec3 sigma;         // KHR_materials_volume absorption per world unit (MAT_VOLUME)
    vec3 sheen_color;   // KHR_materials_sheen, black = none
    float sheen_roughness;
    float iridescence;  // KHR_materials_iridescence factor, 0 = no film
    float iridescence_ior;
    float iridescence_thickness_min; // nm
    float iridescence_thickness_max; // nm
    float anisotropy;   // KHR_materials_anisotropy strength, 0 = isotropic
    float anisotropy_rotation; // radians from the tangent
};

#define LIGHT_POINT 0u
#define LIGHT_SPOT 1u
#define LIGHT_DIRECTIONAL 2u

struct LightRecord {
    vec3 position;
    uint kind;
    vec3 direction;
    float range; // <= 0: infinite
    vec3 radiance;
    float cos_outer;
    float cos_inner;
    float pad0;
    float pad1;
    float pad2;
};

// An emitting triangle in render space (src/render/scene_gpu.rs: EmissiveTriangle).
struct EmissiveTriangle {
    vec3 p0;
    uint instance;
    vec3 e1;        // p1 - p0
    uint geometry;  // index into geometries[]
    vec3 e2;        // p2 - p0
    uint primitive;
    vec3 normal;    // the emitting front's unit normal
    float area;
};

struct AliasEntry {
    float threshold;
    uint alias;
    float pdf;
    uint pad;
};

layout(set = 0, binding = 0) uniform accelerationStructureEXT tlas;


layout(set = 0, binding = 2, scalar) readonly buffer Vertices { Vertex vertices[]; };
layout(set = 0, binding = 3, scalar) readonly buffer Indices { uint indices[]; };
layout(set = 0, binding = 4, scalar) readonly buffer Geometries { GeometryRecord geometries[]; };
layout(set = 0, binding = 5, scalar) readonly buffer Instances { InstanceRecord instances[]; };
layout(set = 0, binding = 6, scalar) readonly buffer Materials { MaterialRecord materials[]; };
layout(set = 0, binding = 7, scalar) readonly buffer Lights { LightRecord lights[]; };
layout(set = 0, binding = 8, scalar) readonly buffer EmissiveTriangles { EmissiveTriangle emissive_tris[]; };
layout(set = 0, binding = 9, scalar) readonly buffer EmissiveAlias { AliasEntry emissive_alias[]; };
layout(set = 0, binding = 10, scalar) readonly buffer EnvAlias { AliasEntry env_alias[]; };
layout(set = 0, binding = 11) uniform sampler2D env_map;
layout(set = 0, binding = 13) uniform sampler2D textures[];

struct HitInfo {
    float t;
    uint instance;
    uint geometry; // geometry index within the instance's mesh
    uint primitive;
    vec2 bary;
};

vec2 transform_uv(MaterialRecord m, int slot, vec2 uv) {
    int o = slot * 6;
    return vec2(m.xform[o + 0] * uv.x + m.xform[o + 1] * uv.y + m.xform[o + 2],
                m.xform[o + 3] * uv.x + m.xform[o + 4] * uv.y + m.xform[o + 5]);
}

vec4 sample_slot(MaterialRecord m, int slot, vec2 uv0, vec2 uv1, float lod) {
    int t = m.tex[slot];
    vec2 uv = m.texcoord[slot] == 1u ? uv1 : uv0;
    return textureLod(textures[nonuniformEXT(t)], transform_uv(m, slot, uv), lod);
}

// The width in a slot's texels of a ray footprint of `footprint_uv`
// (footprint width times texels-per-unit-area density, in the units of each
// texture coordinate set: x for TEXCOORD_0, y for TEXCOORD_1), carried through
// the slot's KHR_texture_transform: its linear part scales areas by |det|, so
// widths by its square root (a scale of 1e6 is 1e6 times the footprint; a
// rotation none).
float slot_texels(MaterialRecord m, int slot, vec2 footprint_uv) {
    ivec2 ts = textureSize(textures[nonuniformEXT(m.tex[slot])], 0);
    int o = slot * 6;
    float det = m.xform[o + 0] * m.xform[o + 4] - m.xform[o + 1] * m.xform[o + 3];
    float width = (m.texcoord[slot] == 1u ? footprint_uv.y : footprint_uv.x) * sqrt(abs(det));
    return width * sqrt(float(ts.x * ts.y));
}

// The slot's texture at the mip level of that footprint, log2 of its width in texels.
vec4 sample_slot_footprint(MaterialRecord m, int slot, vec2 uv0, vec2 uv1, vec2 footprint_uv) {
    return sample_slot(m, slot, uv0, uv1, log2(max(slot_texels(m, slot, footprint_uv), 1e-8)));
}

// A tangent-space normal texel applied to normal n with world tangent t and
// bitangent sign; n itself where the result degenerates.
vec3 normal_mapped(vec3 n, vec3 texel, float scale, vec3 t_world, float sign_w) {
    vec3 tn = texel * 2.0 - 1.0;
    tn.xy *= scale;
    vec3 t = normalize(t_world - n * dot(n, t_world));
    vec3 b = cross(n, t) * sign_w;
    vec3 mapped = tn.x * t + tn.y * b + tn.z * n;
    return dot(mapped, mapped) > 1e-12 ? normalize(mapped) : n;
}

// Both texture coordinates of a triangle at barycentrics (b1, b2).
void interpolate_uvs(GeometryRecord g, uint primitive, vec2 bary, out vec2 uv0, out vec2 uv1) {
    uint i0 = indices[g.index_offset + primitive * 3u + 0u] + g.vertex_offset;
    uint i1 = indices[g.index_offset + primitive * 3u + 1u] + g.vertex_offset;
    uint i2 = indices[g.index_offset + primitive * 3u + 2u] + g.vertex_offset;
    vec3 w = vec3(1.0 - bary.x - bary.y, bary.x, bary.y);
    uv0 = w.x * vertices[i0].uv0 + w.y * vertices[i1].uv0 + w.z * vertices[i2].uv0;
    uv1 = w.x * vertices[i0].uv1 + w.y * vertices[i1].uv1 + w.z * vertices[i2].uv1;
}

// Coverage of a candidate hit: alpha mask, or stochastic coverage for BLEND.
// The random number is a hash of the path seed and the hit's texture
// coordinate, so it does not depend on traversal order.
bool alpha_test(uint instance, uint geometry, uint primitive, vec2 bary, uint seed) {
    if (!SC_ALPHA_TEST) {
        return true;
    }
    GeometryRecord g = geometries[instances[instance].geometry_base + geometry];
    MaterialRecord m = materials[g.material];
    if (m.alpha_mode == ALPHA_OPAQUE) {
        return true;
    }
    float alpha = m.base_color.a;
    if (SC_TEXTURES && m.tex[SLOT_BASE] >= 0) {
        vec2 uv0, uv1;
        interpolate_uvs(g, primitive, bary, uv0, uv1);
        alpha *= sample_slot(m, SLOT_BASE, uv0, uv1, 0.0).a;
    }
    if (m.alpha_mode == ALPHA_MASK) {
        return alpha >= m.alpha_cutoff;
    }
    uint h = pcg_hash(seed ^ pcg_hash(floatBitsToUint(bary.x) ^ pcg_hash(floatBitsToUint(bary.y) + primitive)));
    return float(h >> 8u) * (1.0 / 16777216.0) < alpha;
}

// Everything shading needs about a hit point, in world space.
struct Surface {
    vec3 position;
    vec3 ng;        // geometric normal, facing the incoming ray
    vec3 n;         // shading normal (normal-mapped), same hemisphere as ng
    bool front_face;
    vec3 base_color;
    float metallic;
    float alpha;    // GGX alpha = roughness^2 (clamped)
    float specular; // dielectric specular weight
    vec3 f0;        // dielectric normal-incidence reflectance against air (ior, specular colour)
    vec3 specular_tint; // the specular colour (factor and texture) that F0 scales
    float roughness; // linear (perceptual) roughness
    float clearcoat; // coat weight (0 = none), KHR_materials_clearcoat
    float coat_alpha; // the coat's GGX alpha
    vec3 coat_n;     // the coat's shading normal, facing the viewer
    bool unlit;     // KHR_materials_unlit: shows `emission`, reflects nothing
    float transmission; // KHR_materials_transmission weight of the dielectric base
    bool volume;    // KHR_materials_volume: refracts into / out of a medium
    float eta;      // IOR of the far side over the near side (volume only;
                    // against air here: the integrator's media set it)
    vec3 sigma;     // the medium's absorption coefficient
    vec3 sheen_color; // KHR_materials_sheen colour (black: none)
    float sheen_roughness; // perceptual
    float iridescence; // KHR_materials_iridescence weight (0: no film)
    float iridescence_ior;
    float iridescence_thickness; // nm
    float anisotropy; // KHR_materials_anisotropy strength (0: isotropic)
    vec3 aniso_t;     // the anisotropy direction (world, in the tangent plane)
    vec3 position_object; // for motion vectors of animated instances
    float position_error; // bound on |position - the exact hit point|, per axis
    // The texels a footprint one unit wide facing the ray spans here in the
    // most minified of the textures that make a perfect mirror (base colour,
    // metal-roughness, normal): 0 without them. Set whether or not texture
    // prefiltering is on.
    float mirror_texel_density;
    vec3 emission;  // already zero on back faces of single-sided materials
    uint material;
};

// Reconstructs the surface at a hit. `cone_width` is the ray footprint at the
// hit, used to pick a texture mip level.
Surface surface_at(HitInfo hit, vec3 ray_dir, float cone_width) {
    InstanceRecord inst = instances[hit.instance];
    GeometryRecord g = geometries[inst.geometry_base + hit.geometry];
    MaterialRecord m = materials[g.material];
    uint i0 = indices[g.index_offset + hit.primitive * 3u + 0u] + g.vertex_offset;
    uint i1 = indices[g.index_offset + hit.primitive * 3u + 1u] + g.vertex_offset;
    uint i2 = indices[g.index_offset + hit.primitive * 3u + 2u] + g.vertex_offset;
    Vertex v0 = vertices[i0];
    Vertex v1 = vertices[i1];
    Vertex v2 = vertices[i2];
    vec3 w = vec3(1.0 - hit.bary.x - hit.bary.y, hit.bary.x, hit.bary.y);

    Surface s;
    vec3 p_obj = w.x * v0.position + w.y * v1.position + w.z * v2.position;
    s.position = (inst.object_to_world * vec4(p_obj, 1.0)).xyz;
    // The rounding error of the barycentric interpolation and the instance
    // transform in f32 (pbrt-v4's bounds, gamma(7) and gamma(3) of the unit
    // roundoff 2^-24): it grows with the triangle's own vertex magnitudes,
    // not with the hit point's, so a 1e6 m ground triangle's hit beside a
    // 1 cm object is uncertain by centimetres where |p| alone says nanometres.
    vec3 abs_obj = w.x * abs(v0.position) + w.y * abs(v1.position) + w.z * abs(v2.position);
    mat3 abs_linear = mat3(abs(inst.object_to_world[0].xyz), abs(inst.object_to_world[1].xyz),
                           abs(inst.object_to_world[2].xyz));
    const float unit_roundoff = 5.9604645e-8;
    vec3 err = 7.0 * unit_roundoff * (abs_linear * abs_obj)
        + 3.0 * unit_roundoff * (abs_linear * abs(p_obj) + abs(inst.object_to_world[3].xyz));
    s.position_error = max3(err);
    mat3 nmat = mat3(inst.normal_to_world);
    // The object-space winding normal mapped by the normal matrix is the front
    // side also for mirrored (negative-determinant) instances, as glTF defines.
    vec3 ng_obj = cross(v1.position - v0.position, v2.position - v0.position);
    vec3 ng = normalize(nmat * ng_obj);
    vec3 n_interp = w.x * v0.normal + w.y * v1.normal + w.z * v2.normal;
    vec3 n = dot(n_interp, n_interp) > 0.0 ? normalize(nmat * n_interp) : ng;
    vec2 uv0 = w.x * v0.uv0 + w.y * v1.uv0 + w.z * v2.uv0;
    vec2 uv1 = w.x * v0.uv1 + w.y * v1.uv1 + w.z * v2.uv1;

    // Texture LOD from the ray cone footprint and the triangle's texel density.
    vec3 e1 = (inst.object_to_world * vec4(v1.position - v0.position, 0.0)).xyz;
    vec3 e2 = (inst.object_to_world * vec4(v2.position - v0.position, 0.0)).xyz;
    float world_area = length(cross(e1, e2));
    vec2 d1 = v1.uv0 - v0.uv0;
    vec2 d2 = v2.uv0 - v0.uv0;
    float uv_area = abs(d1.x * d2.y - d1.y * d2.x);
    vec2 d1_1 = v1.uv1 - v0.uv1;
    vec2 d2_1 = v2.uv1 - v0.uv1;
    float uv1_area = abs(d1_1.x * d2_1.y - d1_1.y * d2_1.x);
    float cos_view = max(abs(dot(ng, ray_dir)), 0.05);
    float footprint = cone_width / cos_view;
    vec2 density = world_area > 0.0 ? sqrt(vec2(uv_area, uv1_area) / world_area) : vec2(0.0);

    s.front_face = dot(ng, ray_dir) < 0.0;
    vec4 base = m.base_color;
    float metallic = m.metallic;
    float roughness = m.roughness;
    vec3 emission = m.emissive;
    float specular = m.specular;
    vec3 f0 = m.specular_color;
    float clearcoat = m.clearcoat;
    float transmission = SC_TRANSMISSION ? m.transmission : 0.0;
    vec3 sheen_color = SC_SHEEN ? m.sheen_color : vec3(0.0);
    float sheen_roughness = m.sheen_roughness;
    float iridescence = SC_IRIDESCENCE ? m.iridescence : 0.0;
    // Without a thickness texture the film is at its maximum thickness.
    float iridescence_thickness = m.iridescence_thickness_max;
    float anisotropy = SC_ANISOTROPY ? m.anisotropy : 0.0;
    vec2 aniso_dir = vec2(1.0, 0.0); // in the tangent frame, before the rotation
    vec3 aniso_t = vec3(0.0);
    float coat_roughness = m.clearcoat_roughness;
    // Without its own normal texture the coat follows the interpolated normal.
    vec3 coat_n = n;
    vec2 footprint_uv = footprint * density;
    // The interpolated tangent (xyz) and bitangent sign (w): zero where the
    // mesh has none. Normal maps and anisotropy use it.
    vec4 t_obj = w.x * v0.tangent + w.y * v1.tangent + w.z * v2.tangent;
    float mirror_density = 0.0;
    if (SC_TEXTURES) {
        if (m.tex[SLOT_BASE] >= 0) {
            base *= sample_slot_footprint(m, SLOT_BASE, uv0, uv1, footprint_uv);
            mirror_density = slot_texels(m, SLOT_BASE, density);
        }
        if (m.tex[SLOT_MR] >= 0) {
            vec4 mr = sample_slot_footprint(m, SLOT_MR, uv0, uv1, footprint_uv);
            mirror_density = max(mirror_density, slot_texels(m, SLOT_MR, density));
            roughness *= mr.g;
            metallic *= mr.b;
        }
        if (m.tex[SLOT_EMISSIVE] >= 0) {
            emission *= sample_slot_footprint(m, SLOT_EMISSIVE, uv0, uv1, footprint_uv).rgb;
        }
        if (m.tex[SLOT_SPECULAR] >= 0) {
            specular *= sample_slot_footprint(m, SLOT_SPECULAR, uv0, uv1, footprint_uv).a;
        }
        if (m.tex[SLOT_SPECULAR_COLOR] >= 0) {
            f0 *= sample_slot_footprint(m, SLOT_SPECULAR_COLOR, uv0, uv1, footprint_uv).rgb;
        }
        if (transmission > 0.0 && m.tex[SLOT_TRANSMISSION] >= 0) {
            transmission *= sample_slot_footprint(m, SLOT_TRANSMISSION, uv0, uv1, footprint_uv).r;
        }
        if (max3(sheen_color) > 0.0) {
            if (m.tex[SLOT_SHEEN_COLOR] >= 0) {
                sheen_color *= sample_slot_footprint(m, SLOT_SHEEN_COLOR, uv0, uv1, footprint_uv).rgb;
            }
            if (m.tex[SLOT_SHEEN_ROUGHNESS] >= 0) {
                sheen_roughness *= sample_slot_footprint(m, SLOT_SHEEN_ROUGHNESS, uv0, uv1, footprint_uv).a;
            }
        }
        if (iridescence > 0.0) {
            if (m.tex[SLOT_IRIDESCENCE] >= 0) {
                iridescence *= sample_slot_footprint(m, SLOT_IRIDESCENCE, uv0, uv1, footprint_uv).r;
            }
            if (m.tex[SLOT_IRIDESCENCE_THICKNESS] >= 0) {
                float g = sample_slot_footprint(m, SLOT_IRIDESCENCE_THICKNESS, uv0, uv1, footprint_uv).g;
                iridescence_thickness = mix(m.iridescence_thickness_min, m.iridescence_thickness_max, g);
            }
        }
        if (SC_CLEARCOAT && clearcoat > 0.0) {
            if (m.tex[SLOT_CLEARCOAT] >= 0) {
                clearcoat *= sample_slot_footprint(m, SLOT_CLEARCOAT, uv0, uv1, footprint_uv).r;
            }
            if (m.tex[SLOT_CLEARCOAT_ROUGHNESS] >= 0) {
                coat_roughness *= sample_slot_footprint(m, SLOT_CLEARCOAT_ROUGHNESS, uv0, uv1, footprint_uv).g;
            }
        }
        if (anisotropy > 0.0 && m.tex[SLOT_ANISOTROPY] >= 0) {
            vec3 texel = sample_slot_footprint(m, SLOT_ANISOTROPY, uv0, uv1, footprint_uv).rgb;
            aniso_dir = texel.rg * 2.0 - 1.0;
            anisotropy *= texel.b;
        }
        if (SC_NORMAL_MAPS && dot(t_obj.xyz, t_obj.xyz) > 0.0) {
            vec3 t_world = (inst.object_to_world * vec4(t_obj.xyz, 0.0)).xyz;
            float sign_w = t_obj.w < 0.0 ? -1.0 : 1.0;
            if (SC_CLEARCOAT && clearcoat > 0.0 && m.tex[SLOT_CLEARCOAT_NORMAL] >= 0) {
                vec3 texel = sample_slot_footprint(m, SLOT_CLEARCOAT_NORMAL, uv0, uv1, footprint_uv).xyz;
                coat_n = normal_mapped(n, texel, m.clearcoat_normal_scale, t_world, sign_w);
            }
            if (m.tex[SLOT_NORMAL] >= 0) {
                vec3 texel = sample_slot_footprint(m, SLOT_NORMAL, uv0, uv1, footprint_uv).xyz;
                n = normal_mapped(n, texel, m.normal_scale, t_world, sign_w);
                mirror_density = max(mirror_density, slot_texels(m, SLOT_NORMAL, density));
            }
        }
    }
    if (anisotropy > 0.0 && dot(t_obj.xyz, t_obj.xyz) > 0.0) {
        // The direction in the tangent frame, rotated; the BSDF projects it
        // onto the shading normal's plane.
        vec3 t_w = normalize((inst.object_to_world * vec4(t_obj.xyz, 0.0)).xyz);
        vec3 b_w = cross(n, t_w) * (t_obj.w < 0.0 ? -1.0 : 1.0);
        float c = cos(m.anisotropy_rotation);
        float sr = sin(m.anisotropy_rotation);
        vec2 d = vec2(c * aniso_dir.x - sr * aniso_dir.y, sr * aniso_dir.x + c * aniso_dir.y);
        aniso_t = d.x * t_w + d.y * b_w;
    }
    // Keep the shading normal on the geometric normal's side, then face both to the ray.
    if (dot(n, ng) < 0.0) {
        ng = -ng;
    }
    if (dot(ng, ray_dir) > 0.0) {
        ng = -ng;
        n = -n;
    }
    // The coat normal on the same side; where it faces away from the viewer
    // the geometric normal stands in (as shading_normal does for n).
    if (dot(coat_n, ng) < 0.0) {
        coat_n = -coat_n;
    }
    if (dot(coat_n, -ray_dir) <= 0.0) {
        coat_n = ng;
    }
    s.ng = ng;
    s.n = n;
    s.base_color = base.rgb;
    s.metallic = clamp(metallic, 0.0, 1.0);
    float r = clamp(roughness, 0.0, 1.0);
    s.alpha = max(r * r, 1e-3);
    s.roughness = r;
    s.position_object = p_obj;
    s.mirror_texel_density = mirror_density;
    bool emits = s.front_face || (m.flags & MAT_DOUBLE_SIDED) != 0u;
    s.emission = emits ? emission : vec3(0.0);
    s.material = g.material;
    s.specular = clamp(specular, 0.0, 1.0);
    s.specular_tint = f0;
    s.f0 = min(f0 * dielectric_f0(m.ior), vec3(1.0));
    s.clearcoat = SC_CLEARCOAT ? clamp(clearcoat, 0.0, 1.0) : 0.0;
    float cr = clamp(coat_roughness, 0.0, 1.0);
    s.coat_alpha = max(cr * cr, 1e-3);
    s.coat_n = coat_n;
    s.unlit = (m.flags & MAT_UNLIT) != 0u;
    s.transmission = clamp(transmission, 0.0, 1.0);
    // ior 0 reflects everything (F = 1): no light enters, there is no medium.
    s.volume = SC_VOLUME && (m.flags & MAT_VOLUME) != 0u && m.ior > 0.0;
    s.eta = m.ior > 0.0 ? (s.front_face ? m.ior : 1.0 / m.ior) : 1.0;
    s.sigma = m.sigma;
    s.sheen_color = clamp(sheen_color, 0.0, 1.0);
    s.sheen_roughness = clamp(sheen_roughness, 0.0, 1.0);
    s.iridescence = clamp(iridescence, 0.0, 1.0);
    s.iridescence_ior = m.iridescence_ior;
    s.iridescence_thickness = max(iridescence_thickness, 0.0);
    // Without a tangent frame (or with a vanishing direction) the lobe stays
    // isotropic.
    bool has_direction = dot(aniso_t, aniso_t) > 1e-12;
    s.anisotropy = has_direction ? clamp(anisotropy, 0.0, 1.0) : 0.0;
    s.aniso_t = has_direction ? normalize(aniso_t) : vec3(0.0);
    if (s.unlit) {
        // Unlit: the base colour is what is seen, as emission; nothing reflects.
        s.emission = emits ? s.base_color : vec3(0.0);
        s.base_color = vec3(0.0);
        s.metallic = 0.0;
        s.specular = 0.0;
        s.clearcoat = 0.0;
        s.transmission = 0.0;
        s.sheen_color = vec3(0.0);
        s.iridescence = 0.0;
        s.anisotropy = 0.0;
    } else if (s.clearcoat > 0.0) {
        // The coat sits over emission too and dims it by its Fresnel reflectance.
        s.emission *= 1.0 - s.clearcoat * fresnel_schlick_scalar(CLEARCOAT_F0, dot(coat_n, -ray_dir));
    }
    return s;
}

#endif
