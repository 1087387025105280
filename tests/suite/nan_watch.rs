//! The NaN watch: every pass of a real-time frame that writes floating-point
//! images (trace, each denoiser pass, compose, TAA) is watched; a clean frame reports zero everywhere;
//! a NaN injected right after any one pass is caught at that pass; and the
//! trace pass's sanitising of non-finite radiance is counted, not hidden.
use crate::common;

use glam::Vec3;
use std::collections::BTreeSet;
use std::sync::Arc;
use vk_denoise::denoise::DenoiserSettings;
use vk_denoise::gpu::GpuContext;
use vk_denoise::render::{FrameTimings, GpuScene, RealtimeRenderer, RealtimeSettings};
use vk_denoise::scene::{cornell::cornell_box, Scene};

const SIZE: u32 = 32;

fn renderer(
    ctx: &Arc<GpuContext>,
    scene: &Scene,
    denoiser: Option<DenoiserSettings>,
) -> RealtimeRenderer {
    let mut s = RealtimeSettings::new(SIZE, SIZE).with_denoiser(denoiser);
    s.nan_watch = true;
    RealtimeRenderer::new(
        ctx.clone(),
        GpuScene::new(ctx.clone(), scene).expect("scene upload"),
        None,
        s,
    )
    .expect("renderer")
}

fn frames(r: &mut RealtimeRenderer, scene: &Scene, n: u32) -> FrameTimings {
    let camera = scene.camera(None).expect("camera");
    let mut last = FrameTimings::default();
    for _ in 0..n {
        last = r.render_frame(&camera).expect("frame");
    }
    last
}

fn passes(t: &FrameTimings) -> BTreeSet<&'static str> {
    t.nan_watch.iter().map(|c| c.pass).collect()
}

/// Clean frames, then a NaN injected after each watched pass in turn.
fn every_pass_is_watched_and_catches_an_injected_nan(denoiser: Option<DenoiserSettings>) {
    let (_lock, ctx) = common::gpu();
    if !ctx.caps.storage_image_without_format {
        eprintln!("skipped: the device cannot read storage images without a format");
        return;
    }
    let scene = cornell_box();
    let mut r = renderer(&ctx, &scene, denoiser);
    // Three frames, so the denoisers' and TAA's history paths run too.
    let clean = frames(&mut r, &scene, 3);
    let watched = passes(&clean);
    println!("watched: {watched:?}");
    assert!(
        clean.nan_problems().is_empty(),
        "clean frame: {:?}",
        clean.nan_problems()
    );
    assert_eq!(clean.sanitized, 0, "clean frame sanitised texels");
    // The tonemap pass writes RGBA8 UNORM, which cannot hold a NaN: what
    // reaches it is caught at TAA's floating-point output.
    for must in ["trace signals", "compose", "taa"] {
        assert!(
            watched.iter().any(|p| p.contains(must)),
            "pass '{must}' is not watched: {watched:?}"
        );
    }
    if let Some(d) = denoiser {
        // Every denoiser pass writes an image the watch sees.
        let denoiser_passes = watched.iter().filter(|p| p.starts_with(d.name())).count();
        assert!(
            denoiser_passes >= 3,
            "only {denoiser_passes} {} passes are watched: {watched:?}",
            d.name()
        );
    }
    let mut missed = Vec::new();
    for pass in &watched {
        r.nan_watch_mut()
            .expect("watch on")
            .inject_after(Some(pass));
        let t = frames(&mut r, &scene, 1);
        let at_pass: u32 = t
            .nan_watch
            .iter()
            .filter(|c| c.pass == *pass)
            .map(|c| c.nan)
            .sum();
        if at_pass == 0 {
            missed.push(*pass);
        }
    }
    r.nan_watch_mut().expect("watch on").inject_after(None);
    assert!(
        missed.is_empty(),
        "a NaN injected after these passes was not seen there: {missed:?}"
    );
    // History is poisoned by the injections; a camera cut would clear it,
    // but the watch itself must keep working: it still lists every pass.
    let after = frames(&mut r, &scene, 1);
    assert_eq!(passes(&after), watched);
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn watch_without_denoiser() {
    every_pass_is_watched_and_catches_an_injected_nan(None);
}

#[test]
fn watch_with_reblur() {
    every_pass_is_watched_and_catches_an_injected_nan(Some(DenoiserSettings::Reblur(
        Default::default(),
    )));
}

#[test]
fn watch_with_relax() {
    every_pass_is_watched_and_catches_an_injected_nan(Some(DenoiserSettings::Relax(
        Default::default(),
    )));
}

#[test]
fn sanitised_radiance_is_counted() {
    let (_lock, ctx) = common::gpu();
    // An infinitely bright back wall: every texel that sees it has non-finite
    // radiance, which the trace pass writes as 0 and must count.
    let mut scene = cornell_box();
    let wall = scene
        .materials
        .iter()
        .position(|m| m.emissive.max_element() > 0.0)
        .expect("the Cornell box has a light");
    scene.materials[wall].emissive = Vec3::splat(f32::INFINITY);
    let mut r = renderer(
        &ctx,
        &scene,
        Some(DenoiserSettings::Relax(Default::default())),
    );
    let t = frames(&mut r, &scene, 1);
    println!("sanitised texels: {}", t.sanitized);
    assert!(
        t.sanitized > 0,
        "non-finite radiance was zeroed without a count"
    );
    // Sanitised means nothing non-finite reaches the images.
    if ctx.caps.storage_image_without_format {
        assert!(t.nan_problems().is_empty(), "{:?}", t.nan_problems());
    }
    common::assert_no_validation_errors(&ctx);
}
