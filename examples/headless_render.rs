//! The shortest use of the library: load a glTF scene (or the built-in Cornell
//! box), render real-time frames (path-traced signals, relax-denoised, TAA,
//! tonemapped) on a device of vk-denoise's own choosing, and write the last
//! one as PNG.
//!
//! ```sh
//! cargo run --release --example headless_render -- [OUT.png [SCENE.gltf]]
//! ```
use anyhow::Result;
use std::path::Path;
use std::sync::Arc;
use vk_denoise::denoise::DenoiserSettings;
use vk_denoise::gpu::{ContextDesc, GpuContext};
use vk_denoise::render::{GpuScene, RealtimeRenderer, RealtimeSettings, Signal};

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let out = args.next().unwrap_or_else(|| "headless.png".into());
    let scene = match args.next() {
        Some(path) => vk_denoise::scene::load_gltf(Path::new(&path))?,
        None => vk_denoise::scene::cornell::cornell_box(),
    };
    let ctx = Arc::new(GpuContext::new(&ContextDesc::default())?);
    let (w, h) = (256, 256);
    let settings = RealtimeSettings::new(w, h)
        .with_denoiser(Some(DenoiserSettings::Relax(Default::default())));
    let gpu_scene = GpuScene::new(ctx.clone(), &scene)?;
    let mut renderer = RealtimeRenderer::new(ctx.clone(), gpu_scene, None, settings)?;
    let camera = scene.camera(None)?;
    for _ in 0..16 {
        renderer.render_frame(&camera)?;
    }
    // The final frame is RGBA8, sRGB-encoded: drop alpha and write it as is.
    let rgba = renderer.read_raw(Signal::Final)?;
    let rgb: Vec<u8> = rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    vk_denoise::image_io::write_png_srgb8(Path::new(&out), w, h, &rgb)?;
    println!("wrote {out}");
    Ok(())
}
