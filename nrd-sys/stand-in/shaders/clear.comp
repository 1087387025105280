#version 460
// CLEAR_AND_RESTART: zeroes the permanent pool before the frame's passes,
// as NRD prepends its clear dispatches.
#include "common.glsl"
layout(local_size_x = 16, local_size_y = 16) in;

// One binding per pool entry, as NRD's shaders declare their registers.
layout(set = 0, binding = 3) uniform writeonly image2D pool0;
layout(set = 0, binding = 4) uniform writeonly image2D pool1;
layout(set = 0, binding = 5) uniform writeonly image2D pool2;
layout(set = 0, binding = 6) uniform writeonly image2D pool3;
layout(set = 0, binding = 7) uniform writeonly image2D pool4;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(uvec2(p), resource_size()))) {
        return;
    }
    imageStore(pool0, p, vec4(0.0));
    imageStore(pool1, p, vec4(0.0));
    imageStore(pool2, p, vec4(0.0));
    imageStore(pool3, p, vec4(0.0));
    imageStore(pool4, p, vec4(0.0));
}
