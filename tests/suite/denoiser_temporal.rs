//! Temporal behaviour of the built-in denoisers (Cornell box, 64², one path per
//! signal per frame, no jitter): a moving camera keeps the error bounded, a
//! camera cut recovers within 8 frames, and a static camera is stable.
use crate::common;

use glam::Vec3;
use std::sync::Arc;
use vk_denoise::denoise::DenoiserSettings;
use vk_denoise::gpu::GpuContext;
use vk_denoise::image_io::RgbImage;
use vk_denoise::metrics::rel_mse;
use vk_denoise::render::{
    render_reference, GpuScene, RealtimeRenderer, RealtimeSettings, RenderSettings, Signal,
};
use vk_denoise::scene::{Camera, Scene};

const SIZE: u32 = 64;

fn denoisers() -> [DenoiserSettings; 2] {
    [
        DenoiserSettings::Reblur(Default::default()),
        DenoiserSettings::Relax(Default::default()),
    ]
}

fn renderer(ctx: &Arc<GpuContext>, scene: &Scene, d: Option<DenoiserSettings>) -> RealtimeRenderer {
    let mut s = RealtimeSettings::new(SIZE, SIZE).with_denoiser(d);
    s.jitter = false;
    RealtimeRenderer::new(
        ctx.clone(),
        GpuScene::new(ctx.clone(), scene).unwrap(),
        None,
        s,
    )
    .unwrap()
}

fn composed(r: &mut RealtimeRenderer) -> RgbImage {
    common::read_rgb(r, Signal::Composed)
}

fn reference(ctx: &Arc<GpuContext>, scene: &Scene, camera: &Camera, spp: u32) -> RgbImage {
    let mut s = RenderSettings::new(SIZE, SIZE, spp, camera.clone());
    s.pixel_centre = true;
    render_reference(ctx, scene, &s, None, &mut |_, _| {})
        .unwrap()
        .image()
}

/// The Cornell camera moved sideways by `dx` and turned to keep the box centred.
fn moved(base: &Camera, dx: f32) -> Camera {
    let mut c = base.clone();
    let target = base.position + base.forward * 1.0;
    c.position = base.position + Vec3::new(dx, 0.0, 0.0);
    c.forward = (target - c.position).normalize();
    c
}

#[test]
fn moving_camera_keeps_the_error_bounded() {
    let (_lock, ctx) = common::gpu();
    let scene = vk_denoise::scene::cornell::cornell_box();
    let base = scene.camera(None).unwrap();
    // 30 frames, 2 mm per frame (about a third of a pixel of parallax on the back wall).
    let camera_at = |f: u32| moved(&base, 0.002 * f as f32 - 0.03);
    let checks = [10u32, 20, 30];
    let refs: Vec<RgbImage> = checks
        .iter()
        .map(|f| reference(&ctx, &scene, &camera_at(*f), 512))
        .collect();
    let mut noisy = renderer(&ctx, &scene, None);
    for d in denoisers() {
        let mut r = renderer(&ctx, &scene, Some(d));
        let (mut errors, mut noisy_errors) = (Vec::new(), Vec::new());
        for f in 1..=30 {
            r.render_frame(&camera_at(f)).unwrap();
            if let Some(k) = checks.iter().position(|c| *c == f) {
                noisy.render_frame(&camera_at(f)).unwrap();
                errors.push(rel_mse(&composed(&mut r), &refs[k]));
                noisy_errors.push(rel_mse(&composed(&mut noisy), &refs[k]));
            }
        }
        println!(
            "{} moving: relMSE at frames {checks:?}: {errors:.4?} (undenoised {noisy_errors:.4?})",
            d.name()
        );
        for (e, n) in errors.iter().zip(&noisy_errors) {
            assert!(
                e * 5.0 < *n,
                "{}: moving-camera error {e:.4} vs undenoised {n:.4}",
                d.name()
            );
        }
        assert!(
            errors[2] < 1.5 * errors[0],
            "{}: the error grows while the camera moves: {errors:?}",
            d.name()
        );
    }
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn camera_cut_recovers_within_8_frames() {
    let (_lock, ctx) = common::gpu();
    let scene = vk_denoise::scene::cornell::cornell_box();
    let a = scene.camera(None).unwrap();
    let b = moved(&a, 0.15);
    let ref_b = reference(&ctx, &scene, &b, 1024);
    for d in denoisers() {
        let bound = 2.0;
        let mut r = renderer(&ctx, &scene, Some(d));
        for _ in 0..16 {
            r.render_frame(&a).unwrap();
        }
        r.reset_history();
        let mut after_cut = Vec::new();
        for _ in 0..8 {
            r.render_frame(&b).unwrap();
            after_cut.push(rel_mse(&composed(&mut r), &ref_b));
        }
        for _ in 8..32 {
            r.render_frame(&b).unwrap();
        }
        let steady = rel_mse(&composed(&mut r), &ref_b);
        println!(
            "{} cut: relMSE frames 1-8 after the cut {after_cut:.5?}, steady state {steady:.5}",
            d.name()
        );
        assert!(
            after_cut[7] < bound * steady,
            "{}: 8 frames after the cut the error {:.4} is over {bound}x the steady {steady:.4}",
            d.name(),
            after_cut[7]
        );
        assert!(
            after_cut[0] > 2.0 * steady,
            "{}: the cut did not reset anything",
            d.name()
        );
    }
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn static_camera_is_stable_after_convergence() {
    let (_lock, ctx) = common::gpu();
    let scene = vk_denoise::scene::cornell::cornell_box();
    let camera = scene.camera(None).unwrap();
    let luminance = |i: &RgbImage| -> Vec<f64> {
        i.pixels
            .iter()
            .map(|p| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64)
            .collect()
    };
    for d in [None].into_iter().chain(denoisers().map(Some)) {
        let mut r = renderer(&ctx, &scene, d);
        // Undenoised frames are independent noise from the first; printed for
        // scale only, they need no convergence.
        for _ in 0..if d.is_some() { 40 } else { 1 } {
            r.render_frame(&camera).unwrap();
        }
        let mut prev = luminance(&composed(&mut r));
        let mut changes = Vec::new();
        for _ in 0..8 {
            r.render_frame(&camera).unwrap();
            let l = luminance(&composed(&mut r));
            let diff: f64 = l.iter().zip(&prev).map(|(a, b)| (a - b).abs()).sum();
            changes.push(diff / l.iter().sum::<f64>());
            prev = l;
        }
        let mean = changes.iter().sum::<f64>() / changes.len() as f64;
        let name = d.map_or("none", |d| d.name());
        println!(
            "{name}: mean frame-to-frame luminance change {:.3} %",
            mean * 100.0
        );
        if d.is_some() {
            assert!(
                mean <= 0.01,
                "{name}: frame-to-frame change {:.2} %",
                mean * 100.0
            );
        }
    }
    common::assert_no_validation_errors(&ctx);
}
