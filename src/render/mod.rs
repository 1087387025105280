//! Rendering: acceleration structures, the scene on the GPU, and the
//! renderers built on the frame graph (gpu::graph).

pub mod accel;
pub mod display;
pub mod frame;
pub mod pipelines;
pub mod post;
pub mod realtime;
pub mod reference;
pub mod scene_gpu;
pub mod selftest;

pub use display::{DisplayPass, DisplaySettings, DisplayView};
pub use post::{PostSettings, Tonemapper};
pub use realtime::{
    nan_watch_default, unpack_normal_roughness, FrameState, FrameTimings, HostTarget,
    RealtimeRenderer, RealtimeSettings, Signal, SignalPacking,
};
pub use reference::{Checkpoint, Kernel, ReferenceRenderer, RenderOutput, RenderSettings};
pub use scene_gpu::{EnvParams, GpuScene, SceneFeatures};

use crate::gpu::{Backend, GpuContext, GpuResult};
use crate::image_io::RgbImage;
use crate::scene::Scene;
use std::sync::Arc;

/// Uploads `scene` and renders it once with the reference path tracer.
pub fn render_reference(
    ctx: &Arc<GpuContext>,
    scene: &Scene,
    settings: &RenderSettings,
    backend: Option<Backend>,
    progress: &mut dyn FnMut(u32, u32),
) -> GpuResult<RenderOutput> {
    let gpu_scene = Arc::new(GpuScene::new(ctx.clone(), scene)?);
    let mut renderer = ReferenceRenderer::new(ctx.clone(), gpu_scene, backend)?;
    renderer.render(settings, Kernel::PathTrace, progress)
}

impl RenderOutput {
    pub fn image(&self) -> RgbImage {
        RgbImage {
            width: self.width,
            height: self.height,
            pixels: self.pixels.clone(),
        }
    }
}
