//! TAA conserves energy (issue 16): with TAA on, the whole-frame mean of the
//! HDR output (what an EXR of a real-time frame holds) after 16 and 64 frames
//! equals the mean of the box-filtered reference, the directly seen light's
//! pixels included, for both built-in denoisers at 128² and 256².
//!
//! The reference is reference mode's jittered render (a one-pixel box filter,
//! the pixel's integral, which is what TAA's jittered frames average to); its
//! frame mean carries ~0.05 % noise at 64 spp. Resolve weights that favour dark
//! samples (Karis' 1/(1 + luma)) or clipping that decides which samples count
//! lose several per cent here, most of it at the light (issue 16 measured
//! -6.2 % at 256² and -13 % at 128² before).
//!
//! The Cornell box's light is where the jitter shows: a static pixel's TAA
//! output is the mean of its samples at the 16 jitter offsets, so the light's
//! edges are covered only as well as the offsets stratify the pixel. With
//! Halton (2, 3) offsets (no y offset above 0.93 of the pixel) 128² relax was
//! -1.35 % after 64 frames; with the centred Sobol' net (one offset in each
//! 1/16 of x and of y) every case is within 0.65 % (2026-12-20).
use crate::common;

use std::sync::Arc;
use vk_denoise::denoise::DenoiserSettings;
use vk_denoise::gpu::GpuContext;
use vk_denoise::render::{
    render_reference, GpuScene, RealtimeRenderer, RealtimeSettings, RenderSettings, Signal,
};
use vk_denoise::scene::{procedural, Scene};

const TOLERANCE: f64 = 0.01;

fn luminance(p: &[f32]) -> f64 {
    0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64
}

fn reference_mean(ctx: &Arc<GpuContext>, scene: &Scene, size: u32, spp: u32) -> f64 {
    let settings = RenderSettings::new(size, size, spp, scene.camera(None).unwrap());
    let out = render_reference(ctx, scene, &settings, None, &mut |_, _| {}).unwrap();
    assert_eq!(out.dropped_samples, 0);
    out.pixels.iter().map(|p| luminance(p)).sum::<f64>() / out.pixels.len() as f64
}

fn mean_luminance(r: &mut RealtimeRenderer, signal: Signal) -> f64 {
    let px = r.read(signal).unwrap();
    assert!(px.iter().all(|p| p[..3].iter().all(|c| c.is_finite())));
    px.iter().map(|p| luminance(&p[..3])).sum::<f64>() / px.len() as f64
}

/// The mean luminance of the HDR output and of TAA's input (the composition)
/// after each of `frames` (ascending).
fn taa_means(
    ctx: &Arc<GpuContext>,
    scene: &Scene,
    size: u32,
    denoiser: DenoiserSettings,
    frames: &[u32],
) -> Vec<(f64, f64)> {
    let settings = RealtimeSettings::new(size, size).with_denoiser(Some(denoiser));
    assert!(settings.post.taa, "TAA is on by default");
    let gpu_scene = GpuScene::new(ctx.clone(), scene).unwrap();
    let mut r = RealtimeRenderer::new(ctx.clone(), gpu_scene, None, settings).unwrap();
    let camera = scene.camera(None).unwrap();
    let mut means = Vec::new();
    let mut rendered = 0;
    for &n in frames {
        while rendered < n {
            r.render_frame(&camera).unwrap();
            rendered += 1;
        }
        means.push((
            mean_luminance(&mut r, Signal::Taa),
            mean_luminance(&mut r, Signal::Composed),
        ));
    }
    means
}

fn both() -> [DenoiserSettings; 2] {
    [
        DenoiserSettings::Reblur(Default::default()),
        DenoiserSettings::Relax(Default::default()),
    ]
}

fn check(name: &str, scene: &Scene, size: u32, denoisers: &[DenoiserSettings]) {
    check_against(name, scene, size, denoisers, 64, TOLERANCE);
}

/// [`check`] against a reference of `reference_spp` paths a pixel, within
/// `tolerance` (relative).
fn check_against(
    name: &str,
    scene: &Scene,
    size: u32,
    denoisers: &[DenoiserSettings],
    reference_spp: u32,
    tolerance: f64,
) {
    let (_lock, ctx) = common::gpu();
    let frames = [16, 64];
    let mut failures = Vec::new();
    let reference = reference_mean(&ctx, scene, size, reference_spp);
    for &denoiser in denoisers {
        let means = taa_means(&ctx, scene, size, denoiser, &frames);
        for (n, (m, composed)) in frames.iter().zip(&means) {
            let off = m / reference - 1.0;
            println!(
                "{name}, {size}², {}, {n} frames: TAA output mean {m:.5}, reference {reference:.5} \
                 ({:+.2} %; TAA's input {:+.2} %)",
                denoiser.name(),
                off * 100.0,
                (composed / reference - 1.0) * 100.0
            );
            if off.abs() > tolerance {
                failures.push(format!(
                    "{size}² {} {n} frames {:+.2} %",
                    denoiser.name(),
                    off * 100.0
                ));
            }
        }
    }
    common::assert_no_validation_errors(&ctx);
    assert!(
        failures.is_empty(),
        "{name}: TAA output mean off the reference by more than {:.1} %: {failures:?}",
        tolerance * 100.0
    );
}

#[test]
fn taa_keeps_the_cornell_box_energy_at_128() {
    let scene = vk_denoise::scene::cornell::cornell_box();
    check("Cornell box", &scene, 128, &both());
}

#[test]
fn taa_keeps_the_cornell_box_energy_at_256() {
    let scene = vk_denoise::scene::cornell::cornell_box();
    check("Cornell box", &scene, 256, &both());
}

// Three tests of about equal cost, which run side by side.
#[test]
fn taa_keeps_the_glossy_scene_energy_at_128() {
    check("glossy scene", &procedural::glossy_scene(), 128, &both());
}

#[test]
fn taa_keeps_the_glossy_scene_energy_at_256_reblur() {
    check(
        "glossy scene",
        &procedural::glossy_scene(),
        256,
        &both()[..1],
    );
}

#[test]
fn taa_keeps_the_glossy_scene_energy_at_256_relax() {
    check(
        "glossy scene",
        &procedural::glossy_scene(),
        256,
        &both()[1..],
    );
}

/// The glossy scene itself, MetalRoughSpheresNoTextures under the
/// full-resolution royal_esplanade: sun glints smaller than a pixel, which the
/// jitter finds one frame in many, are what TAA's clip took (README, "The real
/// glossy scene and TAA's clip"). 128², both denoisers, 16 and 64 frames,
/// against 256 paths a pixel of reference mode (+0.30 % off a 4096-spp
/// render's mean; 64 would be ±1 %: the sun's rare paths), within 1.5 %.
///
/// One seed's frame mean here is itself that uncertain: TAA alone, seeds 0 /
/// 1 / 2, 16 frames: +0.17 / −3.47 / +0.83 % against the same seed's 2048-spp
/// reference. Measured 2026-12-24 with this test: reblur −1.26 / −1.06 %,
/// relax −1.15 / −1.14 % after 16 / 64 frames. Until then the denoisers read
/// the specular history at the jitter's sub-pixel offset (a blur every frame)
/// and scored −0.32 / +0.29 % and −0.48 / −0.68 %: that blur carried the
/// glints' energy into the dark pixels around them (seed 0, 16 frames, share
/// of the frame's energy off the reference in pixels darker than 0.5: +1.21 %
/// with it, −0.74 % without, TAA alone −0.46 %; brighter than 2: −1.48 %,
/// −0.84 %, −0.83 %).
#[test]
fn taa_keeps_the_metal_rough_spheres_energy_at_128() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let scene = common::metal_rough_spheres_under_royal_esplanade(&shared);
    check_against(
        "MetalRoughSpheres + royal_esplanade",
        &scene,
        128,
        &both(),
        256,
        0.015,
    );
}
