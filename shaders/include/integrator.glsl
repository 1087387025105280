// The reference path tracer: unidirectional, next-event estimation to
// punctual lights, emissive triangles and the environment, combined with BSDF
// sampling by multiple importance sampling (power heuristic), Russian roulette.
//
// The including backend defines, before including this file:
//   bool trace_closest(vec3 origin, vec3 dir, float tmax, uint seed, out HitInfo hit);
//   bool trace_visible(vec3 origin, vec3 dir, float tmax, uint seed);
#ifndef INTEGRATOR_GLSL
#define INTEGRATOR_GLSL

#include "bsdf.glsl"
#include "lights.glsl"

layout(set = 0, binding = 12, rgba32f) uniform image2D accum_image;
layout(set = 0, binding = 14, scalar) buffer RayCounter { uint ray_count; };

layout(push_constant) uniform PassConstants {
    uint sample_base;
    uint sample_count;
} pass;

// Russian roulette starts after this many bounces.
const uint RR_START = 3u;

uint rays_traced = 0u;

vec3 camera_ray_dir(uvec2 pixel, vec2 jitter) {
    vec2 ndc = (vec2(pixel) + jitter) / vec2(frame.image_size) * 2.0 - 1.0;
    return normalize(frame.cam_forward
        + ndc.x * frame.tan_half_fov_y * frame.aspect * frame.cam_right
        - ndc.y * frame.tan_half_fov_y * frame.cam_up);
}

vec3 trace_path(vec3 ray_origin, vec3 ray_dir, inout Rng rng) {
    vec3 radiance = vec3(0.0);
    vec3 throughput = vec3(1.0);
    float prev_bsdf_pdf = 0.0;
    bool from_camera = true;
    float cone_width = 0.0;

    for (uint depth = 0u;; ++depth) {
        HitInfo hit;
        rays_traced++;
        if (!trace_closest(ray_origin, ray_dir, FLT_MAX, pcg_hash(rng.state), hit)) {
            if (SC_ENV_MAP) {
                float w = from_camera ? 1.0 : power_heuristic(prev_bsdf_pdf, env_pdf(ray_dir));
                radiance += throughput * env_radiance(ray_dir) * w;
            }
            break;
        }
        cone_width += hit.t * frame.pixel_spread;
        Surface s = surface_at(hit, ray_dir, cone_width);

        if (SC_EMISSIVE_TRIANGLES && max3(s.emission) > 0.0) {
            float w = 1.0;
            if (!from_camera) {
                uint record = instances[hit.instance].geometry_base + hit.geometry;
                int first = geometries[record].light_offset;
                if (first >= 0) {
                    float pdf_light = emissive_pdf(uint(first) + hit.primitive, hit.t, abs(dot(s.ng, ray_dir)));
                    w = power_heuristic(prev_bsdf_pdf, pdf_light);
                }
            }
            radiance += throughput * s.emission * w;
        }
        if (depth >= frame.max_bounces) {
            break;
        }

        BsdfParams bp = BsdfParams(s.base_color, s.metallic, s.alpha, s.specular);
        vec3 v = -ray_dir;
        // A shading normal facing away from the viewer (normal maps, interpolation)
        // would make the BSDF vanish; fall back to the geometric normal there.
        vec3 n = dot(s.n, v) > 0.0 ? s.n : s.ng;
        vec3 p = s.position;
        vec3 origin_above = offset_ray(p, s.ng);
        vec3 origin_below = offset_ray(p, -s.ng);

        // Next-event estimation: punctual lights (delta: no MIS).
        if (SC_PUNCTUAL_LIGHTS) {
            for (uint i = 0u; i < frame.num_lights; ++i) {
                LightRecord light = lights[i];
                vec3 wi;
                float dist;
                vec3 li = light.radiance;
                if (light.kind == LIGHT_DIRECTIONAL) {
                    wi = -light.direction;
                    dist = FLT_MAX;
                } else {
                    vec3 d = light.position - p;
                    float dist2 = dot(d, d);
                    dist = sqrt(dist2);
                    wi = d / dist;
                    li /= dist2;
                    if (light.range > 0.0) {
                        float r = dist / light.range;
                        float window = clamp(1.0 - r * r * r * r, 0.0, 1.0);
                        li *= window * window;
                    }
                    if (light.kind == LIGHT_SPOT) {
                        float cd = dot(light.direction, -wi);
                        float a = clamp((cd - light.cos_outer) / max(light.cos_inner - light.cos_outer, 1e-4), 0.0, 1.0);
                        li *= a * a;
                    }
                }
                float cos_l = dot(n, wi);
                if (cos_l <= 0.0 || max3(li) <= 0.0) {
                    continue;
                }
                vec3 f = bsdf_eval(bp, n, v, wi);
                if (max3(f) <= 0.0) {
                    continue;
                }
                vec3 o = dot(wi, s.ng) > 0.0 ? origin_above : origin_below;
                rays_traced++;
                if (trace_visible(o, wi, dist < FLT_MAX ? dist * (1.0 - 1e-4) : FLT_MAX, pcg_hash(rng.state + i))) {
                    radiance += throughput * f * cos_l * li;
                }
            }
        }

        // Next-event estimation: one emissive triangle, chosen by power.
        if (SC_EMISSIVE_TRIANGLES && frame.num_emissive > 0u) {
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
            vec3 wi = d / dist;
            float cos_light = dot(nl, -wi);
            if (material_double_sided(tri.geometry)) {
                cos_light = abs(cos_light);
            }
            float cos_l = dot(n, wi);
            if (cos_light > 0.0 && cos_l > 0.0 && dist > 0.0) {
                float pdf_light = emissive_alias[li].pdf * dist2 / (tri.area * cos_light);
                vec3 f = bsdf_eval(bp, n, v, wi);
                if (pdf_light > 0.0 && max3(f) > 0.0) {
                    vec3 o = dot(wi, s.ng) > 0.0 ? origin_above : origin_below;
                    rays_traced++;
                    if (trace_visible(o, wi, dist * (1.0 - 1e-4), pcg_hash(rng.state))) {
                        vec3 le = emission_at(tri.geometry, tri.primitive, bary);
                        float w = power_heuristic(pdf_light, bsdf_pdf(bp, n, v, wi));
                        radiance += throughput * f * cos_l * le * (w / pdf_light);
                    }
                }
            }
        }

        // Next-event estimation: the environment.
        if (SC_ENV_MAP) {
            float pdf_env;
            vec3 wi = sample_env(rng, pdf_env);
            float cos_l = dot(n, wi);
            if (pdf_env > 0.0 && cos_l > 0.0) {
                vec3 f = bsdf_eval(bp, n, v, wi);
                if (max3(f) > 0.0) {
                    vec3 o = dot(wi, s.ng) > 0.0 ? origin_above : origin_below;
                    rays_traced++;
                    if (trace_visible(o, wi, FLT_MAX, pcg_hash(rng.state))) {
                        float w = power_heuristic(pdf_env, bsdf_pdf(bp, n, v, wi));
                        radiance += throughput * f * cos_l * env_radiance(wi) * (w / pdf_env);
                    }
                }
            }
        }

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
        ray_origin = dot(l, s.ng) > 0.0 ? origin_above : origin_below;
        ray_dir = l;
        prev_bsdf_pdf = pdf;
        from_camera = false;

        if (depth + 1u >= RR_START) {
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

// Adds this pass's samples of one pixel to the accumulation image.
// RGB holds the radiance sum, A the number of non-finite samples dropped.
void render_pixel(uvec2 pixel) {
    vec3 sum = vec3(0.0);
    float dropped = 0.0;
    for (uint k = 0u; k < pass.sample_count; ++k) {
        Rng rng = rng_init(pixel, frame.image_size.x, pass.sample_base + k, frame.seed);
        vec2 jitter = rng_next2(rng);
        vec3 dir = camera_ray_dir(pixel, jitter);
        vec3 l = trace_path(frame.cam_position, dir, rng);
        if (any(isnan(l)) || any(isinf(l))) {
            dropped += 1.0;
        } else {
            sum += l;
        }
    }
    vec4 prev = pass.sample_base == 0u ? vec4(0.0) : imageLoad(accum_image, ivec2(pixel));
    imageStore(accum_image, ivec2(pixel), prev + vec4(sum, dropped));
    atomicAdd(ray_count, rays_traced);
}

#endif
