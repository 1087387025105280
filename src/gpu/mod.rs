//! Vulkan plumbing: instance and device (owned, or wrapped from a host engine),
//! memory, buffers, images, command submission and timestamp queries.
//! Nothing in here knows about scenes or rendering.

mod buffer;
mod context;
mod debug;
pub mod graph;
mod image;
mod nan_watch;
mod pipeline;
pub mod requirements;
mod timer;

pub use buffer::Buffer;
pub use context::{Backend, ContextDesc, DeviceCaps, GpuContext, HostHandles, ValidationCounter};
pub use image::{upload_image, Image, ValueRange};
pub use nan_watch::{NanCount, NanWatch};
pub use pipeline::{
    create_shader_module, create_shader_module_from, DescriptorWriter, ShaderStage,
};
pub use timer::GpuTimer;

/// Errors of the Vulkan layer.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("the Vulkan loader could not be loaded ({0}); install libvulkan1 and a driver (Mesa lavapipe: mesa-vulkan-drivers)")]
    Loader(String),
    #[error("no Vulkan device found")]
    NoDevice,
    #[error("device index {index} requested, but only {count} Vulkan device(s) exist")]
    DeviceIndex { index: usize, count: usize },
    #[error("no usable Vulkan device: {0}")]
    Unsupported(String),
    #[error("backend '{requested}' is not supported by device '{device}': {reason}")]
    BackendUnsupported {
        requested: &'static str,
        device: String,
        reason: String,
    },
    #[error("the host's device '{device}' lacks what vk-denoise needs: {} (see the README's \"Embedding\")", missing.join(", "))]
    HostDeviceLacks {
        device: String,
        /// Each missing extension, feature or property, named as in the Vulkan specification.
        missing: Vec<String>,
    },
    #[error("Vulkan call {call} failed: {result}")]
    Vk {
        call: &'static str,
        result: ash::vk::Result,
    },
    #[error("GPU memory allocation failed: {0}")]
    Alloc(#[from] gpu_allocator::AllocationError),
    #[error("invalid SPIR-V for shader {0}")]
    Spirv(String),
}

pub type GpuResult<T> = Result<T, GpuError>;

/// Adds the Vulkan call's name to a raw `vk::Result`.
pub(crate) trait VkContext<T> {
    fn vk(self, call: &'static str) -> GpuResult<T>;
}

impl<T> VkContext<T> for Result<T, ash::vk::Result> {
    fn vk(self, call: &'static str) -> GpuResult<T> {
        self.map_err(|result| GpuError::Vk { call, result })
    }
}
