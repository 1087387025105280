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

#define SLOT_BASE 0
#define SLOT_MR 1
#define SLOT_NORMAL 2
#define SLOT_EMISSIVE 3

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
    int tex[4];      // texture index per slot, -1 = none
    uint texcoord[4]; // texcoord set per slot
    float xform[24]; // row-major 2x3 per slot
    vec3 dielectric_f0; // ((ior - 1)/(ior + 1))^2 * specularColorFactor, <= 1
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

struct EmissiveTriangle {
    vec3 p0;
    uint instance;
    vec3 p1;
    uint geometry; // index into geometries[]
    vec3 p2;
    uint primitive;
    float area;
    uint pad0;
    uint pad1;
    uint pad2;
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
    vec3 f0;        // dielectric normal-incidence reflectance (ior, specular colour)
    float roughness; // linear (perceptual) roughness
    vec3 position_object; // for motion vectors of animated instances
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
    float cos_view = max(abs(dot(ng, ray_dir)), 0.05);
    float footprint = cone_width / cos_view;
    float density = world_area > 0.0 ? sqrt(uv_area / world_area) : 0.0;

    s.front_face = dot(ng, ray_dir) < 0.0;
    vec4 base = m.base_color;
    float metallic = m.metallic;
    float roughness = m.roughness;
    vec3 emission = m.emissive;
    if (SC_TEXTURES) {
        if (m.tex[SLOT_BASE] >= 0) {
            ivec2 ts = textureSize(textures[nonuniformEXT(m.tex[SLOT_BASE])], 0);
            float lod = log2(max(footprint * density * sqrt(float(ts.x * ts.y)), 1e-8));
            base *= sample_slot(m, SLOT_BASE, uv0, uv1, lod);
        }
        if (m.tex[SLOT_MR] >= 0) {
            ivec2 ts = textureSize(textures[nonuniformEXT(m.tex[SLOT_MR])], 0);
            float lod = log2(max(footprint * density * sqrt(float(ts.x * ts.y)), 1e-8));
            vec4 mr = sample_slot(m, SLOT_MR, uv0, uv1, lod);
            roughness *= mr.g;
            metallic *= mr.b;
        }
        if (m.tex[SLOT_EMISSIVE] >= 0) {
            ivec2 ts = textureSize(textures[nonuniformEXT(m.tex[SLOT_EMISSIVE])], 0);
            float lod = log2(max(footprint * density * sqrt(float(ts.x * ts.y)), 1e-8));
            emission *= sample_slot(m, SLOT_EMISSIVE, uv0, uv1, lod).rgb;
        }
        vec4 t_obj = w.x * v0.tangent + w.y * v1.tangent + w.z * v2.tangent;
        if (SC_NORMAL_MAPS && m.tex[SLOT_NORMAL] >= 0 && dot(t_obj.xyz, t_obj.xyz) > 0.0) {
            ivec2 ts = textureSize(textures[nonuniformEXT(m.tex[SLOT_NORMAL])], 0);
            float lod = log2(max(footprint * density * sqrt(float(ts.x * ts.y)), 1e-8));
            vec3 tn = sample_slot(m, SLOT_NORMAL, uv0, uv1, lod).xyz * 2.0 - 1.0;
            tn.xy *= m.normal_scale;
            vec3 t = (inst.object_to_world * vec4(t_obj.xyz, 0.0)).xyz;
            t = normalize(t - n * dot(n, t));
            float sign_w = t_obj.w < 0.0 ? -1.0 : 1.0;
            vec3 b = cross(n, t) * sign_w;
            vec3 mapped = tn.x * t + tn.y * b + tn.z * n;
            if (dot(mapped, mapped) > 1e-12) {
                n = normalize(mapped);
            }
        }
    }
    // Keep the shading normal on the geometric normal's side, then face both to the ray.
    if (dot(n, ng) < 0.0) {
        ng = -ng;
    }
    if (dot(ng, ray_dir) > 0.0) {
        ng = -ng;
        n = -n;
    }
    s.ng = ng;
    s.n = n;
    s.base_color = base.rgb;
    s.metallic = clamp(metallic, 0.0, 1.0);
    float r = clamp(roughness, 0.0, 1.0);
    s.alpha = max(r * r, 1e-3);
    s.roughness = r;
    s.position_object = p_obj;
    bool emits = s.front_face || (m.flags & MAT_DOUBLE_SIDED) != 0u;
    s.emission = emits ? emission : vec3(0.0);
    s.material = g.material;
    s.specular = m.specular;
    s.f0 = m.dielectric_f0;
    return s;
}

#endif
