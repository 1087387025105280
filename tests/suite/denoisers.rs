//! The built-in denoisers (reblur, relax): quality after 16 static frames at
//! one path per signal per frame, against the converged reference, for the
//! Cornell box and a glossy scene under an environment map. Jitter is off
//! (resolving it is TAA's job), so the reference traces pixel centres.
//!
//! The 2048-spp references take 11 minutes each on lavapipe, so they are
//! rendered by this test once and kept in `assets/golden/` (re-bless with
//! VK_DENOISE_BLESS=1). Each run renders a 32-spp image and checks the stored
//! reference against it block by block, so a path-tracer change that moves
//! the converged image fails here with a request to re-bless, instead of
//! being read as a denoiser regression.
use crate::common;

use std::path::PathBuf;
use std::sync::Arc;
use vk_denoise::denoise::DenoiserSettings;
use vk_denoise::gpu::GpuContext;
use vk_denoise::image_io::{read_exr, write_exr, RgbImage};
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
const REFERENCE_SPP: u32 = 2048;
const CHECK_SPP: u32 = 32;
/// 4x4 blocks of 64x64 pixels: at 32 spp the worst block mean is off by
/// about 1 % (noise; see the test's output), so 3 % catches a real change
/// without failing on another CPU's rounding. (8x8 blocks: 2.1 % worst.)
const CHECK_GRID: u32 = 4;
const CHECK_TOLERANCE: f64 = 0.03;

fn reference_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("assets/golden/denoise_reference_{name}_{SIZE}.exr"))
}

fn render_pixel_centres(ctx: &Arc<GpuContext>, scene: &Scene, spp: u32, seed: u32) -> RgbImage {
    // Without jitter (anti-aliasing is TAA's job), the denoisers' target is the
    // converged image through pixel centres.
    let mut settings = RenderSettings::new(SIZE, SIZE, spp, scene.camera(None).unwrap());
    settings.pixel_centre = true;
    settings.seed = seed;
    let out = render_reference(ctx, scene, &settings, None, &mut |_, _| {}).unwrap();
    assert_eq!(out.dropped_samples, 0);
    out.image()
}

fn block_means(img: &RgbImage) -> Vec<[f64; 3]> {
    let b = img.width / CHECK_GRID;
    let mut out = vec![[0f64; 3]; (CHECK_GRID * CHECK_GRID) as usize];
    for y in 0..img.height {
        for x in 0..img.width {
            let p = img.get(x, y);
            let m = &mut out[((y / b) * CHECK_GRID + x / b) as usize];
            for c in 0..3 {
                m[c] += p[c] as f64 / (b * b) as f64;
            }
        }
    }
    out
}

/// The worst block-mean deviation of `check` from `reference`, relative to
/// the block's brightest channel (so near-black channels do not dominate).
fn worst_block_deviation(check: &RgbImage, reference: &RgbImage) -> (usize, f64) {
    let mut worst = (0, 0f64);
    for (i, (a, b)) in block_means(check)
        .iter()
        .zip(block_means(reference))
        .enumerate()
    {
        let scale = b.iter().cloned().fold(0.0, f64::max).max(1e-3);
        for c in 0..3 {
            let d = (a[c] - b[c]).abs() / scale;
            if d > worst.1 {
                worst = (i, d);
            }
        }
    }
    worst
}

/// The stored converged reference (rendered and stored when blessing), after
/// checking that the path tracer still converges to it.
fn converged_reference(ctx: &Arc<GpuContext>, name: &str, scene: &Scene) -> RgbImage {
    let path = reference_path(name);
    if std::env::var("VK_DENOISE_BLESS").is_ok_and(|v| v == "1") {
        let reference = render_pixel_centres(ctx, scene, REFERENCE_SPP, 0);
        write_exr(&path, &reference).expect("write the reference");
        eprintln!("blessed {}", path.display());
    }
    let reference = read_exr(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (render it with VK_DENOISE_BLESS=1 cargo test --release --test suite denoisers::)",
            path.display()
        )
    });
    assert_eq!((reference.width, reference.height), (SIZE, SIZE));
    assert!(all_finite(&reference));
    // An independent noise realisation of the same image.
    let check = render_pixel_centres(ctx, scene, CHECK_SPP, 0x5eed);
    let (block, d) = worst_block_deviation(&check, &reference);
    println!(
        "{name}: stored reference vs a {CHECK_SPP}-spp render: worst block {block} off by {:.2} %",
        d * 100.0
    );
    assert!(
        d <= CHECK_TOLERANCE,
        "{name}: the path tracer no longer converges to {} (block {block} off by {:.1} %): \
         if the change is intended, re-bless with VK_DENOISE_BLESS=1",
        path.display(),
        d * 100.0
    );
    // The guard has teeth: the reference 5 % brighter is caught.
    let brighter = RgbImage {
        pixels: reference
            .pixels
            .iter()
            .map(|p| p.map(|v| v * 1.05))
            .collect(),
        ..reference.clone()
    };
    assert!(worst_block_deviation(&check, &brighter).1 > CHECK_TOLERANCE);
    reference
}

fn composed(r: &mut RealtimeRenderer) -> RgbImage {
    common::read_rgb(r, Signal::Composed)
}

/// Frame `n` of a static camera with `denoiser`: the displayed composition
/// and the same frame's undenoised composition (`Signal::ComposedNoisy`).
fn frame_n(
    ctx: &Arc<GpuContext>,
    scene: &Scene,
    camera: &Camera,
    n: u32,
    denoiser: DenoiserSettings,
) -> (RgbImage, RgbImage) {
    let mut s = RealtimeSettings::new(SIZE, SIZE).with_denoiser(Some(denoiser));
    s.jitter = false;
    s.compose_noisy = true;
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
    (
        composed(&mut r),
        common::read_rgb(&mut r, Signal::ComposedNoisy),
    )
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
    let reference = converged_reference(&ctx, name, scene);
    let mut failures = Vec::new();
    for d in [
        DenoiserSettings::Reblur(Default::default()),
        DenoiserSettings::Relax(Default::default()),
    ] {
        let (denoised, noisy) = frame_n(&ctx, scene, &camera, 16, d);
        assert!(all_finite(&denoised));
        let e = rel_mse(&denoised, &reference);
        let f = hdr_flip(&denoised, &reference);
        let e_noisy = rel_mse(&noisy, &reference);
        let f_noisy = hdr_flip(&noisy, &reference);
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

#[test]
fn a_scene_without_specular_lobes_gets_the_diffuse_only_denoisers() {
    // Pure Lambert everywhere (KHR_materials_specular's factor 0): the
    // specular signal is zero, so the trace pass skips its path and the
    // denoisers their specular half (NRD's *_DIFFUSE variants). Against the
    // same scene with the specular family switched on (so the specular path
    // is traced and denoised, all zero), the diffuse output and the frame
    // must be the same, for fewer rays, less time and less memory.
    let (_lock, ctx) = common::gpu();
    let mut scene = vk_denoise::scene::cornell::cornell_box();
    for m in &mut scene.materials {
        m.specular = 0.0;
    }
    assert!(!scene.features().specular_lobes);
    let camera = scene.camera(None).unwrap();
    let size = 96;
    let frames = 6;
    for denoiser in [
        DenoiserSettings::Reblur(Default::default()),
        DenoiserSettings::Relax(Default::default()),
    ] {
        let run = |specular_lobes: bool| {
            let mut gpu_scene = GpuScene::new(ctx.clone(), &scene).unwrap();
            assert!(!gpu_scene.features.specular_lobes);
            gpu_scene.features.specular_lobes = specular_lobes;
            let settings = RealtimeSettings::new(size, size).with_denoiser(Some(denoiser));
            let mut r = RealtimeRenderer::new(ctx.clone(), gpu_scene, None, settings).unwrap();
            let (mut rays, mut denoise_ms) = (0, 0.0);
            for _ in 0..frames {
                let t = r.render_frame(&camera).unwrap();
                rays += t.rays;
                denoise_ms += t
                    .passes
                    .iter()
                    .filter(|(name, _)| *name == denoiser.name())
                    .map(|(_, ms)| ms)
                    .sum::<f64>();
            }
            let produced_spec = r
                .produced_signals()
                .contains(&Signal::OutSpecRadianceHitDist);
            assert_eq!(produced_spec, specular_lobes);
            assert_eq!(r.specular_denoised(), specular_lobes);
            let diffuse = r.read(Signal::OutDiffRadianceHitDist).unwrap();
            let frame = r.read(Signal::Taa).unwrap();
            (diffuse, frame, rays, denoise_ms, r.denoiser_memory_bytes())
        };
        let (d_only, f_only, rays_only, ms_only, mem_only) = run(false);
        let (d_full, f_full, rays_full, ms_full, mem_full) = run(true);
        let max_rel = |a: &[[f32; 4]], b: &[[f32; 4]], channels: usize| {
            a.iter()
                .zip(b)
                .flat_map(|(x, y)| (0..channels).map(move |c| (x[c], y[c])))
                .map(|(x, y)| ((x - y).abs() / x.abs().max(y.abs()).max(1e-6)) as f64)
                .fold(0.0, f64::max)
        };
        let (dd, df) = (max_rel(&d_only, &d_full, 4), max_rel(&f_only, &f_full, 3));
        println!(
            "{}: diffuse-only vs full, {frames} frames at {size}²: OUT_DIFF max rel. difference {dd:.2e}, \
             frame {df:.2e}; rays {rays_only} vs {rays_full}; denoiser GPU time {ms_only:.1} vs {ms_full:.1} ms; \
             memory {:.2} vs {:.2} MB",
            denoiser.name(),
            mem_only as f64 / 1e6,
            mem_full as f64 / 1e6,
        );
        assert!(
            dd <= 1e-6,
            "{}: OUT_DIFF differs by {dd:e}",
            denoiser.name()
        );
        assert!(
            df <= 1e-5,
            "{}: the frame differs by {df:e}",
            denoiser.name()
        );
        assert!(
            (rays_only as f64) < 0.8 * rays_full as f64,
            "the specular path was traced: {rays_only} vs {rays_full} rays"
        );
        assert!(
            (mem_only as f64) < 0.8 * mem_full as f64,
            "{}: {mem_only} vs {mem_full} bytes",
            denoiser.name()
        );
    }
    common::assert_no_validation_errors(&ctx);
}
