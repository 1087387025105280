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
pub(crate) use context::SharedObject;
pub use context::{
    Backend, ContextDesc, DeviceCaps, GpuContext, HostHandles, ValidationCounter,
    MAX_FRAMES_IN_FLIGHT,
};
pub use image::{upload_image, Image, ValueRange};
pub use nan_watch::{NanCount, NanWatch};
pub(crate) use pipeline::create_compute_pipeline;
pub use pipeline::{
    create_shader_module, create_shader_module_from, DescriptorWriter, ShaderStage,
};
pub use timer::GpuTimer;

/// Errors of the Vulkan layer.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// The Vulkan loader (libvulkan) could not be loaded.
    #[error("the Vulkan loader could not be loaded ({0}); install libvulkan1 and a driver (Mesa lavapipe: mesa-vulkan-drivers)")]
    Loader(String),
    /// No Vulkan device exists.
    #[error("no Vulkan device found")]
    NoDevice,
    /// The device index asked for does not exist.
    #[error("device index {index} requested, but only {count} Vulkan device(s) exist")]
    DeviceIndex {
        /// The index asked for.
        index: usize,
        /// How many devices exist.
        count: usize,
    },
    /// The device or the request cannot be served (the text says why).
    #[error("no usable Vulkan device: {0}")]
    Unsupported(String),
    /// The requested tracing back end is not available on the device.
    #[error("backend '{requested}' is not supported by device '{device}': {reason}")]
    BackendUnsupported {
        /// The back end asked for.
        requested: &'static str,
        /// The device's name.
        device: String,
        /// What it lacks.
        reason: String,
    },
    /// A host's device lacks required extensions, features or properties.
    #[error("the host's device '{device}' lacks what vk-denoise needs: {} (see the README's \"Embedding\")", missing.join(", "))]
    HostDeviceLacks {
        /// The device's name.
        device: String,
        /// Each missing extension, feature or property, named as in the Vulkan specification.
        missing: Vec<String>,
    },
    /// A Vulkan call returned an error.
    #[error("Vulkan call {call} failed: {result}")]
    Vk {
        /// The call.
        call: &'static str,
        /// What it returned.
        result: ash::vk::Result,
    },
    /// Device memory could not be allocated.
    #[error("GPU memory allocation failed: {0}")]
    Alloc(#[from] gpu_allocator::AllocationError),
    /// A shader's SPIR-V is malformed.
    #[error("invalid SPIR-V for shader {0}")]
    Spirv(String),
    /// The linked NRD library is not the version vk-denoise was written for.
    #[error("NRD {linked} is linked, but vk-denoise was written for NRD {expected}")]
    NrdVersion {
        /// The linked library's version (major.minor.build).
        linked: String,
        /// The version vk-denoise's declarations describe (major.minor).
        expected: String,
    },
    /// A denoiser's pool texture has a format the device cannot sample and
    /// write as a storage image (refused before anything is created).
    #[error("the denoiser's {pool} pool entry {index} has format {format:?}, which {device} cannot sample and write as a storage image")]
    PoolFormat {
        /// `permanent` or `transient`.
        pool: &'static str,
        /// The entry's index in its pool.
        index: usize,
        /// Its format.
        format: ash::vk::Format,
        /// The device's name.
        device: String,
    },
    /// An NRD entry point returned a failure code.
    #[error("NRD {call} failed with {result}")]
    Nrd {
        /// The entry point, as NRD names it (e.g. `CreateInstance`).
        call: &'static str,
        /// NRD's result code, by name (e.g. `INVALID_ARGUMENT`), or its number.
        result: String,
    },
}

/// The result of the Vulkan layer's operations.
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
