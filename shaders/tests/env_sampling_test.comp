#version 460
// The environment map's alias-table sampler against its pdf, on the GPU code
// itself (tests/sampling.rs): draws directions with sample_env, or evaluates
// env_pdf at the centre of every texel.
// scene.glsl declares the TLAS (not used here), so the kernel needs ray queries.
#extension GL_EXT_ray_query : require

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

#include "include/lights.glsl"

// The ray-counter binding (not used by this kernel otherwise) holds the output.
layout(set = 0, binding = 14, std430) writeonly buffer Outputs { vec4 outputs[]; };
layout(push_constant) uniform Push {
    uint count;
    uint mode;  // 0: sample; 1: env_pdf at every texel's centre
    uint seed;
    uint unused;
} pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) {
        return;
    }
    if (pc.mode == 0u) {
        Rng rng = rng_init(uvec2(i, 0u), 1u, i, pc.seed);
        float pdf;
        vec3 d = sample_env(rng, pdf);
        // The pdf the sampler returns, and the one the MIS path computes.
        outputs[i] = vec4(d, pdf);
        outputs[pc.count + i] = vec4(env_pdf(d), 0.0, 0.0, 0.0);
        return;
    }
    // Mode 1: env_pdf at the centre of texel i (row-major), through the same
    // uv-to-direction mapping the sampler uses.
    uint w = frame.env_width;
    vec2 uv = (vec2(i % w, i / w) + 0.5) / vec2(w, frame.env_height);
    outputs[i] = vec4(env_pdf(env_direction(uv)), 0.0, 0.0, 0.0);
}
