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
    /// Also print where the path tracer's time goes, by ablation: the same
    /// samples rendered with the path cut after each bounce, without
    /// environment light sampling and with texture prefiltering toggled, beside the
    /// camera rays alone (ns per sample, and each stage's share)
    #[arg(long)]
    profile: bool,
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
    if args.profile {
        profile(&mut renderer, &args.scene, args.spp, &camera)?;
        // The counters need pipelines of their own (counting is compiled out
        // of every other): a second upload with `profile` on.
        let mut counted = super::upload_scene(&ctx, &scene, &args.scene)?;
        counted.features.profile = true;
        let mut counting = ReferenceRenderer::new(
            ctx.clone(),
            Arc::new(counted),
            args.scene.backend.to_backend(),
        )?;
        let s = settings(&args.scene, args.spp, camera.clone());
        let out = counting.render(&s, Kernel::PathTrace, &mut |_, _| {})?;
        if let Some(p) = out.profile {
            print_path_profile(&p, w as u64 * h as u64 * args.spp as u64);
        }
    }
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

/// Where the path tracer's time goes, by ablation. Each row renders the
/// same samples with one change from the row above (or from the full
/// render), so the difference between rows is the cost of what the change
/// removed: camera rays alone (the ray-cast kernel: traversal to the closest
/// hit, no shading), then paths cut after 0, 1, 2 and 4 bounces, then full
/// paths; and the full render without environment light sampling (NEE's
/// environment share) and with the texture prefilter (the ray-cone LOD) toggled.
fn profile(
    renderer: &mut ReferenceRenderer,
    scene: &SceneArgs,
    spp: u32,
    camera: &vk_denoise::scene::Camera,
) -> Result<()> {
    let (w, h) = scene.size;
    let samples = w as f64 * h as f64 * spp as f64;
    let full = settings(scene, spp, camera.clone());
    // (ns per sample, rays per sample)
    let mut run = |s: &vk_denoise::render::RenderSettings, kernel| -> Result<(f64, f64)> {
        let (secs, rays) = fastest_render(renderer, s, kernel)?;
        Ok((secs * 1e9 / samples, rays as f64 / samples))
    };
    let (ns, rays) = run(&full, Kernel::RayCast)?;
    let mut rows = vec![("camera rays only (ray-cast kernel)".to_string(), ns, rays)];
    for bounces in [0u32, 1, 2, 4] {
        if bounces < full.max_bounces {
            let mut s = full.clone();
            s.max_bounces = bounces;
            let label = match bounces {
                0 => "+ primary hit shading and emission (0 bounces)".to_string(),
                1 => "+ NEE at the primary hit and the first bounce (1)".to_string(),
                b => format!("+ bounces up to {b}"),
            };
            let (ns, rays) = run(&s, Kernel::PathTrace)?;
            rows.push((label, ns, rays));
        }
    }
    let (ns, rays) = run(&full, Kernel::PathTrace)?;
    let label = format!(
        "+ the rest (full paths, up to {} bounces)",
        full.max_bounces
    );
    rows.push((label, ns, rays));
    let total = rows.last().map_or(1.0, |r| r.1).max(1e-9);
    println!(
        "profile ({w}x{h}, {spp} spp; ns per sample per pixel, GPU timestamps, fastest of {RUNS} runs):"
    );
    println!("| stage | rays/sample | ns/sample | this stage | share of full |");
    println!("| --- | ---: | ---: | ---: | ---: |");
    let mut prev = 0.0;
    for (label, ns, rays) in &rows {
        let stage = ns - prev;
        println!(
            "| {label} | {rays:.2} | {ns:.2} | {stage:.2} | {:.0} % |",
            100.0 * stage / total
        );
        prev = *ns;
    }
    let mut no_env = full.clone();
    no_env.env_light_sampling = false;
    let mut no_prefilter = full.clone();
    no_prefilter.texture_prefilter = !full.texture_prefilter;
    let prefilter_label = if full.texture_prefilter {
        "full, texture prefiltering off"
    } else {
        "full, texture prefiltering on"
    };
    for (label, s) in [
        ("full, environment light sampling off", &no_env),
        (prefilter_label, &no_prefilter),
    ] {
        let (ns, rays) = run(s, Kernel::PathTrace)?;
        println!(
            "| {label} | {rays:.2} | {ns:.2} | {:+.2} | {:+.0} % |",
            ns - total,
            100.0 * (ns - total) / total
        );
    }
    Ok(())
}

/// The shaders' counters of a profiled run, per sample.
fn print_path_profile(p: &vk_denoise::render::PathProfile, samples: u64) {
    let per = |n: u64| n as f64 / samples.max(1) as f64;
    let pct = |n: u64| 100.0 * n as f64 / p.paths().max(1) as f64;
    println!("path counters ({samples} samples, {} paths):", p.paths());
    println!(
        "  per sample: {:.2} closest-hit rays, {:.2} shadow rays ({:.0} % blocked), {:.2} surfaces shaded",
        per(p.closest_rays),
        per(p.shadow_rays),
        100.0 * p.shadow_blocked as f64 / p.shadow_rays.max(1) as f64,
        per(p.surfaces)
    );
    println!(
        "  paths ended: {:.1} % missed, {:.1} % max bounces, {:.1} % Russian roulette, {:.1} % back face, {:.1} % BSDF sample failed, {:.1} % unlit, {:.1} % zero throughput",
        pct(p.ended_miss),
        pct(p.ended_max_bounces),
        pct(p.ended_russian_roulette),
        pct(p.ended_back_face),
        pct(p.ended_bsdf),
        pct(p.ended_unlit),
        pct(p.ended_zero_throughput)
    );
    let bins: Vec<String> = p
        .segments
        .iter()
        .enumerate()
        .map(|(i, &n)| {
            let label = if i + 1 == p.segments.len() {
                format!("{}+", i + 1)
            } else {
                format!("{}", i + 1)
            };
            format!("{label}: {:.1} %", pct(n))
        })
        .collect();
    println!("  closest-hit segments per path: {}", bins.join(", "));
}

/// Timed runs per measurement of `--profile` and `--scaling`: on a shared CPU
/// (lavapipe) single runs vary by ±20 %, more than some stages cost.
const RUNS: usize = 3;

/// The fastest of [`RUNS`] renders of the same settings: (seconds, rays).
fn fastest_render(
    renderer: &mut ReferenceRenderer,
    s: &vk_denoise::render::RenderSettings,
    kernel: Kernel,
) -> Result<(f64, u64)> {
    let (mut best, mut rays) = (f64::INFINITY, 0);
    for _ in 0..RUNS {
        let t = std::time::Instant::now();
        let out = renderer.render(s, kernel, &mut |_, _| {})?;
        best = best.min(gpu_or_wall_secs(out.gpu_ms, t.elapsed().as_secs_f64()));
        rays = out.rays;
    }
    Ok((best, rays))
}

/// Camera-ray cost against triangle count: the same view of a sphere made of
/// 1k to 1M triangles in scrambled order. A BVH that works grows the per-ray
/// time with the tree depth (logarithmically), not with the triangle count.
fn scaling(args: &BenchArgs) -> Result<()> {
    let ctx = context(args.scene.device)?;
    let (w, h) = args.scene.size;
    println!(
        "device: {} ({}), camera rays, {}x{}, {} per pixel, fastest of {RUNS} runs",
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
        let (secs, rays) = fastest_render(&mut renderer, &warm, Kernel::RayCast)?;
        let ns = secs * 1e9 / rays.max(1) as f64;
        let base = *first_ns.get_or_insert(ns);
        println!(
            "| {} | {:.0} | {:.3} | {:.1} | {:.2} |",
            scene.triangle_count(),
            build_ms,
            rays as f64 / secs / 1e6,
            ns,
            ns / base
        );
    }
    Ok(())
}
