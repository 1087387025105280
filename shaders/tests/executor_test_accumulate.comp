#version 460
// Executor test pass: read-modify-write of a storage image, img += in * a.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 20) uniform texture2D in_texture;
layout(set = 0, binding = 3, r32f) uniform image2D accum_image;
layout(set = 1, binding = 0) uniform sampler nearest_clamp;
layout(set = 1, binding = 2) uniform Constants {
    vec4 params;
    uvec4 size;
};

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(p, ivec2(size.xy)))) {
        return;
    }
    float x = texelFetch(sampler2D(in_texture, nearest_clamp), p, 0).r;
    imageStore(accum_image, p, imageLoad(accum_image, p) + vec4(x * params.x));
}
