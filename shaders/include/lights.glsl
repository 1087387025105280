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

// The map's radiance toward `dir`, interpolated bilinearly. Columns are
// texel-centred and periodic; rows are samples at latitudes v (H - 1), the
// first at the north pole and the last at the south pole, as Mitsuba 3's
// `envmap` places them (the reference we check against: with texel-centred
// rows the directly seen map differed from it by 0.68 % per pixel, 0.07 %
// with this). Importance sampling keeps its piecewise-constant texels: the
// lookup's convention does not change which directions it proposes.
vec3 env_radiance(vec3 dir) {
    vec2 uv = env_uv(dir);
    float h = float(frame.env_height);
    uv.y = (uv.y * max(h - 1.0, 0.0) + 0.5) / max(h, 1.0);
    return textureLod(env_map, uv, 0.0).rgb * frame.env_intensity;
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

// A bin of an n-bin alias table from one 32-bit word: the bin from the high
// word of word·n, the keep-or-alias choice from its low word. (A float's 24
// bits left a 2M-texel map 3 bits for that choice: thresholds rounded to
// eighths, a sampling distribution off its stored pdf, the default sky's sun
// 7 % dark.)
void alias_bin(uint word, uint n, out uint bin, out float choice) {
    uint hi, lo;
    umulExtended(word, n, hi, lo);
    bin = min(hi, n - 1u);
    choice = unit_float(lo);
}

uint alias_pick_env(uint word) {
    uint i;
    float choice;
    alias_bin(word, frame.env_width * frame.env_height, i, choice);
    return choice < env_alias[i].threshold ? i : env_alias[i].alias;
}

// Returns the direction and its solid-angle pdf (0 when unusable).
vec3 sample_env(inout Rng rng, out float pdf) {
    uint idx = alias_pick_env(rng_next_u32(rng));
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
uint alias_pick_emissive(uint word) {
    uint i;
    float choice;
    alias_bin(word, frame.num_emissive, i, choice);
    return choice < emissive_alias[i].threshold ? i : emissive_alias[i].alias;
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

// --- light samples as seen from a shading point ---------------------------
// One light sample as seen from a shading point.
struct LightSample {
    vec3 wi;
    float dist;  // shadow-ray length
    vec3 li;     // incident radiance (delta lights: irradiance-like intensity / d^2)
    float pdf;   // solid-angle pdf (ignored for delta lights)
    bool delta;
    bool valid;
};

LightSample sample_punctual(uint i, vec3 p) {
    LightSample ls;
    LightRecord light = lights[i];
    ls.li = light.radiance;
    ls.delta = true;
    ls.pdf = 1.0;
    if (light.kind == LIGHT_DIRECTIONAL) {
        ls.wi = -light.direction;
        ls.dist = FLT_MAX;
    } else {
        vec3 d = light.position - p;
        float dist2 = dot(d, d);
        float dist = sqrt(dist2);
        ls.wi = d / dist;
        ls.dist = dist * (1.0 - 1e-4);
        ls.li /= dist2;
        if (light.range > 0.0) {
            float r = dist / light.range;
            float window = clamp(1.0 - r * r * r * r, 0.0, 1.0);
            ls.li *= window * window;
        }
        if (light.kind == LIGHT_SPOT) {
            float cd = dot(light.direction, -ls.wi);
            float a = clamp((cd - light.cos_outer) / max(light.cos_inner - light.cos_outer, 1e-4), 0.0, 1.0);
            ls.li *= a * a;
        }
    }
    ls.valid = max3(ls.li) > 0.0;
    return ls;
}

LightSample sample_emissive(vec3 p, inout Rng rng) {
    LightSample ls;
    ls.delta = false;
    ls.valid = false;
    uint li = alias_pick_emissive(rng_next_u32(rng));
    vec2 u = rng_next2(rng);
    EmissiveTriangle tri = emissive_tris[li];
    float su = sqrt(u.x);
    vec2 bary = vec2(u.y * su, 1.0 - su); // weights of p1 and p2
    vec3 q = tri.p0 + bary.x * tri.e1 + bary.y * tri.e2;
    vec3 nl = tri.normal;
    vec3 d = q - p;
    float dist2 = dot(d, d);
    float dist = sqrt(dist2);
    if (!(dist > 0.0)) {
        return ls;
    }
    ls.wi = d / dist;
    ls.dist = dist * (1.0 - 1e-4);
    float cos_light = dot(nl, -ls.wi);
    if (material_double_sided(tri.geometry)) {
        cos_light = abs(cos_light);
    }
    if (cos_light <= 0.0 || tri.area <= 0.0) {
        return ls;
    }
    ls.pdf = emissive_alias[li].pdf * dist2 / (tri.area * cos_light);
    ls.li = emission_at(tri.geometry, tri.primitive, bary);
    ls.valid = ls.pdf > 0.0;
    return ls;
}

LightSample sample_environment(inout Rng rng) {
    LightSample ls;
    ls.delta = false;
    ls.wi = sample_env(rng, ls.pdf);
    ls.dist = FLT_MAX;
    ls.li = env_radiance(ls.wi);
    ls.valid = ls.pdf > 0.0;
    return ls;
}

#endif
