//! `render --mode realtime`: frames of NRD's signals, composed; AOV dumps.
use super::{context, load_scene, OnOff, PackingArg, RealtimeArgs, SceneArgs};
use anyhow::{bail, Context, Result};
use std::path::Path;
use vk_denoise::image_io::{write_exr_rgba, write_image, write_png_srgb8, RgbImage};
use vk_denoise::render::{EnvParams, RealtimeRenderer, RealtimeSettings, Signal, SignalPacking};
use vk_denoise::scene::Scene;

pub fn settings(scene: &SceneArgs, rt: &RealtimeArgs, spp: u32) -> RealtimeSettings {
    let mut s = RealtimeSettings::new(scene.size.0, scene.size.1);
    s.max_bounces = scene.bounces;
    s.seed = scene.seed;
    if let Some(sampler) = scene.sampler {
        s.sampler = sampler.to_sampler();
    }
    s.env = EnvParams {
        intensity: scene.env_intensity,
        rotation_deg: scene.env_rotation,
    };
    s.paths_per_pixel = spp.max(1);
    if let Some(p) = scene.texture_prefilter {
        s.texture_prefilter = p == OnOff::On;
    }
    apply(&mut s, rt);
    s
}

/// The real-time options of `rt` applied to `s`.
fn apply(s: &mut RealtimeSettings, rt: &RealtimeArgs) {
    s.psr_max_hops = rt.psr_hops;
    s.lobe_choice = rt.lobe_choice;
    s.packing = match packing(rt) {
        PackingArg::Relax => SignalPacking::Relax,
        PackingArg::Reblur => SignalPacking::REBLUR_DEFAULT,
    };
    s.denoiser = rt.denoiser;
    s.post.taa = rt.taa == OnOff::On;
    s.jitter = rt.jitter.map_or(s.post.taa, |j| j == OnOff::On);
    s.post.tonemapper = rt.tonemap.to_tonemapper();
    s.nan_watch |= rt.nan_watch;
}

/// The passes one real-time frame of `scene` runs with the options `rt`, as
/// the frame graph recorded them (one 16x16 frame is rendered to find out),
/// and whether a denoiser runs that denoises only the diffuse signal.
pub fn frame_passes(scene: &Scene, rt: &RealtimeArgs) -> Result<(Vec<&'static str>, bool)> {
    let ctx = context(None)?;
    let mut s = RealtimeSettings::new(16, 16);
    apply(&mut s, rt);
    let camera = scene.camera(None)?;
    let gpu_scene = vk_denoise::render::GpuScene::new(ctx.clone(), scene)?;
    let mut renderer = RealtimeRenderer::new(ctx, gpu_scene, None, s)?;
    renderer.render_frame(&camera)?;
    let diffuse_only = renderer.settings().denoiser.is_some() && !renderer.specular_denoised();
    Ok((renderer.frame_passes().to_vec(), diffuse_only))
}

/// The packing asked for, else the one the denoiser eats.
fn packing(rt: &RealtimeArgs) -> PackingArg {
    rt.packing.unwrap_or(match rt.denoiser {
        Some(d) if d.wants_reblur_packing() => PackingArg::Reblur,
        _ => PackingArg::Relax,
    })
}

pub fn render(
    scene_args: &SceneArgs,
    rt: &RealtimeArgs,
    spp: u32,
    out: &Path,
    exposure: super::Exposure,
) -> Result<()> {
    if let Some(d) = rt.denoiser {
        let reblur = packing(rt) == PackingArg::Reblur;
        if d.wants_reblur_packing() != reblur {
            bail!(
                "--denoiser {} needs --packing {}",
                d.name(),
                if reblur { "relax" } else { "reblur" }
            );
        }
    }
    if rt.frames == 0 {
        bail!("--frames must be at least 1");
    }
    if !(rt.fps.is_finite() && rt.fps > 0.0 && rt.time.is_finite()) {
        bail!("--fps must be positive and --time finite");
    }
    if let Some(dir) = &rt.aov {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create AOV directory", dir.display()))?;
    }
    let (scene, camera) = load_scene(scene_args)?;
    let ctx = context(scene_args.device)?;
    let mut gpu_scene = super::upload_scene(&ctx, &scene, scene_args)?;
    if scene.is_animated() {
        let t = scene.instance_transforms_at(rt.time);
        gpu_scene.set_instance_transforms(&t)?;
        gpu_scene.settle_instances()?;
    }
    let mut rt_settings = settings(scene_args, rt, spp);
    rt_settings.post.exposure_stops = exposure.initial_stops();
    let mut renderer = RealtimeRenderer::new(
        ctx.clone(),
        gpu_scene,
        scene_args.backend.to_backend(),
        rt_settings,
    )?;
    eprintln!(
        "real-time: {} on {} ({} backend), {}x{}, {} frames",
        scene.name,
        ctx.caps.device_name,
        renderer.backend.name(),
        scene_args.size.0,
        scene_args.size.1,
        rt.frames
    );
    // --exposure auto meters a frame before the last: with one frame, one more.
    let frames = if exposure == super::Exposure::Auto {
        rt.frames.max(2)
    } else {
        rt.frames
    };
    let bar = indicatif::ProgressBar::new(frames as u64);
    let mut total_ms = 0.0;
    let (mut sanitized, mut problems) = (0u64, Vec::new());
    for f in 0..frames {
        if f > 0 && scene.is_animated() {
            let t = rt.time + f as f32 / rt.fps;
            renderer
                .scene_mut()?
                .set_instance_transforms(&scene.instance_transforms_at(t))?;
        }
        if exposure == super::Exposure::Auto && f + 1 == frames {
            // Metered on the frame before the last (one more is rendered for
            // --frames 1): the last is displayed at the exposure it sets.
            meter_exposure(&mut renderer, scene_args.size)?;
        }
        let timings = renderer.render_frame(&camera)?;
        total_ms += timings.passes.iter().map(|p| p.1).sum::<f64>();
        sanitized += timings.sanitized;
        for c in timings.nan_problems() {
            problems.push(format!("frame {f}: {c}"));
        }
        if let Some(dir) = &rt.aov {
            for s in renderer.produced_signals() {
                let px = renderer.read(s)?;
                let path = dir.join(format!("{}_{f:04}.exr", s.name()));
                write_exr_rgba(&path, scene_args.size.0, scene_args.size.1, &px)?;
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if sanitized > 0 {
        eprintln!(
            "warning: {sanitized} texel(s) of non-finite radiance were written as 0 by the trace pass"
        );
    }
    if !problems.is_empty() {
        let shown = problems.len().min(20);
        eprintln!(
            "warning: the NaN watch saw non-finite or negative values {} time(s):\n  {}",
            problems.len(),
            problems[..shown].join("\n  ")
        );
    } else if renderer.settings().nan_watch && sanitized == 0 {
        eprintln!("nan watch: every watched pass was clean");
    }
    if renderer.settings().nan_watch && sanitized > 0 {
        // The trace pass zeroes what it sanitises before the watch looks, so
        // the passes look clean: the radiance was not.
        eprintln!("nan watch: not clean: the trace pass sanitised {sanitized} texel(s)");
    }
    // EXR: linear HDR after TAA, before the display transform; PNG: the
    // tonemapped frame as the GPU made it.
    let (w, h) = scene_args.size;
    let is_exr = out
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if is_exr {
        let px = renderer.read(Signal::Taa)?;
        let image = RgbImage::new(w, h, px.iter().map(|p| [p[0], p[1], p[2]]).collect())?;
        write_image(out, &image, 0.0)?;
    } else {
        let raw = renderer.read_raw(Signal::Final)?;
        let rgb: Vec<u8> = raw
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        write_png_srgb8(out, w, h, &rgb)?;
    }
    eprintln!(
        "wrote {} (GPU {:.2} ms per frame)",
        out.display(),
        total_ms / frames as f64
    );
    Ok(())
}

/// Sets the renderer's exposure from the last frame's linear HDR output.
fn meter_exposure(renderer: &mut RealtimeRenderer, (w, h): (u32, u32)) -> Result<()> {
    let px = renderer.read(Signal::Taa)?;
    debug_assert_eq!(px.len(), (w * h) as usize);
    let stops = vk_denoise::render::auto_exposure_stops(px.iter().map(|p| [p[0], p[1], p[2]]));
    let mut settings = renderer.settings().clone();
    settings.post.exposure_stops = stops;
    renderer.apply(&settings)?;
    eprintln!("exposure: auto, {stops:+.2} stops");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::{RealtimeArgs, SceneArgs};
    use clap::Parser;

    #[derive(Parser)]
    struct Args {
        #[command(flatten)]
        scene: SceneArgs,
        #[command(flatten)]
        rt: RealtimeArgs,
    }

    fn jitter(args: &[&str]) -> bool {
        let a = Args::try_parse_from(std::iter::once("test").chain(args.iter().copied()))
            .expect("arguments parse");
        super::settings(&a.scene, &a.rt, 1).jitter
    }

    #[test]
    fn jitter_follows_taa_unless_asked_for() {
        assert!(jitter(&[]), "TAA on: jittered");
        assert!(!jitter(&["--taa", "off"]), "TAA off: pixel centres");
        assert!(jitter(&["--taa", "off", "--jitter", "on"]));
        assert!(!jitter(&["--jitter", "off"]));
    }
}
