//! `view`: the interactive viewer on the scene the arguments describe.
use super::{load_scene, realtime, OnOff, RealtimeArgs, SceneArgs};
use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;
use vk_denoise::viewer::{self, ViewerOptions};

#[derive(Args)]
pub struct ViewArgs {
    #[command(flatten)]
    scene: SceneArgs,
    #[command(flatten)]
    realtime: RealtimeArgs,
    /// Paths per signal per frame
    #[arg(long = "spp", default_value_t = 1)]
    spp: u32,
    /// Exposure in stops, or `auto` (metered from the frames, smoothed)
    #[arg(long, default_value = "0", value_parser = super::parse_exposure)]
    exposure: super::Exposure,
    /// Wait for vertical sync when presenting
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    vsync: OnOff,
    /// Run the commands in this file (frames, screenshot, resize, open, expect-error, view, split, quit)
    #[arg(long)]
    script: Option<PathBuf>,
    /// Where the screenshot key (F12) writes its PNG and EXR
    #[arg(long, default_value = ".")]
    screenshot_dir: PathBuf,
}

pub fn run(args: ViewArgs) -> Result<()> {
    if !args.screenshot_dir.is_dir() {
        bail!(
            "{}: screenshot directory does not exist",
            args.screenshot_dir.display()
        );
    }
    let (scene, camera) = load_scene(&args.scene)?;
    let mut settings = realtime::settings(&args.scene, &args.realtime, args.spp);
    settings.post.exposure_stops = args.exposure.initial_stops();
    viewer::run(ViewerOptions {
        scene,
        scene_path: args.scene.scene.clone(),
        camera,
        backend: args.scene.backend.to_backend(),
        device: args.scene.device,
        settings,
        script: args.script,
        screenshot_dir: args.screenshot_dir,
        vsync: args.vsync == OnOff::On,
        auto_exposure: args.exposure == super::Exposure::Auto,
        validation: super::validating(),
        import: args.scene.import.options(),
    })?;
    Ok(())
}
