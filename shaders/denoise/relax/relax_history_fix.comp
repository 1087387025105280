#version 460
// RELAX-style disocclusion fix: histories shorter than a few frames borrow
// from converged neighbours on the same surface (denoise_filters.glsl) for
// this frame's output. It reads the clamped history and leaves it unfixed:
// fed back, the fix's blur would stay in it for the history's whole length.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/relax_common.glsl"

layout(set = 0, binding = 20) uniform texture2D in_diff; // rgb + history length
layout(set = 0, binding = 21) uniform texture2D in_spec;
layout(set = 0, binding = 22) uniform texture2D in_viewz;
layout(set = 0, binding = 23) uniform texture2D in_normal_roughness;
layout(set = 0, binding = 3, rgba16f) uniform writeonly image2D out_diff; // rgb + history length
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_spec;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) {
        return;
    }
    vec4 d = load_signal(in_diff, p);
    vec4 s = vec4(0.0);
    if (DENOISE_SPECULAR) {
        s = load_signal(in_spec, p);
    }
    float z = load_view_z(in_viewz, p);
    if (z >= VIEWZ_SKY) {
        imageStore(out_diff, p, f16_round(d));
        if (DENOISE_SPECULAR) {
            imageStore(out_spec, p, f16_round(s));
        }
        return;
    }
    vec4 nr = load_normal_roughness(in_normal_roughness, p);
    vec3 x = world_position(p, z);
    vec4 fd = history_fix_gather(in_diff, in_viewz, in_normal_roughness, in_diff, 3, p, x, nr, z,
                                 d.w, rc.history_fix_frames, rc.history_fix_stride, false);
    // The gather averages lengths too; the pixel keeps its own.
    imageStore(out_diff, p, f16_round(vec4(fd.rgb, d.w)));
    if (DENOISE_SPECULAR) {
        vec4 fs = history_fix_gather(in_spec, in_viewz, in_normal_roughness, in_spec, 3, p, x, nr, z,
                                     s.w, rc.history_fix_frames, rc.history_fix_stride, true);
        imageStore(out_spec, p, f16_round(vec4(fs.rgb, s.w)));
    }
}
