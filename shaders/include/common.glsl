// Constants, random numbers and small math helpers shared by every pass.
#ifndef COMMON_GLSL
#define COMMON_GLSL

#define PI 3.14159265358979323846
#define INV_PI 0.31830988618379067154
#define TWO_PI 6.28318530717958647692
#define FLT_MAX 3.402823466e+38

bool all_finite(vec3 v) {
    return !(any(isnan(v)) || any(isinf(v)));
}

// PCG hash (Jarzynski & Olano, "Hash Functions for GPU Rendering", JCGT 2020).
uint pcg_hash(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

// Per-sample random stream: seeded from (pixel, sample, user seed) so that a
// render is the same whatever the split of samples into passes.
//
// Two kinds. Independent (rng_init): a PCG stream, white noise in every
// dimension. Low-discrepancy (rng_init_sobol, reference mode's default): each
// draw is one dimension (or a 2-D pair) of a padded, Owen-scrambled Sobol'
// sequence over the pixel's samples (Burley, "Practical Hash-based Owen
// Scrambling", JCGT 2020): the samples of one pixel stratify every pair they
// draw (the pixel footprint, the light sample, the BSDF sample of each bounce)
// while a hash of (pixel, dimension) shuffles the sample order per dimension,
// so that dimensions are as independent as white noise. Every draw is still
// uniform on [0, 1), so estimators stay unbiased; only the variance drops.
// `state` advances on every draw either way: it seeds the stochastic alpha test.
struct Rng {
    uint state;
    uint sample_index;
    uint pixel_seed;
    uint dimension;
    bool sobol;
};

Rng rng_init(uvec2 pixel, uint width, uint sample_index, uint seed) {
    Rng r;
    r.state = pcg_hash(pixel.y * width + pixel.x + pcg_hash(sample_index + pcg_hash(seed)));
    r.sample_index = sample_index;
    r.pixel_seed = 0u;
    r.dimension = 0u;
    r.sobol = false;
    return r;
}

Rng rng_init_sobol(uvec2 pixel, uint width, uint sample_index, uint seed) {
    Rng r = rng_init(pixel, width, sample_index, seed);
    r.pixel_seed = pcg_hash(pixel.y * width + pixel.x + pcg_hash(seed ^ 0x5bd1e995u));
    r.sobol = true;
    return r;
}

// A Sobol' stream drawn from one sequence shared by every pixel (scrambled by
// `sequence_seed`, not by the pixel): the caller picks which of its samples
// the pixel takes (see screen_order).
Rng rng_init_sobol_shared(uvec2 pixel, uint width, uint sample_index, uint sequence_seed) {
    Rng r = rng_init(pixel, width, sample_index, sequence_seed);
    r.pixel_seed = sequence_seed;
    r.sobol = true;
    return r;
}

// The pixel's place in a quadtree (Morton) order over the screen whose every
// node permutes its four children by a hash of the node (Ahmed and Wonka,
// "Screen-space blue-noise diffusion of Monte Carlo sampling error via
// hierarchical ordering of pixels", 2020): neighbours get consecutive
// indices, so consecutive blocks of one Sobol' sequence land side by side and
// every 2x2, 4x4, ... tile holds a stratified set. 12 levels: 4096 pixels a
// side before the order repeats.
uint screen_order(uvec2 p, uint seed) {
    uint order = 0u;
    uint node = 1u;
    for (int level = 11; level >= 0; --level) {
        uint quadrant = ((p.x >> uint(level)) & 1u) | (((p.y >> uint(level)) & 1u) << 1u);
        uint flip = pcg_hash(node ^ seed) & 3u;
        node = (node << 2u) | quadrant;
        order = (order << 2u) | (quadrant ^ flip);
    }
    return order;
}

// Laine and Karras' hash permutation: a nested uniform scramble of the bits
// read from the least significant up (each bit flipped by a hash of the lower ones).
uint laine_karras_permutation(uint x, uint seed) {
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
}

// Owen scrambling of a 32-bit fraction (most significant bit first).
uint owen_scramble(uint x, uint seed) {
    return bitfieldReverse(laine_karras_permutation(bitfieldReverse(x), seed));
}

// Sobol' dimension 1 (the Pascal matrix): direction numbers v_{k+1} = v_k ^ (v_k >> 1).
uint sobol_dimension1(uint index) {
    uint x = 0u;
    uint v = 0x80000000u;
    for (uint bit = 0u; bit < 32u; ++bit) {
        if ((index & (1u << bit)) != 0u) {
            x ^= v;
        }
        v ^= v >> 1u;
    }
    return x;
}

float unit_float(uint x) {
    return float(x >> 8u) * (1.0 / 16777216.0);
}

void rng_advance(inout Rng r) {
    r.state = r.state * 747796405u + 2891336453u;
}

// One dimension of the pixel's padded Owen-scrambled Sobol' sequence:
// (dimension 0, dimension 1) of the sample, its order shuffled per dimension.
uvec2 sobol_draw(inout Rng r) {
    uint seed = pcg_hash(r.pixel_seed ^ pcg_hash(r.dimension));
    r.dimension += 1u;
    uint index = owen_scramble(r.sample_index, seed);
    uint sx = pcg_hash(seed);
    return uvec2(owen_scramble(bitfieldReverse(index), sx), owen_scramble(sobol_dimension1(index), pcg_hash(sx)));
}

// The next dimension as a 32-bit word (rng_next's float is its top 24 bits).
uint rng_next_u32(inout Rng r) {
    rng_advance(r);
    uint word;
    if (r.sobol) {
        word = sobol_draw(r).x;
    } else {
        word = ((r.state >> ((r.state >> 28u) + 4u)) ^ r.state) * 277803737u;
        word = (word >> 22u) ^ word;
    }
    return word;
}

float rng_next(inout Rng r) {
    return unit_float(rng_next_u32(r));
}

vec2 rng_next2(inout Rng r) {
    vec2 u;
    if (r.sobol) {
        rng_advance(r);
        uvec2 x = sobol_draw(r);
        u = vec2(unit_float(x.x), unit_float(x.y));
    } else {
        u.x = rng_next(r);
        u.y = rng_next(r);
    }
    return u;
}

float luminance(vec3 c) {
    return dot(c, vec3(0.2126, 0.7152, 0.0722));
}

float max3(vec3 v) {
    return max(v.x, max(v.y, v.z));
}

// Orthonormal basis around n (Duff et al. 2017, "Building an Orthonormal Basis, Revisited").
void branchless_onb(vec3 n, out vec3 t, out vec3 b) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}

// Moves a ray origin off the surface along the geometric normal, scaled to the
// magnitude of the position (Wächter & Binder, Ray Tracing Gems ch. 6).
// `scale` (the scene's size, at most 1) shrinks the near-origin offsets, which
// are absolute: 1/65536 m would carry a ray through a scene 1e-4 m across.
vec3 offset_ray(vec3 p, vec3 n, float scale) {
    float origin = scale / 32.0;
    float float_scale = scale / 65536.0;
    const float int_scale = 256.0;
    ivec3 of_i = ivec3(int_scale * n);
    vec3 p_i = vec3(
        intBitsToFloat(floatBitsToInt(p.x) + ((p.x < 0.0) ? -of_i.x : of_i.x)),
        intBitsToFloat(floatBitsToInt(p.y) + ((p.y < 0.0) ? -of_i.y : of_i.y)),
        intBitsToFloat(floatBitsToInt(p.z) + ((p.z < 0.0) ? -of_i.z : of_i.z)));
    return vec3(
        abs(p.x) < origin ? p.x + float_scale * n.x : p_i.x,
        abs(p.y) < origin ? p.y + float_scale * n.y : p_i.y,
        abs(p.z) < origin ? p.z + float_scale * n.z : p_i.z);
}

// The normal-incidence Fresnel reflectance ((eta - 1) / (eta + 1))² of an
// interface of relative IOR eta: 0 when index-matched, 1 at eta = 0
// (KHR_materials_ior's "ior 0": a Fresnel term of exactly 1).
float dielectric_f0(float eta) {
    float r = (eta - 1.0) / (eta + 1.0);
    return r * r;
}

// Veach's power heuristic a² / (a² + b²) for the strategy of pdf a, as
// 1 / (1 + (b/a)²): the ratio stays finite where the squares of the raw pdfs
// overflow (a point-like emitter's solid-angle pdf exceeds 1e19), and the
// weight falls to 0 when (b/a)² does. An infinite pdf_a (a delta) weighs 1.
float power_heuristic(float pdf_a, float pdf_b) {
    if (!(pdf_a > 0.0)) {
        return 0.0;
    }
    float r = pdf_b / pdf_a;
    return 1.0 / (1.0 + r * r);
}

// (1 - cos)^5, Schlick's Fresnel weight.
float schlick_weight(float cos_theta) {
    float m = clamp(1.0 - cos_theta, 0.0, 1.0);
    float m2 = m * m;
    return m2 * m2 * m;
}

// The clearcoat layer's IOR is fixed at 1.5 (KHR_materials_clearcoat).
#define CLEARCOAT_F0 0.04

float fresnel_schlick_scalar(float f0, float cos_theta) {
    return f0 + (1.0 - f0) * schlick_weight(cos_theta);
}

vec3 fresnel_schlick(vec3 f0, float cos_theta) {
    return f0 + (1.0 - f0) * schlick_weight(cos_theta);
}

#endif
