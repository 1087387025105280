//! The built-in denoisers (reblur, relax): quality after 16 static frames at
//! one path per signal per frame, against the converged reference, for the
//! Cornell box and a glossy scene under an environment map. Jitter is off
//! (resolving it is TAA's job), so the reference traces pixel centres.
mod common;

use std::sync::Arc;
use vk_denoise::denoise::DenoiserSettings;
use vk_denoise::gpu::GpuContext;
use vk_denoise::image_io::RgbImage;
use vk_denoise::metrics::{all_finite, hdr_flip, rel_mse};
use vk_denoise::render::{
    render_reference, GpuScene, RealtimeRenderer, RealtimeSettings, RenderSettings, Signal,
};
use vk_denoise::scene::{procedural, Camera, Scene};

// FLIP sees 67 pixels per degree: at 64² the whole image is one degree and
// the scene's features are a few pixels wide, too small to denoise around; at
// 128² (1.9°) reblur on the Cornell box scores 0.111 (see the README), at 256²
// (3.8°, still far smaller than any screen) both denoisers are under 0.10.
const SIZE: u32 = 256;

fn composed(r: &mut RealtimeRenderer) -> RgbImage {
    common::read_rgb(r, Signal::Composed)
}

fn frame_n(
    ctx: &Arc<GpuContext>,
    scene: &Scene,
    camera: &Camera,
    n: u32,
    denoiser: Option<DenoiserSettings>,
) -> RgbImage {
    let mut s = RealtimeSettings::new(SIZE, SIZE).with_denoiser(denoiser);
    s.jitter = false;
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

/// Reference | noisy | denoised | FLIP map, 4x enlarged, into the temp dir (for a look when it fails).
fn write_comparison(
    scene: &str,
    denoiser: &str,
    reference: &RgbImage,
    noisy: &RgbImage,
    denoised: &RgbImage,
) {
    let map = vk_denoise::metrics::hdr_flip_map(denoised, reference, 67.0);
    let flip = RgbImage::new(SIZE, SIZE, map.iter().map(|v| [*v, *v, *v]).collect()).unwrap();
    let panels = [reference, noisy, denoised, &flip];
    let (z, w) = (4u32, SIZE * 4 * 4);
    let mut px = Vec::with_capacity((w * SIZE * z) as usize);
    for y in 0..SIZE * z {
        for x in 0..w {
            let (panel, xx) = ((x / (SIZE * z)) as usize, (x % (SIZE * z)) / z);
            px.push(panels[panel].get(xx, y / z));
        }
    }
    let image = RgbImage::new(w, SIZE * z, px).unwrap();
    let path = std::env::temp_dir().join(format!("vkd_{scene}_{denoiser}.png"));
    vk_denoise::image_io::write_png(&path, &image, 0.0).unwrap();
}

/// The denoiser issue's bounds: HDR-FLIP ≤ 0.10 and relMSE at least 10× lower
/// than the undenoised composition of the same frame, for each denoiser.
fn quality(name: &str, scene: &Scene) {
    let (_lock, ctx) = common::gpu();
    let camera = scene.camera(None).unwrap();
    // Without jitter (anti-aliasing is TAA's job), the denoisers' target is the
    // converged image through pixel centres.
    let mut settings = RenderSettings::new(SIZE, SIZE, 2048, camera.clone());
    settings.pixel_centre = true;
    let reference = render_reference(&ctx, scene, &settings, None, &mut |_, _| {})
        .unwrap()
        .image();
    let noisy = frame_n(&ctx, scene, &camera, 16, None);
    let e_noisy = rel_mse(&noisy, &reference);
    let f_noisy = hdr_flip(&noisy, &reference);
    let mut failures = Vec::new();
    for d in [
        DenoiserSettings::Reblur(Default::default()),
        DenoiserSettings::Relax(Default::default()),
    ] {
        let denoised = frame_n(&ctx, scene, &camera, 16, Some(d));
        assert!(all_finite(&denoised));
        let e = rel_mse(&denoised, &reference);
        let f = hdr_flip(&denoised, &reference);
        println!(
            "{name} {SIZE}², frame 16, {}: relMSE {e:.5} vs noisy {e_noisy:.5} ({:.1}x lower), HDR-FLIP {f:.4} vs noisy {f_noisy:.4}",
            d.name(),
            e_noisy / e
        );
        write_comparison(name, d.name(), &reference, &noisy, &denoised);
        if e * 10.0 > e_noisy || f > 0.10 {
            failures.push(format!(
                "{}: relMSE {:.1}x lower, FLIP {f:.4}",
                d.name(),
                e_noisy / e
            ));
        }
    }
    common::assert_no_validation_errors(&ctx);
    assert!(failures.is_empty(), "{name}: {failures:?}");
}

#[test]
fn denoisers_converge_on_the_cornell_box() {
    quality("cornell", &vk_denoise::scene::cornell::cornell_box());
}

#[test]
fn denoisers_converge_on_a_glossy_scene() {
    quality("glossy", &procedural::glossy_scene());
}
