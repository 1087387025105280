// Composition of the real-time frame: remodulates the (noisy or denoised)
// diffuse and specular signals with the factors the trace pass divided by,
// computed from the same stored G-buffer values, and adds direct lighting.
#ifndef COMPOSE_GLSL
#define COMPOSE_GLSL

#include "common.glsl"
#include "frame.glsl"
#include "nrd_encoding.glsl"

layout(set = 0, binding = 15, rgba16f) uniform readonly image2D in_diff_radiance_hitdist;
layout(set = 0, binding = 16, rgba16f) uniform readonly image2D in_spec_radiance_hitdist;
layout(set = 0, binding = 17, rgb10_a2) uniform readonly image2D in_normal_roughness;
layout(set = 0, binding = 20, rgba16f) uniform readonly image2D in_direct;
layout(set = 0, binding = 21, rgba8) uniform readonly image2D in_basecolor_metalness;
layout(set = 0, binding = 22, rgba8) uniform readonly image2D in_layer_factors;
layout(set = 0, binding = 24, rgba16f) uniform readonly image2D out_diff_radiance_hitdist;
layout(set = 0, binding = 25, rgba16f) uniform readonly image2D out_spec_radiance_hitdist;
// The pass's output: COMPOSED (23) or, in compose_noisy.comp, COMPOSED_NOISY
// (27); each pipeline writes only its own.
layout(set = 0, binding = COMPOSE_OUT_BINDING, rgba32f) uniform writeonly image2D out_composed;

// Which signals a composition pass remodulates (src/render/realtime.rs:
// ComposeSources): the denoiser's outputs or the noisy inputs.
#define COMPOSE_DENOISED_DIFFUSE 1u
#define COMPOSE_DENOISED_SPECULAR 2u
layout(push_constant) uniform ComposeConstants {
    uint sample_base;
    uint sample_count;
    uint sources;
} compose_pass;

void compose_pixel(uvec2 pixel) {
    ivec2 ip = ivec2(pixel);
    vec4 direct = imageLoad(in_direct, ip);
    vec3 color = direct.rgb;
    if (direct.a > 0.0) {
        vec4 nr = imageLoad(in_normal_roughness, ip);
        vec4 bm = imageLoad(in_basecolor_metalness, ip);
        float roughness, material_id;
        vec3 n = unpack_normal_roughness(nr, roughness, material_id);
        vec3 dir0 = camera_ray_dir(vec2(pixel) + 0.5 + frame.jitter);
        vec3 diffuse_factor, specular_factor;
        vec3 layers = imageLoad(in_layer_factors, ip).xyz;
        material_factors(srgb_decode3(bm.rgb), bm.a, roughness, abs(dot(n, -dir0)), layers, diffuse_factor,
                         specular_factor);
        uint src = compose_pass.sources;
        vec4 d = (src & COMPOSE_DENOISED_DIFFUSE) != 0u ? imageLoad(out_diff_radiance_hitdist, ip)
                                                         : imageLoad(in_diff_radiance_hitdist, ip);
        vec4 s = (src & COMPOSE_DENOISED_SPECULAR) != 0u ? imageLoad(out_spec_radiance_hitdist, ip)
                                                          : imageLoad(in_spec_radiance_hitdist, ip);
        vec3 diff = unpack_signal_radiance(d);
        vec3 spec = unpack_signal_radiance(s);
        color += diff * diffuse_factor + spec * specular_factor;
    }
    imageStore(out_composed, ip, vec4(color, 1.0));
}

#endif
