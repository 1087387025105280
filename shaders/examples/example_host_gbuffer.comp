#version 460
// The G-buffer pass of examples/denoise_own_gbuffer.rs: a host engine's own
// compute pass (not one of vk-denoise's), which fills NRD's inputs for an
// analytic scene and hands them to a vk-denoise denoiser alone. A unit sphere
// resting on a checkered ground plane under a uniform white sky; each pixel
// traces one cosine-distributed ambient-occlusion ray per frame, so its
// demodulated diffuse signal is the sky's visibility (1 or 0), whose mean on
// the plane is known in closed form (1 - 1/d^3, d the distance to the centre).
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#define NRD_ENCODING_NO_FRAME
#include "include/nrd_encoding.glsl"

layout(set = 0, binding = 0, rgba16f) uniform writeonly image2D out_mv;
layout(set = 0, binding = 1, rgb10_a2) uniform writeonly image2D out_normal_roughness;
layout(set = 0, binding = 2, r32f) uniform writeonly image2D out_viewz;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff_radiance_hitdist;
layout(set = 0, binding = 4, rgba8) uniform writeonly image2D out_albedo;

layout(push_constant, std430) uniform HostConstants {
    vec4 cam_position;
    vec4 cam_forward;
    vec4 cam_right;
    vec4 cam_up;
    uvec2 size;
    uint frame_index;
    float tan_half_fov_y;
} pc;

const vec3 SPHERE = vec3(0.0, 1.0, 0.0);

uint hash(uint x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

float random(inout uint state) {
    state = hash(state);
    return float(state >> 8) / 16777216.0;
}

// Distance along the ray to the scene (sphere, then the plane y = 0), or -1.
float intersect(vec3 o, vec3 d, out vec3 n) {
    vec3 oc = o - SPHERE;
    float b = dot(oc, d);
    float c = dot(oc, oc) - 1.0;
    float disc = b * b - c;
    if (disc > 0.0) {
        float t = -b - sqrt(disc);
        if (t > 1e-4) {
            n = normalize(o + t * d - SPHERE);
            return t;
        }
    }
    if (d.y < 0.0 && o.y > 0.0) {
        n = vec3(0.0, 1.0, 0.0);
        return -o.y / d.y;
    }
    return -1.0;
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(uvec2(p), pc.size))) {
        return;
    }
    float aspect = float(pc.size.x) / float(pc.size.y);
    vec2 ndc = (vec2(p) + 0.5) / vec2(pc.size) * 2.0 - 1.0;
    vec3 d = normalize(pc.cam_forward.xyz + ndc.x * pc.tan_half_fov_y * aspect * pc.cam_right.xyz
                       - ndc.y * pc.tan_half_fov_y * pc.cam_up.xyz);
    vec3 n;
    float t = intersect(pc.cam_position.xyz, d, n);
    // A static camera and scene: no motion.
    imageStore(out_mv, p, vec4(0.0));
    if (t < 0.0) {
        imageStore(out_normal_roughness, p, pack_normal_roughness(-d, 1.0, 0.0));
        imageStore(out_viewz, p, vec4(NRD_INF));
        imageStore(out_diff_radiance_hitdist, p, vec4(0.0));
        imageStore(out_albedo, p, vec4(0.0));
        return;
    }
    vec3 x = pc.cam_position.xyz + t * d;
    float view_z = dot(x - pc.cam_position.xyz, pc.cam_forward.xyz);
    // One cosine-distributed ray about n: the sky's visibility, and how far
    // the occluder is (RELAX packing: world units; the sky as far as fp16 goes).
    uint state = hash(uint(p.x) + uint(p.y) * pc.size.x + pc.frame_index * 0x9e3779b9u);
    float u1 = random(state), u2 = random(state);
    float r = sqrt(u1), phi = 6.2831853 * u2;
    vec3 a = abs(n.x) > 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 tx = normalize(cross(a, n)), ty = cross(n, tx);
    vec3 l = normalize(tx * r * cos(phi) + ty * r * sin(phi) + n * sqrt(max(1.0 - u1, 0.0)));
    vec3 ignored;
    float hit = intersect(x + n * 1e-3, l, ignored);
    float visible = hit < 0.0 ? 1.0 : 0.0;
    bool plane = n.y > 0.999 && x.y < 1e-3;
    vec3 albedo = plane ? (((int(floor(x.x)) + int(floor(x.z))) & 1) == 0 ? vec3(0.8) : vec3(0.35)) : vec3(0.7, 0.3, 0.2);
    imageStore(out_normal_roughness, p, pack_normal_roughness(n, 1.0, 0.0));
    imageStore(out_viewz, p, vec4(view_z));
    imageStore(out_diff_radiance_hitdist, p, vec4(vec3(visible), hit < 0.0 ? FP16_MAX : hit));
    imageStore(out_albedo, p, vec4(albedo, plane ? 1.0 : 0.0));
}
