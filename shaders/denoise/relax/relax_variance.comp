#version 460
// Variance of the accumulated signals: temporal (the history's luminance and
// its accumulated variance) once the history is long enough, else estimated
// spatially over 5x5 with edge stopping.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/relax_common.glsl"

layout(set = 0, binding = 20) uniform texture2D acc_diff;
layout(set = 0, binding = 21) uniform texture2D acc_spec;
layout(set = 0, binding = 22) uniform texture2D history_diff; // rgb + history length
layout(set = 0, binding = 23) uniform texture2D history_spec;
layout(set = 0, binding = 24) uniform texture2D fast_diff;    // rgb + luminance variance
layout(set = 0, binding = 25) uniform texture2D fast_spec;
layout(set = 0, binding = 26) uniform texture2D viewz;
layout(set = 0, binding = 27) uniform texture2D normals;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff; // rgb + variance
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;

const float YOUNG_HISTORY_FRAMES = 16.0;

// The luminance moments (m1, m2) of diffuse (xy) and specular (zw) at q.
vec4 moments(ivec2 q) {
    float md = luma(texelFetch(sampler2D(history_diff, nearest_clamp), q, 0).rgb);
    float vd = texelFetch(sampler2D(fast_diff, nearest_clamp), q, 0).w;
    vec2 s = vec2(0.0);
    if (DENOISE_SPECULAR) {
        float ms = luma(texelFetch(sampler2D(history_spec, nearest_clamp), q, 0).rgb);
        s = vec2(ms, ms * ms + texelFetch(sampler2D(fast_spec, nearest_clamp), q, 0).w);
    }
    return vec4(md, md * md + vd, s);
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    vec4 d = texelFetch(sampler2D(acc_diff, nearest_clamp), p, 0);
    float len = d.w;
    // The accumulated colour averages `len` frames: its noise is the samples'
    // variance over len, so edge stopping tightens as the history converges.
    vec2 var = vec2(texelFetch(sampler2D(fast_diff, nearest_clamp), p, 0).w, 0.0);
    if (DENOISE_SPECULAR) {
        var.y = texelFetch(sampler2D(fast_spec, nearest_clamp), p, 0).w;
    }
    var = max(var, vec2(0.0)) / max(len, 1.0);
    if (len < rc.variance_history_threshold) {
        float z = load_view_z(viewz, p);
        vec3 n = load_normal_roughness(normals, p).xyz;
        vec3 xp = world_position(p, z);
        vec4 sum = vec4(0.0);
        float wsum = 0.0;
        for (int y = -2; y <= 2; ++y) {
            for (int x = -2; x <= 2; ++x) {
                ivec2 q = p + ivec2(x, y);
                if (!inside(q)) {
                    continue;
                }
                float qz = load_view_z(viewz, q);
                vec3 qn = load_normal_roughness(normals, q).xyz;
                float plane = abs(dot(n, world_position(q, qz) - xp)) / (rc.depth_threshold * max(z, MIN_PLANE_DEPTH));
                float w = (qz < 1e5 ? exp(-plane) : 0.0) * pow(max(dot(qn, n), 0.0), rc.phi_normal);
                sum += w * moments(q);
                wsum += w;
            }
        }
        sum /= max(wsum, 1e-6);
        // Boost short histories' variance: few samples underestimate it.
        var = max(vec2(sum.y - sum.x * sum.x, sum.w - sum.z * sum.z), vec2(0.0)) * (4.0 / max(len, 1.0));
    }
    // Young histories (a disocclusion, a camera cut) get a looser luminance
    // stop, so the a-trous blur does what the missing frames cannot.
    var *= 1.0 + 3.0 * max(1.0 - len / YOUNG_HISTORY_FRAMES, 0.0);
    imageStore(out_diff, p, f16_round(vec4(d.rgb, var.x)));
    if (DENOISE_SPECULAR) {
        vec4 s = texelFetch(sampler2D(acc_spec, nearest_clamp), p, 0);
        imageStore(out_spec, p, f16_round(vec4(s.rgb, var.y)));
    }
}
