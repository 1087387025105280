#version 460
// ReBLUR-style history fix: where the history is shorter than a few frames
// (disocclusion), the accumulated signal is replaced by a wide, sparse 5x5
// gather that prefers neighbours with longer histories, so newly revealed
// regions are not left with one frame's noise.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/reblur_common.glsl"

layout(set = 0, binding = 20) uniform texture2D in_diff;
layout(set = 0, binding = 21) uniform texture2D in_spec;
layout(set = 0, binding = 22) uniform texture2D in_viewz;
layout(set = 0, binding = 23) uniform texture2D in_normal_roughness;
layout(set = 0, binding = 24) uniform texture2D data;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff;
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    float z = load_view_z(in_viewz, p);
    if (z >= VIEWZ_SKY) {
        imageStore(out_diff, p, f16_round(load_signal(in_diff, p)));
        if (DENOISE_SPECULAR) {
            imageStore(out_spec, p, f16_round(load_signal(in_spec, p)));
        }
        return;
    }
    vec4 nr = load_normal_roughness(in_normal_roughness, p);
    vec3 x = world_position(p, z);
    vec2 len = texelFetch(sampler2D(data, nearest_clamp), p, 0).xy;
    float stride = rc.max_blur_radius * 0.2;
    imageStore(out_diff, p, f16_round(history_fix_gather(in_diff, in_viewz, in_normal_roughness, data, 0, p, x, nr, z,
                                               len.x, rc.history_fix_frames, stride, false)));
    if (DENOISE_SPECULAR) {
        imageStore(out_spec, p, f16_round(history_fix_gather(in_spec, in_viewz, in_normal_roughness, data, 1, p, x, nr, z,
                                                   len.y, rc.history_fix_frames, stride, true)));
    }
}
