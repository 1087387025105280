#version 460
// Composition: direct + remodulated diffuse and specular signals → HDR radiance.
// The signals may be the noisy inputs or a denoiser's outputs (same packing).
// compose_noisy.comp is the same pass writing the noisy composition beside.
#extension GL_EXT_scalar_block_layout : require

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#define COMPOSE_OUT_BINDING 23
#include "include/compose.glsl"

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, frame.image_size))) {
        return;
    }
    compose_pixel(pixel);
}
