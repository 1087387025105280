//! `vk-denoise bench`: path-tracing throughput beside the raw ray-cast ceiling
//! of the same device and scene, measured in the same run.
use super::{context, load_scene, settings, SceneArgs};
use anyhow::Result;
use clap::Args;
use std::sync::Arc;
use vk_denoise::render::{GpuScene, Kernel, RealtimeRenderer, ReferenceRenderer};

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
    /// Also time this many real-time frames (after 2 warm-up frames); 0 = skip
    #[arg(long, default_value_t = 0)]
    realtime_frames: u32,
    #[command(flatten)]
    realtime: super::RealtimeArgs,
    /// Instead of SCENE: time camera rays against a scrambled sphere of 1k,
    /// 10k, 100k and 1M triangles (traversal cost against scene size)
    #[arg(long)]
    scaling: bool,
}

/// Seconds from GPU timestamps, or the wall clock where the device has none.
fn gpu_or_wall_secs(gpu_ms: f64, wall_secs: f64) -> f64 {
    if gpu_ms > 0.0 {
        gpu_ms / 1e3
    } else {
        wall_secs
    }
}

pub fn run(args: BenchArgs) -> Result<()> {
    if args.scaling {
        return scaling(&args);
    }
    let (scene, camera) = load_scene(&args.scene)?;
    let ctx = context(args.scene.device)?;
    let gpu_scene = Arc::new(super::upload_scene(&ctx, &scene, &args.scene)?);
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
    let secs = gpu_or_wall_secs(out.gpu_ms, wall);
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

    let rc = settings(&args.scene, args.cast_rays, camera.clone());
    let t = std::time::Instant::now();
    let cast = renderer.render(&rc, Kernel::RayCast, &mut |_, _| {})?;
    let wall = t.elapsed().as_secs_f64();
    let secs_c = gpu_or_wall_secs(cast.gpu_ms, wall);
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
    drop(renderer);
    if args.realtime_frames > 0 {
        let gpu_scene = super::upload_scene(&ctx, &scene, &args.scene)?;
        let settings = super::realtime::settings(&args.scene, &args.realtime, 1);
        let mut rt = RealtimeRenderer::new(
            ctx.clone(),
            gpu_scene,
            args.scene.backend.to_backend(),
            settings,
        )?;
        for _ in 0..2 {
            rt.render_frame(&camera)?;
        }
        let mut per_pass: Vec<(&'static str, f64)> = Vec::new();
        let mut rays = 0u64;
        let t = std::time::Instant::now();
        for _ in 0..args.realtime_frames {
            let f = rt.render_frame(&camera)?;
            rays += f.rays;
            for (name, ms) in f.passes {
                match per_pass.iter_mut().find(|p| p.0 == name) {
                    Some(p) => p.1 += ms,
                    None => per_pass.push((name, ms)),
                }
            }
        }
        let wall = t.elapsed().as_secs_f64() * 1e3 / args.realtime_frames as f64;
        let n = args.realtime_frames as f64;
        let gpu: f64 = per_pass.iter().map(|p| p.1).sum::<f64>() / n;
        println!(
            "real-time frame ({} backend, {}x{}): GPU {:.3} ms, wall {:.3} ms, {:.1} Mrays/s",
            rt.backend.name(),
            w,
            h,
            gpu,
            wall,
            rays as f64 / n / (gpu * 1e-3) / 1e6
        );
        for (name, ms) in per_pass {
            println!("  pass {name}: {:.3} ms", ms / n);
        }
        if let Some(d) = rt.settings().denoiser {
            println!(
                "  denoiser {} GPU memory: {:.1} MB (its permanent and transient pools; the signals are the renderer's)",
                d.name(),
                rt.denoiser_memory_bytes() as f64 / (1024.0 * 1024.0)
            );
        }
    }
    Ok(())
}

/// Camera-ray cost against triangle count: the same view of a sphere made of
/// 1k to 1M triangles in scrambled order. A BVH that works grows the per-ray
/// time with the tree depth (logarithmically), not with the triangle count.
fn scaling(args: &BenchArgs) -> Result<()> {
    let ctx = context(args.scene.device)?;
    let (w, h) = args.scene.size;
    println!(
        "device: {} ({}), camera rays, {}x{}, {} per pixel",
        ctx.caps.device_name, ctx.caps.driver_name, w, h, args.cast_rays
    );
    println!("| triangles | upload + BVH build ms | Mrays/s | ns per ray | x of the smallest |");
    println!("| ---: | ---: | ---: | ---: | ---: |");
    let mut first_ns = None;
    for target in [1_000u32, 10_000, 100_000, 1_000_000] {
        let scene = vk_denoise::scene::procedural::scrambled_sphere(target);
        let camera = scene.camera(None)?;
        let t = std::time::Instant::now();
        let gpu_scene = Arc::new(GpuScene::new(ctx.clone(), &scene)?);
        let build_ms = t.elapsed().as_secs_f64() * 1e3;
        let mut renderer =
            ReferenceRenderer::new(ctx.clone(), gpu_scene, args.scene.backend.to_backend())?;
        let mut warm = settings(&args.scene, 1, camera.clone());
        renderer.render(&warm, Kernel::RayCast, &mut |_, _| {})?;
        warm.spp = args.cast_rays;
        let t = std::time::Instant::now();
        let cast = renderer.render(&warm, Kernel::RayCast, &mut |_, _| {})?;
        let secs = gpu_or_wall_secs(cast.gpu_ms, t.elapsed().as_secs_f64());
        let ns = secs * 1e9 / cast.rays.max(1) as f64;
        let base = *first_ns.get_or_insert(ns);
        println!(
            "| {} | {:.0} | {:.3} | {:.1} | {:.2} |",
            scene.triangle_count(),
            build_ms,
            cast.rays as f64 / secs / 1e6,
            ns,
            ns / base
        );
    }
    Ok(())
}
