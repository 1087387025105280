//! What vk-denoise needs of a Vulkan device, in one list. An owned context
//! picks a device that has all of it and enables exactly this; a host engine
//! that embeds the crate enables it on its own device and says so in
//! [`super::HostHandles`], and [`super::GpuContext::from_host`] names
//! everything missing. The README's "Embedding" section is this list.
use ash::vk;
use std::ffi::CStr;

/// The instance API version the crate's Vulkan calls need.
pub const API_VERSION: u32 = vk::API_VERSION_1_2;

/// Device extensions every device needs.
pub const REQUIRED_EXTENSIONS: [&CStr; 2] = [
    ash::khr::acceleration_structure::NAME,
    ash::khr::deferred_host_operations::NAME,
];

/// The two tracing back ends: a device needs at least one of them (with its
/// feature): ray queries in compute shaders, or the ray-tracing pipeline.
pub const TRACING_EXTENSIONS: [&CStr; 2] = [
    ash::khr::ray_query::NAME,
    ash::khr::ray_tracing_pipeline::NAME,
];

/// The device features vk-denoise uses, as plain flags (the Vulkan structs
/// they live in are named on each field). [`DeviceFeatures::REQUIRED`] is
/// what a device must have enabled; the last two only the NRD backend uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DeviceFeatures {
    /// VkPhysicalDeviceFeatures: storage images in R10G10B10A2 and R16G16 (the signals, NRD's packing).
    pub shader_storage_image_extended_formats: bool,
    /// VkPhysicalDeviceVulkan12Features: acceleration-structure and shader-binding-table addresses.
    pub buffer_device_address: bool,
    /// VkPhysicalDeviceVulkan12Features: the scene's texture array.
    pub descriptor_indexing: bool,
    /// VkPhysicalDeviceVulkan12Features.
    pub runtime_descriptor_array: bool,
    /// VkPhysicalDeviceVulkan12Features.
    pub shader_sampled_image_array_non_uniform_indexing: bool,
    /// VkPhysicalDeviceVulkan12Features: the texture array is padded, not filled.
    pub descriptor_binding_partially_bound: bool,
    /// VkPhysicalDeviceVulkan12Features: the scene buffers' std430 scalar layout.
    pub scalar_block_layout: bool,
    /// VkPhysicalDeviceAccelerationStructureFeaturesKHR.
    pub acceleration_structure: bool,
    /// VkPhysicalDeviceRayQueryFeaturesKHR (the query back end).
    pub ray_query: bool,
    /// VkPhysicalDeviceRayTracingPipelineFeaturesKHR (the pipeline back end).
    pub ray_tracing_pipeline: bool,
    /// VkPhysicalDeviceFeatures, optional: NRD's shaders declare storage images without a format.
    pub shader_storage_image_read_without_format: bool,
    /// VkPhysicalDeviceFeatures, optional, as above.
    pub shader_storage_image_write_without_format: bool,
}

impl DeviceFeatures {
    /// What a device must have enabled: everything but the tracing back ends
    /// (at least one of `ray_query` and `ray_tracing_pipeline`) and the
    /// optional formatless storage images.
    pub const REQUIRED: DeviceFeatures = DeviceFeatures {
        shader_storage_image_extended_formats: true,
        buffer_device_address: true,
        descriptor_indexing: true,
        runtime_descriptor_array: true,
        shader_sampled_image_array_non_uniform_indexing: true,
        descriptor_binding_partially_bound: true,
        scalar_block_layout: true,
        acceleration_structure: true,
        ray_query: false,
        ray_tracing_pipeline: false,
        shader_storage_image_read_without_format: false,
        shader_storage_image_write_without_format: false,
    };

    /// Each required feature with its Vulkan name, and whether `self` has it.
    fn required_list(&self) -> [(&'static str, bool); 8] {
        [
            (
                "shaderStorageImageExtendedFormats",
                self.shader_storage_image_extended_formats,
            ),
            ("bufferDeviceAddress", self.buffer_device_address),
            ("descriptorIndexing", self.descriptor_indexing),
            ("runtimeDescriptorArray", self.runtime_descriptor_array),
            (
                "shaderSampledImageArrayNonUniformIndexing",
                self.shader_sampled_image_array_non_uniform_indexing,
            ),
            (
                "descriptorBindingPartiallyBound",
                self.descriptor_binding_partially_bound,
            ),
            ("scalarBlockLayout", self.scalar_block_layout),
            ("accelerationStructure", self.acceleration_structure),
        ]
    }

    /// What a physical device supports.
    pub fn supported(instance: &ash::Instance, physical: vk::PhysicalDevice) -> Self {
        let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
        let mut fas = vk::PhysicalDeviceAccelerationStructureFeaturesKHR::default();
        let mut frq = vk::PhysicalDeviceRayQueryFeaturesKHR::default();
        let mut frt = vk::PhysicalDeviceRayTracingPipelineFeaturesKHR::default();
        let mut f2 = vk::PhysicalDeviceFeatures2::default()
            .push_next(&mut f12)
            .push_next(&mut fas)
            .push_next(&mut frq)
            .push_next(&mut frt);
        // SAFETY: a valid physical device of this instance; the chain's
        // structs live until the call returns.
        unsafe { instance.get_physical_device_features2(physical, &mut f2) };
        let f = f2.features;
        let on = |b: vk::Bool32| b == vk::TRUE;
        Self {
            shader_storage_image_extended_formats: on(f.shader_storage_image_extended_formats),
            buffer_device_address: on(f12.buffer_device_address),
            descriptor_indexing: on(f12.descriptor_indexing),
            runtime_descriptor_array: on(f12.runtime_descriptor_array),
            shader_sampled_image_array_non_uniform_indexing: on(
                f12.shader_sampled_image_array_non_uniform_indexing
            ),
            descriptor_binding_partially_bound: on(f12.descriptor_binding_partially_bound),
            scalar_block_layout: on(f12.scalar_block_layout),
            acceleration_structure: on(fas.acceleration_structure),
            ray_query: on(frq.ray_query),
            ray_tracing_pipeline: on(frt.ray_tracing_pipeline),
            shader_storage_image_read_without_format: on(f.shader_storage_image_read_without_format),
            shader_storage_image_write_without_format: on(
                f.shader_storage_image_write_without_format
            ),
        }
    }

    /// The requirements these features (enabled or supported), with these
    /// device extensions and this instance API version, do not meet: one
    /// entry per missing extension, feature or property, named as in the
    /// Vulkan specification. Empty when nothing is missing.
    pub fn missing(&self, extensions: &[&CStr], api_version: u32) -> Vec<String> {
        let mut missing = Vec::new();
        if vk::api_version_major(api_version) < 1
            || (vk::api_version_major(api_version) == 1 && vk::api_version_minor(api_version) < 2)
        {
            missing.push(format!(
                "API version 1.2 (property; it is {}.{})",
                vk::api_version_major(api_version),
                vk::api_version_minor(api_version)
            ));
        }
        let has = |n: &CStr| extensions.contains(&n);
        for e in REQUIRED_EXTENSIONS {
            if !has(e) {
                missing.push(format!("{} (extension)", e.to_string_lossy()));
            }
        }
        for (name, on) in self.required_list() {
            if !on {
                missing.push(format!("{name} (feature)"));
            }
        }
        let query = has(TRACING_EXTENSIONS[0]) && self.ray_query;
        let pipeline = has(TRACING_EXTENSIONS[1]) && self.ray_tracing_pipeline;
        if !query && !pipeline {
            missing.push(
                "VK_KHR_ray_query with rayQuery, or VK_KHR_ray_tracing_pipeline with rayTracingPipeline (extension and feature)"
                    .into(),
            );
        }
        missing
    }

    /// Both formatless storage-image features (what the NRD backend needs).
    pub fn storage_images_without_format(&self) -> bool {
        self.shader_storage_image_read_without_format
            && self.shader_storage_image_write_without_format
    }

    /// The tracing back ends these features and extensions make usable:
    /// (ray queries, ray-tracing pipeline).
    pub fn backends(&self, extensions: &[&CStr]) -> (bool, bool) {
        (
            self.ray_query && extensions.contains(&TRACING_EXTENSIONS[0]),
            self.ray_tracing_pipeline && extensions.contains(&TRACING_EXTENSIONS[1]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all() -> DeviceFeatures {
        DeviceFeatures {
            ray_query: true,
            ..DeviceFeatures::REQUIRED
        }
    }

    const EXTS: [&CStr; 3] = [
        ash::khr::acceleration_structure::NAME,
        ash::khr::deferred_host_operations::NAME,
        ash::khr::ray_query::NAME,
    ];

    #[test]
    fn a_complete_device_misses_nothing() {
        assert!(all().missing(&EXTS, vk::API_VERSION_1_3).is_empty());
        assert_eq!(all().backends(&EXTS), (true, false));
    }

    #[test]
    fn each_missing_requirement_is_named() {
        let m = all().missing(&EXTS[1..], vk::API_VERSION_1_2);
        assert_eq!(m, vec!["VK_KHR_acceleration_structure (extension)"]);
        let m = DeviceFeatures {
            scalar_block_layout: false,
            descriptor_indexing: false,
            ..all()
        }
        .missing(&EXTS, vk::API_VERSION_1_2);
        assert_eq!(
            m,
            vec![
                "descriptorIndexing (feature)",
                "scalarBlockLayout (feature)"
            ]
        );
        let m = all().missing(&EXTS, vk::API_VERSION_1_1);
        assert_eq!(m, vec!["API version 1.2 (property; it is 1.1)"]);
        // A tracing extension without its feature, or the feature without the extension.
        let m = DeviceFeatures {
            ray_query: false,
            ..all()
        }
        .missing(&EXTS, vk::API_VERSION_1_2);
        assert!(m.len() == 1 && m[0].contains("rayQuery"), "{m:?}");
        assert_eq!(all().missing(&EXTS[..2], vk::API_VERSION_1_2).len(), 1);
    }
}
