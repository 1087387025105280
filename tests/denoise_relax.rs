//! The built-in RELAX-style denoiser: quality after 16 static frames.
mod common;

use std::sync::Arc;
use vk_denoise::denoise::relax::RelaxSettings;
use vk_denoise::image_io::RgbImage;
use vk_denoise::metrics::{all_finite, rel_mse};
use vk_denoise::render::{
    render_reference, GpuScene, RealtimeRenderer, RealtimeSettings, RenderSettings, Signal,
};
use vk_denoise::scene::{Camera, Scene};

const SIZE: u32 = 64;

fn composed(r: &mut RealtimeRenderer) -> RgbImage {
    let px = r.read(Signal::Composed).unwrap();
    RgbImage::new(SIZE, SIZE, px.iter().map(|p| [p[0], p[1], p[2]]).collect()).unwrap()
}

fn frames(
    ctx: &Arc<vk_denoise::gpu::GpuContext>,
    scene: &Scene,
    camera: &Camera,
    n: u32,
    relax: Option<RelaxSettings>,
) -> RgbImage {
    let mut s = RealtimeSettings::new(SIZE, SIZE);
    s.relax = relax;
    let mut r = RealtimeRenderer::new(
        ctx.clone(),
        GpuScene::new(ctx.clone(), scene).unwrap(),
        None,
        s,
    )
    .unwrap();
    for _ in 0..n {
        r.render_frame(camera).unwrap();
    }
    composed(&mut r)
}

#[test]
fn relax_lowers_the_error_after_16_frames() {
    let (_lock, ctx) = common::gpu();
    let scene = vk_denoise::scene::cornell::cornell_box();
    let camera = scene.camera(None).unwrap();
    let reference = render_reference(
        &ctx,
        &scene,
        &RenderSettings::new(SIZE, SIZE, 2048, camera.clone()),
        None,
        &mut |_, _| {},
    )
    .unwrap()
    .image();
    let noisy = frames(&ctx, &scene, &camera, 16, None);
    let denoised = frames(&ctx, &scene, &camera, 16, Some(RelaxSettings::default()));
    assert!(all_finite(&denoised));
    let (e_noisy, e_denoised) = (rel_mse(&noisy, &reference), rel_mse(&denoised, &reference));
    println!(
        "Cornell 64², frame 16: relMSE noisy {e_noisy:.5}, relax {e_denoised:.5} ({:.1}x lower)",
        e_noisy / e_denoised
    );
    vk_denoise::image_io::write_png(&std::env::temp_dir().join("vkd_relax.png"), &denoised, 0.0)
        .unwrap();
    common::assert_no_validation_errors(&ctx);
    // Measured 10.5x here (the denoiser issue asks for 10x together with FLIP, still to do);
    // the bound leaves room for another noise realisation.
    assert!(
        e_denoised * 8.0 <= e_noisy,
        "relax only lowers relMSE {:.1}x",
        e_noisy / e_denoised
    );
}
