//! A host engine that embeds vk-denoise on a Vulkan device of its own.
//!
//! The host creates the instance, device, queue, command pool, fence and its
//! own target image with plain ash, enabling only what the README's
//! "Embedding" section lists. It runs two frames in flight, as engines do:
//! each frame slot has its command buffer and fence, and a slot is reused
//! once its fence signalled (`frame_completed` tells vk-denoise so). Every
//! frame it records into the slot's command buffer: a clear of its target
//! (its own pass), vk-denoise's real-time frame (which copies the final
//! picture into the target, taking it over in the clear's state and handing
//! it back ready for a transfer read), and a copy of the target into its
//! readback buffer; it submits with the slot's fence. The last frame is
//! written as PNG.
//!
//! ```sh
//! cargo run --release --example embed_host_device -- [SCENE.gltf] [--size WxH] [--frames N] [--out FILE.png]
//! ```
//! Without a scene it renders the built-in Cornell box. With
//! `VK_DENOISE_VALIDATION=1` the host enables the Khronos validation layer
//! (synchronization validation included) and exits with an error on any
//! validation error or warning.
use anyhow::{bail, Context, Result};
use ash::vk;
use std::ffi::{c_void, CStr, CString};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;
use vk_denoise::denoise::{DenoiserSettings, RelaxSettings};
use vk_denoise::gpu::graph::ImageState;
use vk_denoise::gpu::requirements::DeviceFeatures;
use vk_denoise::gpu::{GpuContext, HostHandles, Image};
use vk_denoise::render::{GpuScene, HostTarget, RealtimeRenderer, RealtimeSettings};

/// Frames the host lets run on the GPU while it records the next.
const FRAMES_IN_FLIGHT: usize = 2;

/// Validation messages of error or warning severity.
static VALIDATION_MESSAGES: AtomicU32 = AtomicU32::new(0);

unsafe extern "system" fn on_validation_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    _user: *mut c_void,
) -> vk::Bool32 {
    let error = severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR);
    if error || severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        VALIDATION_MESSAGES.fetch_add(1, Ordering::SeqCst);
        let message = if data.is_null() || (*data).p_message.is_null() {
            "<no message>".into()
        } else {
            CStr::from_ptr((*data).p_message).to_string_lossy()
        };
        let kind = if error { "error" } else { "warning" };
        eprintln!("[host validation {kind}] {message}");
    }
    vk::FALSE
}

struct Args {
    scene: Option<String>,
    size: (u32, u32),
    frames: u32,
    out: String,
}

fn parse_args() -> Result<Args> {
    let mut args = Args {
        scene: None,
        size: (128, 128),
        frames: 16,
        out: "embedded.png".into(),
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = || it.next().with_context(|| format!("{a} needs a value"));
        match a.as_str() {
            "--size" => {
                let v = value()?;
                let (w, h) = v.split_once('x').context("--size is WxH")?;
                args.size = (w.parse()?, h.parse()?);
            }
            "--frames" => args.frames = value()?.parse()?,
            "--out" => args.out = value()?,
            s if !s.starts_with('-') => args.scene = Some(s.into()),
            s => bail!("unknown option {s}"),
        }
    }
    Ok(args)
}

/// The host's own Vulkan objects.
struct Host {
    entry: ash::Entry,
    instance: ash::Instance,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    physical: vk::PhysicalDevice,
    device: ash::Device,
    family: u32,
    queue: vk::Queue,
    extensions: Vec<&'static CStr>,
    features: DeviceFeatures,
}

fn create_host() -> Result<Host> {
    let entry = unsafe { ash::Entry::load() }.context("no Vulkan loader")?;
    let layer = c"VK_LAYER_KHRONOS_validation";
    let validate = std::env::var("VK_DENOISE_VALIDATION").is_ok_and(|v| v == "1");
    let has_layer = unsafe { entry.enumerate_instance_layer_properties() }?
        .iter()
        .any(|l| l.layer_name_as_c_str() == Ok(layer));
    if validate && !has_layer {
        bail!("VK_DENOISE_VALIDATION=1 but the Khronos validation layer is not installed");
    }
    let app = vk::ApplicationInfo::default()
        .application_name(c"embed_host_device")
        .api_version(vk::API_VERSION_1_2);
    let layers = [layer.as_ptr()];
    let instance_exts = [ash::ext::debug_utils::NAME.as_ptr()];
    let sync = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut validation_features =
        vk::ValidationFeaturesEXT::default().enabled_validation_features(&sync);
    let mut info = vk::InstanceCreateInfo::default().application_info(&app);
    if validate {
        info = info
            .enabled_layer_names(&layers)
            .enabled_extension_names(&instance_exts)
            .push_next(&mut validation_features);
    }
    let instance = unsafe { entry.create_instance(&info, None) }?;
    let debug = if validate {
        let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
        let messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                    | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::GENERAL,
            )
            .pfn_user_callback(Some(on_validation_message));
        let messenger = unsafe { loader.create_debug_utils_messenger(&messenger_info, None) }?;
        Some((loader, messenger))
    } else {
        None
    };

    // The first device with ray queries (else the ray-tracing pipeline) and a
    // graphics + compute queue.
    let mut chosen = None;
    for physical in unsafe { instance.enumerate_physical_devices() }? {
        let exts = unsafe { instance.enumerate_device_extension_properties(physical) }?;
        let has = |n: &CStr| exts.iter().any(|e| e.extension_name_as_c_str() == Ok(n));
        let tracing = if has(ash::khr::ray_query::NAME) {
            ash::khr::ray_query::NAME
        } else if has(ash::khr::ray_tracing_pipeline::NAME) {
            ash::khr::ray_tracing_pipeline::NAME
        } else {
            continue;
        };
        let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
        let Some(family) = families.iter().position(|f| {
            f.queue_flags
                .contains(vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE)
        }) else {
            continue;
        };
        chosen = Some((physical, family as u32, tracing));
        break;
    }
    let (physical, family, tracing) = chosen.context("no device with ray tracing")?;

    // Exactly the README's list: two extensions and one tracing extension,
    // Vulkan 1.2's buffer device address, descriptor indexing (runtime
    // arrays, non-uniform sampled-image indexing, partially bound), scalar
    // block layout, acceleration structures, the tracing feature, and
    // extended storage-image formats.
    let extensions = vec![
        ash::khr::acceleration_structure::NAME,
        ash::khr::deferred_host_operations::NAME,
        tracing,
    ];
    let ray_query = tracing == ash::khr::ray_query::NAME;
    let ext_ptrs: Vec<_> = extensions.iter().map(|e| e.as_ptr()).collect();
    let mut f12 = vk::PhysicalDeviceVulkan12Features::default()
        .buffer_device_address(true)
        .descriptor_indexing(true)
        .runtime_descriptor_array(true)
        .shader_sampled_image_array_non_uniform_indexing(true)
        .descriptor_binding_partially_bound(true)
        .scalar_block_layout(true);
    let mut fas =
        vk::PhysicalDeviceAccelerationStructureFeaturesKHR::default().acceleration_structure(true);
    let mut frq = vk::PhysicalDeviceRayQueryFeaturesKHR::default().ray_query(true);
    let mut frt =
        vk::PhysicalDeviceRayTracingPipelineFeaturesKHR::default().ray_tracing_pipeline(true);
    let core = vk::PhysicalDeviceFeatures::default().shader_storage_image_extended_formats(true);
    let priorities = [1.0f32];
    let queues = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(family)
        .queue_priorities(&priorities)];
    let mut info = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queues)
        .enabled_extension_names(&ext_ptrs)
        .enabled_features(&core)
        .push_next(&mut f12)
        .push_next(&mut fas);
    info = if ray_query {
        info.push_next(&mut frq)
    } else {
        info.push_next(&mut frt)
    };
    let device = unsafe { instance.create_device(physical, &info, None) }?;
    let queue = unsafe { device.get_device_queue(family, 0) };
    let features = DeviceFeatures {
        ray_query,
        ray_tracing_pipeline: !ray_query,
        ..DeviceFeatures::REQUIRED
    };
    Ok(Host {
        entry,
        instance,
        debug,
        physical,
        device,
        family,
        queue,
        extensions,
        features,
    })
}

/// Memory of `kind` for `requirements` (the host's own allocator, such as it is).
fn allocate(
    host: &Host,
    requirements: vk::MemoryRequirements,
    kind: vk::MemoryPropertyFlags,
) -> Result<vk::DeviceMemory> {
    let props = unsafe {
        host.instance
            .get_physical_device_memory_properties(host.physical)
    };
    let index = (0..props.memory_type_count)
        .find(|&i| {
            requirements.memory_type_bits & (1 << i) != 0
                && props.memory_types[i as usize].property_flags.contains(kind)
        })
        .context("no suitable memory type")?;
    let info = vk::MemoryAllocateInfo::default()
        .allocation_size(requirements.size)
        .memory_type_index(index);
    Ok(unsafe { host.device.allocate_memory(&info, None) }?)
}

fn main() -> Result<()> {
    let args = parse_args()?;
    let (w, h) = args.size;
    let host = create_host()?;
    let d = &host.device;

    // The host's target image, command pool, command buffer, fence and readback buffer.
    let target_info = vk::ImageCreateInfo::default()
        .image_type(vk::ImageType::TYPE_2D)
        .format(vk::Format::R8G8B8A8_UNORM)
        .extent(vk::Extent3D {
            width: w,
            height: h,
            depth: 1,
        })
        .mip_levels(1)
        .array_layers(1)
        .samples(vk::SampleCountFlags::TYPE_1)
        .usage(vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::TRANSFER_SRC);
    let target = unsafe { d.create_image(&target_info, None) }?;
    let target_memory = allocate(
        &host,
        unsafe { d.get_image_memory_requirements(target) },
        vk::MemoryPropertyFlags::DEVICE_LOCAL,
    )?;
    unsafe { d.bind_image_memory(target, target_memory, 0) }?;
    let bytes = w as u64 * h as u64 * 4;
    let readback_info = vk::BufferCreateInfo::default()
        .size(bytes)
        .usage(vk::BufferUsageFlags::TRANSFER_DST);
    let readback = unsafe { d.create_buffer(&readback_info, None) }?;
    let readback_memory = allocate(
        &host,
        unsafe { d.get_buffer_memory_requirements(readback) },
        vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT,
    )?;
    unsafe { d.bind_buffer_memory(readback, readback_memory, 0) }?;
    let pool = unsafe {
        d.create_command_pool(
            &vk::CommandPoolCreateInfo::default()
                .queue_family_index(host.family)
                .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
            None,
        )
    }?;
    let cmds = unsafe {
        d.allocate_command_buffers(
            &vk::CommandBufferAllocateInfo::default()
                .command_pool(pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(FRAMES_IN_FLIGHT as u32),
        )
    }?;
    let mut fences = Vec::new();
    for _ in 0..FRAMES_IN_FLIGHT {
        fences.push(unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None) }?);
    }

    // vk-denoise on the host's device.
    let ctx = Arc::new(GpuContext::from_host(HostHandles {
        entry: host.entry.clone(),
        instance: host.instance.clone(),
        physical_device: host.physical,
        device: host.device.clone(),
        queue: host.queue,
        queue_family_index: host.family,
        instance_api_version: vk::API_VERSION_1_2,
        enabled_extensions: host.extensions.iter().map(|e| CString::from(*e)).collect(),
        enabled_features: host.features,
        frames_in_flight: FRAMES_IN_FLIGHT as u32,
    })?);
    let scene = match &args.scene {
        Some(path) => vk_denoise::scene::load_gltf(std::path::Path::new(path))?,
        None => vk_denoise::scene::cornell::cornell_box(),
    };
    let camera = scene.camera(None)?;
    let settings = RealtimeSettings::new(w, h)
        .with_denoiser(Some(DenoiserSettings::Relax(RelaxSettings::default())));
    let mut renderer = RealtimeRenderer::new(
        ctx.clone(),
        GpuScene::new(ctx.clone(), &scene)?,
        None,
        settings,
    )?;
    let target_image = Image::external(
        &ctx,
        target,
        vk::ImageView::null(),
        vk::Format::R8G8B8A8_UNORM,
        vk::Extent2D {
            width: w,
            height: h,
        },
    );
    let range = vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::COLOR,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: 1,
    };

    let mut timings = None;
    for frame in 0..args.frames {
        let slot = frame as usize % FRAMES_IN_FLIGHT;
        let (cmd, fence) = (cmds[slot], fences[slot]);
        if frame as usize >= FRAMES_IN_FLIGHT {
            // The slot's last frame: waited for, then confirmed.
            unsafe {
                d.wait_for_fences(&[fence], true, u64::MAX)?;
                d.reset_fences(&[fence])?;
            }
            timings = Some(renderer.frame_completed()?);
        }
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())?;
            d.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )?;
            // The host's own pass: clear the target to magenta (last
            // frame's transfer read of it first).
            let to_clear = vk::ImageMemoryBarrier::default()
                .image(target)
                .old_layout(vk::ImageLayout::UNDEFINED)
                .new_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
                .src_access_mask(vk::AccessFlags::empty())
                .dst_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .subresource_range(range);
            d.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::TRANSFER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &[to_clear],
            );
            let magenta = vk::ClearColorValue {
                float32: [1.0, 0.0, 1.0, 1.0],
            };
            d.cmd_clear_color_image(
                cmd,
                target,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &magenta,
                &[range],
            );
        }
        // vk-denoise's frame, into the same command buffer.
        renderer.record(
            cmd,
            &camera,
            Some(&HostTarget {
                image: &target_image,
                before: ImageState {
                    layout: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    access: vk::AccessFlags::TRANSFER_WRITE,
                    stage: vk::PipelineStageFlags::TRANSFER,
                },
                after: ImageState {
                    layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    access: vk::AccessFlags::TRANSFER_READ,
                    stage: vk::PipelineStageFlags::TRANSFER,
                },
            }),
        )?;
        unsafe {
            // The host's pass after it: read the target back.
            let region = vk::BufferImageCopy::default()
                .image_subresource(vk::ImageSubresourceLayers {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    mip_level: 0,
                    base_array_layer: 0,
                    layer_count: 1,
                })
                .image_extent(vk::Extent3D {
                    width: w,
                    height: h,
                    depth: 1,
                });
            d.cmd_copy_image_to_buffer(
                cmd,
                target,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                readback,
                &[region],
            );
            let to_host = vk::MemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                .dst_access_mask(vk::AccessFlags::HOST_READ);
            d.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::HOST,
                vk::DependencyFlags::empty(),
                &[to_host],
                &[],
                &[],
            );
            d.end_command_buffer(cmd)?;
            let cmds = [cmd];
            d.queue_submit(
                host.queue,
                &[vk::SubmitInfo::default().command_buffers(&cmds)],
                fence,
            )?;
        }
    }
    // The frames still in flight, oldest first.
    let in_flight = (args.frames as usize).min(FRAMES_IN_FLIGHT);
    for k in 0..in_flight {
        let slot = (args.frames as usize - in_flight + k) % FRAMES_IN_FLIGHT;
        unsafe { d.wait_for_fences(&[fences[slot]], true, u64::MAX) }?;
        timings = Some(renderer.frame_completed()?);
    }
    if let Some(t) = timings {
        let gpu_ms: f64 = t.passes.iter().map(|p| p.1).sum();
        println!(
            "frame {}: {} rays, {gpu_ms:.1} ms of vk-denoise GPU time",
            args.frames, t.rays
        );
    }

    // The last frame, as the host read it back.
    let rgba = unsafe {
        let ptr = d.map_memory(readback_memory, 0, bytes, vk::MemoryMapFlags::empty())?;
        let v = std::slice::from_raw_parts(ptr as *const u8, bytes as usize).to_vec();
        d.unmap_memory(readback_memory);
        v
    };
    let rgb: Vec<u8> = rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    vk_denoise::image_io::write_png_srgb8(std::path::Path::new(&args.out), w, h, &rgb)?;
    println!("wrote {} ({w}x{h}, {} frames)", args.out, args.frames);

    // vk-denoise first (it destroys only its own objects), then the host's.
    drop(target_image);
    drop(renderer);
    drop(ctx);
    unsafe {
        d.device_wait_idle()?;
        for f in fences {
            d.destroy_fence(f, None);
        }
        d.destroy_command_pool(pool, None);
        d.destroy_buffer(readback, None);
        d.free_memory(readback_memory, None);
        d.destroy_image(target, None);
        d.free_memory(target_memory, None);
        d.destroy_device(None);
        if let Some((loader, messenger)) = &host.debug {
            loader.destroy_debug_utils_messenger(*messenger, None);
        }
        host.instance.destroy_instance(None);
    }
    let messages = VALIDATION_MESSAGES.load(Ordering::SeqCst);
    if messages > 0 {
        bail!("{messages} validation error(s) or warning(s) (see above)");
    }
    Ok(())
}
