#version 460
// The emissive-triangle sampler against its pdf, on the GPU code itself
// (tests/sampling.rs): from a shading point, draws light samples with
// sample_emissive and traces each sampled direction, so the test sees which
// triangle and point it reaches and the pdf that BSDF-sampled paths give the
// same direction in the MIS weights (emissive_pdf of the hit).
#extension GL_EXT_ray_query : require

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

#include "include/trace_query.glsl"
#include "include/lights.glsl"

// The ray-counter binding (not used by this kernel otherwise) holds the output.
layout(set = 0, binding = 14, std430) writeonly buffer Outputs { vec4 outputs[]; };
layout(push_constant) uniform Push {
    uint count;
    uint seed;
    uint unused0;
    uint unused1;
    vec4 position;  // the shading point (xyz)
} pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) {
        return;
    }
    vec3 p = pc.position.xyz;
    Rng rng = rng_init(uvec2(i, 0u), 1u, i, pc.seed);
    LightSample ls = sample_emissive(p, rng);
    // Per sample: (wi, pdf or -1 when invalid), (pdf of the traced hit or 0,
    // emissive-triangle index of the hit or -1, hit barycentrics),
    // (radiance, 0).
    outputs[3u * i] = vec4(ls.wi, ls.valid ? ls.pdf : -1.0);
    vec4 traced = vec4(0.0, -1.0, 0.0, 0.0);
    HitInfo hit;
    if (trace_closest(p, ls.wi, FLT_MAX, 0u, hit)) {
        int first = geometries[instances[hit.instance].geometry_base + hit.geometry].light_offset;
        if (first >= 0) {
            uint light = uint(first) + hit.primitive;
            EmissiveTriangle tri = emissive_tris[light];
            traced = vec4(emissive_pdf(light, hit.t, abs(dot(tri.normal, ls.wi))), float(light), hit.bary);
        }
    }
    outputs[3u * i + 1u] = traced;
    outputs[3u * i + 2u] = vec4(ls.valid ? ls.li : vec3(0.0), 0.0);
}
