//! NRD encodings round-trip on the GPU through the real formats, within their precision.
use crate::common;

use glam::Vec3;
use vk_denoise::render::selftest::{encoding_round_trip, EncodingCase};
use vk_denoise::render::SignalPacking;

fn cases() -> Vec<EncodingCase> {
    let mut out = Vec::new();
    let mut seed = 1u32;
    let mut rnd = || {
        seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
        (seed >> 8) as f32 / (1u32 << 24) as f32
    };
    for i in 0..1024 {
        let n = Vec3::new(rnd() * 2.0 - 1.0, rnd() * 2.0 - 1.0, rnd() * 2.0 - 1.0)
            .normalize_or(Vec3::Z);
        let n = match i {
            0 => Vec3::Z,
            1 => Vec3::NEG_Z,
            2 => Vec3::X,
            3 => Vec3::NEG_Y,
            _ => n,
        };
        out.push(EncodingCase {
            normal: n.to_array(),
            roughness: if i % 7 == 0 { 0.0 } else { rnd() },
            radiance: [rnd() * 100.0, rnd() * 3.0, rnd() * 0.01],
            hit_t: if i % 11 == 0 { 1e6 } else { rnd() * 50.0 },
            view_z: 0.5 + rnd() * 20.0,
            material_id: (i % 4) as f32,
            pad: [0.0; 2],
        });
    }
    out
}

#[test]
fn normal_roughness_and_radiance_round_trip() {
    let (_lock, ctx) = common::gpu();
    let cases = cases();
    for packing in [SignalPacking::Relax, SignalPacking::REBLUR_DEFAULT] {
        let out = encoding_round_trip(&ctx, &cases, packing).expect("kernel runs");
        let (mut worst_angle, mut worst_rough, mut worst_rad) = (0f32, 0f32, 0f32);
        for (c, r) in cases.iter().zip(&out) {
            let n0 = Vec3::from(c.normal).normalize();
            let n1 = Vec3::from(r.normal);
            worst_angle = worst_angle.max(n0.dot(n1).clamp(-1.0, 1.0).acos().to_degrees());
            // Roughness is stored with a floor of 1.5/512 in 10 bits.
            worst_rough = worst_rough.max((r.roughness - c.roughness.max(1.5 / 512.0)).abs());
            assert_eq!(r.material_id, c.material_id, "material ID");
            // RELAX stores RGB in fp16: each channel to fp16 precision. REBLUR stores
            // YCoCg in fp16: errors scale with the brightest channel.
            let max_c = c.radiance.iter().cloned().fold(0.0f32, f32::max);
            for k in 0..3 {
                let scale = if packing == SignalPacking::Relax {
                    c.radiance[k].max(1e-3)
                } else {
                    max_c.max(1e-3)
                };
                worst_rad = worst_rad.max((r.radiance[k] - c.radiance[k]).abs() / scale);
            }
            match packing {
                SignalPacking::Relax => {
                    let expect = c.hit_t.min(65504.0);
                    assert!(
                        (r.stored_hit - expect).abs() <= expect * 1e-3 + 1e-3,
                        "hitT {} vs {}",
                        r.stored_hit,
                        expect
                    );
                }
                SignalPacking::Reblur { .. } => {
                    assert!((0.0..=1.0).contains(&r.stored_hit));
                    assert!(
                        (r.stored_hit - r.norm_hit_dist).abs() <= 1e-3,
                        "normalized hit distance"
                    );
                    if c.hit_t >= 1e6 {
                        assert_eq!(r.stored_hit, 1.0, "a miss normalizes to 1");
                    }
                }
            }
        }
        println!("{packing:?}: worst normal error {worst_angle:.3} deg, roughness {worst_rough:.5}, radiance {:.4} %", worst_rad * 100.0);
        // 10-bit octahedral: ~0.2 degrees; roughness r = |2Z - 1| with 10-bit Z: half a step
        // of 2/1023; fp16 radiance: ~0.1 %
        // of each channel (RELAX) or of the brightest channel (REBLUR's YCoCg).
        assert!(worst_angle < 0.3, "normal error {worst_angle} deg");
        assert!(
            worst_rough <= 1.0 / 1023.0 + 1e-6,
            "roughness error {worst_rough}"
        );
        let rad_tol = if packing == SignalPacking::Relax {
            0.001
        } else {
            0.002
        };
        assert!(worst_rad < rad_tol, "radiance error {worst_rad}");
    }
    common::assert_no_validation_errors(&ctx);
}
