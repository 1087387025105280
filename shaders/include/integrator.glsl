// The path tracer: unidirectional, next-event estimation to punctual lights,
// emissive triangles and the environment, combined with BSDF sampling by
// multiple importance sampling (power heuristic), Russian roulette.
// Used as is by the reference renderer and, from the primary hit's secondary
// rays on, by the real-time signals (realtime.glsl).
//
// The including backend defines, before including this file:
//   bool trace_closest(vec3 origin, vec3 dir, float tmax, uint seed, out HitInfo hit);
//   bool trace_visible(vec3 origin, vec3 dir, float tmax, uint seed);
#ifndef INTEGRATOR_GLSL
#define INTEGRATOR_GLSL

#include "bsdf.glsl"
#include "lights.glsl"

// ray_count: rays traced; sanitized_count: real-time texels whose radiance was
// NaN/Inf and written as 0 (reported, so a hidden NaN is still seen).
layout(set = 0, binding = 14, scalar) buffer RayCounter { uint ray_count; uint sanitized_count; };

layout(push_constant) uniform PassConstants {
    uint sample_base;
    uint sample_count;
} pass;


uint rays_traced = 0u;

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
    uint li = alias_pick_emissive(rng_next(rng));
    vec2 u = rng_next2(rng);
    EmissiveTriangle tri = emissive_tris[li];
    float su = sqrt(u.x);
    vec2 bary = vec2(u.y * su, 1.0 - su); // weights of p1 and p2
    vec3 q = (1.0 - bary.x - bary.y) * tri.p0 + bary.x * tri.p1 + bary.y * tri.p2;
    vec3 nl = normalize(cross(tri.p1 - tri.p0, tri.p2 - tri.p0)) * (tri.pad0 != 0u ? -1.0 : 1.0);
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

// Adds one light sample's contribution, f cos Li w / pdf. With `split`, the
// diffuse and specular lobes are separate estimators (each weighted against
// its own lobe's sampling pdf); otherwise both go to `diffuse`, weighted
// against the full BSDF-sampling pdf.
void add_light_sample(LightSample ls, Surface s, BsdfParams bp, vec3 n, vec3 v, bool split, uint seed,
                      inout vec3 diffuse, inout vec3 specular) {
    if (!ls.valid) {
        return;
    }
    float cos_l = dot(n, ls.wi);
    if (cos_l <= 0.0) {
        return;
    }
    vec3 fd, fs;
    bsdf_eval_split(bp, n, v, ls.wi, fd, fs);
    if (max3(fd + fs) <= 0.0) {
        return;
    }
    vec3 o = offset_ray(s.position, dot(ls.wi, s.ng) > 0.0 ? s.ng : -s.ng, frame.ray_offset_scale);
    rays_traced++;
    if (!trace_visible(o, ls.wi, ls.dist, seed)) {
        return;
    }
    vec3 e = cos_l * ls.li;
    if (ls.delta) {
        diffuse += fd * e;
        specular += fs * e;
    } else if (split) {
        diffuse += fd * e * (power_heuristic(ls.pdf, pdf_diffuse_lobe(n, ls.wi)) / ls.pdf);
        specular += fs * e * (power_heuristic(ls.pdf, pdf_specular_lobe(bp, n, v, ls.wi)) / ls.pdf);
    } else {
        diffuse += (fd + fs) * e * (power_heuristic(ls.pdf, bsdf_pdf(bp, n, v, ls.wi)) / ls.pdf);
    }
}

// Next-event estimation at a surface: all punctual lights (when asked), one
// emissive triangle, one environment direction.
void next_event(Surface s, BsdfParams bp, vec3 n, vec3 v, bool punctual, bool split, inout Rng rng,
                inout vec3 diffuse, inout vec3 specular) {
    if (SC_PUNCTUAL_LIGHTS && punctual) {
        for (uint i = 0u; i < frame.num_lights; ++i) {
            add_light_sample(sample_punctual(i, s.position), s, bp, n, v, split, pcg_hash(rng.state + i), diffuse, specular);
        }
    }
    if (SC_EMISSIVE_TRIANGLES && frame.num_emissive > 0u) {
        LightSample ls = sample_emissive(s.position, rng);
        add_light_sample(ls, s, bp, n, v, split, pcg_hash(rng.state), diffuse, specular);
    }
    if (SC_ENV_MAP && (frame.flags & FLAG_NO_ENV_LIGHT_SAMPLING) == 0u) {
        LightSample ls = sample_environment(rng);
        add_light_sample(ls, s, bp, n, v, split, pcg_hash(rng.state), diffuse, specular);
    }
}

BsdfParams bsdf_params(Surface s) {
    return BsdfParams(s.base_color, s.metallic, s.alpha, s.specular);
}

// A shading normal facing away from the viewer (normal maps, interpolation)
// would make the BSDF vanish; fall back to the geometric normal there.
vec3 shading_normal(Surface s, vec3 v) {
    return dot(s.n, v) > 0.0 ? s.n : s.ng;
}

// MIS weight of emission found by a BSDF-sampled ray that hit `hit`.
float emission_mis_weight(HitInfo hit, Surface s, vec3 ray_dir, float bsdf_pdf_prev) {
    uint record = instances[hit.instance].geometry_base + hit.geometry;
    int first = geometries[record].light_offset;
    if (first < 0) {
        return 1.0;
    }
    float pdf_light = emissive_pdf(uint(first) + hit.primitive, hit.t, abs(dot(s.ng, ray_dir)));
    return power_heuristic(bsdf_pdf_prev, pdf_light);
}

// Radiance arriving along a ray, by path tracing. `prev_pdf` is the pdf with
// which the ray's direction was sampled (0 with `from_camera`, which counts
// emitters and the sky fully). `depth` is the bounce index of the ray's
// origin vertex. `first_hit_t` receives the first segment's length (0 when nothing was hit).
vec3 trace_path(vec3 ray_origin, vec3 ray_dir, float prev_pdf, bool from_camera, uint depth, float cone_width,
                inout Rng rng, out float first_hit_t) {
    vec3 radiance = vec3(0.0);
    vec3 throughput = vec3(1.0);
    first_hit_t = 0.0;

    for (;; ++depth) {
        HitInfo hit;
        rays_traced++;
        if (!trace_closest(ray_origin, ray_dir, FLT_MAX, pcg_hash(rng.state), hit)) {
            if (SC_ENV_MAP) {
                float w = (from_camera || (frame.flags & FLAG_NO_ENV_LIGHT_SAMPLING) != 0u) ? 1.0 : power_heuristic(prev_pdf, env_pdf(ray_dir));
                radiance += throughput * env_radiance(ray_dir) * w;
            }
            break;
        }
        if (first_hit_t == 0.0) {
            first_hit_t = hit.t;
        }
        cone_width += hit.t * frame.pixel_spread;
        Surface s = surface_at(hit, ray_dir, cone_width);

        if (SC_EMISSIVE_TRIANGLES && max3(s.emission) > 0.0) {
            float w = from_camera ? 1.0 : emission_mis_weight(hit, s, ray_dir, prev_pdf);
            radiance += throughput * s.emission * w;
        }
        if (depth >= frame.max_bounces) {
            break;
        }

        BsdfParams bp = bsdf_params(s);
        vec3 v = -ray_dir;
        vec3 n = shading_normal(s, v);
        vec3 direct = vec3(0.0);
        vec3 unused = vec3(0.0);
        next_event(s, bp, n, v, true, false, rng, direct, unused);
        radiance += throughput * direct;

        // Continue the path by sampling the BSDF.
        float u_lobe = rng_next(rng);
        vec2 u = rng_next2(rng);
        vec3 l;
        if (!bsdf_sample(bp, n, v, u_lobe, u, l)) {
            break;
        }
        float pdf = bsdf_pdf(bp, n, v, l);
        if (!(pdf > 0.0)) {
            break;
        }
        throughput *= bsdf_eval(bp, n, v, l) * (dot(n, l) / pdf);
        ray_origin = offset_ray(s.position, dot(l, s.ng) > 0.0 ? s.ng : -s.ng, frame.ray_offset_scale);
        ray_dir = l;
        prev_pdf = pdf;
        from_camera = false;

        if (depth + 1u >= frame.rr_start) {
            float q = clamp(max3(throughput), 0.05, 0.95);
            if (rng_next(rng) >= q) {
                break;
            }
            throughput /= q;
        }
        if (max3(throughput) <= 0.0) {
            break;
        }
    }
    return radiance;
}

#endif
