//! vk-denoise: a Vulkan path tracer (ray queries or ray-tracing pipelines)
//! for glTF scenes, built to feed real-time denoisers.
//!
//! Modules depend one way: `gpu` (Vulkan plumbing) ← `render` (passes) ←
//! `accuracy` (error-versus-time sweeps) ← the binary's CLI; `scene` (import) and `image_io`/`metrics` (files and
//! numbers) depend on neither GPU module.

pub mod accuracy;
pub mod denoise;
pub mod gpu;
pub mod image_io;
pub mod metrics;
pub mod render;
pub mod scene;

#[cfg(feature = "viewer")]
pub mod viewer;

/// SPIR-V of every shader in `shaders/`, compiled by build.rs.
pub mod shaders {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}
