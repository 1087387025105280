//! The GPU context: instance, device, queue, allocator and the ray-tracing
//! extension loaders. It either owns its Vulkan objects or wraps a host
//! engine's (see [`GpuContext::from_host`]), in which case it never destroys them.
use super::debug::{messenger_callback, ValidationStats};
use super::requirements::{DeviceFeatures, REQUIRED_EXTENSIONS, TRACING_EXTENSIONS};
use super::{GpuError, GpuResult, VkContext};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::ffi::{c_char, CStr};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Which tracing backend a renderer uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// Ray queries in a compute shader (VK_KHR_ray_query).
    Query,
    /// Ray-tracing pipeline: ray generation, closest hit, miss, any hit (VK_KHR_ray_tracing_pipeline).
    Pipeline,
}

impl Backend {
    /// The back end's name (`query`, `pipeline`), as `--backend` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Query => "query",
            Backend::Pipeline => "pipeline",
        }
    }
}

/// Validation counts of a context, readable after it is dropped; see
/// [`GpuContext::validation_counter`].
#[derive(Clone)]
pub struct ValidationCounter(Arc<ValidationStats>);

impl ValidationCounter {
    /// Validation errors reported so far.
    pub fn errors(&self) -> u32 {
        self.0.errors.load(Ordering::SeqCst)
    }

    /// Validation warnings reported so far.
    pub fn warnings(&self) -> u32 {
        self.0.warnings.load(Ordering::SeqCst)
    }
}

/// How to create an owned context.
#[derive(Debug, Clone)]
pub struct ContextDesc {
    /// Enable the Khronos validation layer when it is installed. Off by
    /// default (validation slows every call), unless `VK_DENOISE_VALIDATION=1`
    /// is in the environment: as the CLI's `render` and `bench` without
    /// `--validate`, and the viewer.
    pub validation: bool,
    /// With validation on, also enable the layer's synchronization validation
    /// (read/write hazards between commands: a missing or wrong barrier).
    /// `VK_DENOISE_SYNC_VALIDATION=0` in the environment turns it off.
    pub synchronization_validation: bool,
    /// Index into the list of physical devices; `None` picks the first suitable one.
    pub device_index: Option<usize>,
    /// Extra instance extensions (a window's surface extensions, say).
    pub instance_extensions: Vec<&'static CStr>,
    /// Extra device extensions (VK_KHR_swapchain for a window).
    pub device_extensions: Vec<&'static CStr>,
    /// How many recorded frames may be unfinished on the GPU at once
    /// ([`GpuContext::frames_in_flight`]); 1 to [`MAX_FRAMES_IN_FLIGHT`].
    pub frames_in_flight: u32,
}

/// The most frames in flight a context takes.
pub const MAX_FRAMES_IN_FLIGHT: u32 = 8;

fn check_frames_in_flight(n: u32) -> GpuResult<()> {
    if (1..=MAX_FRAMES_IN_FLIGHT).contains(&n) {
        Ok(())
    } else {
        Err(GpuError::Unsupported(format!(
            "frames_in_flight is {n}: it must be 1 to {MAX_FRAMES_IN_FLIGHT}"
        )))
    }
}

impl Default for ContextDesc {
    fn default() -> Self {
        Self {
            validation: std::env::var("VK_DENOISE_VALIDATION").is_ok_and(|v| v == "1"),
            synchronization_validation: std::env::var("VK_DENOISE_SYNC_VALIDATION")
                .map_or(true, |v| v != "0"),
            device_index: None,
            instance_extensions: Vec::new(),
            device_extensions: Vec::new(),
            frames_in_flight: 2,
        }
    }
}

/// What the chosen device can do, queried once.
#[derive(Debug, Clone)]
pub struct DeviceCaps {
    /// The device's name.
    pub device_name: String,
    /// The driver's name.
    pub driver_name: String,
    /// VK_KHR_ray_query is enabled.
    pub ray_query: bool,
    /// VK_KHR_ray_tracing_pipeline is enabled.
    pub ray_tracing_pipeline: bool,
    /// minAccelerationStructureScratchOffsetAlignment.
    pub scratch_alignment: u64,
    /// shaderGroupHandleSize (ray-tracing pipelines).
    pub shader_group_handle_size: u32,
    /// shaderGroupHandleAlignment.
    pub shader_group_handle_alignment: u32,
    /// shaderGroupBaseAlignment.
    pub shader_group_base_alignment: u32,
    /// maxRayRecursionDepth.
    pub max_ray_recursion_depth: u32,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period_ns: f32,
    /// timestampValidBits of the queue family.
    pub timestamp_valid_bits: u32,
    /// maxPerStageDescriptorSampledImages.
    pub max_sampled_images: u32,
    /// shaderStorageImageRead/WriteWithoutFormat: NRD's shaders declare storage
    /// images without a format. Enabled on our own devices where supported; an
    /// embedding engine must enable them itself for the NRD backend.
    pub storage_image_without_format: bool,
}

impl DeviceCaps {
    /// `auto` picks ray queries where the device has them, else the pipeline.
    pub fn resolve_backend(&self, requested: Option<Backend>) -> GpuResult<Backend> {
        match requested {
            None if self.ray_query => Ok(Backend::Query),
            None if self.ray_tracing_pipeline => Ok(Backend::Pipeline),
            None => Err(GpuError::Unsupported(format!(
                "{} has neither VK_KHR_ray_query nor VK_KHR_ray_tracing_pipeline",
                self.device_name
            ))),
            Some(Backend::Query) if !self.ray_query => Err(GpuError::BackendUnsupported {
                requested: "query",
                device: self.device_name.clone(),
                reason: "VK_KHR_ray_query is missing (use --backend pipeline)".into(),
            }),
            Some(Backend::Pipeline) if !self.ray_tracing_pipeline => {
                Err(GpuError::BackendUnsupported {
                    requested: "pipeline",
                    device: self.device_name.clone(),
                    reason: "VK_KHR_ray_tracing_pipeline is missing (use --backend query)".into(),
                })
            }
            Some(b) => Ok(b),
        }
    }
}

/// Vulkan objects a host engine already created, and what it enabled on
/// them: [`GpuContext::from_host`] checks that against the crate's
/// requirements ([`crate::gpu::requirements`]; the README's "Embedding"
/// section lists them), since Vulkan cannot be asked what a device enabled.
pub struct HostHandles {
    /// The host's loader entry.
    pub entry: ash::Entry,
    /// The host's instance.
    pub instance: ash::Instance,
    /// The physical device the host's device was created on.
    pub physical_device: vk::PhysicalDevice,
    /// The host's device.
    pub device: ash::Device,
    /// A queue of `queue_family_index`, which must support compute.
    pub queue: vk::Queue,
    /// The queue family of `queue`.
    pub queue_family_index: u32,
    /// The `apiVersion` the instance was created with (at least 1.2).
    pub instance_api_version: u32,
    /// The device extensions the device was created with.
    pub enabled_extensions: Vec<std::ffi::CString>,
    /// The features the device was created with.
    pub enabled_features: DeviceFeatures,
    /// How many of the host's recorded frames may be unfinished on the GPU
    /// at once ([`GpuContext::frames_in_flight`]): 2 or 3 in most engines.
    pub frames_in_flight: u32,
}

/// A context's allocator, shared with the buffers and images it made so
/// that they free their memory when dropped; None once the context is gone
/// (its memory went with the allocator, and the device with it).
#[derive(Clone)]
pub(crate) struct SharedAllocator(Arc<Mutex<Option<Allocator>>>);

impl SharedAllocator {
    fn lock(&self) -> std::sync::MutexGuard<'_, Option<Allocator>> {
        self.0.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Destroys a resource's handle and returns its memory, unless the
    /// context (and its device) is already gone.
    pub(crate) fn release(
        &self,
        allocation: gpu_allocator::vulkan::Allocation,
        destroy: impl FnOnce(),
    ) {
        let mut guard = self.lock();
        if let Some(a) = guard.as_mut() {
            destroy();
            let _ = a.free(allocation);
        }
    }
}

/// The Vulkan instance, device and queue vk-denoise works on, with its
/// memory allocator: created by vk-denoise ([`GpuContext::new`]) or wrapped
/// from a host engine ([`GpuContext::from_host`]).
pub struct GpuContext {
    /// The loader entry.
    pub entry: ash::Entry,
    /// The instance.
    pub instance: ash::Instance,
    /// The physical device.
    pub physical_device: vk::PhysicalDevice,
    /// The device.
    pub device: ash::Device,
    /// The queue everything is submitted to.
    pub queue: vk::Queue,
    /// Its queue family.
    pub queue_family_index: u32,
    /// What the device can do.
    pub caps: DeviceCaps,
    /// VK_KHR_acceleration_structure's functions.
    pub accel: ash::khr::acceleration_structure::Device,
    /// VK_KHR_ray_tracing_pipeline's functions, where that back end is enabled.
    pub rt_pipeline: Option<ash::khr::ray_tracing_pipeline::Device>,
    allocator: SharedAllocator,
    command_pool: vk::CommandPool,
    /// One in-memory pipeline cache for every pipeline this context makes
    /// (drivers that keep their compiled code in it skip recompiling; lavapipe
    /// keeps only NIR there, so its LLVM code generation still runs: see
    /// `shared`).
    pipeline_cache: vk::PipelineCache,
    /// Objects made once per key and shared by every renderer on this context
    /// ([`Self::shared`]): the path-tracing kernels, whose compilation is most
    /// of what creating a renderer costs (2.5 s each on lavapipe).
    shared: Mutex<SharedObjects>,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    stats: Arc<ValidationStats>,
    validation_enabled: bool,
    owns_device: bool,
    frames_in_flight: u32,
    /// Command buffers recorded for a caller (a host engine, the viewer)
    /// whose completion the caller has not confirmed
    /// ([`GpuContext::work_completed`]); while there are any, releasing a
    /// resource waits for the device first.
    unconfirmed_recordings: Mutex<std::collections::HashSet<vk::CommandBuffer>>,
    /// Device-wide waits so far ([`GpuContext::device_waits`]).
    device_waits: std::sync::atomic::AtomicU64,
}

/// An object kept in a context's shared store ([`GpuContext::shared`]).
pub(crate) trait SharedObject: std::any::Any + Send + Sync {
    /// Releases the object's Vulkan handles; called once, when the context
    /// drops (the device is idle and nothing else holds the object).
    fn destroy(&self, ctx: &GpuContext);
}

type DestroyShared = fn(&(dyn std::any::Any + Send + Sync), &GpuContext);

fn destroy_shared<T: SharedObject>(object: &(dyn std::any::Any + Send + Sync), ctx: &GpuContext) {
    if let Some(o) = object.downcast_ref::<T>() {
        o.destroy(ctx);
    }
}

/// [`GpuContext::shared`]'s objects by (type, key).
#[derive(Default)]
struct SharedObjects {
    #[allow(clippy::type_complexity)]
    objects: std::collections::HashMap<
        (std::any::TypeId, Vec<u8>),
        (Arc<dyn std::any::Any + Send + Sync>, DestroyShared),
    >,
}

struct Candidate {
    physical: vk::PhysicalDevice,
    name: String,
    ray_query: bool,
    pipeline: bool,
    features: DeviceFeatures,
    missing: Vec<String>,
}

fn inspect_device(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    extra_extensions: &[&'static CStr],
) -> GpuResult<Candidate> {
    let props = unsafe { instance.get_physical_device_properties(physical) };
    let name = props
        .device_name_as_c_str()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|_| "<unnamed>".into());
    let exts = unsafe { instance.enumerate_device_extension_properties(physical) }
        .vk("vkEnumerateDeviceExtensionProperties")?;
    let available: Vec<&CStr> = exts
        .iter()
        .filter_map(|e| e.extension_name_as_c_str().ok())
        .collect();
    let features = DeviceFeatures::supported(instance, physical);
    let mut missing = features.missing(&available, props.api_version);
    for n in extra_extensions {
        if !available.contains(n) {
            missing.push(format!("{} (extension)", n.to_string_lossy()));
        }
    }
    let (ray_query, pipeline) = features.backends(&available);
    Ok(Candidate {
        physical,
        name,
        ray_query,
        pipeline,
        features,
        missing,
    })
}

impl GpuContext {
    /// Creates an instance and device of our own.
    pub fn new(desc: &ContextDesc) -> GpuResult<Self> {
        check_frames_in_flight(desc.frames_in_flight)?;
        let entry = unsafe { ash::Entry::load() }.map_err(|e| GpuError::Loader(e.to_string()))?;
        let layers = unsafe { entry.enumerate_instance_layer_properties() }
            .vk("vkEnumerateInstanceLayerProperties")?;
        let validation_available = layers
            .iter()
            .any(|l| l.layer_name_as_c_str() == Ok(VALIDATION_LAYER));
        let validation = desc.validation && validation_available;
        let inst_exts = unsafe { entry.enumerate_instance_extension_properties(None) }
            .vk("vkEnumerateInstanceExtensionProperties")?;
        let debug_utils_available = inst_exts
            .iter()
            .any(|e| e.extension_name_as_c_str() == Ok(ash::ext::debug_utils::NAME));
        // VK_EXT_validation_features is provided by the layer itself.
        let validation_features_available = validation
            && unsafe { entry.enumerate_instance_extension_properties(Some(VALIDATION_LAYER)) }
                .map(|exts| {
                    exts.iter().any(|e| {
                        e.extension_name_as_c_str() == Ok(ash::ext::validation_features::NAME)
                    })
                })
                .unwrap_or(false);
        let synchronization = desc.synchronization_validation && validation_features_available;

        let app_info = vk::ApplicationInfo::default()
            .application_name(c"vk-denoise")
            .engine_name(c"vk-denoise")
            .api_version(vk::API_VERSION_1_2);
        let layer_ptrs: Vec<*const c_char> = if validation {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            vec![]
        };
        let mut ext_ptrs: Vec<*const c_char> = Vec::new();
        for e in &desc.instance_extensions {
            if !inst_exts
                .iter()
                .any(|x| x.extension_name_as_c_str() == Ok(*e))
            {
                return Err(GpuError::Unsupported(format!(
                    "the Vulkan instance lacks {}",
                    e.to_string_lossy()
                )));
            }
            ext_ptrs.push(e.as_ptr());
        }
        let use_debug = validation && debug_utils_available;
        if use_debug {
            ext_ptrs.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        if synchronization {
            ext_ptrs.push(ash::ext::validation_features::NAME.as_ptr());
        }
        let stats = Arc::new(ValidationStats {
            synchronization,
            ..Default::default()
        });
        let enabled_features = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut validation_features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled_features);
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                    | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(messenger_callback))
            .user_data(&*stats as *const ValidationStats as *mut std::ffi::c_void);
        let mut instance_info = vk::InstanceCreateInfo::default()
            .application_info(&app_info)
            .enabled_layer_names(&layer_ptrs)
            .enabled_extension_names(&ext_ptrs);
        if use_debug {
            // Also catches messages from vkCreateInstance/vkDestroyInstance.
            instance_info = instance_info.push_next(&mut messenger_info);
        }
        if synchronization {
            instance_info = instance_info.push_next(&mut validation_features);
        }
        let instance =
            unsafe { entry.create_instance(&instance_info, None) }.vk("vkCreateInstance")?;
        let debug = if use_debug {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let messenger = unsafe { loader.create_debug_utils_messenger(&messenger_info, None) }
                .vk("vkCreateDebugUtilsMessengerEXT")?;
            Some((loader, messenger))
        } else {
            None
        };

        // From here on, failures must tear down what was created.
        let result = Self::create_device(&instance, desc);
        let (physical, device, queue, family, cand) = match result {
            Ok(v) => v,
            Err(e) => {
                unsafe {
                    if let Some((loader, m)) = &debug {
                        loader.destroy_debug_utils_messenger(*m, None);
                    }
                    instance.destroy_instance(None);
                }
                return Err(e);
            }
        };
        Self::finish(
            entry,
            instance,
            physical,
            device,
            queue,
            family,
            cand.ray_query,
            cand.pipeline,
            cand.features.storage_images_without_format(),
            debug,
            stats,
            validation,
            true,
            desc.frames_in_flight,
        )
    }

    #[allow(clippy::type_complexity)]
    fn create_device(
        instance: &ash::Instance,
        desc: &ContextDesc,
    ) -> GpuResult<(vk::PhysicalDevice, ash::Device, vk::Queue, u32, Candidate)> {
        let physicals =
            unsafe { instance.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
        if physicals.is_empty() {
            return Err(GpuError::NoDevice);
        }
        let cand = match desc.device_index {
            Some(i) => {
                let p = *physicals.get(i).ok_or(GpuError::DeviceIndex {
                    index: i,
                    count: physicals.len(),
                })?;
                let c = inspect_device(instance, p, &desc.device_extensions)?;
                if !c.missing.is_empty() {
                    return Err(GpuError::Unsupported(format!(
                        "device {i} ({}) lacks: {}",
                        c.name,
                        c.missing.join(", ")
                    )));
                }
                c
            }
            None => {
                let mut report = Vec::new();
                let mut chosen = None;
                for (i, p) in physicals.iter().enumerate() {
                    let c = inspect_device(instance, *p, &desc.device_extensions)?;
                    if c.missing.is_empty() {
                        chosen = Some(c);
                        break;
                    }
                    report.push(format!(
                        "device {i} ({}) lacks: {}",
                        c.name,
                        c.missing.join(", ")
                    ));
                }
                chosen.ok_or_else(|| GpuError::Unsupported(report.join("; ")))?
            }
        };
        let families =
            unsafe { instance.get_physical_device_queue_family_properties(cand.physical) };
        let family = families
            .iter()
            .position(|f| {
                f.queue_flags
                    .contains(vk::QueueFlags::COMPUTE | vk::QueueFlags::GRAPHICS)
            })
            .or_else(|| {
                families
                    .iter()
                    .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
            })
            .ok_or_else(|| GpuError::Unsupported(format!("{} has no compute queue", cand.name)))?
            as u32;
        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(family)
            .queue_priorities(&priorities)];
        // Exactly the requirements list (gpu::requirements), plus the
        // back ends the device has and the optional formatless storage images.
        let mut ext_names: Vec<&CStr> = REQUIRED_EXTENSIONS.to_vec();
        if cand.ray_query {
            ext_names.push(TRACING_EXTENSIONS[0]);
        }
        if cand.pipeline {
            ext_names.push(TRACING_EXTENSIONS[1]);
        }
        ext_names.extend(desc.device_extensions.iter().copied());
        let ext_ptrs: Vec<*const c_char> = ext_names.iter().map(|n| n.as_ptr()).collect();
        let r = DeviceFeatures::REQUIRED;
        let mut f12 = vk::PhysicalDeviceVulkan12Features::default()
            .buffer_device_address(r.buffer_device_address)
            .descriptor_indexing(r.descriptor_indexing)
            .runtime_descriptor_array(r.runtime_descriptor_array)
            .shader_sampled_image_array_non_uniform_indexing(
                r.shader_sampled_image_array_non_uniform_indexing,
            )
            .descriptor_binding_partially_bound(r.descriptor_binding_partially_bound)
            .scalar_block_layout(r.scalar_block_layout);
        let mut fas = vk::PhysicalDeviceAccelerationStructureFeaturesKHR::default()
            .acceleration_structure(r.acceleration_structure);
        let mut frq = vk::PhysicalDeviceRayQueryFeaturesKHR::default().ray_query(true);
        let mut frt =
            vk::PhysicalDeviceRayTracingPipelineFeaturesKHR::default().ray_tracing_pipeline(true);
        let supported = cand.features;
        let features = vk::PhysicalDeviceFeatures::default()
            .shader_storage_image_extended_formats(r.shader_storage_image_extended_formats)
            .shader_storage_image_read_without_format(
                supported.shader_storage_image_read_without_format,
            )
            .shader_storage_image_write_without_format(
                supported.shader_storage_image_write_without_format,
            );
        let mut info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_extension_names(&ext_ptrs)
            .enabled_features(&features)
            .push_next(&mut f12)
            .push_next(&mut fas);
        if cand.ray_query {
            info = info.push_next(&mut frq);
        }
        if cand.pipeline {
            info = info.push_next(&mut frt);
        }
        let device =
            unsafe { instance.create_device(cand.physical, &info, None) }.vk("vkCreateDevice")?;
        let queue = unsafe { device.get_device_queue(family, 0) };
        Ok((cand.physical, device, queue, family, cand))
    }

    /// Wraps a host engine's instance, device and queue. The context records
    /// and submits on that queue but destroys none of the host's objects.
    /// What the host says it enabled is checked against the requirements list
    /// ([`crate::gpu::requirements`]): anything missing is an error naming each
    /// missing extension, feature and property, and nothing is created.
    pub fn from_host(host: HostHandles) -> GpuResult<Self> {
        check_frames_in_flight(host.frames_in_flight)?;
        let extensions: Vec<&CStr> = host
            .enabled_extensions
            .iter()
            .map(|e| e.as_c_str())
            .collect();
        let mut missing = host
            .enabled_features
            .missing(&extensions, host.instance_api_version);
        let families = unsafe {
            host.instance
                .get_physical_device_queue_family_properties(host.physical_device)
        };
        let compute = families
            .get(host.queue_family_index as usize)
            .is_some_and(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE));
        if !compute {
            missing.push(format!(
                "a compute queue (property: queue family {} has none)",
                host.queue_family_index
            ));
        }
        if !missing.is_empty() {
            let props = unsafe {
                host.instance
                    .get_physical_device_properties(host.physical_device)
            };
            let device = props
                .device_name_as_c_str()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            return Err(GpuError::HostDeviceLacks { device, missing });
        }
        let (ray_query, pipeline) = host.enabled_features.backends(&extensions);
        Self::finish(
            host.entry,
            host.instance,
            host.physical_device,
            host.device,
            host.queue,
            host.queue_family_index,
            ray_query,
            pipeline,
            host.enabled_features.storage_images_without_format(),
            None,
            Arc::default(),
            false,
            false,
            host.frames_in_flight,
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn finish(
        entry: ash::Entry,
        instance: ash::Instance,
        physical_device: vk::PhysicalDevice,
        device: ash::Device,
        queue: vk::Queue,
        queue_family_index: u32,
        ray_query: bool,
        ray_tracing_pipeline: bool,
        storage_image_without_format: bool,
        debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
        stats: Arc<ValidationStats>,
        validation_enabled: bool,
        owns_device: bool,
        frames_in_flight: u32,
    ) -> GpuResult<Self> {
        let mut as_props = vk::PhysicalDeviceAccelerationStructurePropertiesKHR::default();
        let mut rt_props = vk::PhysicalDeviceRayTracingPipelinePropertiesKHR::default();
        let mut drv = vk::PhysicalDeviceDriverProperties::default();
        let mut p2 = vk::PhysicalDeviceProperties2::default()
            .push_next(&mut as_props)
            .push_next(&mut rt_props)
            .push_next(&mut drv);
        unsafe { instance.get_physical_device_properties2(physical_device, &mut p2) };
        let props = p2.properties;
        let families =
            unsafe { instance.get_physical_device_queue_family_properties(physical_device) };
        let caps = DeviceCaps {
            device_name: props
                .device_name_as_c_str()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            driver_name: drv
                .driver_name_as_c_str()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            ray_query,
            ray_tracing_pipeline,
            scratch_alignment: (as_props.min_acceleration_structure_scratch_offset_alignment
                as u64)
                .max(1),
            shader_group_handle_size: rt_props.shader_group_handle_size,
            shader_group_handle_alignment: rt_props.shader_group_handle_alignment.max(1),
            shader_group_base_alignment: rt_props.shader_group_base_alignment.max(1),
            max_ray_recursion_depth: rt_props.max_ray_recursion_depth,
            timestamp_period_ns: props.limits.timestamp_period,
            timestamp_valid_bits: families
                .get(queue_family_index as usize)
                .map_or(0, |f| f.timestamp_valid_bits),
            max_sampled_images: props.limits.max_per_stage_descriptor_sampled_images,
            storage_image_without_format,
        };
        let accel = ash::khr::acceleration_structure::Device::new(&instance, &device);
        let rt_pipeline = ray_tracing_pipeline
            .then(|| ash::khr::ray_tracing_pipeline::Device::new(&instance, &device));
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device,
            debug_settings: Default::default(),
            buffer_device_address: true,
            allocation_sizes: Default::default(),
        })?;
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(queue_family_index)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        let command_pool =
            unsafe { device.create_command_pool(&pool_info, None) }.vk("vkCreateCommandPool")?;
        let pipeline_cache =
            unsafe { device.create_pipeline_cache(&vk::PipelineCacheCreateInfo::default(), None) }
                .vk("vkCreatePipelineCache");
        let pipeline_cache = match pipeline_cache {
            Ok(c) => c,
            Err(e) => {
                unsafe { device.destroy_command_pool(command_pool, None) };
                return Err(e);
            }
        };
        Ok(Self {
            entry,
            instance,
            physical_device,
            device,
            queue,
            queue_family_index,
            caps,
            accel,
            rt_pipeline,
            allocator: SharedAllocator(Arc::new(Mutex::new(Some(allocator)))),
            command_pool,
            pipeline_cache,
            debug,
            stats,
            validation_enabled,
            owns_device,
            frames_in_flight,
            unconfirmed_recordings: Mutex::new(std::collections::HashSet::new()),
            device_waits: std::sync::atomic::AtomicU64::new(0),
            shared: Mutex::new(SharedObjects::default()),
        })
    }

    /// The object stored under `key` (its type is part of the key), made by
    /// `make` the first time and kept until the context drops: for immutable
    /// objects that several renderers would otherwise each create, such as
    /// compiled pipelines. `make` runs without the store locked, so another
    /// thread's compilation does not wait for this one; where two threads make
    /// the same object at once, the first stored is kept and the other copy is
    /// destroyed. The store calls [`SharedObject::destroy`] when the context
    /// drops, after the device is idle.
    pub(crate) fn shared<T: SharedObject>(
        &self,
        key: Vec<u8>,
        make: impl FnOnce() -> GpuResult<T>,
    ) -> GpuResult<Arc<T>> {
        let key = (std::any::TypeId::of::<T>(), key);
        let found = |store: &SharedObjects| {
            store
                .objects
                .get(&key)
                .and_then(|(o, _)| o.clone().downcast::<T>().ok())
        };
        if let Some(o) = found(&self.shared_objects()) {
            return Ok(o);
        }
        let made = Arc::new(make()?);
        let mut store = self.shared_objects();
        if let Some(o) = found(&store) {
            made.destroy(self);
            return Ok(o);
        }
        store
            .objects
            .insert(key, (made.clone(), destroy_shared::<T>));
        Ok(made)
    }

    fn shared_objects(&self) -> std::sync::MutexGuard<'_, SharedObjects> {
        self.shared.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The pipeline cache every pipeline of this context is created with
    /// (internally synchronised, so any thread may use it).
    pub fn pipeline_cache(&self) -> vk::PipelineCache {
        self.pipeline_cache
    }

    /// The handle to this context's allocator that buffers and images keep,
    /// so that dropping them returns their memory.
    pub(crate) fn shared_allocator(&self) -> SharedAllocator {
        self.allocator.clone()
    }

    /// Allocates device memory from this context's allocator.
    pub(crate) fn allocate(
        &self,
        desc: &gpu_allocator::vulkan::AllocationCreateDesc,
    ) -> GpuResult<gpu_allocator::vulkan::Allocation> {
        match self.allocator.lock().as_mut() {
            Some(a) => Ok(a.allocate(desc)?),
            None => Err(GpuError::Unsupported(
                "the context is being destroyed".into(),
            )),
        }
    }

    /// Device memory this context's allocator holds for live allocations,
    /// bytes (gpu-allocator's report): what a leak would grow.
    pub fn allocated_bytes(&self) -> u64 {
        self.allocator
            .lock()
            .as_ref()
            .map_or(0, |a| a.generate_report().total_allocated_bytes)
    }

    /// The names and sizes of the live allocations (gpu-allocator's report).
    pub fn live_allocations(&self) -> Vec<(String, u64)> {
        self.allocator.lock().as_ref().map_or(Vec::new(), |a| {
            a.generate_report()
                .allocations
                .iter()
                .map(|r| (r.name.clone(), r.size))
                .collect()
        })
    }

    /// Validation errors reported so far (0 when validation is off).
    pub fn validation_errors(&self) -> u32 {
        self.stats.errors.load(Ordering::SeqCst)
    }

    /// Validation warnings reported so far (0 when validation is off).
    pub fn validation_warnings(&self) -> u32 {
        self.stats.warnings.load(Ordering::SeqCst)
    }

    /// A handle on this context's validation counts that outlives it, so a
    /// caller can read the final counts (destruction included) after the
    /// context is dropped.
    pub fn validation_counter(&self) -> ValidationCounter {
        ValidationCounter(self.stats.clone())
    }

    /// How many recorded frames may be unfinished on the GPU at once: what
    /// a pass writes from the host for a frame (its constants, its
    /// descriptor sets) has this many copies, used in turn, so recording
    /// frame N + k rewrites frame N's only for k = frames_in_flight. The
    /// caller waits for frame N before recording frame N + frames_in_flight
    /// (as an engine waits on the fence of the frame slot it reuses).
    /// Images shared by the frames (histories, signals) are ordered by the
    /// queue: frames run in the order recorded.
    pub fn frames_in_flight(&self) -> u32 {
        self.frames_in_flight
    }

    /// Whether the Khronos validation layer is active on this context.
    pub fn validation_enabled(&self) -> bool {
        self.validation_enabled
    }

    /// Whether the layer's synchronization validation is on as well (an
    /// owned context with validation, where the layer offers
    /// VK_EXT_validation_features).
    pub fn synchronization_validation_enabled(&self) -> bool {
        self.validation_enabled && self.stats.synchronization
    }

    /// Records commands into a fresh command buffer, submits and waits.
    pub fn submit_and_wait<R>(
        &self,
        record: impl FnOnce(vk::CommandBuffer) -> GpuResult<R>,
    ) -> GpuResult<R> {
        let alloc_info = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        let cmd = unsafe { self.device.allocate_command_buffers(&alloc_info) }
            .vk("vkAllocateCommandBuffers")?[0];
        let fence = unsafe {
            self.device
                .create_fence(&vk::FenceCreateInfo::default(), None)
        }
        .vk("vkCreateFence");
        let fence = match fence {
            Ok(f) => f,
            Err(e) => {
                unsafe { self.device.free_command_buffers(self.command_pool, &[cmd]) };
                return Err(e);
            }
        };
        let result = (|| {
            let begin = vk::CommandBufferBeginInfo::default()
                .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            unsafe { self.device.begin_command_buffer(cmd, &begin) }.vk("vkBeginCommandBuffer")?;
            let r = record(cmd)?;
            unsafe { self.device.end_command_buffer(cmd) }.vk("vkEndCommandBuffer")?;
            let cmds = [cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            unsafe { self.device.queue_submit(self.queue, &submit, fence) }.vk("vkQueueSubmit")?;
            unsafe { self.device.wait_for_fences(&[fence], true, u64::MAX) }
                .vk("vkWaitForFences")?;
            // What was recorded into it has completed.
            self.recordings().remove(&cmd);
            Ok(r)
        })();
        unsafe {
            self.device.destroy_fence(fence, None);
            self.device.free_command_buffers(self.command_pool, &[cmd]);
        }
        result
    }

    /// Notes that work was recorded into a caller's command buffer: until
    /// the caller confirms it completed ([`Self::work_completed`]), resources
    /// it may use are released only after waiting for the device.
    pub(crate) fn note_recorded(&self, cmd: vk::CommandBuffer) {
        self.recordings().insert(cmd);
    }

    fn recordings(
        &self,
    ) -> std::sync::MutexGuard<'_, std::collections::HashSet<vk::CommandBuffer>> {
        self.unconfirmed_recordings
            .lock()
            .unwrap_or_else(|p| p.into_inner())
    }

    /// Whether work recorded into a caller's command buffer may still be
    /// running (not yet confirmed complete).
    pub(crate) fn unconfirmed_work(&self) -> bool {
        !self.recordings().is_empty()
    }

    /// Tells vk-denoise that what it recorded into `cmd` has completed (the
    /// caller waited on that submission's fence), where other command
    /// buffers may still run: one frame of several in flight
    /// ([`Self::frames_in_flight`]).
    pub fn work_completed_in(&self, cmd: vk::CommandBuffer) {
        self.recordings().remove(&cmd);
    }

    /// Tells vk-denoise that everything it recorded into the caller's
    /// command buffers so far has completed (the caller waited on its fence
    /// or timeline semaphore). Renderers and denoisers then retire their
    /// resources (on a resize, a settings change, a drop) at once, without
    /// waiting for the device; [`RealtimeRenderer::frame_completed`](crate::render::RealtimeRenderer::frame_completed)
    /// calls it. A caller that never does gets a device-wide wait at each
    /// such release instead: correct, only slower.
    pub fn work_completed(&self) {
        self.recordings().clear();
    }

    /// Makes it safe to release resources the GPU may still use: nothing to
    /// do when all recorded work was confirmed complete (vk-denoise's own
    /// submissions are waited for by their fences), else a device-wide
    /// wait. Every renderer's, pass's and denoiser's release goes through it.
    pub(crate) fn retire(&self) {
        let unconfirmed = {
            let mut r = self.recordings();
            let any = !r.is_empty();
            r.clear();
            any
        };
        if unconfirmed {
            self.wait_idle();
        }
    }

    /// How many device-wide waits ([`Self::wait_idle`]) this context made:
    /// the test suite checks that normal operation makes none.
    #[doc(hidden)]
    pub fn device_waits(&self) -> u64 {
        self.device_waits.load(Ordering::Relaxed)
    }

    /// Waits until the device is idle (errors are logged: nothing to recover).
    pub fn wait_idle(&self) {
        self.device_waits.fetch_add(1, Ordering::Relaxed);
        // Errors here mean device loss; nothing useful remains to do with them.
        let _ = unsafe { self.device.device_wait_idle() };
    }
}

impl Drop for GpuContext {
    fn drop(&mut self) {
        unsafe {
            let _ = self.device.device_wait_idle();
            let shared = std::mem::take(&mut self.shared_objects().objects);
            for (object, destroy) in shared.into_values() {
                destroy(&*object, self);
            }
            self.device.destroy_command_pool(self.command_pool, None);
            self.device
                .destroy_pipeline_cache(self.pipeline_cache, None);
            // Resources still alive after this find the allocator gone and
            // leave their memory to it (freed with it here).
            drop(self.allocator.lock().take());
            if self.owns_device {
                self.device.destroy_device(None);
                if let Some((loader, m)) = self.debug.take() {
                    loader.destroy_debug_utils_messenger(m, None);
                }
                self.instance.destroy_instance(None);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn caps(ray_query: bool, pipeline: bool) -> DeviceCaps {
        DeviceCaps {
            device_name: "test GPU".into(),
            driver_name: String::new(),
            ray_query,
            ray_tracing_pipeline: pipeline,
            scratch_alignment: 128,
            shader_group_handle_size: 32,
            shader_group_handle_alignment: 32,
            shader_group_base_alignment: 64,
            max_ray_recursion_depth: 1,
            timestamp_period_ns: 1.0,
            timestamp_valid_bits: 64,
            max_sampled_images: 1024,
            storage_image_without_format: true,
        }
    }

    #[test]
    fn auto_prefers_ray_queries_and_falls_back_to_the_pipeline() {
        assert_eq!(
            caps(true, true).resolve_backend(None).unwrap(),
            Backend::Query
        );
        // An H100: ray-tracing pipelines, no ray queries.
        assert_eq!(
            caps(false, true).resolve_backend(None).unwrap(),
            Backend::Pipeline
        );
        let e = caps(false, true)
            .resolve_backend(Some(Backend::Query))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("VK_KHR_ray_query is missing") && e.contains("test GPU"),
            "{e}"
        );
        let e = caps(true, false)
            .resolve_backend(Some(Backend::Pipeline))
            .unwrap_err()
            .to_string();
        assert!(e.contains("VK_KHR_ray_tracing_pipeline is missing"), "{e}");
        let e = caps(false, false)
            .resolve_backend(None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("neither VK_KHR_ray_query nor VK_KHR_ray_tracing_pipeline"),
            "{e}"
        );
    }
}
