//! The ray-query and ray-tracing-pipeline backends give the same image.
use crate::common;

use vk_denoise::gpu::Backend;
use vk_denoise::metrics::psnr_srgb;
use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::{cornell::cornell_box, load_gltf, Scene};

fn compare(scene: &Scene, name: &str, size: u32, spp: u32) {
    let (_lock, ctx) = common::gpu();
    if !(ctx.caps.ray_query && ctx.caps.ray_tracing_pipeline) {
        eprintln!(
            "skipped: {} lacks one of the two backends",
            ctx.caps.device_name
        );
        return;
    }
    let settings = RenderSettings::new(size, size, spp, scene.camera(None).unwrap());
    let q = render_reference(&ctx, scene, &settings, Some(Backend::Query), &mut |_, _| {})
        .expect("query render");
    let p = render_reference(
        &ctx,
        scene,
        &settings,
        Some(Backend::Pipeline),
        &mut |_, _| {},
    )
    .expect("pipeline render");
    assert_eq!(q.backend, Backend::Query);
    assert_eq!(p.backend, Backend::Pipeline);
    let identical = q.pixels == p.pixels;
    let psnr = psnr_srgb(&q.image(), &p.image());
    println!("{name}: backends bit-identical: {identical}, PSNR {psnr:.1} dB");
    common::assert_no_validation_errors(&ctx);
    assert!(
        identical || psnr >= 60.0,
        "{name}: query vs pipeline PSNR {psnr:.1} dB < 60 dB"
    );
    assert_eq!(q.rays, p.rays, "{name}: both backends trace the same rays");
}

#[test]
fn cornell_box_same_on_both_backends() {
    compare(&cornell_box(), "Cornell box", 64, 32);
}

#[test]
fn alpha_masked_scene_same_on_both_backends() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let mut scene =
        load_gltf(&shared.join("scenes/AlphaBlendModeTest/AlphaBlendModeTest.glb")).expect("load");
    scene.env = Some(vk_denoise::scene::EnvMap::constant([1.0, 1.0, 1.0]));
    compare(&scene, "AlphaBlendModeTest", 64, 8);
}
