// Shared by the built-in denoisers' passes (NRD 4.17 binding convention:
// set 0 storage images from 3, sampled images from 20; set 1 samplers 0/1 and
// constants 2). The including file declares its constant block `rc` with
// `uvec2 size` and DENOISE_CAMERA_FIELDS (denoise_camera.glsl) before
// including this file.
#ifndef DENOISE_COMMON_GLSL
#define DENOISE_COMMON_GLSL

// 32-bit floats rounded to the nearest 16-bit float before an RGBA16F or
// RG16F store. Lavapipe (llvmpipe) converts such stores by truncation, toward
// zero: measured, each store then loses about 3.7e-4 of the value on average,
// and a history blended at 1/30 a frame compounds that to -1.1 % of the
// denoised frame's energy after 64 frames (Cornell box, 128², both denoisers).
// Rounding first makes the store exact on any device (a no-op where the
// hardware already rounds to nearest). f16 subnormals (below 6.1e-5) and
// values beyond the f16 range are left to the store; the result never rounds
// past the largest f16, 65504.
float f16_round(float x) {
    uint b = floatBitsToUint(x);
    uint e = (b >> 23u) & 0xFFu;
    if (e < 113u || e > 142u) {
        return x;
    }
    b += 0xFFFu + ((b >> 13u) & 1u);
    b &= 0xFFFFE000u;
    float r = uintBitsToFloat(b);
    return clamp(r, -65504.0, 65504.0);
}

vec4 f16_round(vec4 v) {
    return vec4(f16_round(v.x), f16_round(v.y), f16_round(v.z), f16_round(v.w));
}

layout(set = 1, binding = 0) uniform sampler nearest_clamp;
layout(set = 1, binding = 1) uniform sampler linear_clamp;

#define VIEWZ_SKY 1e5
// The smallest view depth the plane-distance tests scale by: only a guard
// against z = 0, so that they stay relative to depth at any scene scale (a
// floor of 1 mm loosened them eightfold for a Cornell box 0.1 mm from the
// camera, and relax blurred across its edges).
#define MIN_PLANE_DEPTH 1e-20

// The diffuse-only variants (NRD's REBLUR_DIFFUSE and RELAX_DIFFUSE): with
// this constant false, for a scene without specular lobes, every pass leaves
// the specular signal alone (its images stay bound, neither read nor written)
// and the diffuse computation is the same code as with it on.
layout(constant_id = 0) const bool DENOISE_SPECULAR = true;

bool inside(ivec2 p) {
    return all(greaterThanEqual(p, ivec2(0))) && all(lessThan(p, ivec2(rc.size)));
}

// World position of a pixel's sample from its view depth (unjittered centre).
vec3 world_position(vec2 uv, float view_z) {
    vec2 ndc = uv * 2.0 - 1.0;
    vec3 d = rc.cam_forward.xyz + ndc.x * rc.tan_half_fov_y * rc.aspect * rc.cam_right.xyz
        - ndc.y * rc.tan_half_fov_y * rc.cam_up.xyz;
    return rc.cam_position.xyz + d * view_z;
}

// The sample a pixel holds was taken at its jittered position: reconstruct
// that point, so plane tests are exact on slanted surfaces.
vec3 world_position(ivec2 p, float view_z) {
    return world_position((vec2(p) + 0.5 + rc.jitter.xy) / vec2(rc.size), view_z);
}

// The same with last frame's camera and jitter.
vec3 prev_world_position(ivec2 p, float view_z) {
    vec2 ndc = (vec2(p) + 0.5 + rc.jitter.zw) / vec2(rc.size) * 2.0 - 1.0;
    vec3 d = rc.prev_cam_forward.xyz + ndc.x * rc.tan_half_fov_y * rc.aspect * rc.prev_cam_right.xyz
        - ndc.y * rc.tan_half_fov_y * rc.prev_cam_up.xyz;
    return rc.prev_cam_position.xyz + d * view_z;
}

// UV of a world point through a camera (x < 0 when it is behind it).
vec2 camera_uv(vec3 x, vec4 position, vec4 right, vec4 up, vec4 forward) {
    vec3 v = x - position.xyz;
    float z = dot(v, forward.xyz);
    if (z <= 1e-6) {
        return vec2(-1.0);
    }
    vec2 ndc = vec2(dot(v, right.xyz) / (z * rc.tan_half_fov_y * rc.aspect),
                    -dot(v, up.xyz) / (z * rc.tan_half_fov_y));
    return ndc * 0.5 + 0.5;
}

// Last frame's UV of a world point.
vec2 prev_uv(vec3 x) {
    return camera_uv(x, rc.prev_cam_position, rc.prev_cam_right, rc.prev_cam_up, rc.prev_cam_forward);
}

// World size of one pixel at view depth z.
float pixel_world_size(float view_z) {
    return 2.0 * rc.tan_half_fov_y * view_z / float(rc.size.y);
}

bool finite(vec4 v) {
    return !(any(isnan(v)) || any(isinf(v)));
}

float luma(vec3 c) {
    return dot(c, vec3(0.2126, 0.7152, 0.0722));
}

// NRD 4.17 R10G10B10A2 normal + roughness decode (see nrd_encoding.glsl).
vec4 decode_normal_roughness(vec4 p) {
    float t = 2.0 * p.z - 1.0;
    vec3 n = vec3(p.x - p.y, p.x + p.y - 1.0, 0.0);
    n.z = (t >= 0.0 ? 1.0 : -1.0) * (1.0 - abs(n.x) - abs(n.y));
    return vec4(normalize(n), abs(t));
}

vec3 decode_normal(vec4 p) {
    return decode_normal_roughness(p).xyz;
}

// Guides, sanitised: a non-finite view Z reads as sky, a non-finite normal
// as facing the camera with roughness 1, a non-finite motion as none, so a
// broken input pixel never reaches a weight.
float load_view_z(texture2D t, ivec2 p) {
    float z = texelFetch(sampler2D(t, nearest_clamp), p, 0).r;
    return (isnan(z) || isinf(z) || z <= 0.0) ? 1e6 : z;
}

vec4 load_normal_roughness(texture2D t, ivec2 p) {
    vec4 e = texelFetch(sampler2D(t, nearest_clamp), p, 0);
    vec4 nr = decode_normal_roughness(e);
    return finite(nr) ? nr : vec4(-rc.cam_forward.xyz, 1.0);
}

vec3 load_motion(texture2D t, ivec2 p) {
    vec3 mv = texelFetch(sampler2D(t, nearest_clamp), p, 0).xyz;
    return finite(vec4(mv, 0.0)) ? mv : vec3(0.0);
}

// A signal texel with non-finite channels zeroed (radiance and hit distance).
vec4 load_signal(texture2D t, ivec2 p) {
    vec4 v = texelFetch(sampler2D(t, nearest_clamp), p, 0);
    return vec4(isnan(v.x) || isinf(v.x) ? 0.0 : v.x, isnan(v.y) || isinf(v.y) ? 0.0 : v.y,
                isnan(v.z) || isinf(v.z) ? 0.0 : v.z, isnan(v.w) || isinf(v.w) ? 0.0 : v.w);
}

// Per-pixel, per-frame hash in [0, 1) (rotates the blur kernels).
float hash_pixel(ivec2 p, uint frame) {
    uint h = uint(p.x) * 1973u + uint(p.y) * 9277u + frame * 26699u;
    h = (h ^ 61u) ^ (h >> 16);
    h *= 9u;
    h ^= h >> 4;
    h *= 0x27d4eb2du;
    h ^= h >> 15;
    return float(h >> 8) / 16777216.0;
}

#endif
