// The reference renderer's per-pixel work: accumulate path-traced samples.
#ifndef REFERENCE_GLSL
#define REFERENCE_GLSL

#include "integrator.glsl"

layout(set = 0, binding = 12, rgba32f) uniform image2D accum_image;

// Adds this pass's samples of one pixel to the accumulation image.
// RGB holds the radiance sum, A the number of non-finite samples dropped.
// (Starting the next sample in a lane whose path ended, path regeneration, was
// measured on lavapipe with the same images: no faster, so the loop stays plain.)
void render_pixel(uvec2 pixel) {
    vec3 sum = vec3(0.0);
    float dropped = 0.0;
    for (uint k = 0u; k < pass.sample_count; ++k) {
        uint sample_index = pass.sample_base + k;
        Rng rng = (frame.flags & FLAG_INDEPENDENT_SAMPLES) != 0u
                      ? rng_init(pixel, frame.image_size.x, sample_index, frame.seed)
                      : rng_init_sobol(pixel, frame.image_size.x, sample_index, frame.seed);
        vec2 jitter = rng_next2(rng);
        if ((frame.flags & FLAG_PIXEL_CENTRE) != 0u) {
            jitter = vec2(0.5);
        }
        vec3 dir = camera_ray_dir(vec2(pixel) + jitter);
        float first_t;
        vec3 l = trace_path(frame.cam_position, dir, 0.0, true, 0u, 0.0, media_none(), rng, first_t);
        if (any(isnan(l)) || any(isinf(l))) {
            dropped += 1.0;
        } else {
            sum += l;
        }
    }
    vec4 prev = pass.sample_base == 0u ? vec4(0.0) : imageLoad(accum_image, ivec2(pixel));
    imageStore(accum_image, ivec2(pixel), prev + vec4(sum, dropped));
    atomicAdd(ray_count, rays_traced);
    profile_flush();
}

#endif
