//! Golden image of the embedded Cornell box, 128x128, 256 spp.
//!
//! The check compares block means (4x4 grid of 32x32-pixel blocks, per
//! channel, 2.5 % relative tolerance) and the relative MSE (<= 0.01). The
//! block means carry ~0.3 % noise at this sample count, so a render with a
//! different noise realisation (another CPU's floating point) still passes,
//! while a 5 % brightness change, a missing light or swapped wall colours
//! fail (asserted below). Re-bless with VK_DENOISE_BLESS=1.
use crate::common;

use std::path::PathBuf;
use vk_denoise::image_io::{read_exr, write_exr, RgbImage};
use vk_denoise::metrics::{all_finite, rel_mse};
use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::cornell::{cornell_box_with, CornellColors};
use vk_denoise::scene::Scene;

const SIZE: u32 = 128;
const SPP: u32 = 256;
const GRID: u32 = 4;
const BLOCK_TOLERANCE: f64 = 0.025;
const REL_MSE_TOLERANCE: f64 = 0.01;

fn golden_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/golden/cornell_128_256spp.exr")
}

fn render(ctx: &std::sync::Arc<vk_denoise::gpu::GpuContext>, scene: &Scene) -> RgbImage {
    let camera = scene.camera(None).expect("camera");
    let settings = RenderSettings::new(SIZE, SIZE, SPP, camera);
    let out = render_reference(ctx, scene, &settings, None, &mut |_, _| {}).expect("render");
    assert_eq!(out.dropped_samples, 0);
    out.image()
}

fn block_means(img: &RgbImage) -> Vec<[f64; 3]> {
    let bw = img.width / GRID;
    let bh = img.height / GRID;
    let mut out = Vec::new();
    for by in 0..GRID {
        for bx in 0..GRID {
            let mut s = [0f64; 3];
            for y in by * bh..(by + 1) * bh {
                for x in bx * bw..(bx + 1) * bw {
                    let p = img.get(x, y);
                    for c in 0..3 {
                        s[c] += p[c] as f64;
                    }
                }
            }
            let n = (bw * bh) as f64;
            out.push([s[0] / n, s[1] / n, s[2] / n]);
        }
    }
    out
}

/// Ok, or the reason the image does not match the golden one.
fn golden_check(img: &RgbImage, golden: &RgbImage) -> Result<String, String> {
    if !all_finite(img) {
        return Err("non-finite pixels".into());
    }
    let mut worst = 0f64;
    for (i, (a, b)) in block_means(img).iter().zip(block_means(golden)).enumerate() {
        for c in 0..3 {
            // Relative to the block's brightest channel, so near-black channels
            // of coloured walls do not dominate.
            let scale = b.iter().cloned().fold(0.0, f64::max).max(1e-3);
            let d = (a[c] - b[c]).abs() / scale;
            worst = worst.max(d);
            if d > BLOCK_TOLERANCE {
                return Err(format!(
                    "block {i} channel {c}: {:.4} vs golden {:.4} ({:.1} %)",
                    a[c],
                    b[c],
                    d * 100.0
                ));
            }
        }
    }
    let r = rel_mse(img, golden);
    if r > REL_MSE_TOLERANCE {
        return Err(format!("relMSE {r:.5} > {REL_MSE_TOLERANCE}"));
    }
    Ok(format!(
        "worst block deviation {:.2} %, relMSE {r:.5}",
        worst * 100.0
    ))
}

#[test]
fn cornell_box_matches_golden_and_regressions_fail() {
    let (_lock, ctx) = common::gpu();
    let image = render(&ctx, &vk_denoise::scene::cornell::cornell_box());
    if std::env::var("VK_DENOISE_BLESS").is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(golden_path().parent().unwrap()).unwrap();
        write_exr(&golden_path(), &image).expect("write golden");
        eprintln!("blessed {}", golden_path().display());
    }
    let golden = read_exr(&golden_path()).expect("golden EXR (bless with VK_DENOISE_BLESS=1)");
    match golden_check(&image, &golden) {
        Ok(m) => println!("golden: {m}"),
        Err(e) => panic!("Cornell box differs from the golden image: {e}"),
    }

    // Another noise realisation (a different seed) passes: the tolerance is
    // wider than Monte Carlo noise, so another CPU's rounding cannot fail it.
    let scene = vk_denoise::scene::cornell::cornell_box();
    let mut settings = RenderSettings::new(SIZE, SIZE, SPP, scene.camera(None).unwrap());
    settings.seed = 12345;
    let reseeded = render_reference(&ctx, &scene, &settings, None, &mut |_, _| {})
        .expect("render")
        .image();
    match golden_check(&reseeded, &golden) {
        Ok(m) => println!("seed 12345: {m}"),
        Err(e) => panic!("a different seed fails the golden check, tolerance too tight: {e}"),
    }

    // Regressions the check must catch.
    let brighter = RgbImage {
        pixels: image
            .pixels
            .iter()
            .map(|p| [p[0] * 1.05, p[1] * 1.05, p[2] * 1.05])
            .collect(),
        ..image.clone()
    };
    let e = golden_check(&brighter, &golden).expect_err("5 % brighter must fail");
    println!("5 % brighter fails: {e}");
    let dimmer = RgbImage {
        pixels: image
            .pixels
            .iter()
            .map(|p| [p[0] * 0.95, p[1] * 0.95, p[2] * 0.95])
            .collect(),
        ..image.clone()
    };
    let e = golden_check(&dimmer, &golden).expect_err("5 % dimmer must fail");
    println!("5 % dimmer fails: {e}");

    // Without its light the box is black at any sample count: 4 spp is enough.
    let unlit = cornell_box_with(CornellColors {
        light: glam::Vec3::ZERO,
        ..Default::default()
    });
    let settings = RenderSettings::new(SIZE, SIZE, 4, unlit.camera(None).unwrap());
    let dark = render_reference(&ctx, &unlit, &settings, None, &mut |_, _| {})
        .expect("render")
        .image();
    let e = golden_check(&dark, &golden).expect_err("missing light must fail");
    println!("missing light fails: {e}");

    // Swapped walls move the side blocks' colour by far more than the noise
    // of 64 spp (about twice the golden's): a quarter of the samples do.
    let c = CornellColors::default();
    let swapped_scene = cornell_box_with(CornellColors {
        red: c.green,
        green: c.red,
        ..c
    });
    let settings = RenderSettings::new(SIZE, SIZE, 64, swapped_scene.camera(None).unwrap());
    let swapped = render_reference(&ctx, &swapped_scene, &settings, None, &mut |_, _| {})
        .expect("render")
        .image();
    let e = golden_check(&swapped, &golden).expect_err("swapped walls must fail");
    println!("swapped wall colours fail: {e}");
    common::assert_no_validation_errors(&ctx);
}
