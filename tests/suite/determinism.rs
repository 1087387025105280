//! Same seed, scene, size and spp give the same image; the split of samples
//! into submissions does not change it beyond float summation order.
use crate::common;

use vk_denoise::metrics::psnr_srgb;
use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::cornell::cornell_box;

#[test]
fn renders_are_deterministic() {
    let (_lock, ctx) = common::gpu();
    let scene = cornell_box();
    let mut settings = RenderSettings::new(48, 48, 16, scene.camera(None).unwrap());
    let a = render_reference(&ctx, &scene, &settings, None, &mut |_, _| {}).unwrap();
    let b = render_reference(&ctx, &scene, &settings, None, &mut |_, _| {}).unwrap();
    assert!(a.pixels == b.pixels, "same settings gave different images");
    settings.samples_per_pass = Some(3);
    let c = render_reference(&ctx, &scene, &settings, None, &mut |_, _| {}).unwrap();
    assert_eq!(c.passes, 6);
    let psnr = psnr_srgb(&a.image(), &c.image());
    println!("1 pass vs 6 passes: PSNR {psnr:.1} dB");
    assert!(psnr > 90.0, "pass split changed the image: {psnr:.1} dB");
    settings.seed = 7;
    let d = render_reference(&ctx, &scene, &settings, None, &mut |_, _| {}).unwrap();
    assert!(a.pixels != d.pixels, "the seed has no effect");
    common::assert_no_validation_errors(&ctx);
}
