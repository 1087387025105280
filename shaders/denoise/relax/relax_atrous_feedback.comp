#version 460
// First a-trous iteration, which also feeds its result back as the temporal
// history (as SVGF does), keeping the history length in .w.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/relax_atrous.glsl"

layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff;
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;
layout(set = 0, binding = 5, rgba16f) uniform image2D history_diff;
layout(set = 0, binding = 6, rgba16f) uniform image2D history_spec;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    vec4 d, s;
    if (atrous_pixel(p, d, s)) {
        imageStore(out_diff, p, f16_round(d));
        imageStore(history_diff, p, f16_round(vec4(d.rgb, imageLoad(history_diff, p).w)));
        if (DENOISE_SPECULAR) {
            imageStore(out_spec, p, f16_round(s));
            imageStore(history_spec, p, f16_round(vec4(s.rgb, imageLoad(history_spec, p).w)));
        }
    }
}
