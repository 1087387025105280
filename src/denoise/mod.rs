//! Denoisers. NRD describes itself as data (pipelines with resource ranges,
//! permanent and transient texture pools, per-frame dispatch lists naming
//! resources); [`executor::Executor`] turns such a description into Vulkan
//! objects and runs its dispatches with barriers derived by the frame graph.
//! Our own denoisers ([`RelaxDenoiser`], [`ReblurDenoiser`]) describe themselves the same way
//! and share NRD's inputs and outputs ([`resource`]).

/// The engine that runs an NRD-style description (pipelines, pools,
/// dispatch lists); the denoisers' internals, public for the test suite.
#[doc(hidden)]
pub mod executor;
mod nrd;
mod reblur;
mod relax;

use crate::gpu::graph::FrameGraph;
use crate::gpu::{GpuContext, GpuResult, Image};
use crate::scene::CameraBasis;
use ash::vk;
use executor::Executor;
use std::collections::HashMap;
use std::sync::Arc;

pub use nrd::NrdDenoiser;
use nrd::NrdKind;
pub use reblur::{ReblurDenoiser, ReblurSettings};
pub use relax::{RelaxDenoiser, RelaxSettings};

/// User resource ids (NRD 4.17 ResourceType values).
pub mod resource {
    /// IN_MV: motion vectors (RGBA16F, 2.5D: pixels xy, view-Z delta).
    pub const IN_MV: u32 = 0;
    /// IN_NORMAL_ROUGHNESS: packed normal and linear roughness (RGB10A2).
    pub const IN_NORMAL_ROUGHNESS: u32 = 1;
    /// IN_VIEWZ: view-space depth (R32F, +Z forward).
    pub const IN_VIEWZ: u32 = 2;
    /// IN_DIFF_RADIANCE_HITDIST: demodulated diffuse radiance and hit distance.
    pub const IN_DIFF_RADIANCE_HITDIST: u32 = 6;
    /// IN_SPEC_RADIANCE_HITDIST: demodulated specular radiance and hit distance.
    pub const IN_SPEC_RADIANCE_HITDIST: u32 = 7;
    /// OUT_DIFF_RADIANCE_HITDIST: the denoised diffuse signal.
    pub const OUT_DIFF_RADIANCE_HITDIST: u32 = 18;
    /// OUT_SPEC_RADIANCE_HITDIST: the denoised specular signal.
    pub const OUT_SPEC_RADIANCE_HITDIST: u32 = 19;
}

/// Which denoiser runs, with its settings: the one denoiser type of the
/// library, the command line (`--denoiser NAME`, parsed by
/// [`DenoiserSettings::parse`]), the viewer's panel and the accuracy report.
/// `Option<DenoiserSettings>` is the whole choice: `None` composes the noisy
/// signals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DenoiserSettings {
    /// Our ReBLUR-style recurrent blur; eats REBLUR packing (YCoCg, normalized hit distance).
    Reblur(ReblurSettings),
    /// Our SVGF-style RELAX; eats RELAX packing (RGB, hit distance in world units).
    Relax(RelaxSettings),
    /// NVIDIA's REBLUR_DIFFUSE_SPECULAR, where the build linked NRD (NRD's default settings).
    NrdReblur(NrdSettings),
    /// NVIDIA's RELAX_DIFFUSE_SPECULAR, where the build linked NRD (NRD's default settings).
    NrdRelax(NrdSettings),
}

/// How vk-denoise drives NVIDIA's denoisers (their own settings stay NRD's
/// defaults).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NrdSettings {
    /// `CommonSettings::enableValidation`: NRD draws its validation view into
    /// OUT_VALIDATION (RGBA8, the render size) every frame, which
    /// [`RealtimeRenderer::read_denoiser_validation`](crate::render::RealtimeRenderer::read_denoiser_validation)
    /// reads back.
    pub validation: bool,
}

/// The whole denoiser choice: `None` composes the noisy signals.
pub type DenoiserChoice = Option<DenoiserSettings>;

/// A denoiser name [`DenoiserSettings::parse`] does not know.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown denoiser '{0}' (one of: {names})", names = DenoiserSettings::NAMES.join(", "))]
pub struct UnknownDenoiser(pub String);

impl DenoiserSettings {
    /// Every name [`DenoiserSettings::parse`] accepts, `none` first (`nrd`
    /// is also accepted, for `nrd-reblur`).
    pub const NAMES: [&'static str; 5] = ["none", "reblur", "relax", "nrd-reblur", "nrd-relax"];

    /// Every choice, each with its default settings, in [`Self::NAMES`] order.
    pub fn choices() -> [DenoiserChoice; 5] {
        [
            None,
            Some(Self::Reblur(ReblurSettings::default())),
            Some(Self::Relax(RelaxSettings::default())),
            Some(Self::NrdReblur(NrdSettings::default())),
            Some(Self::NrdRelax(NrdSettings::default())),
        ]
    }

    /// The choice `name` (one of [`Self::NAMES`]) with its default settings.
    ///
    /// ```
    /// use vk_denoise::denoise::{DenoiserSettings, RelaxSettings};
    ///
    /// assert_eq!(DenoiserSettings::parse("none"), Ok(None));
    /// assert_eq!(
    ///     DenoiserSettings::parse("relax"),
    ///     Ok(Some(DenoiserSettings::Relax(RelaxSettings::default())))
    /// );
    /// assert!(DenoiserSettings::parse("nrd").unwrap().is_some_and(|d| d.name() == "nrd-reblur"));
    /// let e = DenoiserSettings::parse("svgf").unwrap_err();
    /// assert!(e.to_string().contains("one of: none, reblur, relax"));
    /// ```
    pub fn parse(name: &str) -> Result<DenoiserChoice, UnknownDenoiser> {
        let name = if name == "nrd" { "nrd-reblur" } else { name };
        Self::choices()
            .into_iter()
            .find(|c| Self::choice_name(c) == name)
            .ok_or_else(|| UnknownDenoiser(name.to_string()))
    }

    /// The name of a choice, as [`Self::parse`] reads it.
    pub fn choice_name(choice: &DenoiserChoice) -> &'static str {
        choice.as_ref().map_or("none", Self::name)
    }

    /// This denoiser's name, as [`Self::parse`] reads it.
    pub fn name(&self) -> &'static str {
        match self {
            DenoiserSettings::Reblur(_) => "reblur",
            DenoiserSettings::Relax(_) => "relax",
            DenoiserSettings::NrdReblur(_) => "nrd-reblur",
            DenoiserSettings::NrdRelax(_) => "nrd-relax",
        }
    }

    /// Whether this is one of NVIDIA's (available only where the build linked NRD).
    pub fn is_nrd(&self) -> bool {
        matches!(
            self,
            DenoiserSettings::NrdReblur(_) | DenoiserSettings::NrdRelax(_)
        )
    }

    /// Whether this build can run it (NRD's only where the build linked NRD).
    pub fn available(&self) -> bool {
        !self.is_nrd() || nrd_sys::AVAILABLE
    }

    /// Whether the denoiser eats REBLUR packing (else RELAX packing).
    pub fn wants_reblur_packing(&self) -> bool {
        matches!(
            self,
            DenoiserSettings::Reblur(_) | DenoiserSettings::NrdReblur(_)
        )
    }
}

/// Which signals a denoiser denoises (NRD's REBLUR_DIFFUSE_SPECULAR against
/// REBLUR_DIFFUSE, and the same for RELAX).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DenoisedSignals {
    /// Both: OUT_DIFF_RADIANCE_HITDIST and OUT_SPEC_RADIANCE_HITDIST are written.
    #[default]
    DiffuseSpecular,
    /// Diffuse only, for a scene without specular lobes (its specular signal
    /// is zero): IN_SPEC is neither read nor denoised, OUT_SPEC not written,
    /// and the specular history images are 1×1 stand-ins. The diffuse output
    /// is the same as the full variant's.
    Diffuse,
}

impl DenoisedSignals {
    /// The value of the denoiser shaders' DENOISE_SPECULAR constant.
    fn specular(self) -> bool {
        self == DenoisedSignals::DiffuseSpecular
    }

    /// A pool texture of the specular signal: full size, or a 1×1 stand-in.
    fn specular_texture(self, format: vk::Format) -> executor::TextureSpec {
        if self.specular() {
            executor::TextureSpec::full(format)
        } else {
            executor::TextureSpec::unused(format)
        }
    }

    /// One of our denoiser's pipelines, specialised for these signals.
    fn pipeline(
        self,
        shader: crate::gpu::ShaderStage,
        textures: u32,
        storage: u32,
    ) -> executor::PipelineSpec {
        executor::PipelineSpec::new(shader, textures, storage)
            .with_constant(DENOISE_SPECULAR_ID, self.specular() as u32)
    }
}

/// DENOISE_SPECULAR's constant_id in shaders/include/denoise_common.glsl.
const DENOISE_SPECULAR_ID: u32 = 0;

/// The frame a denoiser sees besides its images.
#[derive(Clone, Copy, Debug)]
pub struct DenoiseFrame<'a> {
    /// This frame's camera, relative to the scene's render origin.
    pub camera: &'a CameraBasis,
    /// Last frame's camera, relative to the same origin (this one after a reset).
    pub prev_camera: &'a CameraBasis,
    /// Frames since the renderer started; NRD's frameIndex.
    pub frame_index: u32,
    /// Sub-pixel camera jitter of this and last frame, pixels in [-0.5, 0.5].
    pub jitter: [f32; 2],
    /// Last frame's jitter, pixels.
    pub prev_jitter: [f32; 2],
    /// REBLUR's hit-distance normalization (A, B, C) the signals were packed with.
    pub hit_dist_params: [f32; 3],
    /// A temporal anti-aliasing resolve (a running mean of the composed
    /// output) follows the denoiser this frame. reblur then skips its own
    /// temporal stabilization unless [`crate::denoise::ReblurSettings::stabilize_before_taa`]
    /// asks for it (two running means in a row keep the first, blurriest
    /// outputs in the image), and its post-blur filters the output alone
    /// instead of next frame's history (README, Denoising). NRD's denoisers
    /// ignore it.
    pub taa_follows: bool,
}

/// What every denoiser (ours and NRD's) does for the renderer.
pub trait DenoiserBackend {
    /// The denoiser's name, as [`DenoiserSettings::name`] gives it.
    fn name(&self) -> &'static str;
    /// The signals it denoises (OUT_SPEC is left unwritten when only diffuse).
    fn signals(&self) -> DenoisedSignals {
        DenoisedSignals::DiffuseSpecular
    }
    /// Forget the history (camera cut); the next frame starts from its input.
    fn reset_history(&mut self);
    /// Takes `settings` from the next recorded frame, keeping the history
    /// and making nothing anew, where they are this denoiser's kind and
    /// change only what its frames' constants carry: true then; false (and
    /// nothing changed) where the denoiser must be created anew.
    fn update(&mut self, settings: &DenoiserSettings) -> bool {
        let _ = settings;
        false
    }
    /// Device memory of the denoiser's own images (permanent + transient pools).
    fn memory_bytes(&self) -> u64;
    /// The per-pixel history lengths the last recorded frame wrote, for debug
    /// views; None where the denoiser keeps none we can read (NRD's are internal).
    fn history_length(&self) -> Option<HistoryLength<'_>> {
        None
    }
    /// NRD's OUT_VALIDATION (RGBA8, the render size) as the last recorded
    /// frame drew it, where the denoiser draws one (NRD with
    /// [`NrdSettings::validation`]).
    fn validation(&self) -> Option<&Image> {
        None
    }
    /// Records one frame; `images` maps the ids in [`resource`] to the caller's images.
    ///
    /// The outputs (RGBA16F, the render size, STORAGE and SAMPLED usage) are
    /// also the denoisers' scratch between their passes, as NRD's REBLUR uses
    /// them: they hold the denoised signals only once the frame's last pass
    /// has run, and nothing of theirs is kept from one frame to the next.
    fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        graph: &mut FrameGraph,
        frame: &DenoiseFrame,
        images: &HashMap<u32, &Image>,
    ) -> GpuResult<()>;
}

/// Where a denoiser keeps its history lengths (frames): a channel of an
/// RGBA16F pool image for each signal.
#[derive(Clone, Copy)]
pub struct HistoryLength<'a> {
    /// The image with the diffuse history length.
    pub diffuse: &'a Image,
    /// Its channel with the diffuse history length.
    pub diffuse_channel: u32,
    /// The image with the specular history length (may be the diffuse one).
    pub specular: &'a Image,
    /// Its channel with the specular history length.
    pub specular_channel: u32,
    /// The cap (maxAccumulatedFrameNum): a full history.
    pub max_frames: f32,
}

/// A denoiser, ready to record frames.
pub struct Denoiser(Box<dyn DenoiserBackend>);

impl Denoiser {
    /// A denoiser of `signals`; NRD's backend always denoises both (our
    /// wrapper creates its combined denoisers only).
    pub fn new(
        ctx: Arc<GpuContext>,
        width: u32,
        height: u32,
        settings: DenoiserSettings,
        signals: DenoisedSignals,
    ) -> GpuResult<Self> {
        Ok(Denoiser(match settings {
            DenoiserSettings::Reblur(s) => {
                Box::new(ReblurDenoiser::new(ctx, width, height, s, signals)?)
            }
            DenoiserSettings::Relax(s) => {
                Box::new(RelaxDenoiser::new(ctx, width, height, s, signals)?)
            }
            DenoiserSettings::NrdReblur(s) => {
                Box::new(NrdDenoiser::new(ctx, width, height, NrdKind::Reblur, s)?)
            }
            DenoiserSettings::NrdRelax(s) => {
                Box::new(NrdDenoiser::new(ctx, width, height, NrdKind::Relax, s)?)
            }
        }))
    }
}

impl std::ops::Deref for Denoiser {
    type Target = dyn DenoiserBackend;
    fn deref(&self) -> &Self::Target {
        self.0.as_ref()
    }
}

impl std::ops::DerefMut for Denoiser {
    fn deref_mut(&mut self) -> &mut Self::Target {
        self.0.as_mut()
    }
}

/// The executor of one of our denoisers with its frame parity and reset flag:
/// ping-pong pool images are `base + cur` (written) and `base + prev` (read).
pub(crate) struct FrameHistory {
    pub executor: Executor,
    frame: u32,
    reset: bool,
}

impl FrameHistory {
    pub fn new(
        ctx: Arc<GpuContext>,
        desc: &executor::Description,
        width: u32,
        height: u32,
        max_dispatches: u32,
    ) -> GpuResult<Self> {
        Ok(Self {
            executor: Executor::new(ctx, desc, width, height, max_dispatches)?,
            frame: 0,
            reset: true,
        })
    }

    /// (current, previous) ping-pong offsets.
    pub fn parity(&self) -> (u16, u16) {
        let cur = (self.frame % 2) as u16;
        (cur, 1 - cur)
    }

    /// Whether this frame ignores the history.
    pub fn resetting(&self) -> bool {
        self.reset
    }

    pub fn request_reset(&mut self) {
        self.reset = true;
    }

    /// The permanent image of ping-pong pair `base` that the last recorded frame wrote.
    pub fn last_written(&self, base: u16) -> Option<&Image> {
        // `record` flipped the parity: what was `cur` is now `prev`.
        let (_, prev) = self.parity();
        self.executor.permanent((base + prev) as usize)
    }

    /// Records the frame's dispatches and moves on to the next frame.
    pub fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        graph: &mut FrameGraph,
        dispatches: &[executor::Dispatch],
        images: &HashMap<u32, &Image>,
    ) -> GpuResult<()> {
        self.executor.record(cmd, graph, dispatches, images)?;
        self.frame += 1;
        self.reset = false;
        Ok(())
    }
}

/// The camera block every built-in denoiser's constants end with
/// (shaders/include/denoise_camera.glsl, std140).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CameraConstants {
    tan_half_fov_y: f32,
    aspect: f32,
    pad: [f32; 2],
    position: [f32; 4],
    right: [f32; 4],
    up: [f32; 4],
    forward: [f32; 4],
    prev_position: [f32; 4],
    prev_right: [f32; 4],
    prev_up: [f32; 4],
    prev_forward: [f32; 4],
    /// xy: this frame's jitter, zw: last frame's (pixels).
    jitter: [f32; 4],
}

impl CameraConstants {
    /// The block for `frame`'s cameras and jitter.
    pub fn new(frame: &DenoiseFrame) -> Self {
        let (camera, prev) = (frame.camera, frame.prev_camera);
        Self {
            tan_half_fov_y: camera.tan_half_fov_y,
            aspect: camera.aspect,
            pad: [0.0; 2],
            position: camera.position.extend(1.0).to_array(),
            right: camera.right.extend(0.0).to_array(),
            up: camera.up.extend(0.0).to_array(),
            forward: camera.forward.extend(0.0).to_array(),
            prev_position: prev.position.extend(1.0).to_array(),
            prev_right: prev.right.extend(0.0).to_array(),
            prev_up: prev.up.extend(0.0).to_array(),
            prev_forward: prev.forward.extend(0.0).to_array(),
            jitter: [
                frame.jitter[0],
                frame.jitter[1],
                frame.prev_jitter[0],
                frame.prev_jitter[1],
            ],
        }
    }
}
