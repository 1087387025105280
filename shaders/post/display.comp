#version 460
// The viewer's picture: one of the frame's images (the final frame, any input
// or output signal, a guide, history lengths, the reference accumulation) made
// displayable, optionally split with the noisy composition on the left.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#define NRD_ENCODING_NO_FRAME
#include "include/nrd_encoding.glsl"
#include "include/tonemap.glsl"

// Bindings 0..=12: the renderer's signals in the order of Signal::ALL.
layout(set = 0, binding = 0, rgba16f) uniform readonly image2D in_diff;
layout(set = 0, binding = 1, rgba16f) uniform readonly image2D in_spec;
layout(set = 0, binding = 2, rgb10_a2) uniform readonly image2D in_normal_roughness;
layout(set = 0, binding = 3, r32f) uniform readonly image2D in_viewz;
layout(set = 0, binding = 4, rgba16f) uniform readonly image2D in_mv;
layout(set = 0, binding = 5, rgba16f) uniform readonly image2D direct;
layout(set = 0, binding = 6, rgba8) uniform readonly image2D basecolor_metalness;
layout(set = 0, binding = 7, rgba8) uniform readonly image2D layer_factors;
layout(set = 0, binding = 8, rgba32f) uniform readonly image2D composed;
layout(set = 0, binding = 9, rgba16f) uniform readonly image2D out_diff;
layout(set = 0, binding = 10, rgba16f) uniform readonly image2D out_spec;
layout(set = 0, binding = 11, rgba32f) uniform readonly image2D taa;
layout(set = 0, binding = 12, rgba8) uniform readonly image2D final_frame;   // sRGB-encoded
layout(set = 0, binding = 13, rgba32f) uniform readonly image2D composed_noisy;
layout(set = 0, binding = 14, rgba16f) uniform readonly image2D history_diff;
layout(set = 0, binding = 15, rgba16f) uniform readonly image2D history_spec;
layout(set = 0, binding = 16, rgba32f) uniform readonly image2D reference;
layout(set = 0, binding = 17, rgba8) uniform writeonly image2D display;      // sRGB-encoded unless DISPLAY_LINEAR

layout(push_constant, std430) uniform DisplayConstants {
    uvec2 size;
    uint view;            // VIEW_* below (src/render/display.rs: DisplayView)
    uint flags;           // DISPLAY_*
    uint split_x;         // columns left of it show the noisy composition
    uint tonemapper;
    float exposure;       // linear multiplier
    float distance_scale; // world distances (hit distances, view Z) map through 1 - exp(-d / scale)
    float motion_scale;   // pixels of motion for a fully saturated colour
    float history_max;    // a full history
    uint history_channels; // diffuse channel | specular channel << 8
    float reference_scale; // 1 / the reference's sample count (its image holds the sum)
} pc;

#define DISPLAY_REBLUR_PACKING 1u
#define DISPLAY_LINEAR 2u
#define DISPLAY_HAS_HISTORY 4u
#define DISPLAY_SPLIT 8u

#define VIEW_FINAL 0u
#define VIEW_TAA 1u
#define VIEW_COMPOSED 2u
#define VIEW_COMPOSED_NOISY 3u
#define VIEW_REFERENCE 4u
#define VIEW_IN_DIFF 5u
#define VIEW_IN_DIFF_HIT 6u
#define VIEW_IN_SPEC 7u
#define VIEW_IN_SPEC_HIT 8u
#define VIEW_OUT_DIFF 9u
#define VIEW_OUT_DIFF_HIT 10u
#define VIEW_OUT_SPEC 11u
#define VIEW_OUT_SPEC_HIT 12u
#define VIEW_NORMALS 13u
#define VIEW_ROUGHNESS 14u
#define VIEW_VIEWZ 15u
#define VIEW_MOTION 16u
#define VIEW_DIRECT 17u
#define VIEW_BASECOLOR 18u
#define VIEW_METALNESS 19u
#define VIEW_HISTORY_DIFF 20u
#define VIEW_HISTORY_SPEC 21u
#define VIEW_LAYER_FACTORS 22u

vec3 finite3(vec3 c) {
    return (any(isnan(c)) || any(isinf(c))) ? vec3(0.0) : c;
}

// HDR radiance → display-referred, sRGB-encoded.
vec3 show_hdr(vec3 c) {
    vec3 t = tonemap(finite3(c) * pc.exposure, pc.tonemapper);
    return srgb_encode3(t);
}

vec3 radiance_of(vec4 s) {
    return signal_radiance(s, (pc.flags & DISPLAY_REBLUR_PACKING) != 0u);
}

// REBLUR's hit distances are normalized already; RELAX's are world units.
vec3 show_hit(float h) {
    float v = (pc.flags & DISPLAY_REBLUR_PACKING) != 0u ? h : 1.0 - exp(-max(h, 0.0) / pc.distance_scale);
    return vec3(clamp(v, 0.0, 1.0));
}

// Short histories red, full ones green.
vec3 show_history(float frames) {
    float t = clamp(frames / max(pc.history_max, 1.0), 0.0, 1.0);
    return vec3(1.0 - t, t, 0.0);
}

float channel(vec4 v, uint c) {
    return c == 0u ? v.x : c == 1u ? v.y : c == 2u ? v.z : v.w;
}

vec3 view_color(ivec2 p, uint view) {
    switch (view) {
    case VIEW_FINAL: return imageLoad(final_frame, p).rgb;
    case VIEW_TAA: return show_hdr(imageLoad(taa, p).rgb);
    case VIEW_COMPOSED: return show_hdr(imageLoad(composed, p).rgb);
    case VIEW_COMPOSED_NOISY: return show_hdr(imageLoad(composed_noisy, p).rgb);
    case VIEW_REFERENCE: return show_hdr(imageLoad(reference, p).rgb * pc.reference_scale);
    case VIEW_IN_DIFF: return show_hdr(radiance_of(imageLoad(in_diff, p)));
    case VIEW_IN_DIFF_HIT: return show_hit(imageLoad(in_diff, p).w);
    case VIEW_IN_SPEC: return show_hdr(radiance_of(imageLoad(in_spec, p)));
    case VIEW_IN_SPEC_HIT: return show_hit(imageLoad(in_spec, p).w);
    case VIEW_OUT_DIFF: return show_hdr(radiance_of(imageLoad(out_diff, p)));
    case VIEW_OUT_DIFF_HIT: return show_hit(imageLoad(out_diff, p).w);
    case VIEW_OUT_SPEC: return show_hdr(radiance_of(imageLoad(out_spec, p)));
    case VIEW_OUT_SPEC_HIT: return show_hit(imageLoad(out_spec, p).w);
    case VIEW_NORMALS: {
        float roughness, material_id;
        vec3 n = unpack_normal_roughness(imageLoad(in_normal_roughness, p), roughness, material_id);
        return imageLoad(direct, p).a > 0.0 ? n * 0.5 + 0.5 : vec3(0.0);
    }
    case VIEW_ROUGHNESS: {
        float roughness, material_id;
        unpack_normal_roughness(imageLoad(in_normal_roughness, p), roughness, material_id);
        return imageLoad(direct, p).a > 0.0 ? vec3(roughness) : vec3(0.0);
    }
    case VIEW_VIEWZ: {
        float z = imageLoad(in_viewz, p).r;
        // The sky (NRD_INF) in dark blue, so it is not confused with far geometry.
        return z >= 0.5 * NRD_INF ? vec3(0.05, 0.05, 0.2) : vec3(1.0 - exp(-abs(z) / pc.distance_scale));
    }
    case VIEW_MOTION: {
        // Pixels of motion, signed: x in red, y in green around mid-grey; view-Z change in blue.
        vec4 mv = imageLoad(in_mv, p);
        vec2 px = mv.xy * vec2(pc.size) / pc.motion_scale;
        return clamp(vec3(0.5 + 0.5 * px, 0.5 + 0.5 * mv.z / pc.distance_scale), 0.0, 1.0);
    }
    case VIEW_DIRECT: return show_hdr(imageLoad(direct, p).rgb);
    case VIEW_BASECOLOR: return imageLoad(basecolor_metalness, p).rgb;
    case VIEW_METALNESS: return vec3(imageLoad(basecolor_metalness, p).a);
    case VIEW_LAYER_FACTORS: return imageLoad(layer_factors, p).rgb;
    case VIEW_HISTORY_DIFF:
        if ((pc.flags & DISPLAY_HAS_HISTORY) == 0u) return vec3(0.25, 0.0, 0.25);
        return show_history(channel(imageLoad(history_diff, p), pc.history_channels & 255u));
    case VIEW_HISTORY_SPEC:
        if ((pc.flags & DISPLAY_HAS_HISTORY) == 0u) return vec3(0.25, 0.0, 0.25);
        return show_history(channel(imageLoad(history_spec, p), (pc.history_channels >> 8) & 255u));
    }
    return vec3(1.0, 0.0, 1.0);
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(uvec2(p), pc.size))) {
        return;
    }
    vec3 c;
    if ((pc.flags & DISPLAY_SPLIT) != 0u && uint(p.x) == pc.split_x) {
        c = vec3(1.0);
    } else if ((pc.flags & DISPLAY_SPLIT) != 0u && uint(p.x) < pc.split_x) {
        c = view_color(p, VIEW_COMPOSED_NOISY);
    } else {
        c = view_color(p, pc.view);
    }
    if ((pc.flags & DISPLAY_LINEAR) != 0u) {
        c = srgb_decode3(c);
    }
    imageStore(display, p, vec4(c, 1.0));
}
