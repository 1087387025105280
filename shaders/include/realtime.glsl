// Real-time mode: one frame of NRD's input signals per pixel.
//   primary ray (jittered) → primary surface replacement through perfect mirrors
//   → G-buffer (normal+roughness, view Z, motion, base colour + metalness, layer factors)
//   → direct image: punctual lights at the primary hit, emission, seen sky (not denoised)
//   → diffuse and specular signals: lobe-split NEE + one secondary path per lobe,
//     demodulated, with the first secondary segment's hit distance.
#ifndef REALTIME_GLSL
#define REALTIME_GLSL

#include "integrator.glsl"
#include "nrd_encoding.glsl"

layout(set = 0, binding = 15, rgba16f) uniform writeonly image2D out_diff_radiance_hitdist;
layout(set = 0, binding = 16, rgba16f) uniform writeonly image2D out_spec_radiance_hitdist;
layout(set = 0, binding = 17, rgb10_a2) uniform writeonly image2D out_normal_roughness;
layout(set = 0, binding = 18, r32f) uniform writeonly image2D out_viewz;
layout(set = 0, binding = 19, rgba16f) uniform writeonly image2D out_mv;
layout(set = 0, binding = 20, rgba16f) uniform writeonly image2D out_direct;
layout(set = 0, binding = 21, rgba8) uniform writeonly image2D out_basecolor_metalness;
layout(set = 0, binding = 22, rgba8) uniform writeonly image2D out_layer_factors;

#define MATERIAL_ID_DEFAULT 0.0
#define MATERIAL_ID_METAL 1.0
#define MATERIAL_ID_PSR 2.0

// Projects a world point with a camera basis to [0,1]² uv (row 0 at the top).
vec2 project_uv(vec3 p, vec3 pos, vec3 right, vec3 up, vec3 fwd, float tan_half, float aspect) {
    vec3 d = p - pos;
    float z = max(dot(d, fwd), 1e-6);
    return vec2(0.5 + 0.5 * dot(d, right) / (z * tan_half * aspect), 0.5 - 0.5 * dot(d, up) / (z * tan_half));
}

vec2 project_dir_uv(vec3 d, vec3 right, vec3 up, vec3 fwd, float tan_half, float aspect) {
    float z = max(dot(d, fwd), 1e-6);
    return vec2(0.5 + 0.5 * dot(d, right) / (z * tan_half * aspect), 0.5 - 0.5 * dot(d, up) / (z * tan_half));
}

// The jittered primary-ray direction of a pixel (composition recomputes it).
vec3 primary_dir(uvec2 pixel) {
    return camera_ray_dir(vec2(pixel) + 0.5 + frame.jitter);
}

// The angle a pixel spans, at the image's centre (the cone's spread; also
// where texture prefiltering is off and frame.pixel_spread is 0).
float camera_pixel_angle() {
    return atan(2.0 * frame.tan_half_fov_y / float(frame.image_size.y));
}

// The environment seen through a whole pixel, directly or in the perfect
// mirrors `mirrors` (the product of their reflections, in the order the ray
// met them; the box's rays are reflected as the jittered ray's were, so on a
// curved mirror the box is the camera's, not the mirror's footprint): the
// map's mean over the pixel's box, from a K x K grid of lookups with K set so
// that the grid's spacing is at most a quarter of a texel (K = 1 where a
// texel spans four pixels or more; at most 8). What reference mode converges to, in one frame: a single
// jittered lookup left the seen sky to TAA, whose clip kept only part of the
// small bright lamps and the sun a pixel's sample finds one frame in many
// (DamagedHelmet under royal_esplanade, 256², after 64 frames: −2.2 % of the
// frame's energy, in the sky alone).
vec3 env_pixel_box(uvec2 pixel, mat3 mirrors) {
    float texel = PI / max(float(frame.env_height), 1.0);
    float pixel_angle = camera_pixel_angle();
    int k = int(clamp(ceil(4.0 * pixel_angle / texel), 1.0, 8.0));
    vec3 sum = vec3(0.0);
    for (int j = 0; j < k; ++j) {
        for (int i = 0; i < k; ++i) {
            sum += env_radiance(mirrors * camera_ray_dir(vec2(pixel) + (vec2(i, j) + 0.5) / float(k)));
        }
    }
    return sum / float(k * k);
}

// The sky in a perfect mirror seen directly, over the pixel's whole box,
// where the pixel spans several texels of the textures that make the mirror
// (`texels` wide facing the camera: Surface::mirror_texel_density times the
// pixel's cone there): a K x K grid of camera rays, K = ceil(texels / 2) up
// to MIRROR_BOX, shifted by this frame's jitter so that over the frames the
// grid covers the box evenly, each traced to the mirror, reflected by the
// normal found there (normal map included), weighted by the Fresnel term
// there and looked up in the map if nothing blocks it. One normal per frame
// (the jittered sample's) left a minified normal-mapped mirror to TAA: a
// glint of the sun that a few of its texels reflect was found in a frame or
// two out of 64 (DamagedHelmet at 256², about 6 texels a pixel, TAA alone:
// frame mean after 64 frames −3.5 % with one normal, −1.9 % with the grid).
// Where the pixel spans two texels or fewer the one normal stands (K = 1:
// false): the same helmet at 1920x1080 spans about 1.4, and a 4 x 4 grid
// there bought 1 to 3 % of HDR-FLIP for 65 % more frame time on an H100
// (counting the cosine of incidence too, which sets K > 1 at grazing pixels,
// 20 % more). Grid points that meet another object, a texel that is no
// perfect mirror, a reflection below the surface or a blocked one are left
// out: the frames whose sample falls there take their own path, so the
// mixture stays the pixel's mean. False if no grid point counts.
const int MIRROR_BOX = 4;
bool mirror_pixel_box(uvec2 pixel, HitInfo mirror_hit, float cone_width, float texels, out vec3 radiance) {
    radiance = vec3(0.0);
    int k = int(clamp(ceil(0.5 * texels), 1.0, float(MIRROR_BOX)));
    if (k == 1) {
        return false;
    }
    float count = 0.0;
    for (int j = 0; j < k; ++j) {
        for (int i = 0; i < k; ++i) {
            vec3 d = camera_ray_dir(vec2(pixel) + (vec2(i, j) + 0.5 + frame.jitter) / float(k));
            uint seed = pcg_hash(uint(i + k * j) ^ (pixel.x * 73856093u) ^ (pixel.y * 19349663u));
            HitInfo h;
            if (!trace_closest(frame.cam_position, d, FLT_MAX, seed, h) || h.instance != mirror_hit.instance
                || h.geometry != mirror_hit.geometry) {
                continue;
            }
            Surface m = surface_at(h, d, cone_width);
            vec3 n = shading_normal(m, -d);
            vec3 r = reflect(d, n);
            if (!is_perfect_mirror(m) || dot(r, n) <= 0.0
                || !trace_visible(ray_origin_from(m, r), r, FLT_MAX, pcg_hash(seed))) {
                continue;
            }
            vec3 fresnel = fresnel_schlick(m.base_color, max(dot(n, -d), 0.0));
            radiance += fresnel * env_radiance(r);
            count += 1.0;
        }
    }
    radiance /= max(count, 1.0);
    return count > 0.0;
}

// A reflection off smooth glass met by the primary chain: the ray, its weight
// (the chain's throughput times F) and what its path starts with.
struct GlassReflection {
    vec3 origin;
    vec3 dir;
    vec3 weight;
    uint depth;
    float cone;
    Media media;
};

// Reflections the chain keeps a path for, one each (the rest share the last).
// One path for a reflection picked at random among all of them is unbiased
// too, but its noise lands in the direct image, which only TAA filters, and
// TAA's clamp took 1.2 % off the overlapping-glass furnace.
const uint GLASS_REFLECTIONS = 4u;

// Frames per block of a pixel's Sobol' samples in real-time mode.
const uint SOBOL_BLOCK_FRAMES = 4u;

void realtime_pixel(uvec2 pixel) {
    ivec2 ip = ivec2(pixel);
    // Low-discrepancy (SIGNAL_SOBOL): one Owen-scrambled Sobol' sequence laid
    // over the screen in blocks of b = SOBOL_BLOCK_FRAMES frames: path k of
    // frame f is sample (o·b + f mod b)·paths + k, o the pixel's screen_order,
    // under a scramble renewed every b frames. A pixel's b frames are
    // stratified, and so are a tile's pixels together, which is what a young
    // history's spatial filter averages. b = 4 gave the lowest error 8 frames
    // after a camera cut of 1, 2, 4, 8, 16, 32 (README, Denoising).
    // Otherwise white noise per frame.
    bool sobol = (frame.signal_flags & SIGNAL_SOBOL) != 0u;
    uint frame_paths = max(pass.sample_count, 1u);
    uint first_sample = 0u;
    Rng rng;
    if (sobol) {
        const uint b = SOBOL_BLOCK_FRAMES;
        uint scramble = pcg_hash(frame.seed ^ pcg_hash((frame.frame_index / b) ^ 0x9e3779b9u));
        first_sample = (screen_order(pixel, scramble) * b + frame.frame_index % b) * frame_paths
            + pass.sample_base;
        rng = rng_init_sobol_shared(pixel, frame.image_size.x, first_sample, scramble);
    } else {
        rng = rng_init(pixel, frame.image_size.x, frame.frame_index * 65536u + pass.sample_base, frame.seed);
    }
    vec3 dir0 = primary_dir(pixel);
    vec3 ray_origin = frame.cam_position;
    vec3 ray_dir = dir0;
    vec3 direct = vec3(0.0);
    vec3 throughput = vec3(1.0);
    mat3 mirror = mat3(1.0);
    float total_t = 0.0;
    float cone_width = 0.0;
    bool psr = false;
    // The chain went through smooth glass: directions bent (or, in total
    // internal reflection, reflected) without a mirror matrix.
    bool bent = false;
    uint max_hops = (SC_MIRRORS || SC_TRANSMISSION) && (frame.signal_flags & SIGNAL_PSR) != 0u ? frame.psr_max_hops : 0u;
    HitInfo hit;
    // The first surface met, the mirror of a one-hop chain to the sky.
    HitInfo mirror_hit;
    float mirror_cone = 0.0;
    float mirror_texels = 0.0;
    Surface s;
    bool found = false;
    // The media the primary ray is in (the camera is in air), and the primary
    // surface's crossing (see Media in integrator.glsl).
    Media primary_media = media_none();
    Crossing primary_crossing;
    // Surfaces the primary ray went straight through: false intersections, and
    // index-matched interfaces that pass all they do not absorb (nothing of
    // them is seen: the guides and signals are those of what lies beyond, as
    // primary surface replacement does for mirrors). Not PSR hops.
    uint passes = 0u;
    // The surface's BSDF, once per hop (the chain's tests and the signals share it).
    BsdfParams bp;
    // The reflected shares F of the smooth glass the chain went through, each
    // one path into the direct image, traced after the signal paths by the
    // same path call (one call site in the shader: each is compiled in full).
    GlassReflection glass[GLASS_REFLECTIONS];
    uint glass_count = 0u;
    // Past GLASS_REFLECTIONS, the last slot keeps one of the rest, chosen in
    // proportion to its weight (a one-sample reservoir, so the sum stays
    // unbiased): the total weight it chose from, 0 while it holds one.
    float glass_overflow = 0.0;
    for (uint hop = 0u; hop <= max_hops; ++hop) {
        rays_traced++;
        if (!trace_closest(ray_origin, ray_dir, FLT_MAX, pcg_hash(rng.state), hit)) {
            if (SC_ENV_MAP) {
                // The pixel's whole box, as the camera or its mirrors see it
                // (through glass, the one direction the chain found; in one
                // mirror seen directly, with the normals across the box).
                vec3 box;
                if (hop == 1u && psr && !bent && passes == 0u
                    && mirror_pixel_box(pixel, mirror_hit, mirror_cone, mirror_texels, box)) {
                    direct += box;
                } else {
                    direct += throughput * (bent ? env_radiance(ray_dir) : env_pixel_box(pixel, transpose(mirror)));
                }
            }
            break;
        }
        if (SC_VOLUME && media_top(primary_media) != NO_MEDIUM) {
            throughput *= exp(-materials[media_top(primary_media)].sigma * hit.t);
        }
        total_t += hit.t;
        cone_width += hit.t * frame.pixel_spread;
        s = surface_at(hit, ray_dir, cone_width);
        if (hop == 0u) {
            mirror_hit = hit;
            mirror_cone = cone_width;
            mirror_texels = s.mirror_texel_density * hit.t * camera_pixel_angle();
        }
        primary_crossing = media_crossing(s, primary_media);
        if (primary_crossing.false_hit && passes < MAX_PASSES) {
            passes++;
            primary_media = primary_crossing.beyond;
            ray_origin = ray_origin_from(s, ray_dir);
            hop--; // not a hop
            continue;
        }
        direct += throughput * s.emission;
        bp = bsdf_params(s);
        // The same shading normal the path tracer would use; a reflection that
        // leaves below it ends the chain here (the path tracer's sample fails too).
        vec3 n_mirror = shading_normal(s, -ray_dir);
        if (SC_VOLUME && s.volume && passes < MAX_PASSES) {
            vec3 straight = straight_transmittance(bp, n_mirror, -ray_dir);
            if (max3(straight) > 0.0 && straight_probability(bp, n_mirror, -ray_dir, straight, true) >= 1.0) {
                passes++;
                throughput *= straight;
                primary_media = primary_crossing.beyond;
                ray_origin = ray_origin_from(s, ray_dir);
                hop--;
                continue;
            }
        }
        vec3 reflected = reflect(ray_dir, n_mirror);
        if (hop < max_hops && is_perfect_mirror(s) && dot(reflected, n_mirror) > 0.0) {
            // A perfect mirror's BRDF·cos/pdf is its Fresnel term at the view angle.
            float n_dot_v = max(dot(n_mirror, -ray_dir), 0.0);
            throughput *= fresnel_schlick(s.base_color, n_dot_v);
            mirror = mirror * (mat3(1.0) - 2.0 * outerProduct(n_mirror, n_mirror));
            ray_dir = reflected;
            ray_origin = ray_origin_from(s, reflected);
            psr = true;
            continue;
        }
        // Smooth glass: primary surface replacement through its delta
        // transmission. The chain follows the transmitted ray (refracted,
        // or straight on through a thin wall) with its weight, (1 - F) base
        // (over eta² where it refracts), so that the guides and signals are
        // those of the surface seen through the glass and a denoiser filters
        // it with that surface's own guides. The reflected share F is kept
        // for one path of its own into the direct image (not denoised); total
        // internal reflection turns the chain as a mirror would.
        if (SC_TRANSMISSION && hop < max_hops && smooth_glass(bp)) {
            vec3 v_glass = -ray_dir;
            float cos_i = max(dot(n_mirror, v_glass), 0.0);
            vec3 fresnel = dielectric_fresnel(bp, dielectric_fresnel_weight(bp, cos_i), cos_i);
            vec3 l_t = ray_dir;
            float eta2 = 1.0;
            bool tir = false;
            if (refracts(bp)) {
                tir = !refract_about(v_glass, n_mirror, bp.eta, l_t);
                eta2 = bp.eta * bp.eta;
            }
            vec3 l_r = reflected;
            if (tir) {
                ray_dir = l_r;
                ray_origin = ray_origin_from(s, l_r);
                psr = true;
                bent = true;
                continue;
            }
            if (max3(fresnel) > 0.0 && dot(l_r, s.ng) * dot(v_glass, s.ng) > 0.0) {
                GlassReflection g = GlassReflection(ray_origin_from(s, l_r), l_r, throughput * fresnel, 1u + hop,
                                                    cone_width, primary_media);
                if (glass_count < GLASS_REFLECTIONS) {
                    glass[glass_count++] = g;
                } else {
                    const uint last = GLASS_REFLECTIONS - 1u;
                    glass_overflow = (glass_overflow > 0.0 ? glass_overflow : max3(glass[last].weight)) + max3(g.weight);
                    if (rng_next(rng) * glass_overflow < max3(g.weight)) {
                        glass[last] = g;
                    }
                }
            }
            throughput *= bp.transmission * bp.base_color * (1.0 - max3(fresnel)) / eta2;
            primary_media = SC_VOLUME ? media_after(s, primary_crossing, l_t, primary_media) : primary_media;
            ray_dir = l_t;
            ray_origin = ray_origin_from(s, l_t);
            psr = true;
            bent = true;
            continue;
        }
        found = true;
        break;
    }

    // The G-buffer of the surface found (none for the sky), quantized exactly as stored.
    float view_z = NRD_INF;
    vec3 v = -ray_dir;
    vec3 n = v, straight = vec3(0.0), virtual_pos = vec3(0.0);
    vec4 nr = vec4(0.0), bm = vec4(0.0), layers = vec4(0.0);
    float q_roughness = 1.0;
    vec3 diffuse_factor = vec3(1.0), specular_factor = vec3(1.0);
    if (found) {
        n = shading_normal(s, v);
        straight = straight_transmittance(bp, n, v);
        // In virtual (unfolded) space.
        virtual_pos = frame.cam_position + dir0 * total_t;
        view_z = dot(virtual_pos - frame.cam_position, frame.cam_forward);
        vec3 virtual_n = normalize(mirror * n);
        float material_id = psr ? MATERIAL_ID_PSR : (s.metallic > 0.5 ? MATERIAL_ID_METAL : MATERIAL_ID_DEFAULT);
        nr = quantize_rgb10a2(pack_normal_roughness(virtual_n, s.roughness, material_id));
        bm = quantize_unorm8(vec4(srgb_encode3(s.base_color * throughput), s.metallic));
        float q_material;
        vec3 q_normal = unpack_normal_roughness(nr, q_roughness, q_material);
        layers = quantize_unorm8(vec4(SC_TRANSMISSION ? bp.transmission : 0.0, SC_CLEARCOAT ? bp.clearcoat : 0.0,
                                      SC_CLEARCOAT ? sqrt(bp.coat_alpha) : 0.0, 0.0));
        material_factors(srgb_decode3(bm.rgb), bm.a, q_roughness, abs(dot(q_normal, -dir0)), layers.xyz,
                         diffuse_factor, specular_factor);
    }

    // Noisy lighting, `pass.sample_count` paths per signal: emissive-triangle
    // and environment NEE split by lobe, plus one secondary path per lobe (or
    // one path with a random lobe choice). Hit distance: the smallest non-zero
    // first-segment length over the paths. After them, one job per glass
    // reflection the chain kept (its path through the same call).
    vec3 diff = vec3(0.0), spec = vec3(0.0);
    float hit_diff = 0.0, hit_spec = 0.0;
    // An unlit surface is all direct image (its emission): nothing to trace.
    uint paths = found && !s.unlit ? frame_paths : 0u;
    uint jobs = paths + glass_count;
    uint path_dimension = rng.dimension;
    for (uint k = 0u; k < jobs; ++k) {
        bool reflection_job = k >= paths;
        if (sobol && !reflection_job) {
            rng.sample_index = first_sample + k;
            rng.dimension = path_dimension;
        }
        vec3 d_k = vec3(0.0), s_k = vec3(0.0);
        bool lobe_choice = (frame.signal_flags & SIGNAL_LOBE_CHOICE) != 0u;
        float p_spec = 1.0;
        bool pick_spec = true;
        if (!reflection_job) {
            // Punctual lights once, with the first path's NEE (one shadow-ray
            // site in the shader); delta lights have nothing to denoise, so
            // they go to the direct image.
            NeeEstimate nee = nee_zero();
            next_event(s, bp, n, v, k == 0u, true, primary_media, primary_crossing, rng, nee);
            direct += throughput * (nee.delta_diffuse + nee.delta_specular);
            d_k = nee.diffuse;
            s_k = nee.specular;
            p_spec = lobe_choice ? clamp(specular_probability(bp, v, max(dot(n, v), 0.0)), 0.25, 0.75) : 1.0;
            pick_spec = rng_next(rng) < p_spec;
        }
        for (int lobe = 0; lobe < 2; ++lobe) {
            bool specular_lobe = lobe == 1;
            vec2 u = rng_next2(rng);
            vec3 origin, l, weight;
            float pdf;
            uint depth = 1u;
            float cone = cone_width;
            Media beyond = primary_media;
            if (reflection_job) {
                if (specular_lobe) {
                    continue;
                }
                // A delta: no light sample finds this direction (MIS weight 1 beyond).
                GlassReflection g = glass[k - paths];
                origin = g.origin;
                l = g.dir;
                pdf = FLT_MAX;
                weight = g.weight;
                if (k - paths == GLASS_REFLECTIONS - 1u && glass_overflow > 0.0) {
                    weight *= glass_overflow / max3(g.weight);
                }
                depth = g.depth;
                cone = g.cone;
                beyond = g.media;
            } else {
                if ((lobe_choice && specular_lobe != pick_spec) || (specular_lobe && !SC_SPECULAR_LOBES)) {
                    continue;
                }
                float choice_pdf = lobe_choice ? (specular_lobe ? p_spec : 1.0 - p_spec) : 1.0;
                // An index-matched surface's straight-on transmission (a delta,
                // beside the lobes sample_lobe knows) belongs to the specular
                // family; it is chosen in proportion to its weight.
                float q_straight = specular_lobe && max3(straight) > 0.0
                    ? straight_probability(bp, n, v, straight, false) : 0.0;
                bool through = q_straight >= 1.0 || (q_straight > 0.0 && rng_next(rng) < q_straight);
                if (through) {
                    // A delta: no light sample finds this direction (MIS weight 1 beyond).
                    l = -v;
                    pdf = FLT_MAX;
                    weight = straight / (q_straight * choice_pdf);
                } else {
                    if (!sample_lobe(bp, n, v, specular_lobe, u, l)) {
                        continue;
                    }
                    pdf = specular_lobe ? pdf_specular_lobe(bp, n, v, l) : pdf_diffuse_lobe(n, l);
                    if (!(pdf > 0.0)) {
                        continue;
                    }
                    vec3 fd, fs;
                    bsdf_eval_split(bp, n, v, l, fd, fs);
                    weight = (specular_lobe ? fs : fd) * (abs(dot(n, l)) / (pdf * choice_pdf * (1.0 - q_straight)));
                }
                origin = ray_origin_from(s, l);
                beyond = SC_VOLUME ? media_after(s, primary_crossing, l, primary_media) : primary_media;
            }
            float first_t;
            vec3 li = trace_path(origin, l, pdf, false, depth, cone, beyond, rng, first_t);
            float hit_t = first_t > 0.0 ? first_t : NRD_INF;
            if (reflection_job) {
                direct += weight * li;
            } else if (specular_lobe) {
                s_k += weight * li;
                hit_spec = hit_spec > 0.0 ? min(hit_spec, hit_t) : hit_t;
            } else {
                d_k += weight * li;
                hit_diff = hit_diff > 0.0 ? min(hit_diff, hit_t) : hit_t;
            }
        }
        if (!reflection_job) {
            diff += d_k / float(paths);
            spec += s_k / float(paths);
        }
    }

    if (!found) {
        // Sky (possibly through mirrors): no surface for the denoiser.
        vec2 uv_now = project_dir_uv(dir0, frame.cam_right, frame.cam_up, frame.cam_forward, frame.tan_half_fov_y, frame.aspect);
        vec2 uv_prev = project_dir_uv(dir0, frame.prev_cam_right, frame.prev_cam_up, frame.prev_cam_forward,
                                      frame.prev_tan_half_fov_y, frame.prev_aspect);
        if (!all_finite(direct)) {
            atomicAdd(sanitized_count, 1u);
        }
        imageStore(out_direct, ip, vec4(sanitize_radiance(direct), 0.0));
        imageStore(out_diff_radiance_hitdist, ip, vec4(0.0));
        imageStore(out_spec_radiance_hitdist, ip, vec4(0.0));
        imageStore(out_normal_roughness, ip, pack_normal_roughness(-dir0, 1.0, MATERIAL_ID_DEFAULT));
        imageStore(out_viewz, ip, vec4(NRD_INF));
        imageStore(out_mv, ip, vec4(uv_prev - uv_now, 0.0, 0.0));
        imageStore(out_basecolor_metalness, ip, vec4(0.0));
        imageStore(out_layer_factors, ip, vec4(0.0));
        atomicAdd(ray_count, rays_traced);
        return;
    }

    // Motion: where this surface was last frame, seen by last frame's camera.
    vec3 world_now = psr ? virtual_pos : s.position;
    vec3 world_prev = world_now;
    if (!psr) {
        world_prev = (instances[hit.instance].prev_object_to_world * vec4(s.position_object, 1.0)).xyz;
    }
    vec2 uv_now = project_uv(world_now, frame.cam_position, frame.cam_right, frame.cam_up, frame.cam_forward,
                             frame.tan_half_fov_y, frame.aspect);
    vec2 uv_prev = project_uv(world_prev, frame.prev_cam_position, frame.prev_cam_right, frame.prev_cam_up,
                              frame.prev_cam_forward, frame.prev_tan_half_fov_y, frame.prev_aspect);
    // Both depths from the same formula, so that nothing moving gives exactly zero motion.
    float view_z_prev = dot(world_prev - frame.prev_cam_position, frame.prev_cam_forward);
    float view_z_now = dot(world_now - frame.cam_position, frame.cam_forward);

    vec3 diff_demod = throughput * diff / diffuse_factor;
    vec3 spec_demod = throughput * spec / specular_factor;
    uint bad = (all_finite(direct) ? 0u : 1u) + (all_finite(diff_demod) ? 0u : 1u) + (all_finite(spec_demod) ? 0u : 1u);
    if (bad > 0u) {
        atomicAdd(sanitized_count, bad);
    }
    imageStore(out_direct, ip, vec4(sanitize_radiance(direct), 1.0));
    imageStore(out_diff_radiance_hitdist, ip, pack_signal(diff_demod, hit_diff, view_z, 1.0));
    imageStore(out_spec_radiance_hitdist, ip, pack_signal(spec_demod, hit_spec, view_z, q_roughness));
    imageStore(out_normal_roughness, ip, nr);
    imageStore(out_viewz, ip, vec4(view_z));
    imageStore(out_mv, ip, vec4(uv_prev - uv_now, view_z_prev - view_z_now, 0.0));
    imageStore(out_basecolor_metalness, ip, bm);
    imageStore(out_layer_factors, ip, layers);
    atomicAdd(ray_count, rays_traced);
}

#endif
