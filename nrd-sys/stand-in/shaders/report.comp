#version 460
// The stand-in's report (with CommonSettings::enableValidation): writes into
// OUT_VALIDATION (RGBA8) what it was given, one 32-bit word per texel (the
// bytes as the four UNORM channels), in row-major order:
//   words 0..127     the constant buffer, word for word;
//   128 + 16k + ..   for texture binding k: its width, its height, then the
//                    texels at three probe points (0,0), (w/2,h/3), (w-1,h-1)
//                    as float bits (RGBA each).
// A test reads it back and checks every value against what the CPU knows.
#include "common.glsl"
layout(local_size_x = 64) in;

const int BINDINGS = 13;
// One binding per probed texture, as NRD's shaders declare their registers.
layout(set = 0, binding = 20) uniform texture2D probed0;
layout(set = 0, binding = 21) uniform texture2D probed1;
layout(set = 0, binding = 22) uniform texture2D probed2;
layout(set = 0, binding = 23) uniform texture2D probed3;
layout(set = 0, binding = 24) uniform texture2D probed4;
layout(set = 0, binding = 25) uniform texture2D probed5;
layout(set = 0, binding = 26) uniform texture2D probed6;
layout(set = 0, binding = 27) uniform texture2D probed7;
layout(set = 0, binding = 28) uniform texture2D probed8;
layout(set = 0, binding = 29) uniform texture2D probed9;
layout(set = 0, binding = 30) uniform texture2D probed10;
layout(set = 0, binding = 31) uniform texture2D probed11;
layout(set = 0, binding = 32) uniform texture2D probed12;
layout(set = 0, binding = 3) uniform writeonly image2D out_validation;

void put(uint i, uint value) {
    int w = imageSize(out_validation).x;
    imageStore(out_validation, ivec2(int(i) % w, int(i) / w), unpackUnorm4x8(value));
}

// Binding k's size and probe texels (a macro: separate bindings cannot be indexed).
#define REPORT(tex, k)                                                                  \
    {                                                                                   \
        ivec2 size = textureSize(tex, 0);                                               \
        uint base = 128u + 16u * uint(k);                                               \
        put(base, uint(size.x));                                                        \
        put(base + 1u, uint(size.y));                                                   \
        ivec2 probes[3] = ivec2[3](ivec2(0), ivec2(size.x / 2, size.y / 3), size - 1);  \
        for (int j = 0; j < 3; j++) {                                                   \
            vec4 v = texelFetch(tex, probes[j], 0);                                     \
            for (int c = 0; c < 4; c++) {                                               \
                put(base + 2u + uint(4 * j + c), floatBitsToUint(v[c]));                \
            }                                                                           \
        }                                                                               \
    }

void main() {
    uint t = gl_LocalInvocationID.x;
    for (uint i = t; i < 128u; i += 64u) {
        put(i, word(i));
    }
    if (t == 0u) {
        REPORT(probed0, 0);
        REPORT(probed1, 1);
        REPORT(probed2, 2);
        REPORT(probed3, 3);
        REPORT(probed4, 4);
        REPORT(probed5, 5);
        REPORT(probed6, 6);
        REPORT(probed7, 7);
        REPORT(probed8, 8);
        REPORT(probed9, 9);
        REPORT(probed10, 10);
        REPORT(probed11, 11);
        REPORT(probed12, 12);
    }
}
