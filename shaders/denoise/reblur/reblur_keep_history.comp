#version 460
// ReBLUR-style end of frame: keeps what the next frame reprojects from — the
// stabilized history (written to transients by the stabilization, which reads
// the kept one at reprojected positions) and this frame's guides. One copy
// each instead of ping-pong pairs: 24 bytes a pixel less. When TAA is the
// stabilizer no stabilization runs, and the output is kept in its place.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/reblur_common.glsl"

layout(set = 0, binding = 20) uniform texture2D stab_diff;
layout(set = 0, binding = 21) uniform texture2D stab_spec;
layout(set = 0, binding = 22) uniform texture2D in_viewz;
layout(set = 0, binding = 23) uniform texture2D in_normal_roughness;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D kept_stab_diff;
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D kept_stab_spec;
layout(set = 0, binding = 5, r32f) uniform writeonly image2D kept_viewz;
layout(set = 0, binding = 6, rgb10_a2) uniform writeonly image2D kept_normal; // the input's packing

// pass_kind of the frames whose stabilized history is the output itself.
const uint KEEP_OUTPUT = 3u;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    // The output kept as a one-frame stabilized history (alpha: its length),
    // for when the stabilization runs again (TAA turned off).
    bool output_kept = rc.pass_kind == KEEP_OUTPUT;
    vec4 d = texelFetch(sampler2D(stab_diff, nearest_clamp), p, 0);
    imageStore(kept_stab_diff, p, f16_round(output_kept ? vec4(d.rgb, 1.0) : d));
    if (DENOISE_SPECULAR) {
        vec4 s = texelFetch(sampler2D(stab_spec, nearest_clamp), p, 0);
        imageStore(kept_stab_spec, p, f16_round(output_kept ? vec4(s.rgb, 1.0) : s));
    }
    float z = load_view_z(in_viewz, p);
    if (!sky_keeps_guides(z)) {
        imageStore(kept_viewz, p, vec4(z));
        imageStore(kept_normal, p, texelFetch(sampler2D(in_normal_roughness, nearest_clamp), p, 0));
    }
}
