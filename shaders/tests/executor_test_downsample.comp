#version 460
// Executor test pass: half-resolution average through the linear-clamp sampler.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 20) uniform texture2D in_texture;
layout(set = 0, binding = 3, r32f) uniform writeonly image2D out_image;
layout(set = 1, binding = 1) uniform sampler linear_clamp;
layout(set = 1, binding = 2) uniform Constants {
    vec4 params;
    uvec4 size; // output size in xy, input size in zw
};

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(p, ivec2(size.xy)))) {
        return;
    }
    // The corner shared by the 2x2 block: bilinear weights 1/4 each.
    vec2 uv = vec2(2 * p + 1) / vec2(size.zw);
    imageStore(out_image, p, vec4(textureLod(sampler2D(in_texture, linear_clamp), uv, 0.0).r));
}
