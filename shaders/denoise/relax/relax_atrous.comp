#version 460
// RELAX-style a-trous iteration (see include/relax_atrous.glsl).
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/relax_atrous.glsl"

layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff;
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    vec4 d, s;
    if (atrous_pixel(p, d, s)) {
        imageStore(out_diff, p, f16_round(d));
        if (DENOISE_SPECULAR) {
            imageStore(out_spec, p, f16_round(s));
        }
    }
}
