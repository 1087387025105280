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
// profile: with SC_PROFILE, the PROFILE_* counts below (src/render/reference.rs: PathProfile).
#define PROFILE_CLOSEST_RAYS 0
#define PROFILE_SHADOW_RAYS 1
#define PROFILE_SHADOW_BLOCKED 2
#define PROFILE_SURFACES 3
#define PROFILE_END_MISS 4
#define PROFILE_END_MAX_BOUNCES 5
#define PROFILE_END_UNLIT 6
#define PROFILE_END_BSDF 7
#define PROFILE_END_RR 8
#define PROFILE_END_ZERO_THROUGHPUT 9
// The surface was hit from behind (a single-sided material's back: black).
#define PROFILE_END_BACK_FACE 10
// Closest-hit segments per path: 1..7, then 8 or more.
#define PROFILE_SEGMENTS 11
#define PROFILE_SEGMENT_BINS 8
#define PROFILE_COUNTERS 19
layout(set = 0, binding = 14, scalar) buffer RayCounter {
    uint ray_count;
    uint sanitized_count;
    uint profile[PROFILE_COUNTERS];
};

layout(push_constant) uniform PassConstants {
    uint sample_base;
    uint sample_count;
} pass;


uint rays_traced = 0u;
// This invocation's profile counts, added to `profile` once per pixel.
uint profile_local[PROFILE_COUNTERS] = uint[](0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u);

void profile_count(uint counter) {
    if (SC_PROFILE) {
        profile_local[counter]++;
    }
}

void profile_flush() {
    if (SC_PROFILE) {
        for (uint i = 0u; i < PROFILE_COUNTERS; ++i) {
            if (profile_local[i] > 0u) {
                atomicAdd(profile[i], profile_local[i]);
            }
        }
    }
}

// Where next-event estimation puts its estimates. With `split`, the diffuse and
// specular lobes are separate estimators (each weighted against its own lobe's
// sampling pdf); otherwise everything goes to `diffuse`, weighted against the
// full BSDF-sampling pdf. Delta (punctual) lights go to the `delta_*` pair,
// split by lobe whatever `split` says: nothing samples them but NEE.
struct NeeEstimate {
    vec3 diffuse;
    vec3 specular;
    vec3 delta_diffuse;
    vec3 delta_specular;
};

NeeEstimate nee_zero() {
    return NeeEstimate(vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0));
}

BsdfParams bsdf_params(Surface s) {
    return BsdfParams(s.base_color, s.metallic, s.alpha, s.specular, s.f0, s.clearcoat, s.coat_alpha, s.coat_n,
                      s.transmission, s.volume, s.eta, s.sheen_color, s.sheen_roughness, s.iridescence,
                      s.iridescence_ior, s.iridescence_thickness, s.anisotropy, s.aniso_t);
}

// A shading normal facing away from the viewer (normal maps, interpolation)
// would make the BSDF vanish; fall back to the geometric normal there.
vec3 shading_normal(Surface s, vec3 v) {
    return dot(s.n, v) > 0.0 ? s.n : s.ng;
}

// --- nested media ------------------------------------------------------------
// The KHR_materials_volume media a path is inside, innermost last: a stack of
// material indices, MEDIA_DEPTH deep (a path entering a fifth nested medium
// forgets the outermost). The rule is the innermost volume's (Schmidt and
// Budge 2002, with the most recently entered medium taking priority): the ray
// travels in the top medium and is absorbed by it; a volume's front face is
// entered from the top medium, eta = ior(entered) / ior(top); its back face,
// when it is the top, leaves into the medium below, eta = ior(below) / ior(it);
// a back face of a medium below the top is a false intersection (the surface
// of an outer or overlapping volume inside the one the ray is in: it is
// skipped and its medium dropped). A back face of a medium the path never
// entered (a camera inside a volume) leaves it into the top medium.
#define MEDIA_DEPTH 4u
#define NO_MEDIUM 0xffffffffu

struct Media {
    uint m[MEDIA_DEPTH];
    uint count;
};

Media media_none() {
    Media st;
    for (uint i = 0u; i < MEDIA_DEPTH; ++i) {
        st.m[i] = NO_MEDIUM;
    }
    st.count = 0u;
    return st;
}

uint media_top(Media st) {
    return st.count > 0u ? st.m[st.count - 1u] : NO_MEDIUM;
}

float medium_ior(uint medium) {
    return medium == NO_MEDIUM ? 1.0 : materials[medium].ior;
}

void media_remove(inout Media st, uint at) {
    for (uint i = at; i + 1u < st.count; ++i) {
        st.m[i] = st.m[i + 1u];
    }
    st.count--;
    st.m[st.count] = NO_MEDIUM;
}

void media_push(inout Media st, uint medium) {
    if (st.count == MEDIA_DEPTH) {
        media_remove(st, 0u);
    }
    st.m[st.count] = medium;
    st.count++;
}

// A volume surface as the media see it.
struct Crossing {
    bool false_hit; // skip the surface: it is inside a medium of higher priority
    float eta;      // IOR beyond the surface over the IOR on the ray's side
    Media beyond;   // the media of a ray that crosses the surface
};

Crossing crossing_at(Surface s, Media st) {
    Crossing c;
    c.false_hit = false;
    c.beyond = st;
    float ior = materials[s.material].ior;
    if (s.front_face) {
        c.eta = ior / medium_ior(media_top(st));
        media_push(c.beyond, s.material);
        return c;
    }
    int found = -1;
    for (uint i = 0u; i < st.count; ++i) {
        if (st.m[i] == s.material) {
            found = int(i);
        }
    }
    if (found < 0) {
        c.eta = medium_ior(media_top(st)) / ior;
        return c;
    }
    media_remove(c.beyond, uint(found));
    c.false_hit = uint(found) + 1u != st.count;
    c.eta = medium_ior(media_top(c.beyond)) / ior;
    return c;
}

// Applies the media's relative IOR to a volume surface (surface_at takes air
// on the outside): eta, and the dielectric F0 of that interface.
void set_relative_ior(inout Surface s, float eta) {
    s.eta = eta;
    s.f0 = min(s.specular_tint * dielectric_f0(eta), vec3(1.0));
}

// The crossing of any surface s the ray met in media `st`: a volume's (see
// crossing_at), with its relative IOR applied to s unless it is a false
// intersection; for any other surface, one that keeps the media.
Crossing media_crossing(inout Surface s, Media st) {
    if (!(SC_VOLUME && s.volume)) {
        Crossing c;
        c.false_hit = false;
        c.eta = s.eta;
        c.beyond = st;
        return c;
    }
    Crossing c = crossing_at(s, st);
    if (!c.false_hit) {
        set_relative_ior(s, c.eta);
    }
    return c;
}

// The media after a ray leaves surface s along l: crossing a volume's surface
// (l beyond it) takes the crossing's media, reflecting keeps them.
Media media_after(Surface s, Crossing c, vec3 l, Media st) {
    return (s.volume && dot(l, s.ng) < 0.0) ? c.beyond : st;
}

// The origin of a ray leaving surface s along dir: off the surface on dir's
// side of the geometric normal, first by the hit point's own error bound
// (projected on the normal, as pbrt-v4 offsets), then by offset_ray's
// few ulps of the position.
vec3 ray_origin_from(Surface s, vec3 dir) {
    vec3 n = dot(dir, s.ng) > 0.0 ? s.ng : -s.ng;
    float d = s.position_error * (abs(n.x) + abs(n.y) + abs(n.z));
    return offset_ray(s.position + d * n, n, frame.ray_offset_scale);
}

// Straight-on events (false intersections, index-matched interfaces, smooth
// thin walls) one path (or one shadow ray) may take.
#define MAX_PASSES 64u

// What a shadow ray from `origin` lets through to distance `dist`: every
// surface stops it but those a path goes straight through, false
// intersections (free), index-matched interfaces and smooth thin walls (their
// straight-on transmittance, (1 - F) times the base colour for a thin wall);
// the media absorb along the way. With neither volumes nor transmission in
// the scene it is a plain visibility ray.
vec3 shadow_transmittance(vec3 origin, vec3 dir, float dist, Media media, uint seed) {
    if (!SC_VOLUME && !SC_TRANSMISSION) {
        return trace_visible(origin, dir, dist, seed) ? vec3(1.0) : vec3(0.0);
    }
    vec3 t = vec3(1.0);
    for (uint i = 0u; i < MAX_PASSES; ++i) {
        HitInfo hit;
        if (!trace_closest(origin, dir, dist, seed, hit)) {
            if (SC_VOLUME && media_top(media) != NO_MEDIUM && dist < FLT_MAX) {
                t *= exp(-materials[media_top(media)].sigma * dist);
            }
            return t;
        }
        if (i > 0u) {
            rays_traced++;
        }
        if (SC_VOLUME && media_top(media) != NO_MEDIUM) {
            t *= exp(-materials[media_top(media)].sigma * hit.t);
        }
        Surface s = surface_at(hit, dir, 0.0);
        Crossing c = media_crossing(s, media);
        if (!c.false_hit) {
            BsdfParams bp = bsdf_params(s);
            t *= straight_transmittance(bp, shading_normal(s, -dir), -dir);
            if (max3(t) <= 0.0) {
                return vec3(0.0);
            }
        }
        media = c.beyond;
        vec3 next = ray_origin_from(s, dir);
        dist -= dot(next - origin, dir);
        origin = next;
        if (!(dist > 0.0)) {
            return t;
        }
    }
    return vec3(0.0);
}

// Perfect mirrors (metals of roughness at most ~0.045) are delta reflectors:
// through them a delta light is as invisible as it is to a camera ray (its
// image is a point of zero area), so they take no punctual NEE. Real-time
// mode's primary surface replacement sees them that way too; with NEE the
// clamped roughness (alpha 1e-3) would paint a glint that is only an artefact
// of the clamp.
bool is_perfect_mirror(Surface s) {
    return s.metallic >= 0.99 && s.alpha <= DELTA_ALPHA && s.clearcoat <= 0.0 && s.anisotropy <= 0.0;
}

// Adds one light sample's contribution, f cos Li w / pdf.
// `media` are the media on the viewer's side of s, `crossing` the surface's
// crossing (see Media): a light beyond the surface is reached through its media.
void add_light_sample(LightSample ls, Surface s, BsdfParams bp, vec3 n, vec3 v, bool split, uint seed,
                      Media media, Crossing crossing, inout NeeEstimate est) {
    if (!ls.valid || (ls.delta && is_perfect_mirror(s))) {
        return;
    }
    // Lights beyond the surface only through a transmission lobe.
    float cos_l = dot(n, ls.wi);
    if (cos_l < 0.0 && SC_TRANSMISSION && bp.transmission > 0.0) {
        cos_l = -cos_l;
    } else if (cos_l <= 0.0) {
        return;
    }
    vec3 fd, fs;
    bsdf_eval_split(bp, n, v, ls.wi, fd, fs);
    if (max3(fd + fs) <= 0.0) {
        return;
    }
    vec3 o = ray_origin_from(s, ls.wi);
    rays_traced++;
    profile_count(PROFILE_SHADOW_RAYS);
    vec3 through = shadow_transmittance(o, ls.wi, ls.dist, media_after(s, crossing, ls.wi, media), seed);
    if (max3(through) <= 0.0) {
        profile_count(PROFILE_SHADOW_BLOCKED);
        return;
    }
    vec3 e = cos_l * ls.li * through;
    if (ls.delta) {
        est.delta_diffuse += fd * e;
        est.delta_specular += fs * e;
    } else if (split) {
        est.diffuse += fd * e * (power_heuristic(ls.pdf, pdf_diffuse_lobe(n, ls.wi)) / ls.pdf);
        est.specular += fs * e * (power_heuristic(ls.pdf, pdf_specular_lobe(bp, n, v, ls.wi)) / ls.pdf);
    } else {
        est.diffuse += (fd + fs) * e * (power_heuristic(ls.pdf, bsdf_pdf(bp, n, v, ls.wi)) / ls.pdf);
    }
}

// Next-event estimation at a surface: every punctual light (when `punctual`),
// one emissive triangle, one environment direction. The sources take turns in
// one loop with a run-time trip count, so that the compiled shader holds a
// single shadow-ray traversal (lavapipe inlines a whole BVH traversal at each
// trace call site).
void next_event(Surface s, BsdfParams bp, vec3 n, vec3 v, bool punctual, bool split, Media media, Crossing crossing,
                inout Rng rng, inout NeeEstimate est) {
    uint n_punctual = (SC_PUNCTUAL_LIGHTS && punctual) ? frame.num_lights : 0u;
    bool emissive = SC_EMISSIVE_TRIANGLES && frame.num_emissive > 0u;
    bool environment = SC_ENV_MAP && (frame.flags & FLAG_NO_ENV_LIGHT_SAMPLING) == 0u;
    uint n_sources = n_punctual + uint(emissive) + uint(environment);
    for (uint i = 0u; i < n_sources; ++i) {
        LightSample ls;
        uint seed;
        if (i < n_punctual) {
            ls = sample_punctual(i, s.position);
            seed = pcg_hash(rng.state + i);
        } else if (emissive && i == n_punctual) {
            ls = sample_emissive(s.position, rng);
            seed = pcg_hash(rng.state);
        } else {
            ls = sample_environment(rng);
            seed = pcg_hash(rng.state);
        }
        add_light_sample(ls, s, bp, n, v, split, seed, media, crossing, est);
    }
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
// `media` are the KHR_materials_volume media the ray starts in (see Media);
// the innermost absorbs along each segment inside it.
// Surfaces the path goes straight through (false intersections, index-matched
// interfaces, smooth thin walls) are not bounces, and leave the ray's pdf as it was: shadow rays
// go through them as well (shadow_transmittance), so MIS weighs what lies
// beyond as it would without them.
vec3 trace_path(vec3 ray_origin, vec3 ray_dir, float prev_pdf, bool from_camera, uint depth, float cone_width,
                Media media, inout Rng rng, out float first_hit_t) {
    vec3 radiance = vec3(0.0);
    vec3 throughput = vec3(1.0);
    first_hit_t = 0.0;
    uint segments = 0u;
    // Straight-on events so far: bounded, so that coincident surfaces cannot
    // hold a path forever.
    uint passes = 0u;
    uint end = PROFILE_END_ZERO_THROUGHPUT;

    for (;; ++depth) {
        HitInfo hit;
        rays_traced++;
        segments++;
        profile_count(PROFILE_CLOSEST_RAYS);
        if (!trace_closest(ray_origin, ray_dir, FLT_MAX, pcg_hash(rng.state), hit)) {
            if (SC_ENV_MAP) {
                float w = (from_camera || (frame.flags & FLAG_NO_ENV_LIGHT_SAMPLING) != 0u) ? 1.0 : power_heuristic(prev_pdf, env_pdf(ray_dir));
                radiance += throughput * env_radiance(ray_dir) * w;
            }
            end = PROFILE_END_MISS;
            break;
        }
        if (first_hit_t == 0.0) {
            first_hit_t = hit.t;
        }
        if (SC_VOLUME && media_top(media) != NO_MEDIUM) {
            throughput *= exp(-materials[media_top(media)].sigma * hit.t);
        }
        cone_width += hit.t * frame.pixel_spread;
        Surface s = surface_at(hit, ray_dir, cone_width);
        profile_count(PROFILE_SURFACES);
        Crossing crossing = media_crossing(s, media);
        if (crossing.false_hit && passes < MAX_PASSES) {
            passes++;
            media = crossing.beyond;
            ray_origin = ray_origin_from(s, ray_dir);
            depth--; // not a bounce
            continue;
        }

        if (SC_EMISSIVE_TRIANGLES && max3(s.emission) > 0.0) {
            float w = from_camera ? 1.0 : emission_mis_weight(hit, s, ray_dir, prev_pdf);
            radiance += throughput * s.emission * w;
        }
        BsdfParams bp = bsdf_params(s);
        vec3 v = -ray_dir;
        vec3 n = shading_normal(s, v);
        // An index-matched interface or a smooth thin wall passes light
        // straight on (a delta lobe), chosen in proportion to its weight
        // against the other lobes' albedo.
        vec3 straight = straight_transmittance(bp, n, v);
        if (max3(straight) > 0.0 && passes < MAX_PASSES) {
            float q = straight_probability(bp, n, v, straight, true);
            // (No random number when there is no choice: the path then draws
            // the same numbers as without the surface.)
            if (q >= 1.0 || rng_next(rng) < q) {
                passes++;
                throughput *= straight / q;
                media = crossing.beyond;
                ray_origin = ray_origin_from(s, ray_dir);
                depth--; // not a bounce
                continue;
            }
            throughput /= 1.0 - q;
        }
        if (depth >= frame.max_bounces || s.unlit) {
            end = s.unlit ? PROFILE_END_UNLIT : PROFILE_END_MAX_BOUNCES;
            break;
        }
        NeeEstimate nee = nee_zero();
        next_event(s, bp, n, v, true, false, media, crossing, rng, nee);
        radiance += throughput * (nee.diffuse + nee.delta_diffuse + nee.delta_specular);

        // Continue the path by sampling the BSDF.
        float u_lobe = rng_next(rng);
        vec2 u = rng_next2(rng);
        vec3 l;
        if (!bsdf_sample(bp, n, v, u_lobe, u, l)) {
            // bsdf_sample refuses a surface seen from behind outright.
            end = dot(v, n) <= 0.0 ? PROFILE_END_BACK_FACE : PROFILE_END_BSDF;
            break;
        }
        float pdf = bsdf_pdf(bp, n, v, l);
        if (!(pdf > 0.0)) {
            end = PROFILE_END_BSDF;
            break;
        }
        throughput *= bsdf_eval(bp, n, v, l) * (abs(dot(n, l)) / pdf);
        if (SC_VOLUME) {
            media = media_after(s, crossing, l, media);
        }
        ray_origin = ray_origin_from(s, l);
        ray_dir = l;
        prev_pdf = pdf;
        from_camera = false;

        if (depth + 1u >= frame.rr_start) {
            float q = clamp(max3(throughput), 0.05, 0.95);
            if (rng_next(rng) >= q) {
                end = PROFILE_END_RR;
                break;
            }
            throughput /= q;
        }
        if (max3(throughput) <= 0.0) {
            end = PROFILE_END_ZERO_THROUGHPUT;
            break;
        }
    }
    profile_count(end);
    profile_count(PROFILE_SEGMENTS + min(segments, uint(PROFILE_SEGMENT_BINS)) - 1u);
    return radiance;
}

#endif
