//! The display pass (shaders/post/display.comp): turns one of the real-time frame's
//! images into a displayable 8-bit picture: the final frame, any signal or
//! guide, the denoiser's history lengths, or a reference accumulation, with an
//! optional split screen against the noisy composition. The viewer blits its
//! output to the swapchain; anything else can read it back.
use super::pipelines::{StorageBindings, StorageImageKernels};
use super::post::Tonemapper;
use super::realtime::{RealtimeRenderer, Signal, SignalPacking};
use super::scene_gpu::SceneFeatures;
use crate::gpu::graph::{ImageUse, Pass, Work};
use crate::gpu::{GpuContext, GpuResult, Image};
use crate::shaders;
use ash::vk;
use std::sync::Arc;

/// What the display shows (VIEW_* in display.comp, same order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DisplayView {
    /// The frame as the headless renderer writes it to PNG.
    #[default]
    Final,
    /// The frame after TAA, tonemapped.
    Taa,
    /// The composed frame (before TAA), tonemapped.
    Composed,
    /// The noisy signals composed (no denoiser), tonemapped.
    ComposedNoisy,
    /// The reference renderer's accumulation (its mean), tonemapped.
    Reference,
    /// IN_DIFF's radiance (remodulated for display).
    DiffRadiance,
    /// IN_DIFF's hit distance.
    DiffHitDist,
    /// IN_SPEC's radiance (remodulated for display).
    SpecRadiance,
    /// IN_SPEC's hit distance.
    SpecHitDist,
    /// OUT_DIFF's radiance (the denoised diffuse).
    OutDiffRadiance,
    /// OUT_DIFF's hit distance.
    OutDiffHitDist,
    /// OUT_SPEC's radiance (the denoised specular).
    OutSpecRadiance,
    /// OUT_SPEC's hit distance.
    OutSpecHitDist,
    /// IN_NORMAL_ROUGHNESS's normals.
    Normals,
    /// IN_NORMAL_ROUGHNESS's roughness.
    Roughness,
    /// IN_VIEWZ, as a distance.
    ViewZ,
    /// IN_MV: direction as hue, length as saturation.
    MotionVectors,
    /// Direct lighting (emission seen and light reaching the primary hit).
    DirectLighting,
    /// The primary hit's base colour.
    BaseColor,
    /// The primary hit's metalness.
    Metalness,
    /// The denoiser's diffuse history length (frames, against its cap).
    HistoryLengthDiff,
    /// The denoiser's specular history length.
    HistoryLengthSpec,
    /// Transmission (red), clearcoat (green) and its roughness (blue).
    LayerFactors,
}

impl DisplayView {
    /// Every view, in the panel's order.
    pub const ALL: [DisplayView; 23] = [
        DisplayView::Final,
        DisplayView::Taa,
        DisplayView::Composed,
        DisplayView::ComposedNoisy,
        DisplayView::Reference,
        DisplayView::DiffRadiance,
        DisplayView::DiffHitDist,
        DisplayView::SpecRadiance,
        DisplayView::SpecHitDist,
        DisplayView::OutDiffRadiance,
        DisplayView::OutDiffHitDist,
        DisplayView::OutSpecRadiance,
        DisplayView::OutSpecHitDist,
        DisplayView::Normals,
        DisplayView::Roughness,
        DisplayView::ViewZ,
        DisplayView::MotionVectors,
        DisplayView::DirectLighting,
        DisplayView::BaseColor,
        DisplayView::Metalness,
        DisplayView::HistoryLengthDiff,
        DisplayView::HistoryLengthSpec,
        DisplayView::LayerFactors,
    ];

    /// The view's name, as the panel and the script's `view` command use it.
    pub fn name(self) -> &'static str {
        match self {
            DisplayView::Final => "final (tonemapped)",
            DisplayView::Taa => "after TAA (HDR)",
            DisplayView::Composed => "composed (before TAA)",
            DisplayView::ComposedNoisy => "composed, undenoised",
            DisplayView::Reference => "reference accumulation",
            DisplayView::DiffRadiance => "IN_DIFF radiance",
            DisplayView::DiffHitDist => "IN_DIFF hit distance",
            DisplayView::SpecRadiance => "IN_SPEC radiance",
            DisplayView::SpecHitDist => "IN_SPEC hit distance",
            DisplayView::OutDiffRadiance => "OUT_DIFF radiance",
            DisplayView::OutDiffHitDist => "OUT_DIFF hit distance",
            DisplayView::OutSpecRadiance => "OUT_SPEC radiance",
            DisplayView::OutSpecHitDist => "OUT_SPEC hit distance",
            DisplayView::Normals => "IN_NORMAL_ROUGHNESS normals",
            DisplayView::Roughness => "IN_NORMAL_ROUGHNESS roughness",
            DisplayView::ViewZ => "IN_VIEWZ",
            DisplayView::MotionVectors => "IN_MV",
            DisplayView::DirectLighting => "direct lighting",
            DisplayView::BaseColor => "base colour",
            DisplayView::Metalness => "metalness",
            DisplayView::HistoryLengthDiff => "history length, diffuse",
            DisplayView::HistoryLengthSpec => "history length, specular",
            DisplayView::LayerFactors => "transmission, clearcoat, coat roughness",
        }
    }

    fn index(self) -> u32 {
        self as u32
    }

    /// Whether the view needs [`Signal::ComposedNoisy`].
    pub fn needs_noisy_composition(self) -> bool {
        self == DisplayView::ComposedNoisy
    }
}

/// A reference renderer's accumulation image
/// ([`ReferenceRenderer::record_samples`](super::ReferenceRenderer::record_samples)):
/// the sum of `samples` samples per pixel.
#[derive(Clone, Copy)]
pub struct Accumulation<'a> {
    /// RGBA32F, the sum of the samples' radiance in RGB.
    pub image: &'a Image,
    /// How many samples per pixel it holds.
    pub samples: u32,
}

/// How the display pass draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisplaySettings {
    /// The image shown.
    pub view: DisplayView,
    /// Split screen: the undenoised composition left of this fraction of the width.
    pub split: Option<f32>,
    /// For the HDR views (the final frame has its own, from the post settings).
    pub tonemapper: Tonemapper,
    /// Exposure of the HDR views, stops.
    pub exposure_stops: f32,
    /// World distance that maps to 63 % grey in hit-distance and depth views.
    pub distance_scale: f32,
    /// Pixels of motion that saturate the motion-vector view.
    pub motion_scale: f32,
    /// Write linear values (for an sRGB swapchain, which encodes on write).
    pub linear_output: bool,
}

impl Default for DisplaySettings {
    fn default() -> Self {
        Self {
            view: DisplayView::Final,
            split: None,
            tonemapper: Tonemapper::Aces,
            exposure_stops: 0.0,
            distance_scale: 2.0,
            motion_scale: 8.0,
            linear_output: false,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct DisplayConstants {
    size: [u32; 2],
    view: u32,
    flags: u32,
    split_x: u32,
    tonemapper: u32,
    exposure: f32,
    distance_scale: f32,
    motion_scale: f32,
    history_max: f32,
    history_channels: u32,
    /// 1 / the reference's sample count: its image holds their sum.
    reference_scale: f32,
}

const FLAG_REBLUR_PACKING: u32 = 1;
const FLAG_LINEAR: u32 = 2;
const FLAG_HAS_HISTORY: u32 = 4;
const FLAG_SPLIT: u32 = 8;

/// Storage images of the display pass's set: the signals, two history
/// images, the reference accumulation and the output (see `record`).
const DISPLAY_BINDINGS: u32 = Signal::ALL.len() as u32 + 4;

/// The viewer's display pass: any of the frame's images (or a reference
/// accumulation) made displayable as RGBA8, optionally split against the noisy composition.
pub struct DisplayPass {
    ctx: Arc<GpuContext>,
    kernels: StorageImageKernels,
    /// Bound where no history (RGBA16F, [0]) or reference (RGBA32F, [1]) exists; 1×1.
    placeholders: Vec<Image>,
    output: Option<Image>,
}

impl DisplayPass {
    /// The pass (its pipeline and 1×1 stand-ins for absent images).
    pub fn new(ctx: Arc<GpuContext>) -> GpuResult<Self> {
        let kernels = StorageImageKernels::new(
            &ctx,
            DISPLAY_BINDINGS,
            std::mem::size_of::<DisplayConstants>() as u32,
            &[shaders::DISPLAY_COMP],
            SceneFeatures::NONE,
        )?;
        let mut pass = Self {
            ctx: ctx.clone(),
            kernels,
            placeholders: Vec::new(),
            output: None,
        };
        let one = vk::Extent2D {
            width: 1,
            height: 1,
        };
        let usage = vk::ImageUsageFlags::STORAGE;
        for format in [
            vk::Format::R16G16B16A16_SFLOAT,
            vk::Format::R32G32B32A32_SFLOAT,
        ] {
            let image = Image::new(&ctx, "display placeholder", one, format, usage, 1)?;
            pass.placeholders.push(image);
        }
        Ok(pass)
    }

    /// The last picture drawn (RGBA8, the renderer's size).
    pub fn output(&self) -> Option<&Image> {
        self.output.as_ref()
    }

    /// Records the display pass of `renderer`'s last frame into `cmd` (on the
    /// renderer's frame graph). `reference` is what [`DisplayView::Reference`]
    /// shows: a reference renderer's accumulation at the renderer's size,
    /// which the caller has handed to the renderer's graph
    /// ([`FrameGraph::import_image`](crate::gpu::graph::FrameGraph::import_image)).
    pub fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        renderer: &mut RealtimeRenderer,
        settings: &DisplaySettings,
        reference: Option<Accumulation>,
    ) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        let (w, h) = (renderer.settings().width, renderer.settings().height);
        let stale = self
            .output
            .as_ref()
            .is_none_or(|o| o.extent.width != w || o.extent.height != h);
        if stale {
            ctx.retire();
            if let Some(old) = self.output.take() {
                renderer.graph_mut().forget_image(&old);
            }
            self.output = Some(Image::new(
                &ctx,
                "display",
                vk::Extent2D {
                    width: w,
                    height: h,
                },
                vk::Format::R8G8B8A8_UNORM,
                vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_SRC,
                1,
            )?);
        }
        let (Some(output), [placeholder_f16, placeholder_f32]) =
            (self.output.as_ref(), self.placeholders.as_slice())
        else {
            return Err(crate::gpu::GpuError::Unsupported(
                "display images missing".into(),
            ));
        };
        let reference = reference.filter(|r| {
            r.image.extent.width == w
                && r.image.extent.height == h
                && r.image.format == vk::Format::R32G32B32A32_SFLOAT
        });
        let reference_scale = reference.map_or(0.0, |r| 1.0 / r.samples.max(1) as f32);
        let reference = reference.map(|r| r.image);
        let reblur_packed = matches!(renderer.settings().packing, SignalPacking::Reblur { .. });
        let taa_on = renderer.settings().post.taa;
        let (images, graph) = renderer.images_and_graph();
        let history = images.history;
        let (hd, hs) = match &history {
            Some(hl) => (hl.diffuse, hl.specular),
            None => (placeholder_f16, placeholder_f16),
        };
        // The pass's images in binding order (shaders/post/display.comp):
        // the signals in the order of `Signal::ALL`, the history lengths,
        // the reference accumulation, the output.
        let bindings = Signal::ALL
            .iter()
            .fold(StorageBindings::default(), |b, s| {
                b.bind(images.get(*s), ImageUse::StorageRead)
            })
            .bind(hd, ImageUse::StorageRead)
            .bind(hs, ImageUse::StorageRead)
            .bind(reference.unwrap_or(placeholder_f32), ImageUse::StorageRead)
            .bind(output, ImageUse::StorageWrite);
        self.kernels.write_next(&ctx, &bindings)?;

        // With TAA off its image is not written: the frame is the composition.
        let view = if settings.view == DisplayView::Taa && !taa_on {
            DisplayView::Composed
        } else {
            settings.view
        };
        let mut flags = 0;
        if reblur_packed {
            flags |= FLAG_REBLUR_PACKING;
        }
        if settings.linear_output {
            flags |= FLAG_LINEAR;
        }
        if history.is_some() {
            flags |= FLAG_HAS_HISTORY;
        }
        let split_x = settings
            .split
            .map(|f| (f.clamp(0.0, 1.0) * w as f32) as u32);
        if split_x.is_some() {
            flags |= FLAG_SPLIT;
        }
        let distance = if settings.distance_scale.is_finite() && settings.distance_scale > 0.0 {
            settings.distance_scale
        } else {
            1.0
        };
        let constants = DisplayConstants {
            size: [w, h],
            view: view.index(),
            flags,
            split_x: split_x.unwrap_or(0),
            tonemapper: settings.tonemapper.index(),
            exposure: settings.exposure_stops.exp2(),
            distance_scale: distance,
            motion_scale: settings.motion_scale.max(1e-3),
            history_max: history.as_ref().map_or(1.0, |hl| hl.max_frames),
            history_channels: history.as_ref().map_or(0, |hl| {
                (hl.diffuse_channel & 255) | ((hl.specular_channel & 255) << 8)
            }),
            reference_scale,
        };
        let push = bytemuck::bytes_of(&constants);
        let pass = Pass::new(
            "display",
            Work::Dispatch {
                pipeline: self.kernels.pipelines[0],
                layout: self.kernels.layout,
                set: self.kernels.set(),
                push,
                groups: [w.div_ceil(8), h.div_ceil(8), 1],
            },
        );
        graph.record(&ctx, cmd, bindings.declare(pass), None);
        Ok(())
    }
}

impl Drop for DisplayPass {
    fn drop(&mut self) {
        let ctx = self.ctx.clone();
        ctx.retire();
        self.kernels.destroy(&ctx);
        // The images free themselves after this.
    }
}
