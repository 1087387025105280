//! Embedding: a host engine's Vulkan objects are wrapped, used, and left alive.
mod common;

use std::sync::Arc;
use vk_denoise::gpu::{GpuContext, HostHandles};
use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::cornell::cornell_box;

#[test]
fn a_wrapped_host_device_renders_and_survives_the_wrapper() {
    // The "host engine" here is a context of our own; the wrapper gets its handles.
    let (_lock, host) = common::gpu();
    let scene = cornell_box();
    let settings = RenderSettings::new(24, 24, 4, scene.camera(None).unwrap());
    let wrapped = Arc::new(
        GpuContext::from_host(HostHandles {
            entry: host.entry.clone(),
            instance: host.instance.clone(),
            physical_device: host.physical_device,
            device: host.device.clone(),
            queue: host.queue,
            queue_family_index: host.queue_family_index,
            ray_query_enabled: host.caps.ray_query,
            ray_tracing_pipeline_enabled: host.caps.ray_tracing_pipeline,
        })
        .expect("wrap host handles"),
    );
    assert_eq!(wrapped.caps.device_name, host.caps.device_name);
    let a = render_reference(&wrapped, &scene, &settings, None, &mut |_, _| {})
        .expect("render on the wrapped device");
    drop(wrapped);
    // The host's device must still work after the wrapper is gone.
    let b = render_reference(&host, &scene, &settings, None, &mut |_, _| {})
        .expect("render on the host device");
    assert!(
        a.pixels == b.pixels,
        "same device, same settings, same image"
    );
    common::assert_no_validation_errors(&host);
}
