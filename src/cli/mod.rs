//! Command-line front end: argument parsing, scene loading, progress and output.
use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use glam::Vec3;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use vk_denoise::denoise::{DenoiserChoice, DenoiserSettings};
use vk_denoise::gpu::{Backend, ContextDesc, GpuContext};
use vk_denoise::image_io::{write_image, RgbImage};
use vk_denoise::render::{EnvParams, GpuScene, Kernel, ReferenceRenderer, RenderSettings, Sampler};
use vk_denoise::scene::{self, Camera, EnvMap, Scene, Sky};

mod accuracy;
mod bench;
mod realtime;
#[cfg(feature = "viewer")]
mod view;

#[derive(Parser)]
#[command(
    name = "vk-denoise",
    version,
    about = "Vulkan path tracer with real-time denoising"
)]
struct Cli {
    /// Run under the Khronos validation layer with synchronization validation
    /// (an error when the layer is not installed) and exit non-zero when it
    /// reported any error. Without it, validation is off unless
    /// VK_DENOISE_VALIDATION=1.
    #[arg(long, global = true)]
    validate: bool,
    #[command(subcommand)]
    command: Command,
}

/// Set once from `--validate` before any context exists.
static VALIDATE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
/// Counts of every context the command created, read when it is done.
static VALIDATION_COUNTERS: std::sync::Mutex<Vec<vk_denoise::gpu::ValidationCounter>> =
    std::sync::Mutex::new(Vec::new());

#[derive(Subcommand)]
enum Command {
    /// Render a glTF scene (or the embedded Cornell box) to an EXR or PNG file.
    Render(RenderArgs),
    /// Print what was imported from a glTF scene and the effects it calls for.
    Info {
        /// .gltf or .glb file
        scene: PathBuf,
        #[command(flatten)]
        import: ImportArgs,
        /// Also list the passes a real-time frame of this scene runs with the
        /// real-time options given (renders one 16x16 frame on the GPU)
        #[arg(long)]
        passes: bool,
        #[command(flatten)]
        realtime: RealtimeArgs,
    },
    /// Measure path-tracing throughput beside the device's ray-cast ceiling.
    Bench(bench::BenchArgs),
    /// Measure what accuracy costs in time: error against a converged reference
    /// beside GPU time, over sweeps of the settings (CSV, JSON, Markdown, plots).
    Accuracy(accuracy::AccuracyArgs),
    /// List Vulkan devices and what they support.
    Devices,
    /// Open the interactive viewer on a scene (needs the `viewer` feature).
    #[cfg(feature = "viewer")]
    View(view::ViewArgs),
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum BackendArg {
    Auto,
    Query,
    Pipeline,
}

impl BackendArg {
    pub fn to_backend(self) -> Option<Backend> {
        match self {
            BackendArg::Auto => None,
            BackendArg::Query => Some(Backend::Query),
            BackendArg::Pipeline => Some(Backend::Pipeline),
        }
    }
}

/// Options shared by every command that renders.
#[derive(Args, Clone, Debug)]
pub struct SceneArgs {
    /// .gltf or .glb scene; the embedded Cornell box when omitted
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub import: ImportArgs,
    /// A scene built in code instead of a file: cornell, mirror, furnace, checker
    #[arg(long, conflicts_with = "scene", value_parser = ["cornell", "mirror", "furnace", "checker"])]
    pub builtin: Option<String>,
    /// Image size, WIDTHxHEIGHT
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Camera of the scene to use (default: the first, else one framing the scene)
    #[arg(long, conflicts_with_all = ["look_from", "look_at"])]
    pub camera: Option<usize>,
    /// Camera position X,Y,Z (with --look-at)
    #[arg(long, value_parser = parse_vec3, requires = "look_at")]
    pub look_from: Option<Vec3>,
    /// Camera target X,Y,Z (with --look-from)
    #[arg(long, value_parser = parse_vec3, requires = "look_from")]
    pub look_at: Option<Vec3>,
    /// Vertical field of view in degrees (with --look-from/--look-at, or overriding the camera's)
    #[arg(long)]
    pub fov: Option<f32>,
    /// Equirectangular environment map (.hdr or .exr)
    #[arg(long)]
    pub envmap: Option<PathBuf>,
    /// Light the scene with the default sky even where it has lights of its own
    /// (without --envmap, scenes with no lights and no lamps get it anyway)
    #[arg(long, conflicts_with = "envmap")]
    pub sky: bool,
    /// No default sky: a scene without lights stays black (as glTF defines it)
    #[arg(long, conflicts_with = "sky")]
    pub no_default_light: bool,
    /// The default sky's sun elevation, degrees above the horizon
    #[arg(long, default_value_t = Sky::default().sun_elevation)]
    pub sun_elevation: f32,
    /// The default sky's sun azimuth, degrees from +Z towards +X (0: from the front of a model facing +Z)
    #[arg(long, default_value_t = Sky::default().sun_azimuth)]
    pub sun_azimuth: f32,
    /// The default sky's turbidity (Preetham's T: 2 very clear, 3 clear, 6 hazy; 1.7..=10)
    #[arg(long, default_value_t = Sky::default().turbidity)]
    pub turbidity: f32,
    /// The default sky's ground albedo, below the horizon (0..=1)
    #[arg(long, default_value_t = Sky::default().ground_albedo)]
    pub ground_albedo: f32,
    /// Environment radiance scale
    #[arg(long, default_value_t = 1.0)]
    pub env_intensity: f32,
    /// Environment rotation about +Y, degrees
    #[arg(long, default_value_t = 0.0)]
    pub env_rotation: f32,
    /// Tracing backend: ray queries in compute, or a ray-tracing pipeline
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    /// Vulkan device index (see `vk-denoise devices`)
    #[arg(long)]
    pub device: Option<usize>,
    /// Maximum bounces
    #[arg(long, default_value_t = 64)]
    pub bounces: u32,
    /// Random seed
    #[arg(long, default_value_t = 0)]
    pub seed: u32,
    /// Texture mip level from the ray cone's footprint. Both modes default to off: every
    /// texture at full resolution, the pixel's true integral; on gives less texture noise
    /// per sample or frame, and converges to the prefiltered image instead (see README)
    #[arg(long, value_enum)]
    pub texture_prefilter: Option<OnOff>,
    /// The paths' random numbers: `sobol` (the default; Owen-scrambled
    /// Sobol': less error per sample; in real-time mode one sequence over the
    /// screen and the frames, see `RealtimeSettings::sampler`) or
    /// `independent` (white noise)
    #[arg(long, value_enum)]
    pub sampler: Option<SamplerArg>,
    /// Ignore the materials' normal textures (shading normals from the mesh),
    /// as `reference_render.py --no-normal-maps` does: for comparisons with a
    /// renderer whose normal-map tangent frame differs from glTF's
    #[arg(long)]
    pub no_normal_maps: bool,
    /// Which effects the shaders are compiled with: `scene` (only those the
    /// scene uses, the default) or `all` (the unspecialised pipelines, for
    /// comparison and debugging; the image is the same)
    #[arg(long, value_enum, default_value_t = FeaturesArg::Scene)]
    pub features: FeaturesArg,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum SamplerArg {
    Sobol,
    Independent,
}

impl SamplerArg {
    pub fn to_sampler(self) -> Sampler {
        match self {
            SamplerArg::Sobol => Sampler::Sobol,
            SamplerArg::Independent => Sampler::Independent,
        }
    }
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum FeaturesArg {
    Scene,
    All,
}

/// Uploads `scene`, with the pipelines' feature set that `args` asks for.
pub fn upload_scene(ctx: &Arc<GpuContext>, scene: &Scene, args: &SceneArgs) -> Result<GpuScene> {
    let mut gpu_scene = GpuScene::new(ctx.clone(), scene)?;
    if args.features == FeaturesArg::All {
        gpu_scene.features = vk_denoise::render::SceneFeatures::ALL;
    }
    Ok(gpu_scene)
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum ModeArg {
    /// Converged path tracing (progressive accumulation)
    Reference,
    /// Real-time frames: NRD's signals, denoised, composed, TAA, tonemapped (the default)
    Realtime,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum OnOff {
    On,
    Off,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum TonemapArg {
    Aces,
    Agx,
    Neutral,
    Reinhard,
    Clip,
}

impl TonemapArg {
    pub fn to_tonemapper(self) -> vk_denoise::render::Tonemapper {
        use vk_denoise::render::Tonemapper as T;
        match self {
            TonemapArg::Aces => T::Aces,
            TonemapArg::Agx => T::Agx,
            TonemapArg::Neutral => T::Neutral,
            TonemapArg::Reinhard => T::Reinhard,
            TonemapArg::Clip => T::Clip,
        }
    }
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum PackingArg {
    Relax,
    Reblur,
}

/// `--denoiser NAME`: the library's choice, refused where this build cannot run it.
fn parse_denoiser(name: &str) -> Result<DenoiserChoice, String> {
    let choice = DenoiserSettings::parse(name).map_err(|e| e.to_string())?;
    if choice.is_some_and(|d| !d.available()) {
        return Err("NRD not available in this build (see README: NRD_DIR)".into());
    }
    Ok(choice)
}

/// Real-time mode options.
#[derive(Args, Clone, Debug)]
pub struct RealtimeArgs {
    /// Frames to render (real-time mode); the last one is written to --out
    #[arg(long, default_value_t = 32)]
    pub frames: u32,
    /// Frame rate for animation playback, frames per second
    #[arg(long, default_value_t = 30.0)]
    pub fps: f32,
    /// Animation time of the first frame, seconds
    #[arg(long, default_value_t = 0.0)]
    pub time: f32,
    /// Denoiser (real-time mode): none, the built-in reblur or relax, or NVIDIA's
    /// nrd-reblur or nrd-relax (when linked; nrd = nrd-reblur)
    #[arg(long, default_value = "relax", value_parser = parse_denoiser)]
    pub denoiser: DenoiserChoice,
    /// Write every signal of every frame as EXR into this directory
    #[arg(long)]
    pub aov: Option<PathBuf>,
    /// Temporal anti-aliasing (real-time mode)
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    pub taa: OnOff,
    /// Sub-pixel camera jitter (real-time mode; default: on with TAA, off without, where it
    /// would only make the frame shimmer)
    #[arg(long, value_enum)]
    pub jitter: Option<OnOff>,
    /// Display transform of the PNG output (real-time mode; EXR keeps linear HDR)
    #[arg(long, value_enum, default_value_t = TonemapArg::Aces)]
    pub tonemap: TonemapArg,
    /// Radiance + hit-distance packing of the diffuse/specular signals (default: the denoiser's)
    #[arg(long, value_enum)]
    pub packing: Option<PackingArg>,
    /// Primary surface replacement: hops through perfect mirrors and smooth glass followed (0 = off)
    #[arg(long, default_value_t = 4)]
    pub psr_hops: u32,
    /// One secondary path per pixel with a random lobe choice (instead of one per lobe)
    #[arg(long)]
    pub lobe_choice: bool,
    /// Count NaN, Inf and negative texels after every pass and report them
    /// (real-time mode; also VK_DENOISE_NAN_WATCH=1)
    #[arg(long)]
    pub nan_watch: bool,
}

#[derive(Args)]
struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Rendering mode
    #[arg(long, value_enum, default_value_t = ModeArg::Realtime)]
    mode: ModeArg,
    #[command(flatten)]
    realtime: RealtimeArgs,
    /// Output file: .exr (linear float RGB) or .png (sRGB, clamped)
    #[arg(long, short, default_value = "render.png")]
    out: PathBuf,
    /// Samples per pixel (reference mode, default 256); paths per signal per frame (real-time mode, default 1)
    #[arg(long = "spp")]
    spp_arg: Option<u32>,
    #[arg(skip)]
    spp: u32,
    #[arg(skip)]
    spp_given: bool,
    /// Exposure applied to PNG output: stops, or `auto` (the frame's log-average
    /// luminance to middle grey)
    #[arg(long, default_value = "0", value_parser = parse_exposure)]
    exposure: Exposure,
}

/// `--exposure`: stops, or metered from the frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Exposure {
    /// A fixed exposure, stops.
    Stops(f32),
    /// The frame's log-average luminance to middle grey (see `auto_exposure_stops`).
    Auto,
}

impl Exposure {
    /// The stops a renderer starts with (metering sets them later for `auto`).
    pub(crate) fn initial_stops(self) -> f32 {
        match self {
            Exposure::Stops(s) => s,
            Exposure::Auto => 0.0,
        }
    }
}

pub(crate) fn parse_exposure(s: &str) -> Result<Exposure, String> {
    if s.eq_ignore_ascii_case("auto") {
        return Ok(Exposure::Auto);
    }
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v.abs() <= 32.0 => Ok(Exposure::Stops(v)),
        _ => Err(format!("expected stops (-32..=32) or 'auto', not '{s}'")),
    }
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or("expected WIDTHxHEIGHT, e.g. 256x256")?;
    let w: u32 = w.trim().parse().map_err(|_| format!("bad width '{w}'"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("bad height '{h}'"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err("width and height must be within 1..=16384".into());
    }
    Ok((w, h))
}

fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| {
            c.trim()
                .parse::<f32>()
                .map_err(|_| format!("bad number '{c}'"))
        })
        .collect::<Result<_, _>>()?;
    if v.len() != 3 || !v.iter().all(|c| c.is_finite()) {
        return Err("expected three finite numbers X,Y,Z".into());
    }
    Ok(Vec3::new(v[0], v[1], v[2]))
}

pub fn run() -> Result<()> {
    let cli = Cli::parse();
    let _ = VALIDATE.set(cli.validate);
    let result = run_command(cli.command);
    // Contexts are dropped by now, so the counts include their destruction.
    let counters = VALIDATION_COUNTERS
        .lock()
        .map(|c| c.clone())
        .unwrap_or_default();
    let errors: u32 = counters.iter().map(|c| c.errors()).sum();
    let warnings: u32 = counters.iter().map(|c| c.warnings()).sum();
    if cli.validate && warnings > 0 {
        eprintln!("validation: {warnings} warning(s) reported (see above)");
    }
    match result {
        Err(e) => Err(e),
        Ok(()) if errors > 0 => bail!(
            "the Vulkan validation layer reported {errors} error(s) during the run (see above)"
        ),
        Ok(()) => Ok(()),
    }
}

fn run_command(command: Command) -> Result<()> {
    match command {
        Command::Render(args) => render(args),
        Command::Info {
            scene,
            import,
            passes,
            realtime: rt,
        } => {
            let s = scene::load_gltf_with(&scene, &import.options())?;
            print!("{}", s.summary());
            let unimplemented: Vec<String> = scene::UNIMPLEMENTED_EXTENSIONS
                .iter()
                .map(|(e, what)| format!("{e} ({what})"))
                .collect();
            println!(
                "not implemented (ignored where used, an error where required): {}",
                unimplemented.join(", ")
            );
            if passes {
                let (names, diffuse_only) = realtime::frame_passes(&s, &rt)?;
                println!("real-time frame passes: {}", names.join(", "));
                if diffuse_only {
                    println!(
                        "the denoiser denoises the diffuse signal only: no material has a specular lobe"
                    );
                }
            }
            Ok(())
        }
        Command::Bench(args) => bench::run(args),
        Command::Accuracy(args) => accuracy::run(args),
        Command::Devices => devices(),
        #[cfg(feature = "viewer")]
        Command::View(args) => view::run(args),
    }
}

/// How a scene file is imported (every command that loads one).
#[derive(Args, Clone, Debug)]
pub struct ImportArgs {
    /// The folder the scene's buffer and image files must lie in (default: the
    /// scene file's own folder; a file naming one outside it is refused)
    #[arg(long)]
    pub asset_root: Option<PathBuf>,
}

impl ImportArgs {
    /// The library's import options these arguments give.
    pub fn options(&self) -> scene::ImportOptions {
        scene::ImportOptions {
            asset_root: self.asset_root.clone(),
        }
    }
}

/// Loads the scene, env map and camera the arguments describe.
pub fn load_scene(args: &SceneArgs) -> Result<(Scene, Camera)> {
    let mut scene = match (&args.scene, args.builtin.as_deref()) {
        (Some(p), _) => scene::load_gltf_with(p, &args.import.options())?,
        (None, Some("mirror")) => scene::procedural::mirror_scene(),
        (None, Some("furnace")) => scene::procedural::furnace(1.0),
        (None, Some("checker")) => scene::procedural::textured_plane(8),
        (None, _) => scene::cornell::cornell_box(),
    };
    for w in &scene.report.warnings {
        eprintln!("warning: {w}");
    }
    let lighting = scene.lighting();
    if let Some(env) = &args.envmap {
        scene.env = Some(EnvMap::load(env)?);
        eprintln!(
            "lighting: {} and the environment map {}",
            lighting.describe(),
            env.display()
        );
    } else if scene.env.is_none()
        && (args.sky || (!args.no_default_light && !lighting.lights_the_scene()))
    {
        let sky = Sky {
            sun_elevation: args.sun_elevation,
            sun_azimuth: args.sun_azimuth,
            turbidity: args.turbidity,
            ground_albedo: args.ground_albedo,
        };
        scene.env = Some(sky.env_map(Sky::MAP_WIDTH)?);
        if args.sky {
            eprintln!(
                "lighting: {} and {} (--sky)",
                lighting.describe(),
                sky.describe()
            );
        } else {
            eprintln!(
                "lighting: the scene has no lights of its own ({}), so it is lit by {}; \
                 --envmap FILE for another, --no-default-light for a black world",
                lighting.describe(),
                sky.describe()
            );
        }
    } else {
        eprintln!("lighting: {}", lighting.describe());
    }
    if args.no_normal_maps {
        for m in &mut scene.materials {
            m.normal_texture = None;
            m.clearcoat.normal_texture = None;
        }
    }
    if !args.env_intensity.is_finite() || args.env_intensity < 0.0 {
        bail!("--env-intensity must be a finite non-negative number");
    }
    let mut camera = match (args.look_from, args.look_at) {
        (Some(from), Some(at)) => {
            if (at - from).length() < 1e-6 {
                bail!("--look-from and --look-at must differ");
            }
            // Given in the file's coordinates; the scene's are relative to its origin.
            let origin = scene.origin.as_vec3();
            Camera::look_at(from - origin, at - origin, args.fov.unwrap_or(45.0))
        }
        _ => scene.camera(args.camera)?,
    };
    let which = match (args.look_from, args.camera, scene.cameras.is_empty()) {
        (Some(from), _, _) => format!("--look-from {:.3?}", from.to_array()),
        (None, Some(i), _) => format!("the scene's camera {i} '{}'", camera.name),
        (None, None, false) => format!("the scene's first camera '{}'", camera.name),
        (None, None, true) => "one framing the scene's bounds (the file has no camera)".to_string(),
    };
    eprintln!("camera: {which}");
    if let Some(fov) = args.fov {
        if !(fov > 0.0 && fov < 180.0) {
            bail!("--fov must be between 0 and 180 degrees");
        }
        camera.yfov = fov.to_radians();
    }
    Ok((scene, camera))
}

/// Whether this run validates: `--validate`, or VK_DENOISE_VALIDATION=1.
pub fn validating() -> bool {
    VALIDATE.get().copied().unwrap_or(false)
        || std::env::var("VK_DENOISE_VALIDATION").is_ok_and(|v| v == "1")
}

pub fn context(device: Option<usize>) -> Result<Arc<GpuContext>> {
    let validate = validating();
    let ctx = GpuContext::new(&ContextDesc {
        device_index: device,
        validation: validate,
        ..Default::default()
    })
    .context("cannot initialise Vulkan")?;
    register_validation(&ctx)?;
    Ok(Arc::new(ctx))
}

/// Counts `ctx`'s validation messages toward the run's exit status; with
/// `--validate`, a missing layer is an error rather than a quiet pass.
pub fn register_validation(ctx: &GpuContext) -> Result<()> {
    if VALIDATE.get().copied().unwrap_or(false) {
        if !ctx.validation_enabled() {
            bail!("--validate: the Khronos validation layer is not installed (Debian: vulkan-validationlayers)");
        }
        if !ctx.synchronization_validation_enabled() {
            eprintln!("validation: this layer cannot enable synchronization validation");
        }
    }
    if let Ok(mut c) = VALIDATION_COUNTERS.lock() {
        c.push(ctx.validation_counter());
    }
    // A deliberate invalid call, so the tests can see that errors fail the run.
    if validating() && std::env::var("VK_DENOISE_TEST_INVALID_CALL").is_ok_and(|v| v == "1") {
        let info = ash::vk::BufferCreateInfo::default()
            .size(0)
            .usage(ash::vk::BufferUsageFlags::STORAGE_BUFFER);
        if let Ok(b) = unsafe { ctx.device.create_buffer(&info, None) } {
            unsafe { ctx.device.destroy_buffer(b, None) };
        }
    }
    Ok(())
}

pub fn settings(args: &SceneArgs, spp: u32, camera: Camera) -> RenderSettings {
    let mut s = RenderSettings::new(args.size.0, args.size.1, spp, camera);
    s.max_bounces = args.bounces;
    s.seed = args.seed;
    s.env = EnvParams {
        intensity: args.env_intensity,
        rotation_deg: args.env_rotation,
    };
    if let Some(p) = args.texture_prefilter {
        s.texture_prefilter = p == OnOff::On;
    }
    if let Some(sampler) = args.sampler {
        s.sampler = sampler.to_sampler();
    }
    s
}

fn progress_bar(total: u32, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} spp, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

fn check_output_path(out: &Path) -> Result<()> {
    match out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("exr") | Some("png") => {}
        _ => bail!(
            "{}: output must end in .exr (linear HDR) or .png (sRGB)",
            out.display()
        ),
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            bail!("{}: output directory does not exist", dir.display());
        }
    }
    Ok(())
}

fn render(mut args: RenderArgs) -> Result<()> {
    args.spp_given = args.spp_arg.is_some();
    args.spp = args.spp_arg.unwrap_or(256);
    if args.spp == 0 {
        bail!("--spp must be at least 1");
    }
    check_output_path(&args.out)?;
    if args.mode == ModeArg::Realtime {
        // In real-time mode --spp is paths per signal per frame (default 1).
        let spp = if args.spp_given { args.spp } else { 1 };
        return realtime::render(&args.scene, &args.realtime, spp, &args.out, args.exposure);
    }
    let (scene, camera) = load_scene(&args.scene)?;
    let ctx = context(args.scene.device)?;
    let gpu_scene = Arc::new(upload_scene(&ctx, &scene, &args.scene)?);
    let mut renderer =
        ReferenceRenderer::new(ctx.clone(), gpu_scene, args.scene.backend.to_backend())?;
    eprintln!(
        "rendering {} on {} ({} backend), {}x{}, {} spp",
        scene.name,
        ctx.caps.device_name,
        renderer.backend.name(),
        args.scene.size.0,
        args.scene.size.1,
        args.spp
    );
    let settings = settings(&args.scene, args.spp, camera);
    let bar = progress_bar(args.spp, "path tracing");
    let start = std::time::Instant::now();
    let out = renderer.render(&settings, Kernel::PathTrace, &mut |done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    if out.dropped_samples > 0 {
        eprintln!(
            "warning: {} non-finite samples were dropped",
            out.dropped_samples
        );
    }
    let image = RgbImage::new(out.width, out.height, out.pixels)?;
    let stops = match args.exposure {
        Exposure::Stops(s) => s,
        Exposure::Auto => {
            let s = vk_denoise::render::auto_exposure_stops(image.pixels.iter().copied());
            eprintln!("exposure: auto, {s:+.2} stops");
            s
        }
    };
    write_image(&args.out, &image, stops)?;
    eprintln!(
        "wrote {} in {:.2} s ({:.1} Mrays/s, GPU {:.1} ms)",
        args.out.display(),
        secs,
        out.rays as f64 / secs / 1e6,
        out.gpu_ms
    );
    Ok(())
}

fn devices() -> Result<()> {
    let entry = unsafe { ash::Entry::load() }.context("cannot load the Vulkan loader")?;
    let app = ash::vk::ApplicationInfo::default().api_version(ash::vk::API_VERSION_1_2);
    let instance = unsafe {
        entry.create_instance(
            &ash::vk::InstanceCreateInfo::default().application_info(&app),
            None,
        )
    }
    .context("vkCreateInstance failed")?;
    let physicals = unsafe { instance.enumerate_physical_devices() }
        .context("vkEnumeratePhysicalDevices failed")?;
    for (i, p) in physicals.iter().enumerate() {
        let props = unsafe { instance.get_physical_device_properties(*p) };
        let name = props
            .device_name_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let exts =
            unsafe { instance.enumerate_device_extension_properties(*p) }.unwrap_or_default();
        let has = |n: &std::ffi::CStr| exts.iter().any(|e| e.extension_name_as_c_str() == Ok(n));
        println!(
            "{i}: {name} (Vulkan {}.{}): ray_query {}, ray_tracing_pipeline {}, acceleration_structure {}",
            ash::vk::api_version_major(props.api_version),
            ash::vk::api_version_minor(props.api_version),
            has(ash::khr::ray_query::NAME),
            has(ash::khr::ray_tracing_pipeline::NAME),
            has(ash::khr::acceleration_structure::NAME)
        );
    }
    unsafe { instance.destroy_instance(None) };
    Ok(())
}
