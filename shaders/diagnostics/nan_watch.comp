#version 460
// The NaN watch: counts the NaN, ±Inf and (when asked) negative texels of one
// image into a slot of a counter buffer. Runs after every pass that writes a
// floating-point image when the watch is on (tests, --nan-watch).
#extension GL_EXT_shader_image_load_formatted : require
layout(local_size_x = 8, local_size_y = 8) in;

// No format qualifier: one pipeline reads every float format.
layout(set = 0, binding = 0) uniform readonly image2D watched;
layout(set = 0, binding = 1) buffer Counts { uint counts[]; };

layout(push_constant) uniform Watch {
    uint slot;
    uint check_negative;
} watch;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(p, imageSize(watched)))) {
        return;
    }
    vec4 v = imageLoad(watched, p);
    // Atomics only where something is wrong: a clean image costs loads alone.
    if (any(isnan(v))) {
        atomicAdd(counts[watch.slot * 4u + 0u], 1u);
    }
    if (any(isinf(v))) {
        atomicAdd(counts[watch.slot * 4u + 1u], 1u);
    }
    if (watch.check_negative != 0u && any(lessThan(v, vec4(0.0)))) {
        atomicAdd(counts[watch.slot * 4u + 2u], 1u);
    }
}
