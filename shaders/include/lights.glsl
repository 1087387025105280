// Light sampling: punctual lights, emissive triangles (alias table by power)
// and the environment map (alias table by luminance x sin(theta)).
#ifndef LIGHTS_GLSL
#define LIGHTS_GLSL

#include "scene.glsl"

// --- environment ----------------------------------------------------------
// Lat-long convention (Mitsuba's): phi = 2pi(u - 0.5), theta = pi v,
// d = (-sin(theta) sin(phi), cos(theta), sin(theta) cos(phi)); rotated about +Y.
vec3 rotate_y(vec3 d, float a) {
    float c = cos(a);
    float s = sin(a);
    return vec3(c * d.x + s * d.z, d.y, -s * d.x + c * d.z);
}

vec3 env_direction(vec2 uv) {
    float phi = TWO_PI * (uv.x - 0.5);
    float theta = PI * uv.y;
    vec3 d = vec3(-sin(theta) * sin(phi), cos(theta), sin(theta) * cos(phi));
    return rotate_y(d, frame.env_rotation);
}

vec2 env_uv(vec3 dir) {
    vec3 d = rotate_y(dir, -frame.env_rotation);
    float u = atan(-d.x, d.z) * (1.0 / TWO_PI) + 0.5;
    float v = acos(clamp(d.y, -1.0, 1.0)) * INV_PI;
    return vec2(u, v);
}

vec3 env_radiance(vec3 dir) {
    return textureLod(env_map, env_uv(dir), 0.0).rgb * frame.env_intensity;
}

// Solid-angle pdf of sampling `dir` from the environment's alias table.
float env_pdf(vec3 dir) {
    vec2 uv = env_uv(dir);
    uint w = frame.env_width;
    uint h = frame.env_height;
    uint x = min(uint(uv.x * float(w)), w - 1u);
    uint y = min(uint(uv.y * float(h)), h - 1u);
    float sin_theta = sin(PI * uv.y);
    if (sin_theta <= 0.0) {
        return 0.0;
    }
    return env_alias[y * w + x].pdf * float(w * h) / (2.0 * PI * PI * sin_theta);
}

uint alias_pick_env(float u) {
    uint n = frame.env_width * frame.env_height;
    float x = u * float(n);
    uint i = min(uint(x), n - 1u);
    return (x - float(i)) < env_alias[i].threshold ? i : env_alias[i].alias;
}

// Returns the direction and its solid-angle pdf (0 when unusable).
vec3 sample_env(inout Rng rng, out float pdf) {
    uint idx = alias_pick_env(rng_next(rng));
    vec2 jitter = rng_next2(rng);
    uint w = frame.env_width;
    uint x = idx % w;
    uint y = idx / w;
    vec2 uv = (vec2(x, y) + jitter) / vec2(w, frame.env_height);
    float sin_theta = sin(PI * uv.y);
    pdf = sin_theta > 0.0
        ? env_alias[idx].pdf * float(w * frame.env_height) / (2.0 * PI * PI * sin_theta)
        : 0.0;
    return env_direction(uv);
}

// --- emissive triangles ----------------------------------------------------
uint alias_pick_emissive(float u) {
    uint n = frame.num_emissive;
    float x = u * float(n);
    uint i = min(uint(x), n - 1u);
    return (x - float(i)) < emissive_alias[i].threshold ? i : emissive_alias[i].alias;
}

// Emitted radiance of a triangle at barycentrics (b1, b2), front side.
vec3 emission_at(uint geometry_record, uint primitive, vec2 bary) {
    GeometryRecord g = geometries[geometry_record];
    MaterialRecord m = materials[g.material];
    vec3 e = m.emissive;
    if (SC_TEXTURES && m.tex[SLOT_EMISSIVE] >= 0) {
        vec2 uv0, uv1;
        interpolate_uvs(g, primitive, bary, uv0, uv1);
        e *= sample_slot(m, SLOT_EMISSIVE, uv0, uv1, 0.0).rgb;
    }
    return e;
}

bool material_double_sided(uint geometry_record) {
    return (materials[geometries[geometry_record].material].flags & MAT_DOUBLE_SIDED) != 0u;
}

// Solid-angle pdf that emissive-triangle sampling would pick the point that a
// BSDF ray hit at distance t with cosine cos_light on triangle `light`.
float emissive_pdf(uint light, float t, float cos_light) {
    EmissiveTriangle tri = emissive_tris[light];
    if (cos_light <= 0.0 || tri.area <= 0.0) {
        return 0.0;
    }
    return emissive_alias[light].pdf * t * t / (tri.area * cos_light);
}

#endif
