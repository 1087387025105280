//! vk-denoise: a Vulkan path tracer (ray queries or ray-tracing pipelines)
//! for glTF scenes, built to feed real-time denoisers.
//!
//! Modules depend one way: `gpu` (Vulkan plumbing) ← `render` (passes) ←
//! `accuracy` (error-versus-time sweeps) ← the binary's CLI; `scene` (import) and `image_io`/`metrics` (files and
//! numbers) depend on neither GPU module.
//!
//! Real-time frames of the built-in Cornell box on a device of vk-denoise's
//! own choosing (an engine with its own device wraps it with
//! [`gpu::GpuContext::from_host`] and records frames into its own command
//! buffers with [`render::RealtimeRenderer::record`]; see the README's
//! "Embedding" and `examples/`):
//!
//! ```
//! use std::sync::Arc;
//! use vk_denoise::denoise::DenoiserSettings;
//! use vk_denoise::gpu::{ContextDesc, GpuContext};
//! use vk_denoise::render::{GpuScene, RealtimeRenderer, RealtimeSettings, Signal};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let ctx = Arc::new(GpuContext::new(&ContextDesc::default())?);
//! let scene = vk_denoise::scene::cornell::cornell_box();
//! let camera = scene.camera(None)?;
//! let settings = RealtimeSettings::new(32, 32).with_denoiser(DenoiserSettings::parse("relax")?);
//! let mut renderer = RealtimeRenderer::new(ctx.clone(), GpuScene::new(ctx.clone(), &scene)?, None, settings)?;
//! for _ in 0..4 {
//!     renderer.render_frame(&camera)?;
//! }
//! // Linear HDR after TAA: RGBA, row-major from the top row.
//! let hdr = renderer.read(Signal::Taa)?;
//! assert_eq!(hdr.len(), 32 * 32);
//! assert!(hdr.iter().all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)));
//! // The validation layer (with synchronization validation) found nothing.
//! assert_eq!(ctx.validation_errors() + ctx.validation_warnings(), 0);
//! # Ok(())
//! # }
//! ```

#![deny(missing_docs)]

#[cfg(feature = "accuracy")]
pub mod accuracy;
pub mod denoise;
pub mod gpu;
pub mod image_io;
pub mod metrics;
pub mod render;
pub mod scene;

#[cfg(feature = "viewer")]
pub mod viewer;

/// SPIR-V of every shader in `shaders/`, compiled by build.rs (the test
/// suite dispatches its test shaders; not part of the embedding API).
#[doc(hidden)]
pub mod shaders {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}
