//! `vk-denoise bench`: path-tracing throughput beside the raw ray-cast ceiling
//! of the same device and scene, measured in the same run.
use super::{context, load_scene, settings, SceneArgs};
use anyhow::Result;
use clap::Args;
use std::sync::Arc;
use vk_denoise::render::{GpuScene, Kernel, ReferenceRenderer};

#[derive(Args)]
pub struct BenchArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Samples per pixel of the timed path-tracing run
    #[arg(long, default_value_t = 64)]
    spp: u32,
    /// Camera rays per pixel of the timed ray-cast run
    #[arg(long, default_value_t = 64)]
    cast_rays: u32,
}

pub fn run(args: BenchArgs) -> Result<()> {
    let (scene, camera) = load_scene(&args.scene)?;
    let ctx = context(args.scene.device)?;
    let gpu_scene = Arc::new(GpuScene::new(ctx.clone(), &scene)?);
    let mut renderer =
        ReferenceRenderer::new(ctx.clone(), gpu_scene, args.scene.backend.to_backend())?;
    let (w, h) = args.scene.size;
    println!(
        "device: {} ({}), backend: {}, scene: {}, {} triangles, {}x{}",
        ctx.caps.device_name,
        ctx.caps.driver_name,
        renderer.backend.name(),
        scene.name,
        scene.triangle_count(),
        w,
        h
    );
    // Warm-up: drivers (lavapipe especially) compile shaders at first dispatch.
    let mut warm = settings(&args.scene, 1, camera.clone());
    renderer.render(&warm, Kernel::PathTrace, &mut |_, _| {})?;
    warm.spp = 1;
    renderer.render(&warm, Kernel::RayCast, &mut |_, _| {})?;

    let pt = settings(&args.scene, args.spp, camera.clone());
    let t = std::time::Instant::now();
    let out = renderer.render(&pt, Kernel::PathTrace, &mut |_, _| {})?;
    let wall = t.elapsed().as_secs_f64();
    let secs = if out.gpu_ms > 0.0 {
        out.gpu_ms / 1e3
    } else {
        wall
    };
    let samples = w as f64 * h as f64 * args.spp as f64;
    println!(
        "path tracing: {:.3} Mrays/s, {:.3} Msamples/s, {:.2} rays/sample ({} spp, {} passes, GPU {:.1} ms, wall {:.1} ms)",
        out.rays as f64 / secs / 1e6,
        samples / secs / 1e6,
        out.rays as f64 / samples,
        args.spp,
        out.passes,
        out.gpu_ms,
        wall * 1e3
    );

    let rc = settings(&args.scene, args.cast_rays, camera);
    let t = std::time::Instant::now();
    let cast = renderer.render(&rc, Kernel::RayCast, &mut |_, _| {})?;
    let wall = t.elapsed().as_secs_f64();
    let secs_c = if cast.gpu_ms > 0.0 {
        cast.gpu_ms / 1e3
    } else {
        wall
    };
    let ceiling = cast.rays as f64 / secs_c / 1e6;
    println!(
        "ray-cast ceiling: {:.3} Mrays/s ({} rays, GPU {:.1} ms, wall {:.1} ms)",
        ceiling,
        cast.rays,
        cast.gpu_ms,
        wall * 1e3
    );
    println!(
        "path tracer reaches {:.1} % of the ray-cast ceiling",
        100.0 * (out.rays as f64 / secs / 1e6) / ceiling
    );
    Ok(())
}
