#version 460
// Exposure, a display transform (include/tonemap.glsl) and the sRGB OETF,
// from the frame's HDR result into the 8-bit output.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

#include "include/post.glsl"
#include "include/tonemap.glsl"

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!post_inside(p)) {
        return;
    }
    // Without TAA its pass does not run: the composition is the frame.
    vec4 frame = (pc.flags & POST_TAA) != 0u ? imageLoad(taa_out, p) : imageLoad(in_composed, p);
    vec3 c = finite_or_zero(frame.rgb) * pc.exposure;
    vec3 t = tonemap(c, pc.tonemapper);
    imageStore(final_out, p, vec4(srgb_oetf(t.r), srgb_oetf(t.g), srgb_oetf(t.b), 1.0));
}
