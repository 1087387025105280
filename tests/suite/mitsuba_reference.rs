//! Against an independent renderer: the shared Cornell box, camera 0, compared
//! with Mitsuba 3's 256x256, 4096-spp render using the glTF BRDF. Both use a
//! one-pixel box filter, so a 128x128 pixel is exactly the mean of a 2x2
//! block of 256x256 ones: ours renders 128x128 at 512 spp (an eighth of the
//! cost of 256x256 at 1024 spp) against Mitsuba's image averaged 2x2 (16 384
//! samples a pixel).
use crate::common;

use vk_denoise::denoise::DenoiserSettings;
use vk_denoise::image_io::{read_exr, RgbImage};
use vk_denoise::metrics::{hdr_flip, mean_rel_diff, psnr_srgb, rel_mse};
use vk_denoise::render::{
    render_reference, GpuScene, RealtimeRenderer, RealtimeSettings, RenderSettings, Sampler, Signal,
};
use vk_denoise::scene::{load_gltf, Scene};

/// Each 2x2 block averaged (a box filter twice as wide).
fn half_size(img: &RgbImage) -> RgbImage {
    let (w, h) = (img.width / 2, img.height / 2);
    let mut px = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let mut s = [0f32; 3];
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let p = img.get(2 * x + dx, 2 * y + dy);
                for c in 0..3 {
                    s[c] += 0.25 * p[c];
                }
            }
            px.push(s);
        }
    }
    RgbImage::new(w, h, px).expect("a whole image")
}

/// The shared Cornell box and Mitsuba's 256x256 render of it (None, with a
/// message, where ../shared is absent).
fn shared_cornell_and_full_reference() -> Option<(Scene, RgbImage)> {
    let dir = common::shared_dir()?.join("scenes/CornellBox");
    let scene = load_gltf(&dir.join("cornell_box.gltf")).expect("shared Cornell box loads");
    let reference =
        read_exr(&dir.join("mitsuba_ref_gltf_4096spp.exr")).expect("reference EXR reads");
    assert_eq!((reference.width, reference.height), (256, 256));
    Some((scene, reference))
}

/// The shared Cornell box and Mitsuba's render of it averaged 2x2 to 128x128.
fn shared_cornell_and_reference() -> Option<(Scene, RgbImage)> {
    shared_cornell_and_full_reference().map(|(scene, reference)| (scene, half_size(&reference)))
}

#[test]
fn cornell_box_matches_mitsuba_reference() {
    let Some((scene, reference)) = shared_cornell_and_reference() else {
        return;
    };
    assert_eq!((reference.width, reference.height), (128, 128));
    let spp: u32 = std::env::var("VK_DENOISE_MITSUBA_SPP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(512);
    let (_lock, ctx) = common::gpu();
    let settings = RenderSettings::new(128, 128, spp, scene.camera(Some(0)).expect("camera 0"));
    let out = render_reference(&ctx, &scene, &settings, None, &mut |_, _| {}).expect("render");
    assert_eq!(out.dropped_samples, 0);
    let image = out.image();
    let psnr = psnr_srgb(&image, &reference);
    let rel = rel_mse(&image, &reference);
    let mean = mean_rel_diff(&image, &reference);
    println!(
        "Cornell vs Mitsuba ({spp} spp): PSNR {psnr:.2} dB, relMSE {rel:.5}, mean rel diff {:.3} %",
        mean * 100.0
    );
    println!(
        "means: ours {:?}, mitsuba {:?}",
        image.mean(),
        reference.mean()
    );
    common::assert_no_validation_errors(&ctx);
    assert!(psnr >= 42.0, "PSNR {psnr:.2} dB < 42 dB");
}

/// Reference mode's default sampler (padded Owen-scrambled Sobol') against
/// white noise, both measured against Mitsuba's render: the same mean (the
/// sequence is unbiased) and less error at the same sample count.
#[test]
fn sobol_sampler_lowers_error_against_mitsuba() {
    let Some((scene, reference)) = shared_cornell_and_reference() else {
        return;
    };
    let (_lock, ctx) = common::gpu();
    let camera = scene.camera(Some(0)).expect("camera 0");
    let mean_error = |sampler: Sampler| {
        let mut sum = 0.0;
        for seed in 1..=3 {
            let mut settings = RenderSettings::new(128, 128, 16, camera.clone());
            settings.sampler = sampler;
            settings.seed = seed;
            let out =
                render_reference(&ctx, &scene, &settings, None, &mut |_, _| {}).expect("render");
            assert_eq!(out.dropped_samples, 0);
            let image = out.image();
            let bias = mean_rel_diff(&image, &reference);
            assert!(
                bias < 0.01,
                "{sampler:?}, seed {seed}: image mean {:.2} % off Mitsuba's",
                bias * 100.0
            );
            sum += rel_mse(&image, &reference);
        }
        sum / 3.0
    };
    let independent = mean_error(Sampler::Independent);
    let sobol = mean_error(Sampler::Sobol);
    println!(
        "16 spp, 128x128, mean relMSE of 3 seeds: independent {independent:.5}, Sobol' {sobol:.5} \
         ({:.2}x)",
        sobol / independent
    );
    common::assert_no_validation_errors(&ctx);
    // Measured 0.75x at 16 spp (256x256: 0.0111 against 0.0148); white noise
    // with another seed scatters by a few per cent.
    assert!(
        sobol < 0.85 * independent,
        "Sobol' relMSE {sobol:.5} is not below 0.85x white noise's {independent:.5}"
    );
}

fn luminance_mean(img: &RgbImage) -> f64 {
    let m = img.mean();
    0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2]
}

/// Issue 16's bar for the built-in denoisers: the default real-time frame
/// (one path per signal per frame, denoised, composed, TAA on: the linear HDR
/// image an EXR of the frame holds) after 16 frames of a static camera,
/// against Mitsuba's 4096-spp render: HDR-FLIP ≤ 0.085 at 256² and ≤ 0.10 at
/// 128², the mean luminance within 1 %. Intel Open Image Denoise 2.5 given
/// the same 16 samples (a 16-spp accumulation) scores HDR-FLIP 0.081 at 256²
/// (0.075 at 256², 0.098 at 128² on reference mode's 16-spp Sobol' render,
/// colour only). Returns the failures; prints every figure.
fn denoised_against_mitsuba(denoiser: DenoiserSettings, frames: &[u32]) -> Vec<String> {
    let Some((scene, full)) = shared_cornell_and_full_reference() else {
        return Vec::new();
    };
    let (_lock, ctx) = common::gpu();
    let camera = scene.camera(Some(0)).expect("camera 0");
    let mut failures = Vec::new();
    for (size, reference, bound) in [(256u32, full.clone(), 0.085), (128, half_size(&full), 0.10)] {
        let reference_mean = luminance_mean(&reference);
        let settings = RealtimeSettings::new(size, size).with_denoiser(Some(denoiser));
        assert!(settings.post.taa, "TAA is on by default");
        let gpu_scene = GpuScene::new(ctx.clone(), &scene).expect("scene uploads");
        let mut r = RealtimeRenderer::new(ctx.clone(), gpu_scene, None, settings)
            .expect("real-time renderer");
        let mut rendered = 0;
        for &n in frames {
            while rendered < n {
                r.render_frame(&camera).expect("frame");
                rendered += 1;
            }
            let image = common::read_rgb(&mut r, Signal::Taa);
            let flip = hdr_flip(&image, &reference);
            let psnr = psnr_srgb(&image, &reference);
            let mean_off = luminance_mean(&image) / reference_mean - 1.0;
            println!(
                "Cornell {size}², {}, {n} frames: HDR-FLIP {flip:.4}, PSNR {psnr:.2} dB, \
                 mean luminance {:+.2} %",
                denoiser.name(),
                mean_off * 100.0
            );
            if n == 16 && (flip > bound || mean_off.abs() > 0.01) {
                failures.push(format!(
                    "{size}² {} 16 frames: HDR-FLIP {flip:.4} (bound {bound}), mean {:+.2} %",
                    denoiser.name(),
                    mean_off * 100.0
                ));
            }
        }
    }
    common::assert_no_validation_errors(&ctx);
    failures
}

/// relax meets issue 16's bar (measured 2026-12-21, 16 / 32 / 64 frames:
/// 256² 0.0743 / 0.0639 / 0.0525, 128² 0.0954 / 0.0807 / 0.0693; means
/// within −0.50 … +0.28 %). 16 frames only here, to keep CI short.
#[test]
fn relax_frame_matches_mitsuba_reference() {
    let failures = denoised_against_mitsuba(DenoiserSettings::Relax(Default::default()), &[16]);
    assert!(failures.is_empty(), "{failures:?}");
}

/// reblur meets the same bar since its post-blur under TAA filters the displayed
/// frame alone (measured 2026-12-21, 16 / 32 / 64 frames: 256² 0.0776 / 0.0669 /
/// 0.0585, 128² 0.0995 / 0.0872 / 0.0808; means within −0.57 … +0.75 %; README,
/// Denoising: against Mitsuba). 16 frames only here, to keep CI short.
#[test]
fn reblur_frame_matches_mitsuba_reference() {
    let failures = denoised_against_mitsuba(DenoiserSettings::Reblur(Default::default()), &[16]);
    assert!(failures.is_empty(), "{failures:?}");
}
