// The pre-pass both denoisers run (reblur_prepass.comp, relax_prepass.comp):
// a Poisson-disk blur of the raw signals before they enter the history, its
// radius scaled by the hit-distance factor (estimated first at the full
// radius), so contact detail keeps its sharpness. The including entry point
// defines, before this file, its denoiser's common header and
//   float prepass_hit_dist(float packed, float z, float roughness)
//     the hit distance in world units from the signal's w (its packing);
//   const uint PREPASS_SEED_SCALE
//     the frame index's factor in the disk's rotation seed.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 20) uniform texture2D in_diff;
layout(set = 0, binding = 21) uniform texture2D in_spec;
layout(set = 0, binding = 22) uniform texture2D in_viewz;
layout(set = 0, binding = 23) uniform texture2D in_normal_roughness;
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
    float angle = hash_pixel(p, rc.frame_index * PREPASS_SEED_SCALE) * 6.2831853;

    float rd = rc.diff_prepass_radius;
    float hd = prepass_hit_dist(poisson_blur(in_diff, in_viewz, in_normal_roughness, p, x, nr, z, rd, false, angle).w, z, 1.0);
    vec4 d = poisson_blur(in_diff, in_viewz, in_normal_roughness, p, x, nr, z, rd * hit_distance_factor(hd, z), false, angle);
    imageStore(out_diff, p, f16_round(d));
    if (DENOISE_SPECULAR) {
        float rs = rc.spec_prepass_radius * min(specular_lobe_tan(nr.w), 1.0);
        float hs = prepass_hit_dist(poisson_blur(in_spec, in_viewz, in_normal_roughness, p, x, nr, z, rs, true, angle).w, z, nr.w);
        vec4 s = poisson_blur(in_spec, in_viewz, in_normal_roughness, p, x, nr, z, rs * hit_distance_factor(hs, z), true, angle);
        imageStore(out_spec, p, f16_round(s));
    }
}
