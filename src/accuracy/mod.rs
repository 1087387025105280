//! What accuracy costs in time: sweeps over the settings that trade one for the
//! other (samples per pixel, bounces, Russian roulette, texture prefiltering,
//! denoiser, frames, paths per signal, TAA, PSR, lobe choice, resolution), each
//! point's error against a converged reference (relMSE, PSNR, HDR-FLIP, mean
//! luminance bias) beside its GPU time, and a report (CSV, JSON, Markdown and
//! plots) with the Pareto front and the time each mode takes to reach a target
//! error. `vk-denoise accuracy` is its command line.
//!
//! Sweeps that read the error of one progressive run at several sample counts
//! (reference-mode spp, real-time frames) time each point by the GPU time of
//! everything rendered up to it, so a point's time is what its image cost.

mod plot;
mod report;

pub use report::{pareto_front, time_to_target, TargetTime, TARGETS};

use crate::denoise::{DenoiserChoice, DenoiserSettings};
use crate::gpu::{Backend, GpuContext, GpuError};
use crate::image_io::{ImageIoError, RgbImage};
use crate::metrics;
use crate::render::{
    Checkpoint, EnvParams, GpuScene, Kernel, RealtimeRenderer, RealtimeSettings, ReferenceRenderer,
    RenderSettings, Sampler, Signal, SignalPacking,
};
use crate::scene::{Camera, Scene};
use serde::Serialize;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What can go wrong while measuring or writing a report.
#[derive(Debug, thiserror::Error)]
pub enum AccuracyError {
    /// A `--sweep NAME=VALUES` that cannot be read.
    #[error("malformed --sweep '{spec}': {why}")]
    BadSweep {
        /// The sweep as given.
        spec: String,
        /// What is wrong with it.
        why: String,
    },
    /// The reference image cannot be used.
    #[error("reference {path}: {why}")]
    Reference {
        /// Its file.
        path: PathBuf,
        /// Why not.
        why: String,
    },
    /// Settings that cannot be measured together.
    #[error("{0}")]
    Settings(String),
    /// A GPU error while rendering a point.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// An image could not be read or written.
    #[error(transparent)]
    Image(#[from] ImageIoError),
    /// A report file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A plot could not be drawn.
    #[error("cannot draw {name}: {why}")]
    Plot {
        /// The plot's file name.
        name: String,
        /// Why not.
        why: String,
    },
    /// The report could not be encoded as JSON.
    #[error("cannot encode the report as JSON: {0}")]
    Json(#[from] serde_json::Error),
}

fn parse_denoiser(s: &str) -> Result<DenoiserChoice, String> {
    let d = DenoiserSettings::parse(s).map_err(|e| e.to_string())?;
    if d.is_some_and(|d| !d.available()) {
        return Err("NRD not available in this build (see README: NRD_DIR)".into());
    }
    Ok(d)
}

/// One swept setting and its values: `--sweep NAME=VALUES`.
#[derive(Clone, Debug)]
pub enum Axis {
    /// Reference mode, one progressive run read at each sample count.
    Spp(Vec<u32>),
    /// Reference mode at the fixed spp: maximum path length in bounces.
    Bounces(Vec<u32>),
    /// Reference mode at the fixed spp: bounces before Russian roulette starts.
    RrStart(Vec<u32>),
    /// Reference mode at the fixed spp: ray-cone texture prefiltering.
    Prefilter(Vec<bool>),
    /// Reference mode: one progressive run per sampler other than the `spp`
    /// run's (Sobol'), read at the `spp` axis's values.
    Sampler(Vec<Sampler>),
    /// Real-time mode: one run per denoiser, read at each of the frames values.
    Denoiser(Vec<DenoiserChoice>),
    /// Real-time mode: the frame counts at which each denoiser's run is read.
    Frames(Vec<u32>),
    /// Real-time mode at the fixed frames: paths per signal per pixel and frame.
    Paths(Vec<u32>),
    /// Real-time mode at the fixed frames: TAA on or off.
    Taa(Vec<bool>),
    /// Real-time mode at the fixed frames: primary-surface-replacement hops.
    Psr(Vec<u32>),
    /// Real-time mode at the fixed frames: one path with a random lobe choice.
    Lobe(Vec<bool>),
    /// Both modes at their fixed settings: render size as a fraction of the
    /// reference's, upsampled (bilinear) to it for the error.
    Scale(Vec<f32>),
}

/// Each real-time run's warm-up before its measured frames: at least this many
/// frames, and on until this much wall time has passed (at most the max).
const WARM_UP_FRAMES_MIN: u32 = 2;
const WARM_UP_FRAMES_MAX: u32 = 64;
const WARM_UP_TIME: Duration = Duration::from_millis(250);

/// The names `--sweep` accepts, with what each means (for `--help`).
pub const AXIS_HELP: &str = "\
spp=1..1024          reference mode, one progressive run read at each value
bounces=1,2,4,8,64   reference mode at --fixed-spp: maximum bounces
rr=1,2,3,5,8         reference mode at --fixed-spp: bounces before Russian roulette
prefilter=off,on     reference mode at --fixed-spp: ray-cone texture prefiltering
sampler=independent  reference mode: one more progressive run per sampler, read at the
                     `spp` values (the spp run itself draws Owen-scrambled Sobol')
denoiser=none,reblur,relax[,nrd-reblur,nrd-relax]
                     real-time mode: one run per denoiser, read at each `frames` value
frames=1..64         real-time mode: the frame counts each denoiser run is read at
paths=1,2,4          real-time mode (relax) at --fixed-frames: paths per signal
taa=on,off           real-time mode (relax) at --fixed-frames: TAA
psr=0,4              real-time mode (relax) at --fixed-frames: PSR mirror hops
lobe=off,on          real-time mode (relax) at --fixed-frames: random lobe choice
scale=0.25,0.5,1     both modes at their fixed settings: render size / reference size
A..B is A, 2A, 4A, ... up to B (B included); otherwise a comma-separated list.";

fn parse_u32_list(values: &str, min: u32) -> Result<Vec<u32>, String> {
    let out: Vec<u32> = if let Some((a, b)) = values.split_once("..") {
        let a: u32 = a.trim().parse().map_err(|_| format!("bad number '{a}'"))?;
        let b: u32 = b.trim().parse().map_err(|_| format!("bad number '{b}'"))?;
        if a == 0 {
            return Err("a range must start at 1 or more (it doubles)".into());
        }
        if b < a {
            return Err(format!("range {a}..{b} is empty"));
        }
        let mut v = Vec::new();
        let mut x = a as u64;
        while x < b as u64 {
            v.push(x as u32);
            x *= 2;
        }
        v.push(b);
        v
    } else {
        values
            .split(',')
            .map(|c| {
                c.trim()
                    .parse::<u32>()
                    .map_err(|_| format!("bad number '{}'", c.trim()))
            })
            .collect::<Result<_, _>>()?
    };
    if let Some(v) = out.iter().find(|&&v| v < min) {
        return Err(format!("value {v} is below the smallest allowed, {min}"));
    }
    Ok(out)
}

fn parse_bools(values: &str) -> Result<Vec<bool>, String> {
    values
        .split(',')
        .map(|c| match c.trim() {
            "on" | "true" | "1" => Ok(true),
            "off" | "false" | "0" => Ok(false),
            o => Err(format!("'{o}' is not on or off")),
        })
        .collect()
}

impl FromStr for Axis {
    type Err = AccuracyError;

    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        let bad = |why: String| AccuracyError::BadSweep {
            spec: spec.to_string(),
            why,
        };
        let (name, values) = spec
            .split_once('=')
            .ok_or_else(|| bad("expected NAME=VALUES, e.g. spp=1..1024".into()))?;
        let values = values.trim();
        if values.is_empty() {
            return Err(bad("no values".into()));
        }
        let axis = match name.trim() {
            "spp" => Axis::Spp(parse_u32_list(values, 1).map_err(bad)?),
            "bounces" => Axis::Bounces(parse_u32_list(values, 1).map_err(bad)?),
            "rr" => Axis::RrStart(parse_u32_list(values, 1).map_err(bad)?),
            "prefilter" => Axis::Prefilter(parse_bools(values).map_err(bad)?),
            "sampler" => Axis::Sampler(
                values
                    .split(',')
                    .map(|v| {
                        Sampler::parse(v.trim()).ok_or_else(|| {
                            format!("sampler '{}' is not one of {:?}", v.trim(), Sampler::NAMES)
                        })
                    })
                    .collect::<Result<_, _>>()
                    .map_err(bad)?,
            ),
            "denoiser" => Axis::Denoiser(
                values
                    .split(',')
                    .map(|d| parse_denoiser(d.trim()))
                    .collect::<Result<_, _>>()
                    .map_err(bad)?,
            ),
            "frames" => Axis::Frames(parse_u32_list(values, 1).map_err(bad)?),
            "paths" => Axis::Paths(parse_u32_list(values, 1).map_err(bad)?),
            "taa" => Axis::Taa(parse_bools(values).map_err(bad)?),
            "psr" => Axis::Psr(parse_u32_list(values, 0).map_err(bad)?),
            "lobe" => Axis::Lobe(parse_bools(values).map_err(bad)?),
            "scale" => Axis::Scale(
                values
                    .split(',')
                    .map(|c| match c.trim().parse::<f32>() {
                        Ok(v) if v > 0.0 && v <= 1.0 => Ok(v),
                        _ => Err(format!("scale '{}' must be in (0, 1]", c.trim())),
                    })
                    .collect::<Result<_, _>>()
                    .map_err(bad)?,
            ),
            other => return Err(bad(format!("unknown axis '{other}'; one of:\n{AXIS_HELP}"))),
        };
        Ok(axis)
    }
}

impl Axis {
    /// The default sweep: every axis with the values the report shows.
    pub fn default_sweep() -> Vec<Axis> {
        let relax = Some(DenoiserSettings::Relax(Default::default()));
        let reblur = Some(DenoiserSettings::Reblur(Default::default()));
        vec![
            Axis::Spp((0..=10).map(|i| 1 << i).collect()),
            Axis::Bounces(vec![1, 2, 4, 8, 64]),
            Axis::RrStart(vec![1, 2, 3, 5, 8]),
            Axis::Prefilter(vec![false, true]),
            Axis::Sampler(vec![Sampler::Independent]),
            Axis::Denoiser(vec![None, reblur, relax]),
            Axis::Frames((0..=6).map(|i| 1 << i).collect()),
            Axis::Paths(vec![1, 2, 4]),
            Axis::Taa(vec![true, false]),
            Axis::Psr(vec![0, 4]),
            Axis::Lobe(vec![false, true]),
            Axis::Scale(vec![0.25, 0.5, 1.0]),
        ]
    }
}

/// What every point shares, and the fixed values of the axes a point does not sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Render width of every point (the reference's), pixels.
    pub width: u32,
    /// Render height, pixels.
    pub height: u32,
    /// The camera of every point.
    pub camera: Camera,
    /// The environment's intensity and rotation.
    pub env: EnvParams,
    /// The tracing back end (None: the device's best).
    pub backend: Option<Backend>,
    /// Seed of the random sequences.
    pub seed: u32,
    /// Maximum bounces of every point off the bounces axis.
    pub max_bounces: u32,
    /// Samples per pixel of reference-mode points off the spp axis.
    pub fixed_spp: u32,
    /// Frames of real-time points off the frames axis.
    pub fixed_frames: u32,
    /// Keep every point's image in the report (`--keep-images`).
    pub keep_images: bool,
    /// Ray-cone texture prefiltering of every point off the prefilter axis (None: each
    /// mode's default, off in both).
    pub texture_prefilter: Option<bool>,
    /// The paths' random numbers of every point (None: each mode's default).
    pub sampler: Option<Sampler>,
}

/// Every setting of one point (a CSV row's settings columns).
#[derive(Clone, Debug, Serialize)]
pub struct PointSettings {
    /// "reference" or "realtime".
    pub mode: &'static str,
    /// Render width, pixels.
    pub width: u32,
    /// Render height, pixels.
    pub height: u32,
    /// Reference mode: samples per pixel; real-time mode: paths per signal per frame.
    pub spp: u32,
    /// Real-time frames rendered (0 in reference mode).
    pub frames: u32,
    /// Maximum path length in bounces.
    pub max_bounces: u32,
    /// Bounces before Russian roulette.
    pub rr_start: u32,
    /// Ray-cone texture prefiltering.
    pub texture_prefilter: bool,
    /// "none", "reblur", "relax", "nrd-reblur", "nrd-relax" ("-" in reference mode).
    pub denoiser: &'static str,
    /// TAA on (real-time mode).
    pub taa: bool,
    /// Primary-surface-replacement hops (real-time mode).
    pub psr_hops: u32,
    /// One path with a random lobe choice (real-time mode).
    pub lobe_choice: bool,
    /// The samples' random numbers: "sobol" or "independent".
    pub sampler: &'static str,
}

/// One measured point.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    /// Its index in the report.
    pub id: usize,
    /// The curve the point belongs to, e.g. "reference spp", "realtime relax".
    pub family: String,
    /// The swept axis and its value at this point.
    pub axis: &'static str,
    /// The axis value, as written in the sweep.
    pub value: String,
    /// Every setting of the point.
    pub settings: PointSettings,
    /// Relative MSE against the reference.
    pub rel_mse: f64,
    /// On sRGB display values clamped to [0, 1].
    pub psnr_db: f64,
    /// HDR-FLIP against the reference (mean over pixels).
    pub hdr_flip: f64,
    /// Mean luminance against the reference's, in percent (+ brighter).
    pub bias_percent: f64,
    /// GPU time of everything that made this image (timestamps), ms.
    pub gpu_ms: f64,
    /// Real-time: mean GPU time of one frame; reference: of one sample per pixel.
    pub unit_ms: f64,
    /// Wall time of the same work (submission and waiting included), ms.
    pub wall_ms: f64,
    /// Mean GPU ms per pass (real-time: per frame; reference: the tracing pass in all).
    pub passes: Vec<(String, f64)>,
    /// Non-finite samples dropped (reference mode; should be 0).
    pub dropped_samples: u64,
    /// On the Pareto front of (gpu_ms, hdr_flip) over all points.
    pub pareto: bool,
    /// On the Pareto front of (gpu_ms, rel_mse).
    pub pareto_rel_mse: bool,
    /// The image, when asked for (`keep_images`).
    #[serde(skip)]
    pub image: Option<RgbImage>,
}

/// Where the reference came from.
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceInfo {
    /// "file" (given), "rendered" (this run) or "cached" (an earlier run's).
    pub source: &'static str,
    /// Its file.
    pub path: PathBuf,
    /// Our own reference mode's spp (None for a given file).
    pub spp: Option<u32>,
    /// Whether our own reference mode took the ray cone's texture mip levels
    /// (false: full-resolution textures, the pixel's true integral; false for
    /// a given file, which says nothing of it).
    pub texture_prefilter: bool,
    /// Its mean luminance.
    pub mean_luminance: f64,
}

/// The whole measurement.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// The scene's name.
    pub scene: String,
    /// A hash of the scene's content (FNV-1a), to tell runs of other scenes apart.
    pub scene_hash: String,
    /// Triangles in the scene.
    pub triangles: usize,
    /// The device that ran it.
    pub device: String,
    /// Its driver.
    pub driver: String,
    /// The tracing back end.
    pub backend: &'static str,
    /// Render width, pixels.
    pub width: u32,
    /// Render height, pixels.
    pub height: u32,
    /// Samples per pixel of reference-mode points off the spp axis.
    pub fixed_spp: u32,
    /// Frames of real-time points off the frames axis.
    pub fixed_frames: u32,
    /// The reference.
    pub reference: ReferenceInfo,
    /// Every measured point.
    pub points: Vec<Point>,
    /// Time to each target error per curve.
    pub targets: Vec<TargetTime>,
    /// Wall time of the whole sweep, s.
    pub wall_s: f64,
}

/// Progress of a sweep: work done and in all (sample-per-pixel equivalents), and what runs.
pub type Progress<'a> = dyn FnMut(u64, u64, &str) + 'a;

/// The image's mean Rec. 709 luminance.
pub fn luminance_mean(img: &RgbImage) -> f64 {
    let m = img.mean();
    0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2]
}

/// The metrics of `test` against `reference` (equal sizes).
pub fn measure(test: &RgbImage, reference: &RgbImage) -> (f64, f64, f64, f64) {
    let rel = metrics::rel_mse(test, reference);
    let psnr = metrics::psnr_srgb(test, reference);
    let flip = metrics::hdr_flip(test, reference);
    let lr = luminance_mean(reference);
    let bias = if lr > 0.0 {
        (luminance_mean(test) / lr - 1.0) * 100.0
    } else {
        0.0
    };
    (rel, psnr, flip, bias)
}

/// Bilinear resampling to `width`×`height` (pixel centres aligned).
pub fn resample(img: &RgbImage, width: u32, height: u32) -> RgbImage {
    if img.width == width && img.height == height {
        return img.clone();
    }
    let (sx, sy) = (
        img.width as f32 / width as f32,
        img.height as f32 / height as f32,
    );
    let at = |x: i64, y: i64| {
        img.get(
            x.clamp(0, img.width as i64 - 1) as u32,
            y.clamp(0, img.height as i64 - 1) as u32,
        )
    };
    let mut pixels = Vec::with_capacity(width as usize * height as usize);
    for y in 0..height {
        let fy = (y as f32 + 0.5) * sy - 0.5;
        let (y0, ty) = (fy.floor() as i64, fy - fy.floor());
        for x in 0..width {
            let fx = (x as f32 + 0.5) * sx - 0.5;
            let (x0, tx) = (fx.floor() as i64, fx - fx.floor());
            let (a, b, c, d) = (
                at(x0, y0),
                at(x0 + 1, y0),
                at(x0, y0 + 1),
                at(x0 + 1, y0 + 1),
            );
            pixels.push(std::array::from_fn(|k| {
                (a[k] * (1.0 - tx) + b[k] * tx) * (1.0 - ty) + (c[k] * (1.0 - tx) + d[k] * tx) * ty
            }));
        }
    }
    RgbImage {
        width,
        height,
        pixels,
    }
}

/// A reference-mode run: its settings and the sample counts it is read at.
struct ReferenceRun {
    family: String,
    axis: &'static str,
    /// The value label per checkpoint (None: the spp itself).
    value: Option<String>,
    settings: RenderSettings,
    checkpoints: Vec<u32>,
}

/// A real-time run: its settings and the frame counts it is read at.
struct RealtimeRun {
    family: String,
    axis: &'static str,
    value: Option<String>,
    settings: RealtimeSettings,
    frames: Vec<u32>,
}

/// An image waiting for its metrics.
struct Measured {
    point: Point,
    image: RgbImage,
}

fn on_off(b: bool) -> String {
    if b { "on" } else { "off" }.to_string()
}

/// Plans the runs of `axes` (empty: the default sweep).
fn plan(
    axes: &[Axis],
    o: &SweepOptions,
) -> Result<(Vec<ReferenceRun>, Vec<RealtimeRun>), AccuracyError> {
    let default_axes;
    let axes = if axes.is_empty() {
        default_axes = Axis::default_sweep();
        &default_axes[..]
    } else {
        axes
    };
    let planner = Planner {
        o,
        frames_axis: axes
            .iter()
            .find_map(|a| match a {
                Axis::Frames(f) => Some(f.clone()),
                _ => None,
            })
            .unwrap_or_else(|| (0..=6).map(|i| 1 << i).collect()),
        spp_axis: axes.iter().find_map(|a| match a {
            Axis::Spp(v) => Some(v.clone()),
            _ => None,
        }),
    };
    let mut refs = Vec::new();
    let mut rts = Vec::new();
    for axis in axes {
        refs.extend(planner.reference_runs(axis));
        rts.extend(planner.realtime_runs(axis));
    }
    // A frames axis alone reads the default denoisers.
    let denoisers_given = axes.iter().any(|a| matches!(a, Axis::Denoiser(_)));
    if !denoisers_given && axes.iter().any(|a| matches!(a, Axis::Frames(_))) {
        for d in [
            None,
            Some(DenoiserSettings::Reblur(Default::default())),
            relax(),
        ] {
            rts.push(planner.frames_run(d));
        }
    }
    if refs.is_empty() && rts.is_empty() {
        return Err(AccuracyError::Settings("the sweep has no points".into()));
    }
    Ok((refs, rts))
}

/// Relax with its defaults: the denoiser of the real-time axes other than `denoiser`.
fn relax() -> DenoiserChoice {
    Some(DenoiserSettings::Relax(Default::default()))
}

/// Turns the sweep's axes into runs, each with the sweep's common settings.
struct Planner<'o> {
    o: &'o SweepOptions,
    /// The frame counts each denoiser run is read at.
    frames_axis: Vec<u32>,
    /// The spp axis, when the sweep has one (the sampler axis reads at its values).
    spp_axis: Option<Vec<u32>>,
}

impl Planner<'_> {
    fn reference(&self, w: u32, h: u32, spp: u32) -> RenderSettings {
        let o = self.o;
        let mut s = RenderSettings::new(w, h, spp, o.camera.clone());
        s.max_bounces = o.max_bounces;
        s.seed = o.seed;
        s.env = o.env;
        s.texture_prefilter = o.texture_prefilter.unwrap_or(s.texture_prefilter);
        s.sampler = o.sampler.unwrap_or(s.sampler);
        s
    }

    fn realtime(&self, w: u32, h: u32, d: DenoiserChoice) -> RealtimeSettings {
        let o = self.o;
        let mut s = RealtimeSettings::new(w, h);
        s.max_bounces = o.max_bounces;
        s.seed = o.seed;
        s.env = o.env;
        s.texture_prefilter = o.texture_prefilter.unwrap_or(s.texture_prefilter);
        s.sampler = o.sampler.unwrap_or(s.sampler);
        s.packing = SignalPacking::Relax;
        s.with_denoiser(d)
    }

    /// A reference-mode point at --fixed-spp.
    fn fixed(
        &self,
        family: &str,
        axis: &'static str,
        value: String,
        settings: RenderSettings,
    ) -> ReferenceRun {
        ReferenceRun {
            family: family.into(),
            axis,
            value: Some(value),
            settings,
            checkpoints: vec![self.o.fixed_spp],
        }
    }

    /// A real-time point at --fixed-frames.
    fn fixed_rt(
        &self,
        family: &str,
        axis: &'static str,
        value: String,
        settings: RealtimeSettings,
    ) -> RealtimeRun {
        RealtimeRun {
            family: family.into(),
            axis,
            value: Some(value),
            settings,
            frames: vec![self.o.fixed_frames],
        }
    }

    /// One denoiser's run, read at every frame count of the frames axis.
    fn frames_run(&self, d: DenoiserChoice) -> RealtimeRun {
        let (w, h) = (self.o.width, self.o.height);
        RealtimeRun {
            family: format!("realtime {}", DenoiserSettings::choice_name(&d)),
            axis: "frames",
            value: None,
            settings: self.realtime(w, h, d),
            frames: self.frames_axis.clone(),
        }
    }

    /// A reference-mode point at --fixed-spp for each of `values`, the
    /// setting `set` changes taking that value.
    fn varied_reference<T: Copy>(
        &self,
        values: &[T],
        family: &str,
        axis: &'static str,
        name: fn(T) -> String,
        set: fn(&mut RenderSettings, T),
    ) -> Vec<ReferenceRun> {
        let (w, h, fixed_spp) = (self.o.width, self.o.height, self.o.fixed_spp);
        values
            .iter()
            .map(|&v| {
                let mut s = self.reference(w, h, fixed_spp);
                set(&mut s, v);
                self.fixed(family, axis, name(v), s)
            })
            .collect()
    }

    /// A real-time point (relax) at --fixed-frames for each of `values`, the
    /// setting `set` changes taking that value.
    fn varied_realtime<T: Copy>(
        &self,
        values: &[T],
        family: &str,
        axis: &'static str,
        name: fn(T) -> String,
        set: fn(&mut RealtimeSettings, T),
    ) -> Vec<RealtimeRun> {
        let (w, h) = (self.o.width, self.o.height);
        values
            .iter()
            .map(|&v| {
                let mut s = self.realtime(w, h, relax());
                set(&mut s, v);
                self.fixed_rt(family, axis, name(v), s)
            })
            .collect()
    }

    /// The reference-mode runs of one axis (none for the real-time axes).
    fn reference_runs(&self, axis: &Axis) -> Vec<ReferenceRun> {
        let (w, h, fixed_spp) = (self.o.width, self.o.height, self.o.fixed_spp);
        match axis {
            Axis::Spp(v) => vec![ReferenceRun {
                family: "reference spp".into(),
                axis: "spp",
                value: None,
                settings: self.reference(w, h, v.iter().copied().max().unwrap_or(1)),
                checkpoints: v.clone(),
            }],
            Axis::Sampler(v) => {
                let checkpoints = self.spp_axis.clone().unwrap_or_else(|| vec![fixed_spp]);
                let max = checkpoints.iter().copied().max().unwrap_or(1);
                v.iter()
                    .filter(|&&s| s != Sampler::default())
                    .map(|&sampler| {
                        let mut s = self.reference(w, h, max);
                        s.sampler = sampler;
                        ReferenceRun {
                            family: format!("reference spp {}", sampler.name()),
                            axis: "spp",
                            value: None,
                            settings: s,
                            checkpoints: checkpoints.clone(),
                        }
                    })
                    .collect()
            }
            Axis::Bounces(v) => self.varied_reference(
                v,
                "reference bounces",
                "bounces",
                |b| b.to_string(),
                |s, b| s.max_bounces = b,
            ),
            Axis::RrStart(v) => self.varied_reference(
                v,
                "reference rr start",
                "rr",
                |r| r.to_string(),
                |s, r| s.rr_start = r,
            ),
            Axis::Prefilter(v) => {
                self.varied_reference(v, "reference prefilter", "prefilter", on_off, |s, p| {
                    s.texture_prefilter = p
                })
            }
            Axis::Scale(v) => v
                .iter()
                .map(|&f| {
                    let (sw, sh) = scaled(w, h, f);
                    self.fixed(
                        "reference resolution",
                        "scale",
                        format!("{f}"),
                        self.reference(sw, sh, fixed_spp),
                    )
                })
                .collect(),
            Axis::Denoiser(_)
            | Axis::Frames(_)
            | Axis::Paths(_)
            | Axis::Taa(_)
            | Axis::Psr(_)
            | Axis::Lobe(_) => Vec::new(),
        }
    }

    /// The real-time runs of one axis (none for the reference-mode axes).
    fn realtime_runs(&self, axis: &Axis) -> Vec<RealtimeRun> {
        let (w, h) = (self.o.width, self.o.height);
        match axis {
            Axis::Denoiser(v) => v.iter().map(|d| self.frames_run(*d)).collect(),
            Axis::Paths(v) => self.varied_realtime(
                v,
                "realtime paths",
                "paths",
                |p| p.to_string(),
                |s, p| s.paths_per_pixel = p,
            ),
            Axis::Taa(v) => {
                self.varied_realtime(v, "realtime taa", "taa", on_off, |s, t| s.post.taa = t)
            }
            Axis::Psr(v) => self.varied_realtime(
                v,
                "realtime psr",
                "psr",
                |p| p.to_string(),
                |s, p| s.psr_max_hops = p,
            ),
            Axis::Lobe(v) => {
                self.varied_realtime(v, "realtime lobe choice", "lobe", on_off, |s, l| {
                    s.lobe_choice = l
                })
            }
            Axis::Scale(v) => v
                .iter()
                .map(|&f| {
                    let (sw, sh) = scaled(w, h, f);
                    self.fixed_rt(
                        "realtime resolution",
                        "scale",
                        format!("{f}"),
                        self.realtime(sw, sh, relax()),
                    )
                })
                .collect(),
            Axis::Spp(_)
            | Axis::Sampler(_)
            | Axis::Bounces(_)
            | Axis::RrStart(_)
            | Axis::Prefilter(_)
            | Axis::Frames(_) => Vec::new(),
        }
    }
}

/// `w` × `h` scaled by `f`, at least one pixel each way.
fn scaled(w: u32, h: u32, f: f32) -> (u32, u32) {
    (
        ((w as f32 * f).round() as u32).max(1),
        ((h as f32 * f).round() as u32).max(1),
    )
}

/// The runs a sweep makes, one line each (for a dry run or `--help`-like listing).
pub fn describe_plan(axes: &[Axis], o: &SweepOptions) -> Result<Vec<String>, AccuracyError> {
    let (refs, rts) = plan(axes, o)?;
    let mut out: Vec<String> = refs
        .iter()
        .map(|r| {
            format!(
                "{} {}: {}x{}, read at spp {:?}",
                r.family,
                r.value.as_deref().unwrap_or(""),
                r.settings.width,
                r.settings.height,
                r.checkpoints
            )
        })
        .collect();
    out.extend(rts.iter().map(|r| {
        format!(
            "{} {}: {}x{}, read at frames {:?}",
            r.family,
            r.value.as_deref().unwrap_or(""),
            r.settings.width,
            r.settings.height,
            r.frames
        )
    }));
    Ok(out)
}

/// Runs the sweep `axes` (empty: the default sweep) of `scene` against
/// `reference`, computing every point's metrics.
pub fn run_sweep(
    ctx: &Arc<GpuContext>,
    scene: &Scene,
    reference: &RgbImage,
    reference_info: ReferenceInfo,
    axes: &[Axis],
    options: &SweepOptions,
    progress: &mut Progress<'_>,
) -> Result<Report, AccuracyError> {
    let o = options;
    check_reference(reference, &reference_info, o)?;
    let (refs, rts) = plan(axes, o)?;
    let start = Instant::now();
    let mut tally = Tally::new(o, &refs, &rts, progress);
    let mut measured: Vec<Measured> = Vec::new();
    let mut backend_name = "";
    if !refs.is_empty() {
        backend_name = measure_reference_runs(ctx, scene, &refs, o, &mut tally, &mut measured)?;
    }
    if !rts.is_empty() {
        backend_name = measure_realtime_runs(ctx, scene, &rts, o, &mut tally, &mut measured)?;
    }

    // Metrics after all rendering: on lavapipe the GPU is these CPU cores, so
    // measuring while it renders would slow the timed work.
    tally.finish("measuring");
    let mut points = compute_metrics(measured, reference, o.keep_images);
    for (i, p) in points.iter_mut().enumerate() {
        p.id = i;
    }
    let flip: Vec<(f64, f64)> = points.iter().map(|p| (p.gpu_ms, p.hdr_flip)).collect();
    let rel: Vec<(f64, f64)> = points.iter().map(|p| (p.gpu_ms, p.rel_mse)).collect();
    for i in pareto_front(&flip) {
        points[i].pareto = true;
    }
    for i in pareto_front(&rel) {
        points[i].pareto_rel_mse = true;
    }
    let targets = report::targets(&points);
    Ok(Report {
        scene: scene.name.clone(),
        scene_hash: format!("{:016x}", scene.content_hash()),
        triangles: scene.triangle_count(),
        device: ctx.caps.device_name.clone(),
        driver: ctx.caps.driver_name.clone(),
        backend: backend_name,
        width: o.width,
        height: o.height,
        fixed_spp: o.fixed_spp,
        fixed_frames: o.fixed_frames,
        reference: reference_info,
        points,
        targets,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// The reference must be the sweep's size and finite.
fn check_reference(
    reference: &RgbImage,
    info: &ReferenceInfo,
    o: &SweepOptions,
) -> Result<(), AccuracyError> {
    if (reference.width, reference.height) != (o.width, o.height) {
        return Err(AccuracyError::Reference {
            path: info.path.clone(),
            why: format!(
                "it is {}x{}, but the sweep renders {}x{}",
                reference.width, reference.height, o.width, o.height
            ),
        });
    }
    if !metrics::all_finite(reference) {
        return Err(AccuracyError::Reference {
            path: info.path.clone(),
            why: "it holds NaN or infinite pixels".into(),
        });
    }
    Ok(())
}

/// The sweep's progress in units of full-size samples (a sample of a
/// quarter-size point counts a quarter), reported as it goes.
struct Tally<'p, 'a> {
    done: u64,
    total: u64,
    full_pixels: u64,
    progress: &'p mut Progress<'a>,
}

impl<'p, 'a> Tally<'p, 'a> {
    fn new(
        o: &SweepOptions,
        refs: &[ReferenceRun],
        rts: &[RealtimeRun],
        progress: &'p mut Progress<'a>,
    ) -> Self {
        let mut t = Self {
            done: 0,
            total: 0,
            full_pixels: (o.width as u64 * o.height as u64).max(1),
            progress,
        };
        let reference: u64 = refs
            .iter()
            .map(|r| t.units(r.settings.width, r.settings.height, r.settings.spp as u64))
            .sum();
        let realtime: u64 = rts
            .iter()
            .map(|r| {
                let frames = r.frames.iter().copied().max().unwrap_or(0) as u64 + 2;
                t.units(
                    r.settings.width,
                    r.settings.height,
                    frames * 2 * r.settings.paths_per_pixel as u64,
                )
            })
            .sum();
        t.total = (reference + realtime).max(1);
        t
    }

    fn units(&self, w: u32, h: u32, spp: u64) -> u64 {
        spp * (w as u64 * h as u64) / self.full_pixels
    }

    /// Counts `spp` samples of a `w` × `h` image done, without reporting.
    fn add(&mut self, w: u32, h: u32, spp: u64) {
        self.done += self.units(w, h, spp);
    }

    /// Counts `spp` samples of a `w` × `h` image done and reports `what`.
    fn advance(&mut self, w: u32, h: u32, spp: u64, what: &str) {
        self.add(w, h, spp);
        (self.progress)(self.done, self.total, what);
    }

    fn finish(&mut self, what: &str) {
        (self.progress)(self.total, self.total, what);
    }
}

/// A point as rendered, its metrics still to come.
fn unmeasured(
    family: &str,
    axis: &'static str,
    value: String,
    settings: PointSettings,
    gpu_ms: f64,
    units: f64,
) -> Point {
    Point {
        id: 0,
        family: family.to_string(),
        axis,
        value,
        settings,
        rel_mse: 0.0,
        psnr_db: 0.0,
        hdr_flip: 0.0,
        bias_percent: 0.0,
        gpu_ms,
        unit_ms: gpu_ms / units,
        wall_ms: 0.0,
        passes: Vec::new(),
        dropped_samples: 0,
        pareto: false,
        pareto_rel_mse: false,
        image: None,
    }
}

/// Reference mode's runs, each one progressive render read at its checkpoints.
/// Returns the backend's name.
fn measure_reference_runs(
    ctx: &Arc<GpuContext>,
    scene: &Scene,
    refs: &[ReferenceRun],
    o: &SweepOptions,
    tally: &mut Tally<'_, '_>,
    measured: &mut Vec<Measured>,
) -> Result<&'static str, AccuracyError> {
    let gpu_scene = Arc::new(GpuScene::new(ctx.clone(), scene)?);
    let mut renderer = ReferenceRenderer::new(ctx.clone(), gpu_scene, o.backend)?;
    // Warm-up: drivers (lavapipe especially) compile at the first dispatch.
    let warm = RenderSettings::new(8, 8, 1, o.camera.clone());
    renderer.render(&warm, Kernel::PathTrace, &mut |_, _| {})?;
    for run in refs {
        let (w, h) = (run.settings.width, run.settings.height);
        let what = format!("{} {}", run.family, run.value.as_deref().unwrap_or(""));
        let t0 = Instant::now();
        let mut paused = 0.0f64;
        let mut last_spp = 0u32;
        let s = &run.settings;
        renderer.render_progressive(
            s,
            Kernel::PathTrace,
            &run.checkpoints,
            &mut |spp, _| {
                tally.advance(w, h, (spp - last_spp) as u64, &what);
                last_spp = spp;
            },
            &mut |c: Checkpoint<'_>| {
                let wall = t0.elapsed().as_secs_f64() * 1e3 - paused;
                let t = Instant::now();
                let image = RgbImage {
                    width: w,
                    height: h,
                    pixels: c.pixels.to_vec(),
                };
                let settings = PointSettings {
                    mode: "reference",
                    width: w,
                    height: h,
                    spp: c.spp,
                    frames: 0,
                    max_bounces: s.max_bounces,
                    rr_start: s.rr_start,
                    texture_prefilter: s.texture_prefilter,
                    denoiser: "-",
                    taa: false,
                    psr_hops: 0,
                    lobe_choice: false,
                    sampler: s.sampler.name(),
                };
                let value = run.value.clone().unwrap_or_else(|| c.spp.to_string());
                let mut point = unmeasured(
                    &run.family,
                    run.axis,
                    value,
                    settings,
                    c.gpu_ms,
                    c.spp as f64,
                );
                point.wall_ms = wall;
                point.passes = vec![("path trace".into(), c.gpu_ms)];
                point.dropped_samples = c.dropped_samples;
                measured.push(Measured { point, image });
                paused += t.elapsed().as_secs_f64() * 1e3;
                Ok(())
            },
        )?;
    }
    Ok(renderer.backend.name())
}

/// Real-time mode's runs, each warmed up, restarted and read at its frame
/// counts. Returns the backend's name.
fn measure_realtime_runs(
    ctx: &Arc<GpuContext>,
    scene: &Scene,
    rts: &[RealtimeRun],
    o: &SweepOptions,
    tally: &mut Tally<'_, '_>,
    measured: &mut Vec<Measured>,
) -> Result<&'static str, AccuracyError> {
    let mut gpu_scene = GpuScene::new(ctx.clone(), scene)?;
    if scene.is_animated() {
        gpu_scene.set_instance_transforms(&scene.instance_transforms_at(0.0))?;
        gpu_scene.settle_instances()?;
    }
    let first = rts[0].settings.clone();
    let mut renderer = RealtimeRenderer::new(ctx.clone(), gpu_scene, o.backend, first)?;
    for run in rts {
        let s = &run.settings;
        let what = format!("{} {}", run.family, run.value.as_deref().unwrap_or(""));
        renderer.apply(s)?;
        // Warm-up (pipelines compile at their first dispatch, and a GPU's
        // clocks and caches settle: on an NVIDIA GPU the first run's first
        // frame took 5x a later run's after two frames), then a cut back
        // to the first frame: every run draws the same samples.
        let warm_up = Instant::now();
        for k in 0..WARM_UP_FRAMES_MAX {
            renderer.render_frame(&o.camera)?;
            if k + 1 >= WARM_UP_FRAMES_MIN && warm_up.elapsed() >= WARM_UP_TIME {
                break;
            }
        }
        // The first frame after a cut can cost more than the frames after it
        // (on an NVIDIA GPU, in a report's first run): one such frame is part
        // of the warm-up.
        renderer.restart();
        renderer.render_frame(&o.camera)?;
        renderer.restart();
        tally.add(s.width, s.height, 4 * s.paths_per_pixel as u64);
        let max_frames = run.frames.iter().copied().max().unwrap_or(1);
        let (mut gpu_ms, mut wall_ms) = (0.0f64, 0.0f64);
        let mut passes: Vec<(String, f64)> = Vec::new();
        for f in 1..=max_frames {
            let t = Instant::now();
            let timings = renderer.render_frame(&o.camera)?;
            wall_ms += t.elapsed().as_secs_f64() * 1e3;
            for (name, ms) in timings.passes {
                gpu_ms += ms;
                match passes.iter_mut().find(|p| p.0 == name) {
                    Some(p) => p.1 += ms,
                    None => passes.push((name.to_string(), ms)),
                }
            }
            tally.advance(s.width, s.height, 2 * s.paths_per_pixel as u64, &what);
            if !run.frames.contains(&f) {
                continue;
            }
            let px = renderer.read(Signal::Taa)?;
            let image = RgbImage::new(
                s.width,
                s.height,
                px.iter().map(|p| [p[0], p[1], p[2]]).collect(),
            )?;
            let settings = PointSettings {
                mode: "realtime",
                width: s.width,
                height: s.height,
                spp: s.paths_per_pixel,
                frames: f,
                max_bounces: s.max_bounces,
                rr_start: s.rr_start,
                texture_prefilter: s.texture_prefilter,
                denoiser: DenoiserSettings::choice_name(&s.denoiser),
                taa: s.post.taa,
                psr_hops: s.psr_max_hops,
                lobe_choice: s.lobe_choice,
                sampler: s.sampler.name(),
            };
            let value = run.value.clone().unwrap_or_else(|| f.to_string());
            let mut point = unmeasured(&run.family, run.axis, value, settings, gpu_ms, f as f64);
            point.wall_ms = wall_ms;
            point.passes = passes
                .iter()
                .map(|(n, ms)| (n.clone(), ms / f as f64))
                .collect();
            measured.push(Measured { point, image });
        }
    }
    Ok(renderer.backend.name())
}

/// Every point's metrics against `reference`, on all CPU cores.
fn compute_metrics(measured: Vec<Measured>, reference: &RgbImage, keep: bool) -> Vec<Point> {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .clamp(1, 16);
    let mut slots: Vec<Option<Point>> = vec![None; measured.len()];
    let work: Vec<(usize, Measured)> = measured.into_iter().enumerate().collect();
    let chunks: Vec<Vec<(usize, Measured)>> = {
        let mut c: Vec<Vec<(usize, Measured)>> = (0..threads).map(|_| Vec::new()).collect();
        for (k, item) in work.into_iter().enumerate() {
            c[k % threads].push(item);
        }
        c
    };
    let results: Vec<Vec<(usize, Point)>> = std::thread::scope(|scope| {
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| {
                scope.spawn(move || {
                    chunk
                        .into_iter()
                        .map(|(i, m)| {
                            let mut p = m.point;
                            let full = resample(&m.image, reference.width, reference.height);
                            let (rel, psnr, flip, bias) = measure(&full, reference);
                            p.rel_mse = rel;
                            p.psnr_db = psnr;
                            p.hdr_flip = flip;
                            p.bias_percent = bias;
                            if keep {
                                p.image = Some(m.image);
                            }
                            (i, p)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    for (i, p) in results.into_iter().flatten() {
        slots[i] = Some(p);
    }
    slots.into_iter().flatten().collect()
}

pub use report::write_report;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_specs_parse_and_refuse() {
        match "spp=1..1024".parse::<Axis>() {
            Ok(Axis::Spp(v)) => assert_eq!(v, (0..=10).map(|i| 1 << i).collect::<Vec<u32>>()),
            other => panic!("{other:?}"),
        }
        match "frames=3..20".parse::<Axis>() {
            Ok(Axis::Frames(v)) => assert_eq!(v, vec![3, 6, 12, 20]),
            other => panic!("{other:?}"),
        }
        match "psr=0,4".parse::<Axis>() {
            Ok(Axis::Psr(v)) => assert_eq!(v, vec![0, 4]),
            other => panic!("{other:?}"),
        }
        match "taa=on,off".parse::<Axis>() {
            Ok(Axis::Taa(v)) => assert_eq!(v, vec![true, false]),
            other => panic!("{other:?}"),
        }
        for bad in [
            "spp",
            "spp=",
            "spp=0",
            "spp=4..2",
            "bounces=0,1",
            "frames=x",
            "scale=0",
            "scale=1.5",
            "lobe=yes",
            "denoiser=oidn",
            "nope=1",
        ] {
            assert!(bad.parse::<Axis>().is_err(), "{bad} was accepted");
        }
    }

    #[test]
    fn pareto_front_is_the_non_dominated_set() {
        let pts = [
            (1.0, 0.5),
            (2.0, 0.6),
            (2.0, 0.4),
            (3.0, 0.4),
            (4.0, 0.1),
            (0.5, 0.9),
        ];
        assert_eq!(pareto_front(&pts), vec![5, 0, 2, 4]);
        assert_eq!(pareto_front(&[(1.0, f64::NAN), (2.0, 1.0)]), vec![1]);
    }

    #[test]
    fn time_to_target_interpolates_log_log() {
        // error ∝ 1/t: from (10, 0.2) to (40, 0.05), 0.1 is reached at t = 20.
        let curve = [(10.0, 0.2), (40.0, 0.05)];
        let (t, first) = time_to_target(&curve, 0.1).unwrap();
        assert!((t - 20.0).abs() < 1e-9 && !first);
        assert_eq!(time_to_target(&curve, 0.3), Some((10.0, true)));
        assert_eq!(time_to_target(&curve, 0.01), None);
    }

    #[test]
    fn resample_keeps_a_constant_and_the_mean_of_a_ramp() {
        let img = RgbImage {
            width: 4,
            height: 2,
            pixels: (0..8).map(|i| [(i % 4) as f32; 3]).collect(),
        };
        let up = resample(&img, 8, 4);
        assert_eq!((up.width, up.height), (8, 4));
        assert!((up.mean()[0] - img.mean()[0]).abs() < 1e-6);
        let flat = RgbImage {
            width: 3,
            height: 3,
            pixels: vec![[0.25; 3]; 9],
        };
        assert!(resample(&flat, 7, 5).pixels.iter().all(|p| p[0] == 0.25));
    }
}
