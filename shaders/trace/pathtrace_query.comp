#version 460
// Reference path tracer, ray-query backend (compute).
#extension GL_EXT_ray_query : require

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/trace_query.glsl"
#include "include/reference.glsl"

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, frame.image_size))) {
        return;
    }
    render_pixel(pixel);
}
