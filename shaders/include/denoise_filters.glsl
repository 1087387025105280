// Reprojection taps and the Poisson-disk blur shared by the built-in
// denoisers. The including file defines DENOISE_PLANE_DISTANCE,
// DENOISE_LOBE_ANGLE_FRACTION and DENOISE_ROUGHNESS_FRACTION (its constants)
// and includes denoise_common.glsl first.
#ifndef DENOISE_FILTERS_GLSL
#define DENOISE_FILTERS_GLSL

// Tangent of the half-angle holding 75 % of a GGX lobe's energy (α = r²):
// tan θ = α·sqrt(E / (1 − E)).
float specular_lobe_tan(float roughness) {
    return roughness * roughness * 1.7320508;
}

// Fraction of the view frustum the lobe's footprint at the hit covers: the
// hit-distance factor that scales blur radii (short hits = contact detail).
float hit_distance_factor(float hit_world, float view_z) {
    float frustum = 2.0 * rc.tan_half_fov_y * view_z;
    return clamp(hit_world / max(frustum, 1e-6), 0.0, 1.0);
}

// --- Reprojection -----------------------------------------------------------
// The four bilinear taps around last frame's position, each kept only if last
// frame's surface there lies on this pixel's plane and faces the same way.
// Where none does, the diffuse signal takes the nearest of the 8 texels
// around that position that does: the jitter moves a pixel's sample across
// any crease or edge inside the pixel, so its own history holds the other
// surface every other frame. Restarting those pixels' histories left them to
// the history fix, which fills them from one side (brighter lines along every
// concave corner of the Cornell box); the neighbour's history is the same
// surface one pixel away, and diffuse irradiance changes little over a
// pixel. (Accepting the other surface's history instead keeps a mixed
// history that a blur then spreads across the edge.) The specular signal
// never takes a neighbour's history: a reflection can change completely from
// one pixel to the next (a sun glint on glossy metal, beside a pixel that
// misses it), and on DamagedHelmet at 128² a quarter of the pixels take the
// fallback every frame (normal-map detail and small creases inside the
// pixel): copying neighbours into their specular histories smeared the
// reflections and carried glints into the pixels beside them (HDR-FLIP after
// 64 frames 0.069 with the fallback, 0.063 without; TAA alone 0.054).
struct Taps {
    ivec2 base;
    vec4 w;
    float sum;
    bool from_neighbour; // a neighbour's history, not the pixel's own
};

bool history_holds_surface(ivec2 q, vec3 x, vec3 n, float z, texture2D prev_viewz,
                           texture2D prev_normal) {
    if (!inside(q)) {
        return false;
    }
    float pz = load_view_z(prev_viewz, q);
    vec3 pn = load_normal_roughness(prev_normal, q).xyz;
    float plane = abs(dot(n, prev_world_position(q, pz) - x));
    return pz < VIEWZ_SKY && plane <= DENOISE_PLANE_DISTANCE * max(z, MIN_PLANE_DEPTH) && dot(pn, n) >= 0.9;
}

const ivec2 RING8[8] = ivec2[](ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1),
                               ivec2(1, 1), ivec2(-1, 1), ivec2(1, -1), ivec2(-1, -1));

// neighbour_fallback: the diffuse signal's fallback to a neighbour's history.
Taps reprojection_taps(vec2 uv_prev, vec3 x, vec3 n, float z, texture2D prev_viewz,
                       texture2D prev_normal, bool neighbour_fallback) {
    Taps t;
    t.w = vec4(0.0);
    t.sum = 0.0;
    t.from_neighbour = false;
    vec2 pos = uv_prev * vec2(rc.size) - 0.5;
    t.base = ivec2(floor(pos));
    if (!(all(greaterThan(uv_prev, vec2(-0.5))) && all(lessThan(uv_prev, vec2(1.5))))) {
        return t;
    }
    vec2 f = pos - vec2(t.base);
    for (int k = 0; k < 4; ++k) {
        ivec2 q = t.base + ivec2(k & 1, k >> 1);
        if (!history_holds_surface(q, x, n, z, prev_viewz, prev_normal)) {
            continue;
        }
        float w = ((k & 1) == 1 ? f.x : 1.0 - f.x) * ((k >> 1) == 1 ? f.y : 1.0 - f.y);
        t.w[k] = w;
        t.sum += w;
    }
    if (neighbour_fallback && t.sum <= 1e-3) {
        ivec2 c = ivec2(floor(pos + 0.5));
        for (int k = 0; k < 8; ++k) {
            ivec2 q = c + RING8[k];
            if (history_holds_surface(q, x, n, z, prev_viewz, prev_normal)) {
                t.base = q;
                t.w = vec4(1.0, 0.0, 0.0, 0.0);
                t.sum = 1.0;
                t.from_neighbour = true;
                break;
            }
        }
    }
    return t;
}

vec4 gather_taps(texture2D t, Taps taps) {
    vec4 s = vec4(0.0);
    for (int k = 0; k < 4; ++k) {
        if (taps.w[k] > 0.0) {
            s += taps.w[k] * load_signal(t, taps.base + ivec2(k & 1, k >> 1));
        }
    }
    return taps.sum > 0.0 ? s / taps.sum : vec4(0.0);
}

// A pixel whose sample sees the sky this frame keeps the history of the
// surface it saw before (signals, lengths and, in the pass that keeps them,
// the guides), so that a silhouette pixel, whose jittered samples fall on the
// surface in some frames and on the sky in others, goes on accumulating its
// surface samples instead of restarting every time it sees the sky (and
// leaving its history to the history fix and the widest blur). Kept only
// while the sky does not move on screen (the camera does not turn) and no
// reset was asked for: otherwise the surface test against the kept guides
// fails and the history restarts as before. DamagedHelmet at 128², reblur:
// HDR-FLIP after 64 frames 0.063 -> 0.058, relMSE after 16 frames 1.3 -> 0.06.
bool sky_keeps_history(float view_z, vec3 motion) {
    return view_z >= VIEWZ_SKY && rc.reset == 0u && all(equal(motion.xy, vec2(0.0)));
}

// Whether the pass that keeps this frame's guides for the next one writes
// them at a pixel whose sample sees the sky (see sky_keeps_history).
bool sky_keeps_guides(float view_z) {
    return view_z >= VIEWZ_SKY && rc.reset == 0u;
}

// Specular reflections move with the reflected point, not the surface: the
// virtual image of a hit at distance d lies d further along the view ray.
// Like the surface's motion vector, this is a motion: the history pixel of
// this pixel's centre, not of its jittered sample. x is the jittered sample's
// point, so the virtual point projects to the jittered position now; without
// taking this frame's jitter off, a static camera read every mirror-like
// history at a new sub-pixel offset each frame, and the bilinear taps blurred
// it a little more with every frame (DamagedHelmet: error rising with the
// frame count, with jitter on only).
vec2 virtual_prev_uv(vec3 x, float hit_world) {
    vec3 v = normalize(x - rc.cam_position.xyz);
    vec2 uv = prev_uv(x + v * hit_world);
    return uv.x < -0.5 ? uv : uv - rc.jitter.xy / vec2(rc.size);
}

// How much specular follows the virtual image instead of the surface: all
// of it for mirrors, none for wide lobes.
float virtual_motion_amount(float roughness) {
    return 1.0 - smoothstep(0.15, 0.6, roughness);
}

// --- Spatial filter ---------------------------------------------------------
const vec2 POISSON8[8] = vec2[](
    vec2(-0.4706069, -0.4427112), vec2(-0.9057375, 0.3003471), vec2(-0.3487388, 0.4037880),
    vec2(0.1023042, 0.6439373), vec2(0.5699277, 0.3513750), vec2(0.2939128, -0.1131226),
    vec2(0.7836658, -0.4208784), vec2(0.1564120, -0.8198990));

// Geometry weight: distance of the tap from this pixel's plane, relative to depth.
float plane_weight(vec3 n, vec3 x, vec3 xq, float z) {
    return clamp(1.0 - abs(dot(n, xq - x)) / (DENOISE_PLANE_DISTANCE * max(z, MIN_PLANE_DEPTH)), 0.0, 1.0);
}

float normal_weight(vec3 n, vec3 nq, float max_angle) {
    float a = acos(clamp(dot(n, nq), -1.0, 1.0));
    return clamp(1.0 - a / max_angle, 0.0, 1.0);
}

// Allowed normal deviation: a fraction of the lobe's half-angle (diffuse: 45°).
float lobe_angle(bool specular, float roughness) {
    float half_angle = specular ? atan(specular_lobe_tan(roughness)) : 0.7853982;
    return max(half_angle * DENOISE_LOBE_ANGLE_FRACTION, 0.05);
}

// How much tap q belongs to this pixel's surface: plane distance, normal
// within the lobe's angle, and (specular) roughness; 0 on the sky.
float surface_weight(texture2D viewz, texture2D normal_roughness, ivec2 q, vec3 x, vec4 nr, float z,
                     float max_angle, bool specular) {
    float qz = load_view_z(viewz, q);
    if (qz >= VIEWZ_SKY) {
        return 0.0;
    }
    vec4 qnr = load_normal_roughness(normal_roughness, q);
    float w = plane_weight(nr.xyz, x, world_position(q, qz), z) * normal_weight(nr.xyz, qnr.xyz, max_angle);
    if (specular) {
        w *= clamp(1.0 - abs(qnr.w - nr.w) / (DENOISE_ROUGHNESS_FRACTION * max(nr.w, 0.05) + 0.01), 0.0, 1.0);
    }
    return w;
}

// This frame's pixel whose sample lies nearest world point y (the inverse of
// world_position(ivec2, z), jitter included); behind the camera the UV is
// (−1, −1), off the image.
ivec2 pixel_of(vec3 y) {
    vec2 uv = camera_uv(y, rc.cam_position, rc.cam_right, rc.cam_up, rc.cam_forward);
    return ivec2(floor(uv * vec2(rc.size) - rc.jitter.xy));
}

// Poisson-disk blur of `src` around p, rotated by `angle`; weights: plane
// distance, normal (lobe), roughness (specular) and a Gaussian falloff. Sky
// taps and taps off the image are skipped. The disk lies on the surface's
// tangent plane, `radius_px` pixels at this depth across, so a surface seen
// at a grazing angle (the Cornell box's floor and ceiling) is blurred over
// the same world distance as one facing the camera, not over one stretched
// by 1/cos along its slope, which smeared soft shadows into their
// surroundings (reblur, Cornell box 128²: HDR-FLIP 0.124 with a screen-space
// disk, 0.116 with this one, 0.111 with it at a 45-px radius).
vec4 poisson_blur(texture2D src, texture2D viewz, texture2D normal_roughness, ivec2 p, vec3 x,
                  vec4 nr, float z, float radius_px, bool specular, float angle) {
    vec4 c = load_signal(src, p);
    if (radius_px < 0.5) {
        return c;
    }
    vec3 t = normalize(cross(nr.xyz, abs(nr.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0)));
    vec3 b = cross(nr.xyz, t);
    float world_radius = radius_px * pixel_world_size(z);
    vec4 sum = c;
    float wsum = 1.0;
    float max_angle = lobe_angle(specular, nr.w);
    float cs = cos(angle), sn = sin(angle);
    for (int i = 0; i < 8; ++i) {
        vec2 o = POISSON8[i];
        o = vec2(o.x * cs - o.y * sn, o.x * sn + o.y * cs) * world_radius;
        ivec2 q = pixel_of(x + t * o.x + b * o.y);
        if (!inside(q) || q == p) {
            continue;
        }
        float w = surface_weight(viewz, normal_roughness, q, x, nr, z, max_angle, specular);
        // Symmetric: a tap counts only as much as its mirror image through x
        // does, so beside a crease or a contact the disk shrinks towards the
        // edge instead of sitting on the open side of the plane (which
        // carries its light into the darkening towards the corner).
        ivec2 m = pixel_of(x - t * o.x - b * o.y);
        w = inside(m) ? min(w, surface_weight(viewz, normal_roughness, m, x, nr, z, max_angle, specular)) : 0.0;
        w *= exp(-2.0 * dot(POISSON8[i], POISSON8[i]));
        sum += w * load_signal(src, q);
        wsum += w;
    }
    return sum / wsum;
}

// History fix: where the history is shorter than `fix_frames`, a sparse 5x5
// gather at a stride that widens as the history shortens, weighted by the
// neighbours' history lengths (channel `channel` of `lengths`), so newly
// revealed regions borrow from converged neighbours on the same surface.
//
// A specular stride shrinks with the lobe, as the pre-pass radius does. Where
// it falls under a pixel (a near-mirror), each neighbour reflects another part
// of the scene, and a restarted pixel beside a glint's long history took the
// glint: there the gather keeps one-pixel spacing and takes only neighbours
// no older than the pixel, smoothing one frame's noise among equally young
// pixels (the first frames, a disocclusion) without handing a young pixel an
// old neighbour's reflection (DamagedHelmet, 256², relMSE after one frame:
// relax 1.64 -> 0.29, reblur 2.41 -> 0.35; HDR-FLIP in the README).
vec4 history_fix_gather(texture2D src, texture2D viewz, texture2D normal_roughness,
                        texture2D lengths, int channel, ivec2 p, vec3 x, vec4 nr, float z,
                        float len, float fix_frames, float base_stride, bool specular) {
    vec4 c = load_signal(src, p);
    if (len >= fix_frames) {
        return c;
    }
    float stride = base_stride * (fix_frames - len + 1.0) / fix_frames;
    if (specular) {
        stride *= min(specular_lobe_tan(nr.w), 1.0);
    }
    bool peers_only = specular && stride < 1.0;
    stride = max(stride, 1.0);
    float max_angle = lobe_angle(specular, nr.w);
    vec4 sum = c * len;
    float wsum = len;
    for (int y = -2; y <= 2; ++y) {
        for (int xo = -2; xo <= 2; ++xo) {
            ivec2 q = p + ivec2(round(vec2(xo, y) * stride));
            if ((xo == 0 && y == 0) || !inside(q)) {
                continue;
            }
            float lq = texelFetch(sampler2D(lengths, nearest_clamp), q, 0)[channel];
            if (peers_only && lq > len) {
                continue;
            }
            float w = surface_weight(viewz, normal_roughness, q, x, nr, z, max_angle, specular);
            sum += w * lq * load_signal(src, q);
            wsum += w * lq;
        }
    }
    return wsum > 0.0 ? sum / wsum : c;
}

#endif
