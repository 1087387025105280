#version 460
// Round trip of NRD's encodings through the real storage formats (test kernel):
// phase 0 packs into R10G10B10A2 / RGBA16F images, phase 1 reads and unpacks.
#extension GL_EXT_scalar_block_layout : require

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

#include "include/nrd_encoding.glsl"

struct EncodingCase {
    vec3 normal;
    float roughness;
    vec3 radiance;
    float hit_t;
    float view_z;
    float material_id;
    float pad0;
    float pad1;
};

layout(set = 0, binding = 2, scalar) readonly buffer Cases { EncodingCase cases[]; };
layout(set = 0, binding = 3, scalar) buffer Results { vec4 results[]; };
layout(set = 0, binding = 15, rgba16f) uniform image2D signal_image;
layout(set = 0, binding = 17, rgb10_a2) uniform image2D normal_roughness_image;

layout(push_constant) uniform PassConstants {
    uint phase;
    uint count;
} pass;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pass.count) {
        return;
    }
    ivec2 p = ivec2(i % 64u, i / 64u);
    EncodingCase c = cases[i];
    if (pass.phase == 0u) {
        imageStore(normal_roughness_image, p, pack_normal_roughness(normalize(c.normal), c.roughness, c.material_id));
        imageStore(signal_image, p, pack_signal(c.radiance, c.hit_t, c.view_z, c.roughness));
    } else {
        float roughness, material_id;
        vec3 n = unpack_normal_roughness(imageLoad(normal_roughness_image, p), roughness, material_id);
        vec4 s = imageLoad(signal_image, p);
        results[i * 3u + 0u] = vec4(n, roughness);
        results[i * 3u + 1u] = vec4(unpack_signal_radiance(s), s.w);
        results[i * 3u + 2u] = vec4(material_id, reblur_norm_hit_dist(c.hit_t, c.view_z, c.roughness), 0.0, 0.0);
    }
}
