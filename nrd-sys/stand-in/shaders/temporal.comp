#version 460
// The stand-in's temporal pass: blends the noisy signals into the history
// (ping-pong pool entries, reprojected with IN_MV and the motion-vector
// scale), counts the history length (R8), and writes a half-resolution
// luminance into the transient pool. MV_STORAGE binds IN_MV as a storage
// image, as NRD's REBLUR does in its temporal stabilisation.
#include "common.glsl"
layout(local_size_x = 16, local_size_y = 16) in;

#ifndef MV_STORAGE
layout(set = 0, binding = 20) uniform texture2D in_mv;
#define TEXTURE0 21
#else
#define TEXTURE0 20
#endif
layout(set = 0, binding = TEXTURE0 + 0) uniform texture2D in_normal_roughness;
layout(set = 0, binding = TEXTURE0 + 1) uniform texture2D in_viewz;
layout(set = 0, binding = TEXTURE0 + 2) uniform texture2D in_diff;
layout(set = 0, binding = TEXTURE0 + 3) uniform texture2D in_spec;
layout(set = 0, binding = TEXTURE0 + 4) uniform texture2D history_diff_prev;
layout(set = 0, binding = TEXTURE0 + 5) uniform texture2D history_spec_prev;
layout(set = 0, binding = 3) uniform writeonly image2D history_diff;
layout(set = 0, binding = 4) uniform writeonly image2D history_spec;
layout(set = 0, binding = 5) uniform image2D history_length;
layout(set = 0, binding = 6) uniform writeonly image2D half_luminance;
#ifdef MV_STORAGE
layout(set = 0, binding = 7) uniform readonly image2D in_mv;
#endif

vec4 load_mv(ivec2 p) {
#ifdef MV_STORAGE
    return imageLoad(in_mv, p);
#else
    return texelFetch(in_mv, p, 0);
#endif
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    uvec2 size = resource_size();
    if (any(greaterThanEqual(uvec2(p), size))) {
        return;
    }
    vec4 diff = texelFetch(in_diff, p, 0);
    vec4 spec = texelFetch(in_spec, p, 0);
    float z = texelFetch(in_viewz, p, 0).x;
    bool sky = abs(z) > fword(W_DENOISING_RANGE);
    vec2 mv_scale = vec2(fword(W_MV_SCALE), fword(W_MV_SCALE + 1u));
    vec2 uv = (vec2(p) + 0.5) / vec2(size);
    vec2 uv_prev = uv + load_mv(p).xy * mv_scale;
    bool inside = all(greaterThanEqual(uv_prev, vec2(0.0))) && all(lessThan(uv_prev, vec2(1.0)));
    float n = imageLoad(history_length, p).x * 255.0;
    if (word(W_RESTART) != 0u || !inside || sky) {
        n = 0.0;
    }
    vec4 prev_diff = textureLod(sampler2D(history_diff_prev, linear_clamp), uv_prev, 0.0);
    vec4 prev_spec = textureLod(sampler2D(history_spec_prev, linear_clamp), uv_prev, 0.0);
    float a = 1.0 / (min(n, 15.0) + 1.0);
    imageStore(history_diff, p, mix(prev_diff, diff, a));
    imageStore(history_spec, p, mix(prev_spec, spec, a));
    imageStore(history_length, p, vec4(min(n + 1.0, 255.0) / 255.0));
    // The roughness channel keeps IN_NORMAL_ROUGHNESS bound and read.
    float roughness = texelFetch(in_normal_roughness, p, 0).w;
    if ((p.x & 1) == 0 && (p.y & 1) == 0) {
        float lum = dot(diff.rgb + spec.rgb, vec3(0.2126, 0.7152, 0.0722));
        imageStore(half_luminance, p >> 1, vec4(lum + 0.0 * roughness));
    }
}
