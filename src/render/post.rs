//! The frame's last passes: TAA in HDR (shaders/post/taa.comp) and the display
//! transform (shaders/post/tonemap.comp). This module owns the TAA history; the
//! images it reads and writes are the real-time renderer's.
use super::pipelines::{StorageBindings, StorageImageKernels};
use super::scene_gpu::SceneFeatures;
use crate::gpu::graph::{FrameGraph, ImageUse, Pass, Work};
use crate::gpu::{GpuContext, GpuResult, GpuTimer, Image};
use crate::shaders;
use ash::vk;
use std::sync::Arc;

/// The display transform applied after exposure (shaders/include/tonemap.glsl).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Tonemapper {
    /// Clamp to [0, 1].
    Clip,
    /// Stephen Hill's fit of ACES (RRT + sRGB ODT).
    #[default]
    Aces,
    /// Troy Sobotka's AgX (polynomial contrast fit).
    Agx,
    /// Khronos PBR Neutral.
    Neutral,
    /// x / (1 + x).
    Reinhard,
}

impl Tonemapper {
    /// Every display transform, in the panel's order.
    pub const ALL: [Tonemapper; 5] = [
        Tonemapper::Clip,
        Tonemapper::Aces,
        Tonemapper::Agx,
        Tonemapper::Neutral,
        Tonemapper::Reinhard,
    ];

    /// The shader's operator index (TONEMAP_* in tonemap.glsl).
    pub fn index(self) -> u32 {
        match self {
            Tonemapper::Clip => 0,
            Tonemapper::Aces => 1,
            Tonemapper::Agx => 2,
            Tonemapper::Neutral => 3,
            Tonemapper::Reinhard => 4,
        }
    }

    /// Its name, as the CLI's `--tonemap` and the panel use it.
    pub fn name(self) -> &'static str {
        match self {
            Tonemapper::Clip => "clip",
            Tonemapper::Aces => "aces",
            Tonemapper::Agx => "agx",
            Tonemapper::Neutral => "neutral",
            Tonemapper::Reinhard => "reinhard",
        }
    }
}

/// TAA and display settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PostSettings {
    /// Temporal anti-aliasing on (else the composed frame goes to the display transform).
    pub taa: bool,
    /// Weight of the current frame in a long history (0.05: about twenty frames);
    /// younger histories average their frames equally.
    pub taa_blend: f32,
    /// Half-width of the variance-clipping box, in standard deviations of the 3x3 neighbourhood.
    pub taa_clip_gamma: f32,
    /// How far the clipping box widens by the pixel's own flicker, in standard deviations of
    /// its input's luma over time (0: the neighbourhood alone decides). A highlight or edge
    /// smaller than a pixel, which the jitter finds one frame in many, sits far outside its
    /// neighbours' box in the other frames, and clipping it there took its energy: glossy
    /// scene (README), 256², 16 frames, no denoiser / reblur / relax, frame mean −7.9 / −3.1 /
    /// −2.6 % without, −2.4 / −2.1 / −1.9 % with the default (TAA's input: −1.2 %).
    pub taa_flicker_sigma: f32,
    /// Flicker up to this fraction of the history's luma does not widen the box (it is
    /// taken off the flicker in quadrature): a young denoiser history changes that much
    /// from frame to frame, and clipping it is what keeps its first, blurriest frames out
    /// (Cornell box 128², reblur, seed 0, HDR-FLIP against Mitsuba after 16 frames:
    /// 0.0997 without widening; with this rule 0.1000 at 0.5, 0.0999 at 0.6).
    pub taa_flicker_floor: f32,
    /// The floor holds in full while TAA's history is at most this many frames long and
    /// fades out over as many again: a history that old no longer changes like a young
    /// one, and the floor then only clipped the sub-pixel glints a long jitter sequence
    /// finds (MetalRoughSpheresNoTextures under royal_esplanade, 128², after 64 frames:
    /// frame mean reblur / relax −1.70 / −1.78 % with a floor of 0.5 that never fades,
    /// −1.00 / −1.09 % with 0.6 fading from 16 to 32; TAA's input −0.01 / −0.08 %).
    pub taa_flicker_floor_frames: u32,
    /// The display transform after exposure.
    pub tonemapper: Tonemapper,
    /// Exposure in stops, applied before the display transform.
    pub exposure_stops: f32,
}

impl Default for PostSettings {
    fn default() -> Self {
        Self {
            taa: true,
            taa_blend: 0.05,
            taa_clip_gamma: 2.0,
            taa_flicker_sigma: 1.0,
            taa_flicker_floor: 0.6,
            taa_flicker_floor_frames: 16,
            tonemapper: Tonemapper::Aces,
            exposure_stops: 0.0,
        }
    }
}

/// The exposure, in stops, that brings a frame's log-average luminance to
/// middle grey (0.18; Reinhard et al. 2002's key value), for `--exposure
/// auto`. Pixels darker than 1e-4 (a black world around a model, the void
/// outside a closed box) are left out, so they do not drag the average down;
/// an image with none brighter gets 0. Clamped to ±16 stops.
pub fn auto_exposure_stops(linear_rgb: impl IntoIterator<Item = [f32; 3]>) -> f32 {
    let (mut sum, mut n) = (0f64, 0u64);
    for p in linear_rgb {
        let l = 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64;
        if l.is_finite() && l > 1e-4 {
            sum += l.ln();
            n += 1;
        }
    }
    if n == 0 {
        return 0.0;
    }
    let log_average = (sum / n as f64).exp();
    ((0.18 / log_average).log2() as f32).clamp(-16.0, 16.0)
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct PostConstants {
    size: [u32; 2],
    jitter: [f32; 2],
    flags: u32,
    tonemapper: u32,
    exposure: f32,
    taa_blend: f32,
    clip_gamma: f32,
    flicker_sigma: f32,
    flicker_floor: f32,
}

/// Storage images of the post passes' set (see [`post_bindings`]).
const POST_BINDINGS: u32 = 7;

/// The post passes' storage images in binding order (shaders/post/taa.comp
/// and tonemap.comp declare them so), with the TAA output's use in this pass.
fn post_bindings<'a>(
    images: &PostImages<'a>,
    history: &'a TaaHistory,
    taa_use: ImageUse,
) -> StorageBindings<'a> {
    // Only the TAA pass reads and writes the flicker variance; the tonemapper
    // binds the same set.
    let variance_use = if taa_use == ImageUse::StorageWrite {
        ImageUse::StorageReadWrite
    } else {
        ImageUse::StorageRead
    };
    StorageBindings::default()
        .bind(images.composed, ImageUse::StorageRead)
        .bind(images.motion, ImageUse::StorageRead)
        .bind(images.view_z, ImageUse::StorageRead)
        .bind(&history.color, ImageUse::StorageRead)
        .bind(images.taa, taa_use)
        .bind(images.final_image, ImageUse::StorageWrite)
        .bind(&history.flicker, variance_use)
}

/// What TAA keeps between frames: last frame's output (RGB + view Z) and each
/// pixel's running variance of its own input's luma (see shaders/post/taa.comp).
struct TaaHistory {
    color: Image,
    flicker: Image,
}

const FLAG_TAA: u32 = 1;
const FLAG_RESET: u32 = 2;

/// The images the post passes touch (the renderer's, except the history).
pub struct PostImages<'a> {
    pub composed: &'a Image,
    pub motion: &'a Image,
    pub view_z: &'a Image,
    /// TAA output: HDR RGB, view Z in alpha (next frame's disocclusion test).
    pub taa: &'a Image,
    /// Display-referred sRGB, 8 bits.
    pub final_image: &'a Image,
}

pub struct PostPasses {
    ctx: Arc<GpuContext>,
    /// TAA, then the display transform.
    kernels: StorageImageKernels,
    history: Option<TaaHistory>,
    history_valid: bool,
    /// Frames blended into the history since its last reset.
    history_frames: u32,
}

impl PostPasses {
    pub fn new(ctx: Arc<GpuContext>, features: SceneFeatures) -> GpuResult<Self> {
        let kernels = StorageImageKernels::new(
            &ctx,
            POST_BINDINGS,
            std::mem::size_of::<PostConstants>() as u32,
            &[shaders::TAA_COMP, shaders::TONEMAP_COMP],
            features,
        )?;
        Ok(Self {
            ctx,
            kernels,
            history: None,
            history_valid: false,
            history_frames: 0,
        })
    }

    /// Points the passes at the renderer's images (after they are made or remade)
    /// and makes a history of their size.
    pub fn bind(&mut self, graph: &mut FrameGraph, images: &PostImages) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        if let Some(h) = self.history.take() {
            graph.forget_image(&h.color);
            graph.forget_image(&h.flicker);
        }
        let history = TaaHistory {
            color: Image::new(
                &ctx,
                "TAA history",
                images.taa.extent,
                images.taa.format,
                vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_DST,
                1,
            )?,
            flicker: Image::new(
                &ctx,
                "TAA flicker variance",
                images.taa.extent,
                vk::Format::R32_SFLOAT,
                vk::ImageUsageFlags::STORAGE,
                1,
            )?,
        };
        self.kernels.write(
            &ctx,
            &post_bindings(images, &history, ImageUse::StorageWrite),
        )?;
        self.history = Some(history);
        self.history_valid = false;
        Ok(())
    }

    /// The next frame starts TAA from its own samples.
    pub fn reset_history(&mut self) {
        self.history_valid = false;
    }

    /// Records TAA, the history copy and the display transform.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        graph: &mut FrameGraph,
        timer: &mut GpuTimer,
        images: &PostImages,
        jitter: [f32; 2],
        settings: &PostSettings,
    ) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        let Some(history) = self.history.as_ref() else {
            return Err(crate::gpu::GpuError::Unsupported(
                "post passes used before bind".into(),
            ));
        };
        let (w, h) = (images.taa.extent.width, images.taa.extent.height);
        let mut flags = 0;
        if settings.taa {
            flags |= FLAG_TAA;
        }
        if !self.history_valid {
            flags |= FLAG_RESET;
        }
        self.history_frames = if self.history_valid {
            self.history_frames.saturating_add(1)
        } else {
            0
        };
        let constants = PostConstants {
            size: [w, h],
            jitter,
            flags,
            tonemapper: settings.tonemapper.index(),
            exposure: settings.exposure_stops.exp2(),
            taa_blend: taa_blend(settings.taa_blend, self.history_frames),
            clip_gamma: settings.taa_clip_gamma.max(0.0),
            flicker_sigma: settings.taa_flicker_sigma.max(0.0),
            flicker_floor: settings.taa_flicker_floor.max(0.0)
                * flicker_floor_weight(self.history_frames, settings.taa_flicker_floor_frames),
        };
        let push = bytemuck::bytes_of(&constants);
        let groups = [w.div_ceil(8), h.div_ceil(8), 1];
        let dispatch = |pipeline| Work::Dispatch {
            pipeline,
            layout: self.kernels.layout,
            set: self.kernels.set(),
            push,
            groups,
        };
        // Both passes bind the one set: only the TAA output's use differs
        // (written by the TAA pass, read by the tonemapper).
        let set_pass = |name, pipeline, taa_use| {
            post_bindings(images, history, taa_use).declare(Pass::new(name, dispatch(pipeline)))
        };
        // With TAA off neither the TAA pass nor its history copy runs: the
        // tonemapper reads the composition directly (`Signal::Taa` then reads
        // back as the composition, see `RealtimeRenderer::read`).
        if settings.taa {
            let pass = set_pass("taa", self.kernels.pipelines[0], ImageUse::StorageWrite);
            graph.record(&ctx, cmd, pass, Some(&mut *timer));
            let copy = Pass::new(
                "taa history copy",
                Work::CopyImage {
                    src: images.taa,
                    dst: &history.color,
                },
            )
            .image(images.taa, ImageUse::TransferSrc)
            .image(&history.color, ImageUse::TransferDst);
            graph.record(&ctx, cmd, copy, None);
        }
        let pass = set_pass("tonemap", self.kernels.pipelines[1], ImageUse::StorageRead);
        graph.record(&ctx, cmd, pass, Some(&mut *timer));
        // A history not kept while TAA was off is stale when it comes back on.
        self.history_valid = settings.taa;
        Ok(())
    }
}

/// The current frame's weight when `history_frames` frames are in the history:
/// an equal-weight running mean until that weight falls to `blend`, then the
/// exponential blend. A fixed blend from the first frame would keep the first,
/// noisiest frames for long (0.95^15: 46 % of frame 16 is still frame 1).
fn taa_blend(blend: f32, history_frames: u32) -> f32 {
    let blend = blend.clamp(0.0, 1.0);
    blend.max(1.0 / (history_frames as f32 + 1.0))
}

/// How much of the flicker floor applies with `history_frames` frames in TAA's history:
/// all of it up to `frames`, then less in a straight line, none from twice `frames` on.
fn flicker_floor_weight(history_frames: u32, frames: u32) -> f32 {
    if history_frames <= frames {
        1.0
    } else {
        (2.0 - history_frames as f32 / frames as f32).max(0.0)
    }
}

impl Drop for PostPasses {
    fn drop(&mut self) {
        let ctx = self.ctx.clone();
        ctx.retire();
        self.kernels.destroy(&ctx);
        // The history image frees itself after this.
    }
}

#[cfg(test)]
mod tests {
    use super::taa_blend;

    #[test]
    fn young_histories_average_their_frames_equally() {
        // Weights 1, 1/2, 1/3, ... give every frame so far the same share.
        let mut mean = 0.0f32;
        for (n, x) in [4.0f32, 8.0, 0.0, 2.0].iter().enumerate() {
            mean += (x - mean) * taa_blend(0.05, n as u32);
        }
        assert!((mean - 3.5).abs() < 1e-6, "{mean}");
        // Once 1/(n+1) is below the blend, the blend holds.
        assert_eq!(taa_blend(0.05, 19), 0.05);
        assert_eq!(taa_blend(0.05, 1000), 0.05);
        assert_eq!(taa_blend(2.0, 5), 1.0);
    }

    #[test]
    fn the_flicker_floor_fades_after_its_frames() {
        use super::flicker_floor_weight as w;
        assert_eq!(w(0, 16), 1.0);
        assert_eq!(w(16, 16), 1.0);
        assert_eq!(w(24, 16), 0.5);
        assert_eq!(w(32, 16), 0.0);
        assert_eq!(w(1000, 16), 0.0);
        // No floor frames: no floor once there is a history.
        assert_eq!(w(0, 0), 1.0);
        assert_eq!(w(1, 0), 0.0);
    }
}
