//! The built-in denoisers converge on textured, glossy, HDRI-lit models: with
//! a static camera and TAA (the defaults), HDR-FLIP against a converged
//! reference falls as the frames add up, and after 64 frames it stays near
//! what TAA alone reaches from the same samples. A denoiser that blurs its own
//! history a little more each frame (reading it at a new sub-pixel offset, or
//! copying neighbours into it) gets worse the longer it looks and fails here.
//!
//! Scenes from `../shared` (skipped without it): DamagedHelmet (textured,
//! normal-mapped metal) and MetalRoughSpheresNoTextures (glossy spheres with
//! sub-pixel sun glints), both under royal_esplanade, 128², seed 0, against
//! 1024 paths a pixel of reference mode. Before the history fixes of
//! 2026-12-24 reblur on the helmet scored 0.082 / 0.088 / 0.098 after 16 / 32
//! / 64 frames (TAA alone 0.054 at 64), i.e. 1.8x TAA alone and rising.
use crate::common;

use glam::Vec3;
use std::sync::Arc;
use vk_denoise::denoise::DenoiserSettings;
use vk_denoise::gpu::GpuContext;
use vk_denoise::image_io::RgbImage;
use vk_denoise::metrics::hdr_flip;
use vk_denoise::render::{render_reference, RealtimeSettings, RenderSettings, Signal};
use vk_denoise::scene::{Camera, Scene};

const SIZE: u32 = 128;
const REFERENCE_SPP: u32 = 1024;
/// The frame counts read; each is twice the one before.
const FRAMES: [u32; 3] = [16, 32, 64];
/// How much worse doubling the frames may leave a denoiser (HDR-FLIP).
const CONVERGENCE_SLACK: f64 = 0.003;
/// A denoiser's HDR-FLIP after 64 frames, at most this times TAA alone's
/// (measured here: helmet reblur 1.05, relax 1.00; spheres 0.99 and 0.93).
const LATE_RATIO: f64 = 1.06;

fn reference(ctx: &Arc<GpuContext>, scene: &Scene, camera: &Camera) -> RgbImage {
    let settings = RenderSettings::new(SIZE, SIZE, REFERENCE_SPP, camera.clone());
    let out = render_reference(ctx, scene, &settings, None, &mut |_, _| {}).expect("reference");
    assert_eq!(out.dropped_samples, 0);
    RgbImage::new(
        SIZE,
        SIZE,
        out.pixels.iter().map(|p| [p[0], p[1], p[2]]).collect(),
    )
    .expect("reference image")
}

/// HDR-FLIP of the TAA output after each of FRAMES.
fn flips(
    ctx: &Arc<GpuContext>,
    scene: &Scene,
    camera: &Camera,
    denoiser: Option<DenoiserSettings>,
    reference: &RgbImage,
) -> Vec<f64> {
    let settings = RealtimeSettings::new(SIZE, SIZE).with_denoiser(denoiser);
    assert!(
        settings.post.taa && settings.jitter,
        "TAA and jitter are the defaults"
    );
    let mut r = common::realtime_renderer(ctx, scene, settings);
    let mut rendered = 0;
    FRAMES
        .iter()
        .map(|&n| {
            while rendered < n {
                r.render_frame(camera).expect("frame");
                rendered += 1;
            }
            hdr_flip(&common::read_rgb(&mut r, Signal::Taa), reference)
        })
        .collect()
}

fn check(name: &str, scene: &Scene, camera: &Camera) {
    let (_lock, ctx) = common::gpu();
    let reference = reference(&ctx, scene, camera);
    let taa_alone = flips(&ctx, scene, camera, None, &reference);
    println!("{name}, {SIZE}², TAA alone: HDR-FLIP {taa_alone:.4?} after {FRAMES:?} frames");
    let mut failures = Vec::new();
    for denoiser in [
        DenoiserSettings::Reblur(Default::default()),
        DenoiserSettings::Relax(Default::default()),
    ] {
        let f = flips(&ctx, scene, camera, Some(denoiser), &reference);
        println!(
            "{name}, {SIZE}², {}: HDR-FLIP {f:.4?} after {FRAMES:?} frames",
            denoiser.name()
        );
        for (k, pair) in f.windows(2).enumerate() {
            if pair[1] > pair[0] + CONVERGENCE_SLACK {
                failures.push(format!(
                    "{}: {:.4} after {} frames, {:.4} after {}",
                    denoiser.name(),
                    pair[0],
                    FRAMES[k],
                    pair[1],
                    FRAMES[k + 1]
                ));
            }
        }
        let late = f[FRAMES.len() - 1];
        let alone = taa_alone[FRAMES.len() - 1];
        if late > LATE_RATIO * alone {
            failures.push(format!(
                "{}: {late:.4} after 64 frames, over {LATE_RATIO}x TAA alone's {alone:.4}",
                denoiser.name()
            ));
        }
    }
    common::assert_no_validation_errors(&ctx);
    assert!(failures.is_empty(), "{name}: {failures:?}");
}

/// Measured 2026-12-24 (lavapipe): TAA alone 0.0644 / 0.0567 / 0.0536, reblur
/// 0.0701 / 0.0631 / 0.0580, relax 0.0728 / 0.0656 / 0.0626 against a 2048-spp
/// reference.
#[test]
fn denoisers_converge_on_damaged_helmet() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let mut scene =
        vk_denoise::scene::load_gltf(&shared.join("scenes/DamagedHelmet/DamagedHelmet.glb"))
            .expect("DamagedHelmet loads");
    scene.env = Some(common::royal_esplanade(&shared));
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, 45.0);
    check("DamagedHelmet + royal_esplanade", &scene, &camera);
}

/// Measured 2026-12-24 (lavapipe, 16 / 64 frames): TAA alone 0.0816 / 0.0650,
/// reblur 0.0861 / 0.0653, relax 0.0864 / 0.0620 against a 2048-spp reference
/// (before the history fixes reblur 0.0878 / 0.0834).
#[test]
fn denoisers_converge_on_the_metal_rough_spheres() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let scene = common::metal_rough_spheres_under_royal_esplanade(&shared);
    let camera = scene.camera(None).expect("the scene's camera");
    check(
        "MetalRoughSpheresNoTextures + royal_esplanade",
        &scene,
        &camera,
    );
}
