#version 460
// The noisy composition beside a denoised one (the viewer's split screen):
// compose.comp's pass, writing COMPOSED_NOISY.
#extension GL_EXT_scalar_block_layout : require

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#define COMPOSE_OUT_BINDING 27
#include "include/compose.glsl"

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, frame.image_size))) {
        return;
    }
    compose_pixel(pixel);
}
