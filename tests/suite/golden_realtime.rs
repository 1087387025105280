//! Golden image of the final real-time Cornell frame: 96², 24 frames, one path
//! per signal per frame, relax, TAA, the HDR result before tonemapping (what
//! an EXR output holds), checked by HDR-FLIP. The tolerance sits between the
//! spread of other noise realisations (other seeds) and real regressions (a
//! 10 % brighter frame, swapped wall colours, TAA off), all asserted below.
//! Re-bless with VK_DENOISE_BLESS=1.
use crate::common;

use std::path::PathBuf;
use std::sync::Arc;
use vk_denoise::denoise::DenoiserSettings;
use vk_denoise::gpu::GpuContext;
use vk_denoise::image_io::{read_exr, write_exr, RgbImage};
use vk_denoise::metrics::{all_finite, hdr_flip};
use vk_denoise::render::{GpuScene, RealtimeRenderer, RealtimeSettings, Signal};
use vk_denoise::scene::cornell::{cornell_box_with, CornellColors};
use vk_denoise::scene::Scene;

const SIZE: u32 = 96;
const FRAMES: u32 = 24;
const FLIP_TOLERANCE: f64 = 0.13;

fn golden_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets/golden/cornell_realtime_96_relax_taa.exr")
}

fn render(ctx: &Arc<GpuContext>, scene: &Scene, seed: u32, taa: bool) -> RgbImage {
    let camera = scene.camera(None).unwrap();
    let mut s = RealtimeSettings::new(SIZE, SIZE)
        .with_denoiser(Some(DenoiserSettings::Relax(Default::default())));
    s.seed = seed;
    s.post.taa = taa;
    let mut r = RealtimeRenderer::new(
        ctx.clone(),
        GpuScene::new(ctx.clone(), scene).unwrap(),
        None,
        s,
    )
    .unwrap();
    for _ in 0..FRAMES {
        r.render_frame(&camera).unwrap();
    }
    common::read_rgb(&mut r, Signal::Taa)
}

#[test]
fn final_realtime_cornell_frame_matches_the_golden_image() {
    let (_lock, ctx) = common::gpu();
    let scene = cornell_box_with(CornellColors::default());
    let image = render(&ctx, &scene, 0, true);
    assert!(all_finite(&image));
    if std::env::var_os("VK_DENOISE_BLESS").is_some() {
        write_exr(&golden_path(), &image).unwrap();
        println!("blessed {}", golden_path().display());
        return;
    }
    let golden = read_exr(&golden_path()).expect("golden EXR (bless with VK_DENOISE_BLESS=1)");
    let f = hdr_flip(&image, &golden);
    println!("HDR-FLIP against the golden image: {f:.4} (tolerance {FLIP_TOLERANCE})");
    assert!(
        f <= FLIP_TOLERANCE,
        "final frame differs from the golden image: HDR-FLIP {f:.4}"
    );

    // The tolerance passes other noise realisations...
    for seed in [7, 12345] {
        let other = hdr_flip(&render(&ctx, &scene, seed, true), &golden);
        println!("seed {seed}: HDR-FLIP {other:.4}");
        assert!(other <= FLIP_TOLERANCE, "seed {seed}: {other:.4}");
    }
    // ...and fails real regressions.
    let brighter = RgbImage::new(
        SIZE,
        SIZE,
        image.pixels.iter().map(|p| p.map(|c| c * 1.10)).collect(),
    )
    .unwrap();
    let swapped = render(
        &ctx,
        &cornell_box_with(CornellColors {
            red: CornellColors::default().green,
            green: CornellColors::default().red,
            ..CornellColors::default()
        }),
        0,
        true,
    );
    let no_taa = render(&ctx, &scene, 0, false);
    for (name, img) in [
        ("10 % brighter", &brighter),
        ("swapped walls", &swapped),
        ("TAA off", &no_taa),
    ] {
        let f = hdr_flip(img, &golden);
        println!("{name}: HDR-FLIP {f:.4}");
        assert!(
            f > FLIP_TOLERANCE,
            "{name} passes the golden check (HDR-FLIP {f:.4})"
        );
    }
    common::assert_no_validation_errors(&ctx);
}
