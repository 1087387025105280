//! The display transforms on the GPU: each maps 0 to 0, stays in [0, 1] and
//! is monotonic, for grey and for each primary, from 0 to 10⁴.
use crate::common;

use vk_denoise::render::selftest::tonemap_curve;
use vk_denoise::render::Tonemapper;

#[test]
fn tonemappers_map_zero_to_zero_and_are_monotonic() {
    let (_lock, ctx) = common::gpu();
    // 0, then a log ramp from 1e-4 to 1e4.
    let ramp: Vec<f32> = std::iter::once(0.0)
        .chain((0..=800).map(|i| 10f32.powf(-4.0 + i as f32 / 100.0)))
        .collect();
    for op in Tonemapper::ALL {
        for (name, dir) in [
            ("grey", [1.0, 1.0, 1.0]),
            ("red", [1.0, 0.0, 0.0]),
            ("green", [0.0, 1.0, 0.0]),
            ("blue", [0.0, 0.0, 1.0]),
        ] {
            let inputs: Vec<[f32; 3]> = ramp.iter().map(|v| dir.map(|d| d * v)).collect();
            let out = tonemap_curve(&ctx, &inputs, op.index()).unwrap();
            let lum = |c: &[f32; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
            assert!(
                out[0].iter().all(|c| c.abs() < 1e-6),
                "{}: 0 maps to {:?}",
                op.name(),
                out[0]
            );
            for c in &out {
                assert!(
                    c.iter().all(|v| (0.0..=1.0).contains(v)),
                    "{}: {c:?}",
                    op.name()
                );
            }
            for (i, w) in out.windows(2).enumerate() {
                assert!(
                    lum(&w[1]) >= lum(&w[0]) - 1e-6,
                    "{} ({name}): not monotonic at {} → {}: {:?} then {:?}",
                    op.name(),
                    ramp[i],
                    ramp[i + 1],
                    w[0],
                    w[1]
                );
            }
            let top = lum(out.last().unwrap());
            println!(
                "{} ({name}): f(1) luminance {:.3}, f(1e4) {top:.3}",
                op.name(),
                lum(&out[401])
            );
        }
    }
    common::assert_no_validation_errors(&ctx);
}
