// Camera rays with closest-hit traversal only: the device's raw ray-cast rate
// on the same scene, the ceiling the path tracer's Mrays/s is compared with.
#ifndef RAYCAST_GLSL
#define RAYCAST_GLSL

#include "reference.glsl"

void raycast_pixel(uvec2 pixel) {
    float sum_t = 0.0;
    for (uint k = 0u; k < pass.sample_count; ++k) {
        Rng rng = rng_init(pixel, frame.image_size.x, pass.sample_base + k, frame.seed);
        vec3 dir = camera_ray_dir(vec2(pixel) + rng_next2(rng));
        HitInfo hit;
        rays_traced++;
        if (trace_closest(frame.cam_position, dir, FLT_MAX, 0u, hit)) {
            sum_t += hit.t;
        }
    }
    imageStore(accum_image, ivec2(pixel), vec4(sum_t));
    atomicAdd(ray_count, rays_traced);
}

#endif
