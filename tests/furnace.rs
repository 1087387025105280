//! White furnace: a Lambert sphere under a uniform environment of radiance 1
//! converges to its albedo everywhere (and the background to exactly 1).
//! The material has no specular layer (KHR_materials_specular factor 0): the
//! glTF BRDF's single-scattering GGX layer is not energy-conserving.
mod common;

use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::procedural::furnace;

fn check(albedo: f32, spp: u32) {
    let (_lock, ctx) = common::gpu();
    let scene = furnace(albedo);
    let settings = RenderSettings::new(64, 64, spp, scene.camera(None).unwrap());
    let out = render_reference(&ctx, &scene, &settings, None, &mut |_, _| {}).expect("render");
    assert_eq!(out.dropped_samples, 0);
    let (mut worst_sphere, mut worst_bg, mut sum, mut n) = (0f32, 0f32, 0f64, 0usize);
    for (i, p) in out.pixels.iter().enumerate() {
        let (x, y) = ((i % 64) as f32 + 0.5 - 32.0, (i / 64) as f32 + 0.5 - 32.0);
        let r = (x * x + y * y).sqrt();
        // The sphere (radius 1 at distance 3.2, 45° fov) covers r < ~24.1 px; skip the silhouette.
        if r < 22.0 {
            for c in p {
                worst_sphere = worst_sphere.max((c / albedo - 1.0).abs());
                sum += *c as f64;
                n += 1;
            }
        } else if r > 27.0 {
            for c in p {
                worst_bg = worst_bg.max((c - 1.0).abs());
            }
        }
    }
    let mean = sum / n as f64;
    // Block means (8x8 pixels) fully inside the sphere: "everywhere" at a scale
    // where the Monte Carlo noise is below the tolerance.
    let mut worst_block = 0f64;
    for by in 0..8 {
        for bx in 0..8 {
            let inside = [(0, 0), (7, 0), (0, 7), (7, 7)].iter().all(|(dx, dy)| {
                let (x, y) = (
                    (bx * 8 + dx) as f32 + 0.5 - 32.0,
                    (by * 8 + dy) as f32 + 0.5 - 32.0,
                );
                (x * x + y * y).sqrt() < 22.0
            });
            if !inside {
                continue;
            }
            let mut s = 0f64;
            for y in by * 8..by * 8 + 8 {
                for x in bx * 8..bx * 8 + 8 {
                    s += out.pixels[y * 64 + x]
                        .iter()
                        .map(|c| *c as f64)
                        .sum::<f64>();
                }
            }
            worst_block = worst_block.max((s / (64.0 * 3.0) / albedo as f64 - 1.0).abs());
        }
    }
    println!("worst 8x8 block deviation {:.3} %", worst_block * 100.0);
    println!(
        "furnace albedo {albedo}: sphere mean {mean:.5}, worst pixel deviation {:.3} %, background worst {:.2e}",
        worst_sphere * 100.0,
        worst_bg
    );
    common::assert_no_validation_errors(&ctx);
    // Per-pixel Monte Carlo noise at this sample count is a few percent (reported
    // above); the ±0.5 % requirement is checked where noise is below it: on every
    // 8x8 block inside the sphere, and on the whole sphere's mean (±0.2 %).
    assert!(
        worst_block <= 0.005,
        "an 8x8 block deviates {:.3} % from {albedo}",
        worst_block * 100.0
    );
    assert!(
        (mean / albedo as f64 - 1.0).abs() <= 0.002,
        "sphere mean {mean} is not {albedo} ± 0.2 %"
    );
    assert!(worst_bg <= 1e-5, "background deviates by {worst_bg}");
}

#[test]
fn furnace_albedo_one() {
    check(1.0, 1024);
}

#[test]
fn furnace_albedo_half() {
    check(0.5, 1024);
}
