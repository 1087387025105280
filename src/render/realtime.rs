//! The real-time renderer: per frame, NRD's input signals (split diffuse and
//! specular radiance with hit distances, normal+roughness, view Z, motion
//! vectors), direct lighting and base colour + metalness, then composition.
//! It owns its images and a frame state (jitter, previous camera).
use super::frame::{CameraBasis, FrameUniforms};
use super::pipelines::{self, binding, SharedTraceKernel, TraceKernel};
use super::post::{PostImages, PostPasses, PostSettings};
use super::reference::{PassConstants, Sampler};
use super::scene_gpu::{EnvParams, GpuScene, SceneFeatures};
use crate::denoise::{DenoiseFrame, DenoisedSignals, Denoiser, DenoiserSettings};
use crate::gpu::graph::{BufferUse, FrameGraph, ImageState, ImageUse, Pass, Work};
use crate::gpu::{
    Backend, Buffer, DescriptorWriter, GpuContext, GpuError, GpuResult, GpuTimer, Image, VkContext,
};
use crate::scene::Camera;
use crate::shaders;
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::collections::HashMap;
use std::sync::Arc;

/// The images a real-time frame produces. Names follow NRD's resource names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Signal {
    /// IN_DIFF_RADIANCE_HITDIST, RGBA16F: demodulated diffuse radiance + hit distance.
    DiffRadianceHitDist,
    /// IN_SPEC_RADIANCE_HITDIST, RGBA16F: demodulated specular radiance + hit distance.
    SpecRadianceHitDist,
    /// IN_NORMAL_ROUGHNESS, A2B10G10R10_UNORM: NRD 4.17 packing (linear roughness, 2-bit material ID).
    NormalRoughness,
    /// IN_VIEWZ, R32F: linear view depth (positive in front), NRD_INF = 1e6 on the sky.
    ViewZ,
    /// IN_MV, RGBA16F: 2.5D motion, xy = uv_prev − uv (uv in \[0,1\]²), z = viewZ_prev − viewZ.
    MotionVectors,
    /// Direct lighting (punctual lights at the primary hit, emission, seen sky), RGBA16F;
    /// alpha 1 on geometry, 0 on the sky. Not denoised.
    DirectLighting,
    /// Base colour (sRGB-encoded, times the PSR throughput) + metalness, RGBA8.
    BaseColorMetalness,
    /// The layers the demodulation factors account for besides the base, RGBA8:
    /// r transmission (KHR_materials_transmission's share of the dielectric),
    /// g clearcoat factor, b clearcoat roughness, a 0.
    LayerFactors,
    /// Composition of the above (direct + remodulated diffuse and specular), RGBA32F.
    Composed,
    /// OUT_DIFF_RADIANCE_HITDIST, RGBA16F: the denoiser's diffuse output (when one runs).
    OutDiffRadianceHitDist,
    /// OUT_SPEC_RADIANCE_HITDIST, RGBA16F: the denoiser's specular output.
    OutSpecRadianceHitDist,
    /// The frame after TAA (or the composition when TAA is off): linear HDR RGB,
    /// view Z in alpha, RGBA32F. What an EXR output holds.
    Taa,
    /// The display-referred frame: exposure, tonemapper, sRGB OETF; RGBA8.
    Final,
    /// Composition of the noisy signals while a denoiser runs (split-screen
    /// views), RGBA32F; written only with [`RealtimeSettings::compose_noisy`].
    ComposedNoisy,
}

impl Signal {
    /// Every signal, in binding order.
    pub const ALL: [Signal; 14] = [
        Signal::DiffRadianceHitDist,
        Signal::SpecRadianceHitDist,
        Signal::NormalRoughness,
        Signal::ViewZ,
        Signal::MotionVectors,
        Signal::DirectLighting,
        Signal::BaseColorMetalness,
        Signal::LayerFactors,
        Signal::Composed,
        Signal::OutDiffRadianceHitDist,
        Signal::OutSpecRadianceHitDist,
        Signal::Taa,
        Signal::Final,
        Signal::ComposedNoisy,
    ];

    /// The file name stem used for AOV dumps.
    pub fn name(self) -> &'static str {
        match self {
            Signal::DiffRadianceHitDist => "IN_DIFF_RADIANCE_HITDIST",
            Signal::SpecRadianceHitDist => "IN_SPEC_RADIANCE_HITDIST",
            Signal::NormalRoughness => "IN_NORMAL_ROUGHNESS",
            Signal::ViewZ => "IN_VIEWZ",
            Signal::MotionVectors => "IN_MV",
            Signal::DirectLighting => "DIRECT_LIGHTING",
            Signal::BaseColorMetalness => "BASECOLOR_METALNESS",
            Signal::LayerFactors => "LAYER_FACTORS",
            Signal::Composed => "COMPOSED",
            Signal::OutDiffRadianceHitDist => "OUT_DIFF_RADIANCE_HITDIST",
            Signal::OutSpecRadianceHitDist => "OUT_SPEC_RADIANCE_HITDIST",
            Signal::Taa => "TAA",
            Signal::Final => "FINAL",
            Signal::ComposedNoisy => "COMPOSED_NOISY",
        }
    }

    /// The image format the renderer stores it in.
    pub fn format(self) -> vk::Format {
        match self {
            Signal::DiffRadianceHitDist
            | Signal::SpecRadianceHitDist
            | Signal::MotionVectors
            | Signal::DirectLighting
            | Signal::OutDiffRadianceHitDist
            | Signal::OutSpecRadianceHitDist => vk::Format::R16G16B16A16_SFLOAT,
            Signal::NormalRoughness => vk::Format::A2B10G10R10_UNORM_PACK32,
            Signal::ViewZ => vk::Format::R32_SFLOAT,
            Signal::BaseColorMetalness | Signal::LayerFactors | Signal::Final => {
                vk::Format::R8G8B8A8_UNORM
            }
            Signal::Composed | Signal::Taa | Signal::ComposedNoisy => {
                vk::Format::R32G32B32A32_SFLOAT
            }
        }
    }

    /// Bytes per texel of [`Signal::format`].
    pub fn bytes_per_pixel(self) -> u64 {
        match self.format() {
            vk::Format::R16G16B16A16_SFLOAT => 8,
            vk::Format::R32G32B32A32_SFLOAT => 16,
            _ => 4,
        }
    }

    /// Its binding in the tracing set (the post passes have their own set).
    fn binding(self) -> Option<u32> {
        match self {
            Signal::Composed => Some(binding::COMPOSED),
            Signal::OutDiffRadianceHitDist => Some(binding::DENOISED[0]),
            Signal::OutSpecRadianceHitDist => Some(binding::DENOISED[1]),
            Signal::ComposedNoisy => Some(binding::COMPOSED_NOISY),
            Signal::Taa | Signal::Final => None,
            s => binding::SIGNALS.get(s as usize).copied(),
        }
    }

    /// Decodes raw texels to RGBA floats (unused channels 0).
    fn decode(self, raw: &[u8]) -> Vec<[f32; 4]> {
        match self.format() {
            vk::Format::R16G16B16A16_SFLOAT => raw
                .chunks_exact(8)
                .map(|c| {
                    std::array::from_fn(|i| {
                        half::f16::from_le_bytes([c[2 * i], c[2 * i + 1]]).to_f32()
                    })
                })
                .collect(),
            vk::Format::R32G32B32A32_SFLOAT => raw
                .chunks_exact(16)
                .map(|c| {
                    std::array::from_fn(|i| {
                        f32::from_le_bytes([c[4 * i], c[4 * i + 1], c[4 * i + 2], c[4 * i + 3]])
                    })
                })
                .collect(),
            vk::Format::R32_SFLOAT => raw
                .chunks_exact(4)
                .map(|c| [f32::from_le_bytes([c[0], c[1], c[2], c[3]]), 0.0, 0.0, 0.0])
                .collect(),
            vk::Format::A2B10G10R10_UNORM_PACK32 => raw
                .chunks_exact(4)
                .map(|c| {
                    let v = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                    [
                        (v & 1023) as f32 / 1023.0,
                        ((v >> 10) & 1023) as f32 / 1023.0,
                        ((v >> 20) & 1023) as f32 / 1023.0,
                        (v >> 30) as f32 / 3.0,
                    ]
                })
                .collect(),
            _ => raw
                .chunks_exact(4)
                .map(|c| std::array::from_fn(|i| c[i] as f32 / 255.0))
                .collect(),
        }
    }
}

/// How the radiance + hit-distance signals are packed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SignalPacking {
    /// REBLUR: YCoCg radiance, normalized hit distance with these parameters (A, B, C).
    Reblur {
        /// hitDistanceParameters A: the base distance, metres. The
        /// normalizing distance is (A + |viewZ|·B)·lerp(C, 1, smc(roughness)).
        a: f32,
        /// B: the share of the view depth added to A.
        b: f32,
        /// C: the factor applied at low roughness.
        c: f32,
    },
    /// RELAX: RGB radiance, hit distance in world units.
    Relax,
}

impl SignalPacking {
    /// REBLUR with NRD 4.17's default hit-distance parameters.
    pub const REBLUR_DEFAULT: SignalPacking = SignalPacking::Reblur {
        a: 3.0,
        b: 0.1,
        c: 20.0,
    };
}

/// What a real-time frame computes and how; change a running renderer's
/// with [`RealtimeRenderer::apply`].
#[derive(Clone, Debug, PartialEq)]
pub struct RealtimeSettings {
    /// Render width, pixels.
    pub width: u32,
    /// Render height, pixels.
    pub height: u32,
    /// Maximum path length in bounces (Russian roulette ends most paths earlier).
    pub max_bounces: u32,
    /// Seed of the per-pixel random sequences.
    pub seed: u32,
    /// The paths' random numbers. [`Sampler::Sobol`] (the default): one
    /// Owen-scrambled Sobol' sequence laid over the screen in a hierarchical
    /// pixel order (Ahmed and Wonka 2020), each pixel taking a block of 4
    /// frames' paths, so that a pixel's paths over those frames are
    /// stratified and so are the paths of neighbouring pixels together: what
    /// both the history and a young history's spatial filter average. Against
    /// Mitsuba (Cornell box, 16 frames, TAA on, seed 0) it lowers HDR-FLIP by
    /// 10–14 % from white noise (256² relax 0.0860 → 0.0742, reblur 0.0934 →
    /// 0.0849; 128² relax 0.1089 → 0.0956, reblur 0.1232 → 0.1105), and the
    /// error 8 frames after a camera cut by 25–31 %.
    /// [`Sampler::Independent`]: white noise per frame.
    pub sampler: Sampler,
    /// Environment intensity and rotation.
    pub env: EnvParams,
    /// Primary surface replacement through perfect mirrors and smooth glass (along its
    /// transmitted ray, the reflected share as a path of its own into the direct image), up to
    /// this many hops (0 = off).
    pub psr_max_hops: u32,
    /// One secondary path per pixel with a random lobe choice, instead of one per lobe.
    pub lobe_choice: bool,
    /// How the diffuse and specular signals are packed (the denoiser's choice).
    pub packing: SignalPacking,
    /// Sub-pixel camera jitter (a 2D Sobol' sequence in Gray-code order, every aligned 16
    /// of its points a centred net; see `jitter_period`).
    pub jitter: bool,
    /// Paths per signal per pixel and frame (NEE + secondary path each).
    pub paths_per_pixel: u32,
    /// The built-in denoiser (its packing must match: see [`RealtimeSettings::with_denoiser`]);
    /// None composes the noisy signals.
    pub denoiser: Option<DenoiserSettings>,
    /// TAA and the display transform.
    pub post: PostSettings,
    /// Frames before the jitter sequence repeats (256). Every 16 consecutive frames from a
    /// multiple of 16 cover the pixel as a 16-point net; the long period makes a static
    /// pixel's mean over many frames the box filter's integral, as reference mode's: with
    /// 16 it stayed a 16-point rule, short of a sub-pixel highlight's share of the pixel
    /// (DamagedHelmet under royal_esplanade, 256², the plain mean of 64 frames: −2.8 % of the
    /// reference's energy with 16, −0.75 % with 256; HDR-FLIP 0.043 → 0.039).
    pub jitter_period: u32,
    /// While a denoiser runs, also compose the noisy signals into
    /// [`Signal::ComposedNoisy`] (the viewer's split screen).
    pub compose_noisy: bool,
    /// Bounces before Russian roulette may end a path.
    pub rr_start: u32,
    /// Texture mip level from the ray cone's footprint (off by default, as in reference
    /// mode: the jittered frames' mean is then the pixel's true integral. On, each frame has
    /// less texture noise, but the mean converges to the prefiltered image: DamagedHelmet
    /// under royal_esplanade, 256², TAA alone after 1 / 16 / 64 frames, HDR-FLIP against
    /// the true integral 0.236 / 0.078 / 0.076 on, 0.241 / 0.059 / 0.050 off; see
    /// [`crate::render::RenderSettings::texture_prefilter`]).
    pub texture_prefilter: bool,
    /// Count NaN, ±Inf and negative texels after every pass (see
    /// [`crate::gpu::NanWatch`]); on in debug builds and under
    /// `VK_DENOISE_NAN_WATCH=1`, off otherwise (it costs a dispatch per
    /// written image).
    pub nan_watch: bool,
}

/// The NaN watch's default: debug builds, or `VK_DENOISE_NAN_WATCH=1`.
pub fn nan_watch_default() -> bool {
    cfg!(debug_assertions) || std::env::var("VK_DENOISE_NAN_WATCH").is_ok_and(|v| v == "1")
}

impl RealtimeSettings {
    /// The defaults at `width` × `height`: 64 bounces, PSR on, jitter, one path
    /// per signal, no denoiser, TAA and ACES.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            max_bounces: 64,
            seed: 0,
            sampler: Sampler::Sobol,
            env: EnvParams::default(),
            psr_max_hops: 4,
            lobe_choice: false,
            packing: SignalPacking::Relax,
            jitter: true,
            jitter_period: 256,
            paths_per_pixel: 1,
            denoiser: None,
            post: PostSettings::default(),
            compose_noisy: false,
            rr_start: super::frame::DEFAULT_RR_START,
            texture_prefilter: false,
            nan_watch: nan_watch_default(),
        }
    }

    /// Settings a renderer can run: a positive size, and the signal packing
    /// the denoiser eats.
    pub fn validate(&self) -> GpuResult<()> {
        if self.width == 0 || self.height == 0 {
            return Err(GpuError::Unsupported("image size must be positive".into()));
        }
        if let Some(d) = self.denoiser {
            let reblur_packed = matches!(self.packing, SignalPacking::Reblur { .. });
            if d.wants_reblur_packing() != reblur_packed {
                return Err(GpuError::Unsupported(format!(
                    "the {} denoiser needs {} signal packing",
                    d.name(),
                    if reblur_packed { "RELAX" } else { "REBLUR" }
                )));
            }
        }
        Ok(())
    }

    /// Whether the frame's signals (not only their display) depend on what
    /// differs between `self` and `other`: then the history is stale.
    fn signals_differ(&self, other: &Self) -> bool {
        let mut a = self.clone();
        // Everything but what only composition, the post passes, the watch
        // or the denoiser read (another denoiser brings its packing, which
        // the signals do depend on).
        a.post = other.post;
        a.denoiser = other.denoiser;
        a.compose_noisy = other.compose_noisy;
        a.nan_watch = other.nan_watch;
        a != *other
    }

    /// Runs `denoiser` and packs the signals the way it eats them.
    pub fn with_denoiser(mut self, denoiser: Option<DenoiserSettings>) -> Self {
        let reblur_packed = matches!(self.packing, SignalPacking::Reblur { .. });
        match denoiser {
            Some(d) if d.wants_reblur_packing() && !reblur_packed => {
                self.packing = SignalPacking::REBLUR_DEFAULT
            }
            Some(d) if !d.wants_reblur_packing() => self.packing = SignalPacking::Relax,
            _ => {}
        }
        self.denoiser = denoiser;
        self
    }
}

/// What one composition pass reads and writes: the diffuse and specular
/// signals it remodulates (the noisy inputs or the denoiser's outputs) and
/// the image it writes (compose.comp's or compose_noisy.comp's). The shader
/// picks its inputs by the `COMPOSE_*` bits (shaders/include/compose.glsl);
/// the frame graph's uses come from the same choice.
#[derive(Clone, Copy)]
struct ComposeSources {
    traced: Traced,
    diffuse: Signal,
    specular: Signal,
    out: Signal,
}

impl ComposeSources {
    fn new(traced: &Traced, diffuse: Signal, specular: Signal, out: Signal) -> Self {
        Self {
            traced: *traced,
            diffuse,
            specular,
            out,
        }
    }

    /// The push-constant bits.
    fn bits(self) -> u32 {
        (self.diffuse == Signal::OutDiffRadianceHitDist) as u32
            | ((self.specular == Signal::OutSpecRadianceHitDist) as u32) << 1
    }

    /// Every image the composition shader binds, with this pass's use: its
    /// output written, every input binding read (both the noisy and the
    /// denoised slots are bound: each must be in GENERAL while the pass runs).
    fn images(self) -> impl Iterator<Item = (Signal, ImageUse)> {
        let t = self.traced;
        [
            t.diffuse,
            t.specular,
            t.normal_roughness,
            t.direct,
            t.base_color_metalness,
            t.layer_factors,
            Signal::OutDiffRadianceHitDist,
            Signal::OutSpecRadianceHitDist,
        ]
        .into_iter()
        .map(|s| (s, ImageUse::StorageRead))
        .chain([(self.out, ImageUse::StorageWrite)])
    }
}

/// One frame's cameras, jitter and constants, as its stages read them.
struct FrameSetup {
    state: FrameState,
    uniforms: FrameUniforms,
    /// The tracing and composition passes' push constants.
    push: PassConstants,
    /// REBLUR's hit-distance normalization the signals are packed with (0 for RELAX).
    hit_dist_params: [f32; 3],
    /// Workgroups of the full-screen passes.
    groups: [u32; 3],
}

/// What the trace stage wrote, by name: NRD's inputs and the G-buffer.
#[derive(Clone, Copy)]
struct Traced {
    diffuse: Signal,
    specular: Signal,
    normal_roughness: Signal,
    view_z: Signal,
    motion: Signal,
    direct: Signal,
    base_color_metalness: Signal,
    layer_factors: Signal,
}

impl Traced {
    /// The trace pass's images (its bindings, `Signal::binding`).
    const SIGNALS: Traced = Traced {
        diffuse: Signal::DiffRadianceHitDist,
        specular: Signal::SpecRadianceHitDist,
        normal_roughness: Signal::NormalRoughness,
        view_z: Signal::ViewZ,
        motion: Signal::MotionVectors,
        direct: Signal::DirectLighting,
        base_color_metalness: Signal::BaseColorMetalness,
        layer_factors: Signal::LayerFactors,
    };

    /// Every image the pass writes.
    fn written(self) -> impl Iterator<Item = Signal> {
        [
            self.diffuse,
            self.specular,
            self.normal_roughness,
            self.view_z,
            self.motion,
            self.direct,
            self.base_color_metalness,
            self.layer_factors,
        ]
        .into_iter()
    }
}

/// What composition remodulates: the denoiser's outputs, or (without a
/// denoiser, or a diffuse-only one's specular) the noisy inputs.
struct Denoised {
    diffuse: Signal,
    specular: Signal,
}

/// What the composition stage wrote for the post stage.
struct Composed {
    composed: Signal,
}

/// What the post stage wrote for a host's target.
struct PostOutput {
    /// Display-referred RGBA8.
    final_image: Signal,
}

/// What [`RealtimeRenderer::apply`] had to do for new settings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SettingsChange {
    /// The images were created anew (another size or signal packing).
    pub images_recreated: bool,
    /// The denoiser was created anew (another size or denoiser, or a setting
    /// it cannot take in place).
    pub denoiser_recreated: bool,
    /// The denoiser took new settings in place: its history, images and
    /// pipelines stay, nothing is allocated ([`crate::denoise::DenoiserBackend::update`]).
    pub denoiser_updated: bool,
    /// The frame's signals changed or the denoiser was created anew: the
    /// history restarted.
    pub history_reset: bool,
}

/// What the denoisers and TAA read about the frame besides its images.
#[derive(Clone, Debug)]
pub struct FrameState {
    /// Frames since the renderer started.
    pub frame_index: u32,
    /// This frame's camera, its position relative to the scene's
    /// `GpuScene::render_origin` (as every position the GPU sees).
    pub camera: CameraBasis,
    /// Last frame's camera, relative to the same origin.
    pub prev_camera: CameraBasis,
    /// Sub-pixel jitter in pixels, in [-0.5, 0.5].
    pub jitter: [f32; 2],
    /// Last frame's jitter, pixels.
    pub prev_jitter: [f32; 2],
}

impl FrameState {
    /// What a denoiser reads about this frame, with the signals packed with
    /// REBLUR's hit-distance normalization `hit_dist_params` (0 for RELAX),
    /// and whether TAA resolves its output (`taa_follows`).
    pub fn denoise_frame(&self, hit_dist_params: [f32; 3], taa_follows: bool) -> DenoiseFrame<'_> {
        DenoiseFrame {
            camera: &self.camera,
            prev_camera: &self.prev_camera,
            frame_index: self.frame_index,
            jitter: self.jitter,
            prev_jitter: self.prev_jitter,
            hit_dist_params,
            taa_follows,
        }
    }
}

// The frame constants go through vkCmdUpdateBuffer (at most 64 KiB, whole words).
const _: () = assert!(
    std::mem::size_of::<FrameUniforms>() <= 65536 && std::mem::size_of::<FrameUniforms>() % 4 == 0
);

/// A host engine's image that [`RealtimeRenderer::record`] blits the
/// frame's final picture into.
pub struct HostTarget<'a> {
    /// The host's image, wrapped with [`Image::external`], created with
    /// TRANSFER_DST usage: R8G8B8A8_UNORM at the render size is copied (any
    /// queue); another size or format is blitted (a graphics queue and a
    /// blittable format).
    pub image: &'a Image,
    /// Its state when the frame's commands start (the last use before them).
    pub before: ImageState,
    /// The state the frame leaves it in (the first use after them).
    pub after: ImageState,
}

/// GPU time per pass of the last frame (ms) and its numerical health.
#[derive(Clone, Debug, Default)]
pub struct FrameTimings {
    /// Each timed pass's name and GPU time, ms.
    pub passes: Vec<(&'static str, f64)>,
    /// Rays the trace pass cast.
    pub rays: u64,
    /// Texels whose radiance the trace pass found NaN or infinite and wrote
    /// as 0 (NRD's front-end sanitising): hidden from the denoisers, but
    /// counted, so "no NaN" and "NaN hidden" can be told apart.
    pub sanitized: u64,
    /// With the NaN watch on: every (pass, image) it looked at this frame,
    /// clean ones included (empty when the watch is off).
    pub nan_watch: Vec<crate::gpu::NanCount>,
}

impl FrameTimings {
    /// The watched (pass, image) pairs that held a NaN, Inf or negative value.
    pub fn nan_problems(&self) -> Vec<&crate::gpu::NanCount> {
        self.nan_watch.iter().filter(|c| c.any()).collect()
    }
}

/// Frame `index`'s sub-pixel jitter in pixels: the points of a 2D Sobol'
/// sequence (the base-2 radical inverse and Sobol's second dimension, a
/// (0, 2)-sequence: any 2^k of them in an aligned block form a net, one point
/// in each 1/2^k stratum of x, of y and of every elementary grid) in Gray-code
/// order, repeating after `period` frames. Each aligned block of
/// [`JITTER_NET`] frames is a net of its own, less its own mean, so the
/// offsets of every 16 frames from a multiple of 16 average to the pixel's
/// centre (a period that 16 does not divide is one block). A static pixel's
/// TAA output is the mean of its samples at these offsets, so an edge inside a
/// pixel is covered in proportion to its area within 1/32 of it after 16
/// frames, and the later blocks' nets fill the pixel in further. Halton (2, 3)
/// does not divide 16 into base-3 rows (no y offset above 0.93 of the pixel:
/// the Cornell box's light lost 1 % of the 128² frame at its edges) and its
/// mean is 0.03 / 0.04 px off the centre. The Gray-code order, where
/// consecutive offsets differ in one direction number, keeps the static
/// displayed shimmer at Halton's (summed over 48², 64², 80² and 96² Cornell
/// boxes: 2.26 % against Halton's 2.38 %; natural order: 0.51 % at 64² alone,
/// over `tests/suite/taa.rs`'s bound).
pub fn jitter_offset(index: u32, period: u32) -> [f32; 2] {
    let period = period.max(1);
    let point = |k: u32| {
        let gray = k ^ (k >> 1);
        [radical_inverse_base2(gray), sobol_second_dimension(gray)]
    };
    let k = index % period;
    let block = if period % JITTER_NET == 0 {
        JITTER_NET
    } else {
        period
    };
    let start = k / block * block;
    let mut mean = [0.0f64; 2];
    for j in start..start + block {
        let q = point(j);
        mean[0] += q[0] / block as f64;
        mean[1] += q[1] / block as f64;
    }
    let q = point(k);
    // Within NRD's allowed [−0.5, 0.5] for every period (the points lie in
    // [0, 1) and their mean near the middle); the clamp only makes it certain.
    [
        ((q[0] - mean[0]) as f32).clamp(-0.5, 0.5),
        ((q[1] - mean[1]) as f32).clamp(-0.5, 0.5),
    ]
}

/// Frames of one jitter net: every aligned block of 16 frames covers the pixel
/// once (see [`jitter_offset`]).
const JITTER_NET: u32 = 16;

fn radical_inverse_base2(i: u32) -> f64 {
    i.reverse_bits() as f64 / 4294967296.0
}

/// Sobol's second dimension: the direction numbers of the Pascal matrix mod 2.
fn sobol_second_dimension(mut i: u32) -> f64 {
    let mut v = 1u32 << 31;
    let mut r = 0u32;
    while i > 0 {
        if i & 1 == 1 {
            r ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    r as f64 / 4294967296.0
}

/// The real-time renderer: per frame, NRD's signals traced, denoised,
/// composed, TAA and the display transform (see [`RealtimeRenderer::record`]).
/// It owns its images and history; create it once per scene upload and size.
pub struct RealtimeRenderer {
    ctx: Arc<GpuContext>,
    scene: Arc<GpuScene>,
    /// The tracing back end it runs (ray queries or ray-tracing pipelines).
    pub backend: Backend,
    settings: RealtimeSettings,
    set_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
    layout: vk::PipelineLayout,
    /// The context's shared kernel (see [`TraceKernel::shared`]).
    trace: Option<Arc<SharedTraceKernel>>,
    denoiser: Option<Denoiser>,
    compose: vk::Pipeline,
    /// The noisy composition beside a denoised one, made when first needed.
    compose_noisy: vk::Pipeline,
    post: PostPasses,
    images: Vec<Image>,
    uniforms: Buffer,
    counter: Buffer,
    graph: FrameGraph,
    timer: GpuTimer,
    state: Option<FrameState>,
    frame_counter: u32,
    frame_passes: Vec<&'static str>,
    /// The caller's command buffers this renderer recorded frames into whose
    /// completion [`Self::frame_completed`] has not confirmed yet, oldest first.
    /// With each, the timer's region its timestamps went to.
    in_flight: std::collections::VecDeque<(vk::CommandBuffer, usize)>,
}

impl RealtimeRenderer {
    /// A renderer of `scene` (owned, or shared with a [`ReferenceRenderer`](super::ReferenceRenderer)
    /// as an `Arc`) with either tracing back end (None: the best the device has).
    pub fn new(
        ctx: Arc<GpuContext>,
        scene: impl Into<Arc<GpuScene>>,
        backend: Option<Backend>,
        settings: RealtimeSettings,
    ) -> GpuResult<Self> {
        let scene = scene.into();
        settings.validate()?;
        let backend = ctx.caps.resolve_backend(backend)?;
        let set_layout = pipelines::tracing_set_layout(&ctx, scene.texture_count())?;
        let pool = pipelines::tracing_pool(&ctx, scene.texture_count(), 1)?;
        let layouts = [set_layout];
        let alloc = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(pool)
            .set_layouts(&layouts);
        let set = unsafe { ctx.device.allocate_descriptor_sets(&alloc) }
            .vk("vkAllocateDescriptorSets")?[0];
        let signals = denoised_signals(&scene.features);
        let denoiser = settings
            .denoiser
            .map(|d| Denoiser::new(ctx.clone(), settings.width, settings.height, d, signals))
            .transpose()?;
        let layout = pipelines::pipeline_layout(
            &ctx,
            set_layout,
            std::mem::size_of::<PassConstants>() as u32,
        )?;
        let features = scene.features;
        let trace = Some(TraceKernel::shared(
            &ctx,
            scene.texture_count(),
            std::mem::size_of::<PassConstants>() as u32,
            backend,
            shaders::REALTIME_QUERY_COMP,
            shaders::REALTIME_RGEN,
            features,
        )?);
        let compose = pipelines::compute_pipeline(&ctx, layout, shaders::COMPOSE_COMP, features)?;
        let uniforms = Buffer::new(
            &ctx,
            "realtime uniforms",
            std::mem::size_of::<FrameUniforms>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        let counter = Buffer::new(
            &ctx,
            "ray counter",
            super::reference::COUNTER_BYTES,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let timer = GpuTimer::new(&ctx, 8)?;
        let post = PostPasses::new(ctx.clone(), features)?;
        let nan_watch = settings.nan_watch;
        let mut r = Self {
            ctx,
            scene,
            backend,
            settings,
            set_layout,
            pool,
            set,
            layout,
            trace,
            denoiser,
            compose,
            compose_noisy: vk::Pipeline::null(),
            post,
            images: Vec::new(),
            uniforms,
            counter,
            graph: FrameGraph::default(),
            timer,
            state: None,
            frame_counter: 0,
            frame_passes: Vec::new(),
            in_flight: std::collections::VecDeque::new(),
        };
        if nan_watch {
            let ctx = r.ctx.clone();
            r.graph.enable_nan_watch(&ctx)?;
        }
        r.create_images()?;
        Ok(r)
    }

    /// The passes the last frame ran, in order (the frame graph's pass names:
    /// what the settings and the scene's features switched on or off).
    pub fn frame_passes(&self) -> &[&'static str] {
        &self.frame_passes
    }

    /// The NaN watch, when [`RealtimeSettings::nan_watch`] turned it on.
    pub fn nan_watch_mut(&mut self) -> Option<&mut crate::gpu::NanWatch> {
        self.graph.nan_watch_mut()
    }

    fn create_images(&mut self) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        for img in self.images.drain(..) {
            self.graph.forget_image(&img);
        }
        let extent = vk::Extent2D {
            width: self.settings.width,
            height: self.settings.height,
        };
        let relax_packed = matches!(self.settings.packing, SignalPacking::Relax);
        for s in Signal::ALL {
            // Radiance is never negative; REBLUR's YCoCg packing can be.
            let non_negative = match s {
                Signal::DirectLighting | Signal::Composed | Signal::ComposedNoisy | Signal::Taa => {
                    true
                }
                Signal::DiffRadianceHitDist
                | Signal::SpecRadianceHitDist
                | Signal::OutDiffRadianceHitDist
                | Signal::OutSpecRadianceHitDist => relax_packed,
                _ => false,
            };
            let image = Image::new(
                &ctx,
                s.name(),
                extent,
                s.format(),
                vk::ImageUsageFlags::STORAGE
                    | vk::ImageUsageFlags::TRANSFER_SRC
                    | vk::ImageUsageFlags::SAMPLED,
                1,
            )?;
            self.images.push(if non_negative {
                image.with_values(crate::gpu::ValueRange::NonNegative)
            } else {
                image
            });
        }
        self.write_sets();
        self.watch_denoised_specular();
        self.post.bind(
            &mut self.graph,
            &post_images(&self.images, Signal::Composed),
        )?;
        Ok(())
    }

    /// A diffuse-only denoiser leaves OUT_SPEC unwritten (it is bound, so its
    /// passes declare it): the NaN watch must not read it then.
    fn watch_denoised_specular(&mut self) {
        let values = if self.specular_denoised() {
            self.images[Signal::OutDiffRadianceHitDist as usize].values
        } else {
            crate::gpu::ValueRange::Unchecked
        };
        self.images[Signal::OutSpecRadianceHitDist as usize].values = values;
    }

    /// Writes the scene's and the images' bindings into the set.
    fn write_sets(&self) {
        let mut w = self
            .scene
            .write_bindings(DescriptorWriter::default())
            .uniform_buffer(binding::FRAME, self.uniforms.raw)
            .storage_buffer(binding::RAY_COUNTER, self.counter.raw);
        for s in Signal::ALL {
            if let Some(b) = s.binding() {
                w = w.storage_image(b, self.images[s as usize].view);
            }
        }
        w.apply(&self.ctx, self.set);
    }

    /// Replaces the scene and restarts the history. A scene with the same
    /// feature set and texture array size keeps the pipelines: only the
    /// descriptor sets are rewritten. Any other scene gets pipelines of its
    /// own, as a new renderer would (its path-tracing kernel, seconds of
    /// compilation on lavapipe, from the context's kernels where a renderer
    /// on this context already compiled one for those features).
    pub fn set_scene(&mut self, scene: impl Into<Arc<GpuScene>>) -> GpuResult<()> {
        let scene = scene.into();
        let keeps_pipelines = scene.features == self.scene.features
            && scene.texture_count() == self.scene.texture_count();
        if !keeps_pipelines {
            *self = Self::new(
                self.ctx.clone(),
                scene,
                Some(self.backend),
                self.settings.clone(),
            )?;
            return Ok(());
        }
        self.ctx.retire();
        self.in_flight.clear();
        self.scene = scene;
        self.reset_history();
        // Frames number from 0 again, as in a new renderer (same jitter and
        // random sequences, so the same images).
        self.frame_counter = 0;
        self.write_sets();
        Ok(())
    }

    /// The settings the renderer runs with; change them with [`Self::apply`].
    pub fn settings(&self) -> &RealtimeSettings {
        &self.settings
    }

    /// Runs with `new` from the next frame on, doing only what the change
    /// calls for: images are created anew for another size or signal
    /// packing, the denoiser for another size or denoiser (or a setting it
    /// cannot take in place: NRD's), while another setting of reblur or relax
    /// is taken in place, history kept and nothing allocated. The history
    /// restarts with a new denoiser and whenever the frame's signals would
    /// differ from those it holds (anything but the post-processing, the
    /// noisy composition, the denoiser's settings and the NaN watch).
    /// Changes of the post settings alone take effect without a reset (TAA
    /// restarts its own history when it is switched back on).
    ///
    /// On an error the renderer keeps running: with `new`'s settings but
    /// without a denoiser if only the denoiser failed, else unchanged.
    ///
    /// ```no_run
    /// # use vk_denoise::render::{RealtimeRenderer, SettingsChange};
    /// # fn brighter(renderer: &mut RealtimeRenderer) -> vk_denoise::gpu::GpuResult<()> {
    /// let mut settings = renderer.settings().clone();
    /// settings.post.exposure_stops += 1.0;
    /// // Only the display transform changes: the history is kept.
    /// assert_eq!(renderer.apply(&settings)?, SettingsChange::default());
    /// settings.max_bounces = 2;
    /// assert!(renderer.apply(&settings)?.history_reset);
    /// # Ok(())
    /// # }
    /// ```
    pub fn apply(&mut self, new: &RealtimeSettings) -> GpuResult<SettingsChange> {
        new.validate()?;
        let old = self.settings.clone();
        if *new == old {
            return Ok(SettingsChange::default());
        }
        let resized = (new.width, new.height) != (old.width, old.height);
        let packing_kind = |s: &RealtimeSettings| matches!(s.packing, SignalPacking::Relax);
        let images_recreated = resized || packing_kind(new) != packing_kind(&old);
        // Another setting of the same denoiser: taken in place where it can be.
        let denoiser_updated = !images_recreated
            && new.denoiser != old.denoiser
            && match (self.denoiser.as_mut(), &new.denoiser) {
                (Some(d), Some(s)) => d.update(s),
                _ => false,
            };
        let denoiser_recreated = resized || (new.denoiser != old.denoiser && !denoiser_updated);
        let change = SettingsChange {
            images_recreated,
            denoiser_recreated,
            denoiser_updated,
            // A new denoiser starts without a history, and so does TAA with it.
            history_reset: new.signals_differ(&old) || denoiser_recreated,
        };
        if change.images_recreated || change.denoiser_recreated {
            self.ctx.retire();
            self.in_flight.clear();
        }
        if new.nan_watch && !old.nan_watch {
            let ctx = self.ctx.clone();
            self.graph.enable_nan_watch(&ctx)?;
        } else if !new.nan_watch {
            self.graph.disable_nan_watch();
        }
        self.settings = new.clone();
        let mut result = Ok(change);
        if change.denoiser_recreated {
            self.denoiser = None;
            let signals = denoised_signals(&self.scene.features);
            let created = new
                .denoiser
                .map(|d| Denoiser::new(self.ctx.clone(), new.width, new.height, d, signals))
                .transpose();
            match created {
                Ok(d) => self.denoiser = d,
                Err(e) => {
                    // Left without one, consistently.
                    self.settings.denoiser = None;
                    result = Err(e);
                }
            }
        }
        if change.images_recreated {
            self.state = None;
            self.create_images()?;
        } else if change.denoiser_recreated {
            // The bindings stay (composition picks its inputs per pass); the
            // NaN watch follows what the new denoiser writes.
            self.watch_denoised_specular();
        }
        if change.history_reset {
            self.reset_history();
        }
        result
    }

    /// A resolution change: [`Self::apply`] with another size.
    pub fn resize(&mut self, width: u32, height: u32) -> GpuResult<()> {
        let new = RealtimeSettings {
            width,
            height,
            ..self.settings.clone()
        };
        self.apply(&new).map(|_| ())
    }

    /// Forgets the previous frame (camera cut): the next frame's motion is zero
    /// and the denoiser starts from its input.
    pub fn reset_history(&mut self) {
        self.state = None;
        self.post.reset_history();
        if let Some(d) = self.denoiser.as_mut() {
            d.reset_history();
        }
    }

    /// A camera cut that also starts the frame sequence (jitter, samples,
    /// kernel rotations) again from its first frame: the frames that follow
    /// are those a new renderer with these settings would draw. Runs that
    /// are compared (the accuracy report's denoisers) then see the same
    /// samples, whatever ran before them.
    pub fn restart(&mut self) {
        self.reset_history();
        self.frame_counter = 0;
    }

    /// The frame graph that tracks this renderer's images, with a lookup of
    /// those images: passes recorded after a frame (a display, a blit to a
    /// window) go through it so their barriers are derived like the frame's.
    pub fn images_and_graph(&mut self) -> (SignalImages<'_>, &mut FrameGraph) {
        let history = self.denoiser.as_ref().and_then(|d| d.history_length());
        (
            SignalImages {
                images: &self.images,
                history,
            },
            &mut self.graph,
        )
    }

    /// The frame graph that tracks the renderer's images (for passes a host
    /// records after the frame).
    pub fn graph_mut(&mut self) -> &mut FrameGraph {
        &mut self.graph
    }

    /// Whether a denoiser runs and denoises the specular signal too (not a
    /// diffuse-only variant).
    pub fn specular_denoised(&self) -> bool {
        self.composed_signals().1 == Signal::OutSpecRadianceHitDist
    }

    /// The diffuse and specular images composition reads: the denoiser's
    /// outputs, but a diffuse-only denoiser's (zero) specular input, and the
    /// noisy signals without a denoiser.
    fn composed_signals(&self) -> (Signal, Signal) {
        match self.denoiser.as_ref().map(|d| d.signals()) {
            None => (Signal::DiffRadianceHitDist, Signal::SpecRadianceHitDist),
            Some(DenoisedSignals::DiffuseSpecular) => (
                Signal::OutDiffRadianceHitDist,
                Signal::OutSpecRadianceHitDist,
            ),
            Some(DenoisedSignals::Diffuse) => {
                (Signal::OutDiffRadianceHitDist, Signal::SpecRadianceHitDist)
            }
        }
    }

    /// Device memory of the denoiser's own images, bytes (0 without one).
    pub fn denoiser_memory_bytes(&self) -> u64 {
        self.denoiser.as_ref().map_or(0, |d| d.memory_bytes())
    }

    /// The last frame's cameras and jitter (None before the first frame or after a reset).
    pub fn frame_state(&self) -> Option<&FrameState> {
        self.state.as_ref()
    }

    /// The scene it renders.
    pub fn scene(&self) -> &GpuScene {
        &self.scene
    }

    /// The scene, shared (a reference renderer of the same upload takes it).
    pub fn shared_scene(&self) -> Arc<GpuScene> {
        self.scene.clone()
    }

    /// The scene, to move its instances (animation); an error while it is
    /// shared with another renderer.
    pub fn scene_mut(&mut self) -> GpuResult<&mut GpuScene> {
        Arc::get_mut(&mut self.scene).ok_or_else(|| {
            GpuError::Unsupported(
                "the scene is shared with another renderer: its instances cannot move".into(),
            )
        })
    }

    /// The image of signal `s`.
    pub fn image(&self, s: Signal) -> &Image {
        &self.images[Signal::ALL.iter().position(|x| *x == s).unwrap_or(0)]
    }

    /// Renders one frame seen from `camera`: [`record`](Self::record) into
    /// a command buffer of the context's own, submitted at once and waited for.
    pub fn render_frame(&mut self, camera: &Camera) -> GpuResult<FrameTimings> {
        let ctx = self.ctx.clone();
        ctx.submit_and_wait(|cmd| self.record(cmd, camera, None))?;
        // Waited for: not a frame in flight.
        let region = self.in_flight.pop_back().map(|f| f.1);
        self.frame_results(region)
    }

    /// Records one frame seen from `camera` into `cmd`, a command buffer of
    /// the caller's in the recording state and outside a render pass, which
    /// the caller submits on the context's queue with its own semaphores and
    /// fence. Up to [`GpuContext::frames_in_flight`] frames may be recorded
    /// and submitted before the first of them ran: what each writes from the
    /// host (constants, descriptor sets) is its own until that many more were
    /// recorded. The renderer's images are shared by its frames, so they must
    /// run in the order recorded.
    /// With a `target`, the final display-referred picture
    /// ([`Signal::Final`], RGBA8 sRGB-encoded) is also copied into the host's
    /// image (copied when it has the same size and format, else blitted:
    /// scaled and converted by vkCmdBlitImage, on a graphics queue), taken over in its state
    /// `target.before` (contents kept) and handed back in `target.after`.
    /// Once the submission completed, [`frame_completed`](Self::frame_completed)
    /// reads its timings and counters.
    pub fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        camera: &Camera,
        target: Option<&HostTarget>,
    ) -> GpuResult<()> {
        // A frame past the context's frames in flight would reuse what the
        // oldest unconfirmed one may still read: wait for the device instead
        // (correct, only slower; confirm frames with `frame_completed`).
        if self.in_flight.len() >= self.ctx.frames_in_flight() as usize {
            self.ctx.retire();
            self.in_flight.clear();
        }
        let frame = self.next_frame(camera);
        self.graph.take_pass_log();
        let timer_region = self.timer.reset(cmd);
        // The stages, each taking what the earlier ones produced.
        let traced = self.trace(cmd, &frame)?;
        let denoised = self.denoise(cmd, &frame, &traced)?;
        let composed = self.compose(cmd, &frame, &traced, &denoised)?;
        let post = self.post_process(cmd, &frame, &composed)?;
        if let Some(t) = target {
            self.copy_to_target(cmd, post.final_image, t);
        }
        let ctx = self.ctx.clone();
        let counter = self.counter.raw;
        self.graph.record(
            &ctx,
            cmd,
            Pass::host_read("host read counter", counter),
            None,
        );
        self.frame_passes = self.graph.take_pass_log();
        self.state = Some(frame.state);
        self.in_flight.push_back((cmd, timer_region));
        Ok(())
    }

    /// The next frame's cameras, jitter and constants.
    fn next_frame(&mut self, camera: &Camera) -> FrameSetup {
        let (w, h) = (self.settings.width, self.settings.height);
        // Relative to the scene's render origin, as the GPU sees positions
        // (the denoisers reconstruct positions from these bases too).
        let basis = CameraBasis::new(camera, w, h).relative_to(self.scene.render_origin);
        let index = self.frame_counter;
        self.frame_counter += 1;
        let jitter = if self.settings.jitter {
            jitter_offset(index, self.settings.jitter_period)
        } else {
            [0.0, 0.0]
        };
        let (prev_camera, prev_jitter) = match &self.state {
            Some(s) => (s.camera, s.jitter),
            None => (basis, jitter),
        };
        let mut u = FrameUniforms::new(&self.scene, camera, w, h, self.settings.env);
        u.set_prev_camera(&prev_camera);
        u.max_bounces = self.settings.max_bounces;
        u.seed = self.settings.seed;
        u.frame_index = index;
        u.psr_max_hops = self.settings.psr_max_hops;
        u.set_path_options(self.settings.rr_start, self.settings.texture_prefilter);
        u.jitter = jitter;
        u.signal_flags = 0;
        let mut hit_dist_params = [0.0; 3];
        if let SignalPacking::Reblur { a, b, c } = self.settings.packing {
            u.signal_flags |= 1;
            u.hit_dist_a = a;
            u.hit_dist_b = b;
            u.hit_dist_c = c;
            hit_dist_params = [a, b, c];
        }
        if self.settings.lobe_choice {
            u.signal_flags |= 2;
        }
        if self.settings.psr_max_hops > 0 {
            u.signal_flags |= 4;
        }
        if self.settings.sampler == Sampler::Sobol {
            u.signal_flags |= 8;
        }
        FrameSetup {
            state: FrameState {
                frame_index: index,
                camera: basis,
                prev_camera,
                jitter,
                prev_jitter,
            },
            uniforms: u,
            push: PassConstants {
                sample_base: 0,
                sample_count: self.settings.paths_per_pixel.max(1),
                ..Default::default()
            },
            hit_dist_params,
            groups: [w.div_ceil(8), h.div_ceil(8), 1],
        }
    }

    /// The frame's constants, then the trace pass: NRD's inputs and the G-buffer.
    fn trace(&mut self, cmd: vk::CommandBuffer, frame: &FrameSetup) -> GpuResult<Traced> {
        let ctx = self.ctx.clone();
        let (uniforms, counter) = (self.uniforms.raw, self.counter.raw);
        let graph = &mut self.graph;
        graph.record(
            &ctx,
            cmd,
            Pass::update_buffer(
                "frame constants",
                uniforms,
                bytemuck::bytes_of(&frame.uniforms),
            ),
            None,
        );
        graph.record(
            &ctx,
            cmd,
            Pass::fill_buffer("clear ray counter", counter, 0),
            None,
        );
        let Some(trace) = self.trace.as_ref() else {
            return Err(GpuError::Unsupported("renderer not initialised".into()));
        };
        let size = [self.settings.width, self.settings.height];
        let work = trace.work(self.layout, self.set, bytemuck::bytes_of(&frame.push), size);
        let traced = Traced::SIGNALS;
        let pass = traced.written().fold(
            Pass::new("trace signals", work)
                .buffer(counter, BufferUse::StorageReadWrite)
                .buffer(uniforms, BufferUse::UniformRead),
            |pass, s| pass.image(&self.images[s as usize], ImageUse::StorageWrite),
        );
        graph.record(&ctx, cmd, pass, Some(&mut self.timer));
        Ok(traced)
    }

    /// The denoiser, when one runs; returns the diffuse and specular signals
    /// composition remodulates (its outputs, or the noisy inputs).
    fn denoise(
        &mut self,
        cmd: vk::CommandBuffer,
        frame: &FrameSetup,
        traced: &Traced,
    ) -> GpuResult<Denoised> {
        let (diffuse, specular) = self.composed_signals();
        let Some(d) = self.denoiser.as_mut() else {
            return Ok(Denoised { diffuse, specular });
        };
        use crate::denoise::resource as r;
        let img = |s: Signal| &self.images[s as usize];
        let map: HashMap<u32, &Image> = [
            (r::IN_MV, img(traced.motion)),
            (r::IN_NORMAL_ROUGHNESS, img(traced.normal_roughness)),
            (r::IN_VIEWZ, img(traced.view_z)),
            (r::IN_DIFF_RADIANCE_HITDIST, img(traced.diffuse)),
            (r::IN_SPEC_RADIANCE_HITDIST, img(traced.specular)),
            (
                r::OUT_DIFF_RADIANCE_HITDIST,
                img(Signal::OutDiffRadianceHitDist),
            ),
            (
                r::OUT_SPEC_RADIANCE_HITDIST,
                img(Signal::OutSpecRadianceHitDist),
            ),
        ]
        .into_iter()
        .collect();
        let scope = self.timer.begin(cmd, d.name());
        let denoise_frame = frame
            .state
            .denoise_frame(frame.hit_dist_params, self.settings.post.taa);
        d.record(cmd, &mut self.graph, &denoise_frame, &map)?;
        self.timer.end(cmd, scope);
        Ok(Denoised { diffuse, specular })
    }

    /// Composition: the denoised (or noisy) signals remodulated into
    /// [`Signal::Composed`]; beside a denoised one, with the split screen on,
    /// the noisy one into [`Signal::ComposedNoisy`] too.
    fn compose(
        &mut self,
        cmd: vk::CommandBuffer,
        frame: &FrameSetup,
        traced: &Traced,
        denoised: &Denoised,
    ) -> GpuResult<Composed> {
        let noisy = self.settings.compose_noisy && self.denoiser.is_some();
        if noisy && self.compose_noisy == vk::Pipeline::null() {
            self.compose_noisy = pipelines::compute_pipeline(
                &self.ctx,
                self.layout,
                shaders::COMPOSE_NOISY_COMP,
                self.scene.features,
            )?;
        }
        let mut passes = vec![(
            "compose",
            self.compose,
            ComposeSources::new(
                traced,
                denoised.diffuse,
                denoised.specular,
                Signal::Composed,
            ),
        )];
        if noisy {
            passes.push((
                "compose noisy",
                self.compose_noisy,
                ComposeSources::new(
                    traced,
                    traced.diffuse,
                    traced.specular,
                    Signal::ComposedNoisy,
                ),
            ));
        }
        let ctx = self.ctx.clone();
        for (name, pipeline, sources) in passes {
            let constants = PassConstants {
                compose_sources: sources.bits(),
                ..frame.push
            };
            let work = Work::Dispatch {
                pipeline,
                layout: self.layout,
                set: self.set,
                push: bytemuck::bytes_of(&constants),
                groups: frame.groups,
            };
            let pass = sources.images().fold(
                Pass::new(name, work).buffer(self.uniforms.raw, BufferUse::UniformRead),
                |pass, (s, usage)| pass.image(&self.images[s as usize], usage),
            );
            self.graph.record(&ctx, cmd, pass, Some(&mut self.timer));
        }
        Ok(Composed {
            composed: Signal::Composed,
        })
    }

    /// TAA (when on) and the display transform.
    fn post_process(
        &mut self,
        cmd: vk::CommandBuffer,
        frame: &FrameSetup,
        composed: &Composed,
    ) -> GpuResult<PostOutput> {
        let images = post_images(&self.images, composed.composed);
        let post = self.settings.post;
        self.post.record(
            cmd,
            &mut self.graph,
            &mut self.timer,
            &images,
            frame.state.jitter,
            &post,
        )?;
        Ok(PostOutput {
            final_image: Signal::Final,
        })
    }

    /// The final picture copied (same size and format, any queue) or blitted
    /// (a graphics queue) into a host's image, taken over and handed back in
    /// the states the host names.
    fn copy_to_target(&mut self, cmd: vk::CommandBuffer, final_image: Signal, t: &HostTarget) {
        let ctx = self.ctx.clone();
        let final_image = &self.images[final_image as usize];
        let graph = &mut self.graph;
        graph.import_image(t.image, t.before);
        let same = t.image.extent == final_image.extent && t.image.format == final_image.format;
        let (name, work) = if same {
            (
                "copy to the host's target",
                Work::CopyImage {
                    src: final_image,
                    dst: t.image,
                },
            )
        } else {
            (
                "blit to the host's target",
                Work::Blit {
                    src: final_image,
                    dst: t.image,
                    dst_rect: None,
                    filter: vk::Filter::LINEAR,
                },
            )
        };
        let pass = Pass::new(name, work)
            .image(final_image, ImageUse::TransferSrc)
            .image(t.image, ImageUse::TransferDst);
        graph.record(&ctx, cmd, pass, None);
        graph.release_image(&ctx, cmd, t.image, t.after);
    }

    /// Call once the oldest frame recorded and not yet confirmed completed
    /// (its submission's fence signalled): tells the context so
    /// ([`GpuContext::work_completed`], for that frame's command buffer
    /// alone), and returns that frame's pass timings with the counters of
    /// the last frame that ran (with frames in flight, a later frame's rays
    /// may have replaced its own).
    pub fn frame_completed(&mut self) -> GpuResult<FrameTimings> {
        let oldest = self.in_flight.pop_front();
        match oldest {
            Some((cmd, _)) => self.ctx.work_completed_in(cmd),
            None => self.ctx.work_completed(),
        }
        self.frame_results(oldest.map(|f| f.1))
    }

    /// [`Self::frame_completed`] for the frame recorded into `cmd`, for a
    /// host that confirms its frame slots by command buffer: that frame's
    /// timings, or None where `cmd` holds no unconfirmed frame of this
    /// renderer's (the context is told it completed either way).
    pub fn frame_completed_in(
        &mut self,
        cmd: vk::CommandBuffer,
    ) -> GpuResult<Option<FrameTimings>> {
        self.ctx.work_completed_in(cmd);
        let Some(i) = self.in_flight.iter().position(|f| f.0 == cmd) else {
            return Ok(None);
        };
        let region = self.in_flight.remove(i).map(|f| f.1);
        self.frame_results(region).map(Some)
    }

    /// The timings of the frame whose timestamps went to timer region
    /// `region` (the last recorded one's without), the counters of the last
    /// frame that ran.
    fn frame_results(&mut self, region: Option<usize>) -> GpuResult<FrameTimings> {
        let rays = self.counter.read_u32(0) as u64;
        let sanitized = self.counter.read_u32(4) as u64;
        Ok(FrameTimings {
            passes: match region {
                Some(r) => self.timer.read_ms_of(r)?,
                None => self.timer.read_ms()?,
            },
            rays,
            sanitized,
            nan_watch: self.graph.take_nan_counts()?,
        })
    }

    /// The images a frame writes: the signals and composition, plus the
    /// denoiser's outputs when one runs.
    pub fn produced_signals(&self) -> Vec<Signal> {
        Signal::ALL
            .iter()
            .copied()
            .filter(|s| match s {
                Signal::OutDiffRadianceHitDist => self.denoiser.is_some(),
                Signal::OutSpecRadianceHitDist => self.specular_denoised(),
                Signal::ComposedNoisy => self.denoiser.is_some() && self.settings.compose_noisy,
                _ => true,
            })
            .collect()
    }

    /// Reads one image of the last frame back as stored (tightly packed texels
    /// of [`Signal::format`]). With TAA off, [`Signal::Taa`]'s image is not
    /// written (no TAA pass runs); [`read`](Self::read) gives the frame then.
    pub fn read_raw(&mut self, signal: Signal) -> GpuResult<Vec<u8>> {
        let ctx = self.ctx.clone();
        let image = &self.images[signal as usize];
        self.graph.read_image(&ctx, image, signal.bytes_per_pixel())
    }

    /// Reads one image of the last frame back, decoded to RGBA floats.
    pub fn read(&mut self, signal: Signal) -> GpuResult<Vec<[f32; 4]>> {
        if !self.produced_signals().contains(&signal) {
            return Err(GpuError::Unsupported(format!(
                "{} is not produced (no denoiser runs)",
                signal.name()
            )));
        }
        if signal == Signal::Taa && !self.settings.post.taa {
            // No TAA pass ran, so its image was not written: the frame is the
            // composition, made finite and given view Z as the TAA pass would.
            let composed = self.read(Signal::Composed)?;
            let view_z = self.read(Signal::ViewZ)?;
            return Ok(composed
                .iter()
                .zip(&view_z)
                .map(|(c, z)| {
                    let finite = c[..3].iter().all(|v| v.is_finite());
                    let rgb = if finite { [c[0], c[1], c[2]] } else { [0.0; 3] };
                    let z = if z[0].is_finite() { z[0] } else { 1e6 };
                    [rgb[0], rgb[1], rgb[2], z]
                })
                .collect());
        }
        let ctx = self.ctx.clone();
        let image = &self.images[signal as usize];
        let raw = self
            .graph
            .read_image(&ctx, image, signal.bytes_per_pixel())?;
        Ok(signal.decode(&raw))
    }

    /// NRD's OUT_VALIDATION (RGBA8 texels, row-major) as the last frame drew
    /// it, where the denoiser draws one (an NRD denoiser with
    /// [`NrdSettings::validation`](crate::denoise::NrdSettings::validation));
    /// None otherwise.
    pub fn read_denoiser_validation(&mut self) -> GpuResult<Option<Vec<[u8; 4]>>> {
        let ctx = self.ctx.clone();
        let Some(image) = self.denoiser.as_ref().and_then(|d| d.validation()) else {
            return Ok(None);
        };
        let raw = self.graph.read_image(&ctx, image, 4)?;
        Ok(Some(
            raw.chunks_exact(4)
                .map(|p| [p[0], p[1], p[2], p[3]])
                .collect(),
        ))
    }
}

impl Drop for RealtimeRenderer {
    fn drop(&mut self) {
        let ctx = self.ctx.clone();
        ctx.retire();
        unsafe {
            ctx.device.destroy_pipeline(self.compose, None);
            ctx.device.destroy_pipeline(self.compose_noisy, None);
            ctx.device.destroy_pipeline_layout(self.layout, None);
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device
                .destroy_descriptor_set_layout(self.set_layout, None);
        }
        // The images and buffers free themselves after this.
    }
}

/// The renderer's images, looked up by signal, and the denoiser's history lengths.
#[derive(Clone, Copy)]
pub struct SignalImages<'a> {
    images: &'a [Image],
    pub history: Option<crate::denoise::HistoryLength<'a>>,
}

impl<'a> SignalImages<'a> {
    pub fn get(&self, s: Signal) -> &'a Image {
        &self.images[s as usize]
    }
}

/// What a scene's denoiser denoises: without specular lobes the specular
/// signal is zero (the trace pass compiles its path out), so only diffuse.
fn denoised_signals(features: &SceneFeatures) -> DenoisedSignals {
    if features.specular_lobes {
        DenoisedSignals::DiffuseSpecular
    } else {
        DenoisedSignals::Diffuse
    }
}

/// The renderer's images the post passes touch (`images` in [`Signal::ALL`] order).
fn post_images(images: &[Image], composed: Signal) -> PostImages<'_> {
    let img = |s: Signal| &images[s as usize];
    PostImages {
        composed: img(composed),
        motion: img(Signal::MotionVectors),
        view_z: img(Signal::ViewZ),
        taa: img(Signal::Taa),
        final_image: img(Signal::Final),
    }
}

/// CPU decode of IN_NORMAL_ROUGHNESS (NRD 4.17 R10G10B10A2 packing):
/// unit normal, linear roughness, material ID.
pub fn unpack_normal_roughness(p: [f32; 4]) -> (glam::Vec3, f32, u32) {
    let t = 2.0 * p[2] - 1.0;
    let x = p[0] - p[1];
    let y = p[0] + p[1] - 1.0;
    let z = if t >= 0.0 { 1.0 } else { -1.0 } * (1.0 - x.abs() - y.abs());
    (
        glam::Vec3::new(x, y, z).normalize_or_zero(),
        t.abs(),
        (p[3] * 3.0).round() as u32,
    )
}

#[cfg(test)]
mod tests {
    use super::{binding, Signal, Traced};

    /// The trace stage's named images are the signals at the trace pass's
    /// bindings, in binding order.
    #[test]
    fn traced_signals_are_the_trace_bindings() {
        let written: Vec<Signal> = Traced::SIGNALS.written().collect();
        assert_eq!(written.len(), binding::SIGNALS.len());
        for (s, b) in written.iter().zip(binding::SIGNALS) {
            assert_eq!(s.binding(), Some(b), "{s:?}");
        }
    }
}
