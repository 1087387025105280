// The stand-in's constant buffer: 128 32-bit words, laid out as nrd-sys's
// `stand_in::words` says; the report pass copies it out word for word.
#extension GL_EXT_samplerless_texture_functions : require
// Storage images without a format, as NRD's shaders use them.
#extension GL_EXT_shader_image_load_formatted : require

layout(set = 1, binding = 0) uniform sampler nearest_clamp;
layout(set = 1, binding = 1) uniform sampler linear_clamp;
layout(set = 1, binding = 2) uniform Constants {
    uvec4 words[32];
};

uint word(uint i) { return words[i >> 2][i & 3u]; }
float fword(uint i) { return uintBitsToFloat(word(i)); }

// Word indices (see `Constants` in src/lib.rs).
const uint W_MV_SCALE = 80u;
const uint W_RESOURCE_SIZE = 87u;
const uint W_DENOISING_RANGE = 97u;
const uint W_RESTART = 104u;

uvec2 resource_size() { return uvec2(word(W_RESOURCE_SIZE), word(W_RESOURCE_SIZE + 1u)); }
