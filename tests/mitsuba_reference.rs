//! Against an independent renderer: the shared Cornell box, camera 0, 256x256,
//! 1024 spp, compared with Mitsuba 3's 4096 spp render using the glTF BRDF.
mod common;

use vk_denoise::image_io::read_exr;
use vk_denoise::metrics::{mean_rel_diff, psnr_srgb, rel_mse};
use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::load_gltf;

#[test]
fn cornell_box_matches_mitsuba_reference() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let dir = shared.join("scenes/CornellBox");
    let scene = load_gltf(&dir.join("cornell_box.gltf")).expect("shared Cornell box loads");
    let reference =
        read_exr(&dir.join("mitsuba_ref_gltf_4096spp.exr")).expect("reference EXR reads");
    let spp: u32 = std::env::var("VK_DENOISE_MITSUBA_SPP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1024);
    let (_lock, ctx) = common::gpu();
    let settings = RenderSettings::new(256, 256, spp, scene.camera(Some(0)).expect("camera 0"));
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
