//! `vk-denoise accuracy`: error against a converged reference beside the GPU
//! time it cost, over sweeps of the settings (see `vk_denoise::accuracy`).
use super::{context, load_scene, OnOff, SceneArgs};
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use vk_denoise::accuracy::{self, Axis, ReferenceInfo, SweepOptions, AXIS_HELP};
use vk_denoise::image_io::{read_exr, write_exr, RgbImage};
use vk_denoise::render::{EnvParams, RenderSettings};
use vk_denoise::scene::Fnv1a;

fn parse_axis(s: &str) -> Result<Axis, String> {
    s.parse::<Axis>().map_err(|e| e.to_string())
}

#[derive(Args)]
#[command(after_help = format!("Sweep axes (--sweep NAME=VALUES, repeatable; none given: all of them):\n{AXIS_HELP}\n\n\
Outputs in --out: accuracy.csv, accuracy.json, accuracy.md, error_vs_time.svg/.png,\n\
error_vs_samples.svg/.png, images/point_NNN.exr with --keep-images, and the cached reference."))]
pub struct AccuracyArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// A converged linear EXR of the same scene, camera and size to measure against
    /// (default: our own reference mode at --reference-spp, cached in --out)
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Samples per pixel of the reference this command renders when none is given
    #[arg(long, default_value_t = 4096)]
    reference_spp: u32,
    /// One swept setting, NAME=VALUES (repeatable; see below)
    #[arg(long = "sweep", value_parser = parse_axis)]
    sweeps: Vec<Axis>,
    /// Samples per pixel of reference-mode points off the spp axis
    #[arg(long, default_value_t = 64)]
    fixed_spp: u32,
    /// Frames of real-time points off the frames axis
    #[arg(long, default_value_t = 16)]
    fixed_frames: u32,
    /// Also write every point's image (images/point_NNN.exr, at its render size)
    #[arg(long)]
    keep_images: bool,
    /// Directory of the report
    #[arg(long, default_value = "accuracy")]
    out: PathBuf,
}

/// The cache key of a self-rendered reference: the scene's content and every
/// setting that changes the converged image.
fn reference_key(scene_hash: u64, s: &RenderSettings) -> u64 {
    let mut h = Fnv1a::default();
    h.write(&scene_hash.to_le_bytes());
    let c = &s.camera;
    h.write(
        format!(
            "{}x{} spp {} seed {} bounces {} rr {} prefilter {} sampler {} env {} {} camera {:?} {:?} {:?} {}",
            s.width,
            s.height,
            s.spp,
            s.seed,
            s.max_bounces,
            s.rr_start,
            s.texture_prefilter,
            s.sampler.name(),
            s.env.intensity,
            s.env.rotation_deg,
            c.position,
            c.forward,
            c.up,
            c.yfov
        )
        .as_bytes(),
    );
    h.0
}

fn check_dir(out: &Path) -> Result<()> {
    if out.exists() && !out.is_dir() {
        bail!("{}: --out must be a directory", out.display());
    }
    Ok(())
}

pub fn run(args: AccuracyArgs) -> Result<()> {
    if args.reference_spp == 0 || args.fixed_spp == 0 || args.fixed_frames == 0 {
        bail!("--reference-spp, --fixed-spp and --fixed-frames must be at least 1");
    }
    check_dir(&args.out)?;
    let (w, h) = args.scene.size;
    // Everything that can be refused is refused before anything is rendered or written.
    let given = match &args.reference {
        Some(path) => {
            if !path.is_file() {
                bail!("reference {}: no such file", path.display());
            }
            let img = read_exr(path).with_context(|| format!("reference {}", path.display()))?;
            if (img.width, img.height) != (w, h) {
                bail!(
                    "reference {} is {}x{}, but --size is {}x{}: render the reference at the sweep's size",
                    path.display(),
                    img.width,
                    img.height,
                    w,
                    h
                );
            }
            Some((path.clone(), img))
        }
        None => None,
    };
    let (scene, camera) = load_scene(&args.scene)?;
    let options = SweepOptions {
        width: w,
        height: h,
        camera: camera.clone(),
        env: EnvParams {
            intensity: args.scene.env_intensity,
            rotation_deg: args.scene.env_rotation,
        },
        backend: args.scene.backend.to_backend(),
        seed: args.scene.seed,
        max_bounces: args.scene.bounces,
        fixed_spp: args.fixed_spp,
        fixed_frames: args.fixed_frames,
        keep_images: args.keep_images,
        texture_prefilter: args.scene.texture_prefilter.map(|p| p == OnOff::On),
        sampler: args.scene.sampler.map(|s| s.to_sampler()),
    };
    let plan = accuracy::describe_plan(&args.sweeps, &options)?;
    let ctx = context(args.scene.device)?;
    eprintln!(
        "accuracy: {} on {} ({}), {}x{}, {} runs",
        scene.name,
        ctx.caps.device_name,
        ctx.caps.driver_name,
        w,
        h,
        plan.len()
    );

    let (reference, info) = match given {
        Some((path, img)) => {
            let info = ReferenceInfo {
                source: "file",
                path,
                spp: None,
                texture_prefilter: false,
                mean_luminance: accuracy::luminance_mean(&img),
            };
            (img, info)
        }
        None => own_reference(&args, &scene, camera, &ctx)?,
    };
    eprintln!(
        "reference: {} ({})",
        info.path.display(),
        match info.source {
            "file" => "given".to_string(),
            s => format!("{s}, {} spp of our reference mode", info.spp.unwrap_or(0)),
        }
    );

    let bar = indicatif::ProgressBar::new(1);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:32} [{bar:40}] {percent}%, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let report = accuracy::run_sweep(
        &ctx,
        &scene,
        &reference,
        info,
        &args.sweeps,
        &options,
        &mut |done, total, what| {
            bar.set_length(total);
            bar.set_position(done);
            bar.set_message(what.to_string());
        },
    )?;
    bar.finish_and_clear();
    let files = accuracy::write_report(&report, &args.out)?;
    for t in report
        .targets
        .iter()
        .filter(|t| t.metric == "hdr_flip" && t.target == 0.10)
    {
        match t.ms {
            Some(ms) => eprintln!(
                "  {}: HDR-FLIP 0.10 after {:.1} ms of GPU time",
                t.family, ms
            ),
            None => eprintln!(
                "  {}: never reaches HDR-FLIP 0.10 (best {:.4} after {:.1} ms)",
                t.family, t.best, t.best_ms
            ),
        }
    }
    eprintln!(
        "wrote {} files into {} ({} points, {} on the Pareto front, {:.1} s)",
        files.len(),
        args.out.display(),
        report.points.len(),
        report.points.iter().filter(|p| p.pareto).count(),
        report.wall_s
    );
    Ok(())
}

/// Our own converged reference: reused from --out when an earlier run made it
/// with the same scene and settings, else rendered and cached there.
fn own_reference(
    args: &AccuracyArgs,
    scene: &vk_denoise::scene::Scene,
    camera: vk_denoise::scene::Camera,
    ctx: &std::sync::Arc<vk_denoise::gpu::GpuContext>,
) -> Result<(RgbImage, ReferenceInfo)> {
    let mut s = super::settings(&args.scene, args.reference_spp, camera);
    // Another seed than the points', so the reference's noise is independent of theirs.
    s.seed = args.scene.seed.wrapping_add(0x5eed_0001);
    let key = reference_key(scene.content_hash(), &s);
    let path = args.out.join(format!("reference_{key:016x}.exr"));
    let spp = Some(args.reference_spp);
    if path.is_file() {
        if let Ok(img) = read_exr(&path) {
            if (img.width, img.height) == (s.width, s.height) {
                let mean_luminance = accuracy::luminance_mean(&img);
                return Ok((
                    img,
                    ReferenceInfo {
                        source: "cached",
                        path,
                        spp,
                        texture_prefilter: s.texture_prefilter,
                        mean_luminance,
                    },
                ));
            }
        }
    }
    eprintln!(
        "rendering the reference: {} spp at {}x{} (cached for later runs)",
        s.spp, s.width, s.height
    );
    let bar = super::progress_bar(s.spp, "reference");
    let out = vk_denoise::render::render_reference(
        ctx,
        scene,
        &s,
        args.scene.backend.to_backend(),
        &mut |done, _| bar.set_position(done as u64),
    )?;
    bar.finish_and_clear();
    if out.dropped_samples > 0 {
        eprintln!(
            "warning: the reference dropped {} non-finite samples",
            out.dropped_samples
        );
    }
    let img = out.image();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create the report directory", args.out.display()))?;
    write_exr(&path, &img)?;
    let meta = serde_json::json!({
        "scene": scene.name,
        "scene_hash": format!("{:016x}", scene.content_hash()),
        "width": s.width,
        "height": s.height,
        "spp": s.spp,
        "seed": s.seed,
        "max_bounces": s.max_bounces,
        "rr_start": s.rr_start,
        "texture_prefilter": s.texture_prefilter,
        "env_intensity": s.env.intensity,
        "env_rotation_deg": s.env.rotation_deg,
        "device": ctx.caps.device_name,
        "gpu_ms": out.gpu_ms,
    });
    let json = path.with_extension("json");
    std::fs::write(&json, serde_json::to_string_pretty(&meta)?)
        .with_context(|| format!("{}: cannot write", json.display()))?;
    let mean_luminance = accuracy::luminance_mean(&img);
    Ok((
        img,
        ReferenceInfo {
            source: "rendered",
            path,
            spp,
            texture_prefilter: s.texture_prefilter,
            mean_luminance,
        },
    ))
}
