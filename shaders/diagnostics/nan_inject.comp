#version 460
// Test hook of the NaN watch: writes a NaN into one texel of an image right
// after the pass that wrote it, so a test can check that the watch sees it.
layout(local_size_x = 1) in;

layout(set = 0, binding = 0) uniform writeonly image2D target;

void main() {
    imageStore(target, ivec2(0), vec4(uintBitsToFloat(0x7fc00000u)));
}
