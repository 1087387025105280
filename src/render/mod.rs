//! Rendering: acceleration structures, the scene on the GPU, and the
//! renderers built on the frame graph (gpu::graph).

mod accel;
mod display;
mod frame;
mod pipelines;
mod post;
mod realtime;
mod reference;
mod scene_gpu;
/// GPU self-tests of the shaders' own code (sampling, encodings, the
/// display transforms), for the test suite; not part of the embedding API.
#[doc(hidden)]
#[cfg(feature = "selftest")]
pub mod selftest;

pub use display::{Accumulation, DisplayPass, DisplaySettings, DisplayView};
pub use post::{auto_exposure_stops, PostSettings, Tonemapper};
pub use realtime::{
    nan_watch_default, unpack_normal_roughness, FrameState, FrameTimings, HostTarget,
    RealtimeRenderer, RealtimeSettings, SettingsChange, Signal, SignalPacking,
};
pub use reference::{
    Checkpoint, Kernel, PathProfile, ReferenceRenderer, RenderOutput, RenderSettings, Sampler,
};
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
    /// The radiance as an [`RgbImage`].
    pub fn image(&self) -> RgbImage {
        RgbImage {
            width: self.width,
            height: self.height,
            pixels: self.pixels.clone(),
        }
    }
}
