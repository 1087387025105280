//! Embedding: a host engine's Vulkan objects are wrapped, used, and left
//! alive; a host that enabled too little is told exactly what is missing;
//! `examples/embed_host_device.rs` (a host with its own instance, device,
//! command buffer and fence) renders what `vk-denoise render` renders.
mod common;

use ash::vk;
use std::ffi::{CStr, CString};
use std::path::PathBuf;
use std::process::Command;
use std::sync::Arc;
use vk_denoise::gpu::requirements::{DeviceFeatures, REQUIRED_EXTENSIONS, TRACING_EXTENSIONS};
use vk_denoise::gpu::{GpuContext, GpuError, HostHandles};
use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::cornell::cornell_box;

/// The handles of the test's own context, described as a host would: what
/// that context enabled (the requirements list and its back ends).
fn handles_of(host: &GpuContext) -> HostHandles {
    let mut extensions: Vec<&CStr> = REQUIRED_EXTENSIONS.to_vec();
    if host.caps.ray_query {
        extensions.push(TRACING_EXTENSIONS[0]);
    }
    if host.caps.ray_tracing_pipeline {
        extensions.push(TRACING_EXTENSIONS[1]);
    }
    HostHandles {
        entry: host.entry.clone(),
        instance: host.instance.clone(),
        physical_device: host.physical_device,
        device: host.device.clone(),
        queue: host.queue,
        queue_family_index: host.queue_family_index,
        instance_api_version: vk::API_VERSION_1_2,
        enabled_extensions: extensions.iter().map(|e| CString::from(*e)).collect(),
        enabled_features: DeviceFeatures {
            ray_query: host.caps.ray_query,
            ray_tracing_pipeline: host.caps.ray_tracing_pipeline,
            ..DeviceFeatures::REQUIRED
        },
        frames_in_flight: host.frames_in_flight(),
    }
}

#[test]
fn a_wrapped_host_device_renders_and_survives_the_wrapper() {
    // The "host engine" here is a context of our own; the wrapper gets its handles.
    let (_lock, host) = common::gpu();
    let scene = cornell_box();
    let settings = RenderSettings::new(24, 24, 4, scene.camera(None).unwrap());
    let wrapped = Arc::new(GpuContext::from_host(handles_of(&host)).expect("wrap host handles"));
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

#[test]
fn a_host_that_enabled_too_little_gets_every_missing_requirement_named() {
    let (_lock, host) = common::gpu();
    let lacks = |h: HostHandles| match GpuContext::from_host(h) {
        Err(GpuError::HostDeviceLacks { missing, .. }) => missing,
        Err(e) => panic!("another error: {e}"),
        Ok(_) => panic!("accepted a host that lacks a requirement"),
    };
    // An extension.
    let mut h = handles_of(&host);
    h.enabled_extensions
        .retain(|e| e.as_c_str() != ash::khr::deferred_host_operations::NAME);
    assert_eq!(
        lacks(h),
        vec!["VK_KHR_deferred_host_operations (extension)"]
    );
    // Features, each named, and the error message lists them all.
    let mut h = handles_of(&host);
    h.enabled_features.buffer_device_address = false;
    h.enabled_features.shader_storage_image_extended_formats = false;
    let missing = lacks(h);
    assert_eq!(
        missing,
        vec![
            "shaderStorageImageExtendedFormats (feature)",
            "bufferDeviceAddress (feature)"
        ]
    );
    let mut h = handles_of(&host);
    h.enabled_features.buffer_device_address = false;
    let message = GpuContext::from_host(h)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        message.contains("bufferDeviceAddress") && message.contains("Embedding"),
        "{message}"
    );
    // No tracing back end: the extension without its feature.
    let mut h = handles_of(&host);
    h.enabled_features.ray_query = false;
    h.enabled_features.ray_tracing_pipeline = false;
    let missing = lacks(h);
    assert!(
        missing.len() == 1 && missing[0].contains("rayQuery"),
        "{missing:?}"
    );
    // Properties: the instance's API version, and the queue's family.
    let mut h = handles_of(&host);
    h.instance_api_version = vk::API_VERSION_1_1;
    assert_eq!(lacks(h), vec!["API version 1.2 (property; it is 1.1)"]);
    let mut h = handles_of(&host);
    h.queue_family_index = 1000;
    let missing = lacks(h);
    assert!(
        missing.len() == 1 && missing[0].contains("compute queue"),
        "{missing:?}"
    );
    // The host's device is untouched and still works.
    let scene = cornell_box();
    let settings = RenderSettings::new(8, 8, 1, scene.camera(None).unwrap());
    render_reference(&host, &scene, &settings, None, &mut |_, _| {}).expect("host still renders");
    common::assert_no_validation_errors(&host);
}

/// The example's binary, which a whole `cargo test` builds beside the test
/// binaries; None (the test skips, with a message) where it was not built,
/// which in CI is a failure.
fn example_binary(name: &str) -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let path = exe.parent()?.parent()?.join("examples").join(name);
    if path.exists() {
        return Some(path);
    }
    assert!(
        !common::ci(),
        "examples/{name} was not built (cargo test builds the examples)"
    );
    println!("skipped: examples/{name} is not built (run the whole `cargo test`)");
    None
}

/// Runs an example with `args` (and `env`), prints its output and returns
/// it (stdout then stderr), failing the test if it failed.
fn run_example(
    example: &std::path::Path,
    args: &[&std::ffi::OsStr],
    env: &[(&str, &str)],
) -> String {
    let out = Command::new(example)
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("run the example");
    let log =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    println!("{log}");
    assert!(out.status.success(), "{} failed:\n{log}", example.display());
    log
}

/// `vk-denoise render` of the built-in Cornell box, relax-denoised, `frames`
/// real-time frames at `size`, to `out`; the LDR-FLIP of `png` against it.
fn flip_against_render(
    png: &std::path::Path,
    out: &std::path::Path,
    size: &str,
    frames: &str,
) -> f64 {
    let r = Command::new(env!("CARGO_BIN_EXE_vk-denoise"))
        .args([
            "render",
            "--size",
            size,
            "--frames",
            frames,
            "--denoiser",
            "relax",
            "--out",
        ])
        .arg(out)
        .output()
        .expect("run vk-denoise render");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    vk_denoise::metrics::ldr_flip(&common::load_png(png), &common::load_png(out))
}

#[test]
fn the_example_host_device_renders_what_render_renders() {
    let Some(example) = example_binary("embed_host_device") else {
        return;
    };
    let dir = common::temp_dir("embedding_example");
    let (embedded, rendered) = (dir.join("embedded.png"), dir.join("render.png"));
    let (size, frames) = ("96x96", "8");
    // The host enables the validation layer (synchronization validation on)
    // itself and fails on any error or warning it reports; the layer is
    // there when the tests' own contexts have it.
    let has_layer = common::gpu().1.validation_enabled();
    assert!(has_layer || !common::ci(), "no validation layer in CI");
    let log = run_example(
        &example,
        &[
            "--size".as_ref(),
            size.as_ref(),
            "--frames".as_ref(),
            frames.as_ref(),
            "--out".as_ref(),
            embedded.as_os_str(),
        ],
        &[("VK_DENOISE_VALIDATION", if has_layer { "1" } else { "0" })],
    );
    assert!(!log.contains("[host validation"), "{log}");
    let flip = flip_against_render(&embedded, &rendered, size, frames);
    let (a, b) = (common::load_png(&embedded), common::load_png(&rendered));
    let differing = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(x, y)| x != y)
        .count();
    println!(
        "example vs render: LDR-FLIP {flip:.5}, {differing} of {} pixels differ",
        a.pixels.len()
    );
    assert!(flip <= 0.01, "LDR-FLIP {flip}");
    // The host cleared its target to magenta first: none of it may be left.
    assert!(
        !a.pixels
            .iter()
            .any(|p| p[0] > 0.99 && p[1] < 0.01 && p[2] > 0.99),
        "the host's clear shows through"
    );
}

#[test]
fn the_headless_example_writes_the_frame_render_writes() {
    let Some(example) = example_binary("headless_render") else {
        return;
    };
    let dir = common::temp_dir("headless_example");
    let (headless, rendered) = (dir.join("headless.png"), dir.join("render.png"));
    // The built-in Cornell box (no scene argument), as `render` without one.
    run_example(
        &example,
        &[headless.as_os_str()],
        &[("VK_DENOISE_VALIDATION", "1")],
    );
    let flip = flip_against_render(&headless, &rendered, "256x256", "16");
    println!("headless example vs render: LDR-FLIP {flip:.5}");
    assert!(flip <= 0.01, "LDR-FLIP {flip}");
}

#[test]
fn renderers_created_and_resized_on_a_host_device_leave_its_memory_flat() {
    // Each cycle creates every pipeline (about a second on lavapipe); a leak
    // shows in the first cycles, since the check is exact (below).
    const CYCLES: u32 = 12;
    use vk_denoise::render::{GpuScene, RealtimeRenderer, RealtimeSettings};
    let (_lock, host) = common::gpu();
    let ctx = Arc::new(GpuContext::from_host(handles_of(&host)).expect("wrap"));
    let scene = cornell_box();
    let camera = scene.camera(None).unwrap();
    let settings = RealtimeSettings::new(16, 16).with_denoiser(Some(
        vk_denoise::denoise::DenoiserSettings::Relax(Default::default()),
    ));
    let cycle = || {
        let gpu_scene = GpuScene::new(ctx.clone(), &scene).expect("scene");
        let mut r = RealtimeRenderer::new(ctx.clone(), gpu_scene, None, settings.clone())
            .expect("renderer");
        r.render_frame(&camera).expect("frame");
    };
    // One cycle first: the allocator keeps its blocks, so the baseline is
    // taken with one renderer's worth of them already made.
    cycle();
    let before = ctx.allocated_bytes();
    let names_before = ctx.live_allocations();
    for _ in 0..CYCLES {
        cycle();
    }
    let after_cycles = ctx.allocated_bytes();
    let mut grown: Vec<(String, u64)> = ctx.live_allocations();
    for n in &names_before {
        if let Some(i) = grown.iter().position(|g| g == n) {
            grown.remove(i);
        }
    }
    grown.truncate(12);
    let gpu_scene = GpuScene::new(ctx.clone(), &scene).expect("scene");
    let mut r = RealtimeRenderer::new(ctx.clone(), gpu_scene, None, settings.clone()).unwrap();
    r.render_frame(&camera).unwrap();
    let with_renderer = ctx.allocated_bytes();
    for i in 0..CYCLES {
        r.resize(16 + i % 7, 16 + i % 5).expect("resize");
        r.render_frame(&camera).expect("frame after a resize");
    }
    r.resize(16, 16).unwrap();
    r.render_frame(&camera).unwrap();
    let after_resizes = ctx.allocated_bytes();
    drop(r);
    println!(
        "allocated: {before} B before, {after_cycles} B after {CYCLES} create/render/destroy cycles; \
         {with_renderer} B with a renderer, {after_resizes} B after {CYCLES} resizes"
    );
    // Exact: the allocator's live allocations are what the objects alive
    // hold, so one image or buffer left behind per cycle shows (the
    // allocator's own blocks are not counted).
    assert!(
        after_cycles == before && grown.is_empty(),
        "{before} -> {after_cycles} bytes after {CYCLES} cycles; allocations left: {grown:?}"
    );
    assert_eq!(
        after_resizes, with_renderer,
        "{with_renderer} -> {after_resizes} bytes after {CYCLES} resizes back to 16x16"
    );
    drop(ctx);
    // The host's device is still usable.
    let settings = RenderSettings::new(8, 8, 1, camera);
    render_reference(&host, &scene, &settings, None, &mut |_, _| {}).expect("host still renders");
    common::assert_no_validation_errors(&host);
}

#[test]
fn a_hosts_own_signals_denoised_alone_match_the_built_in_path() {
    // The host's G-buffer: here the signals a real-time renderer traced,
    // copied into images the host owns and handed to a standalone denoiser
    // in SHADER_READ_ONLY_OPTIMAL, with the frame's camera and jitter. The
    // denoiser only reads them, so their contents must be what the host put
    // there; its outputs must equal the built-in path's on the same signals.
    use std::collections::HashMap;
    use vk_denoise::denoise::{resource as r, Denoiser, DenoiserSettings};
    use vk_denoise::gpu::graph::{FrameGraph, ImageState};
    use vk_denoise::gpu::Image;
    use vk_denoise::render::{GpuScene, RealtimeRenderer, RealtimeSettings, Signal};
    let (_lock, ctx) = common::gpu();
    let scene = cornell_box();
    let camera = scene.camera(None).unwrap();
    let size = 48;
    let denoiser = DenoiserSettings::Relax(Default::default());
    let settings = RealtimeSettings::new(size, size).with_denoiser(Some(denoiser));
    let gpu_scene = GpuScene::new(ctx.clone(), &scene).unwrap();
    let mut built_in = RealtimeRenderer::new(ctx.clone(), gpu_scene, None, settings).unwrap();
    let mut alone = Denoiser::new(ctx.clone(), size, size, denoiser, Default::default()).unwrap();
    let inputs = [
        (r::IN_MV, Signal::MotionVectors),
        (r::IN_NORMAL_ROUGHNESS, Signal::NormalRoughness),
        (r::IN_VIEWZ, Signal::ViewZ),
        (r::IN_DIFF_RADIANCE_HITDIST, Signal::DiffRadianceHitDist),
        (r::IN_SPEC_RADIANCE_HITDIST, Signal::SpecRadianceHitDist),
    ];
    let outputs = [
        (r::OUT_DIFF_RADIANCE_HITDIST, Signal::OutDiffRadianceHitDist),
        (r::OUT_SPEC_RADIANCE_HITDIST, Signal::OutSpecRadianceHitDist),
    ];
    let extent = vk::Extent2D {
        width: size,
        height: size,
    };
    let usage = vk::ImageUsageFlags::SAMPLED
        | vk::ImageUsageFlags::STORAGE
        | vk::ImageUsageFlags::TRANSFER_SRC
        | vk::ImageUsageFlags::TRANSFER_DST;
    let host_image = |s: Signal| Image::new(&ctx, s.name(), extent, s.format(), usage, 1).unwrap();
    let host_in: Vec<Image> = inputs.iter().map(|(_, s)| host_image(*s)).collect();
    let host_out: Vec<Image> = outputs.iter().map(|(_, s)| host_image(*s)).collect();
    // The host's own bookkeeping, and the one it hands the denoiser.
    let (mut host_graph, mut graph) = (FrameGraph::default(), FrameGraph::default());
    let read_only = ImageState {
        layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        access: vk::AccessFlags::SHADER_READ,
        stage: vk::PipelineStageFlags::COMPUTE_SHADER,
    };
    let transfer_src = ImageState {
        layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
        access: vk::AccessFlags::TRANSFER_READ,
        stage: vk::PipelineStageFlags::TRANSFER,
    };
    let mut worst_in = 0usize;
    for frame in 0..6 {
        built_in.render_frame(&camera).unwrap();
        let state = built_in.frame_state().unwrap().clone();
        let uploaded: Vec<Vec<u8>> = inputs
            .iter()
            .map(|(_, s)| built_in.read_raw(*s).unwrap())
            .collect();
        for (img, bytes) in host_in.iter().zip(&uploaded) {
            host_graph.write_image(&ctx, img, bytes).unwrap();
        }
        let denoise_frame = state.denoise_frame([0.0; 3], true);
        ctx.submit_and_wait(|cmd| {
            // The host makes its signals shader-readable, then hands them over.
            for img in &host_in {
                host_graph.release_image(&ctx, cmd, img, read_only);
                graph.import_image(img, read_only);
            }
            let mut map: HashMap<u32, &Image> = HashMap::new();
            for ((id, _), img) in inputs.iter().zip(&host_in) {
                map.insert(*id, img);
            }
            for ((id, _), img) in outputs.iter().zip(&host_out) {
                map.insert(*id, img);
            }
            alone.record(cmd, &mut graph, &denoise_frame, &map)?;
            for img in host_in.iter().chain(&host_out) {
                graph.release_image(&ctx, cmd, img, transfer_src);
                host_graph.import_image(img, transfer_src);
            }
            Ok(())
        })
        .unwrap();
        for ((_, s), img) in outputs.iter().zip(&host_out) {
            let host = host_graph
                .read_image(&ctx, img, s.bytes_per_pixel())
                .unwrap();
            let built = built_in.read_raw(*s).unwrap();
            assert!(
                host == built,
                "frame {frame}: {} differs from the built-in path",
                s.name()
            );
        }
        for (img, bytes) in host_in.iter().zip(&uploaded) {
            let (_, s) = inputs[host_in.iter().position(|x| std::ptr::eq(x, img)).unwrap()];
            let now = host_graph
                .read_image(&ctx, img, s.bytes_per_pixel())
                .unwrap();
            let changed = now.iter().zip(bytes).filter(|(a, b)| a != b).count();
            worst_in = worst_in.max(changed);
        }
    }
    println!("6 frames: OUT_DIFF and OUT_SPEC bit for bit the built-in path's; host inputs changed in {worst_in} bytes");
    assert_eq!(
        worst_in, 0,
        "the denoiser changed a host input it only reads"
    );
    for img in host_in.into_iter().chain(host_out) {
        drop(img);
    }
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn the_own_gbuffer_example_denoises_its_signals_toward_the_closed_form() {
    // examples/denoise_own_gbuffer.rs: the host's own compute pass writes
    // the G-buffer of an analytic scene; a diffuse-only relax denoises it.
    // The plane's true sky visibility is 1 - 1/d³, independent of both.
    let Some(example) = example_binary("denoise_own_gbuffer") else {
        return;
    };
    let dir = common::temp_dir("own_gbuffer_example");
    let png = dir.join("own.png");
    let log = run_example(
        &example,
        &["--out".as_ref(), png.as_os_str()],
        &[("VK_DENOISE_VALIDATION", "1")],
    );
    let number = |key: &str| -> f64 {
        let at = log
            .find(key)
            .unwrap_or_else(|| panic!("no '{key}' in:\n{log}"))
            + key.len();
        log[at..]
            .trim_start()
            .split(|c: char| !(c.is_ascii_digit() || c == '.'))
            .next()
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no number after '{key}'"))
    };
    let (noisy, denoised) = (number("noisy"), number("denoised"));
    assert!(
        noisy > 0.15,
        "one AO ray per pixel should be noisy: {noisy}"
    );
    assert!(
        denoised < 0.03 && denoised * 8.0 < noisy,
        "RMSE noisy {noisy}, denoised {denoised}"
    );
}

/// `RealtimeRenderer::apply` is the one way settings change: it does only
/// what a change needs, and a renderer changed by it renders what a renderer
/// created with the new settings renders.
#[test]
fn applied_settings_do_only_what_the_change_needs() {
    use vk_denoise::denoise::{DenoiserSettings, RelaxSettings};
    use vk_denoise::render::{
        GpuScene, RealtimeRenderer, RealtimeSettings, SettingsChange, Signal,
    };
    let (_lock, ctx) = common::gpu();
    let scene = cornell_box();
    let camera = scene.camera(None).unwrap();
    let relax = Some(DenoiserSettings::Relax(RelaxSettings::default()));
    let start = RealtimeSettings::new(24, 24).with_denoiser(relax);
    let make = |s: &RealtimeSettings| {
        let gpu_scene = GpuScene::new(ctx.clone(), &scene).expect("scene");
        RealtimeRenderer::new(ctx.clone(), gpu_scene, None, s.clone()).expect("renderer")
    };
    let mut r = make(&start);
    for _ in 0..3 {
        r.render_frame(&camera).unwrap();
    }
    let none = SettingsChange::default();
    assert_eq!(
        r.apply(&start).unwrap(),
        none,
        "the same settings change nothing"
    );

    // Display-only changes keep the history: frames go on exactly as in a
    // renderer that had the new exposure from the start.
    let mut brighter = start.clone();
    brighter.post.exposure_stops = 1.0;
    assert_eq!(r.apply(&brighter).unwrap(), none);
    let mut fresh = make(&brighter);
    for _ in 0..3 {
        fresh.render_frame(&camera).unwrap();
    }
    r.render_frame(&camera).unwrap();
    fresh.render_frame(&camera).unwrap();
    let (a, b) = (
        common::read_rgb(&mut r, Signal::Taa),
        common::read_rgb(&mut fresh, Signal::Taa),
    );
    assert_eq!(
        a.pixels, b.pixels,
        "an exposure change must not disturb the history"
    );

    // What the signals depend on restarts the history; nothing is recreated.
    let mut fewer_bounces = brighter.clone();
    fewer_bounces.max_bounces = 2;
    let change = r.apply(&fewer_bounces).unwrap();
    assert_eq!(
        change,
        SettingsChange {
            history_reset: true,
            ..none
        }
    );
    // A denoiser setting is taken in place (a_denoiser_setting_is_taken_in_place);
    // another denoiser brings its packing (images anew); a size recreates both.
    let mut tuned = fewer_bounces.clone();
    let defaults = RelaxSettings::default();
    tuned.denoiser = Some(DenoiserSettings::Relax(RelaxSettings {
        atrous_iterations: defaults.atrous_iterations + 1,
        ..defaults
    }));
    let change = r.apply(&tuned).unwrap();
    assert_eq!(
        change,
        SettingsChange {
            denoiser_updated: true,
            ..none
        }
    );
    let reblur = tuned
        .clone()
        .with_denoiser(Some(DenoiserSettings::Reblur(Default::default())));
    let change = r.apply(&reblur).unwrap();
    assert!(change.denoiser_recreated && change.images_recreated && change.history_reset);
    let resized = RealtimeSettings {
        width: 20,
        height: 28,
        ..reblur.clone()
    };
    let change = r.apply(&resized).unwrap();
    assert!(
        change.images_recreated && change.denoiser_recreated,
        "{change:?}"
    );

    // After all that, the frames are a fresh renderer's with those settings.
    let mut fresh = make(&resized);
    for _ in 0..4 {
        r.render_frame(&camera).unwrap();
        fresh.render_frame(&camera).unwrap();
    }
    let (a, b) = (
        common::read_rgb(&mut r, Signal::Taa),
        common::read_rgb(&mut fresh, Signal::Taa),
    );
    assert_eq!((a.width, a.height), (20, 28));
    // Frame numbers (so jitter and random numbers) go on in `r`: the noise
    // differs, the picture must not.
    let mean = |img: &vk_denoise::image_io::RgbImage| {
        img.pixels
            .iter()
            .map(|p| (p[0] + p[1] + p[2]) as f64)
            .sum::<f64>()
            / img.pixels.len() as f64
    };
    let ratio = mean(&a) / mean(&b);
    println!("applied vs fresh renderer after 4 frames: mean ratio {ratio:.4}");
    assert!((ratio - 1.0).abs() < 0.05, "mean ratio {ratio}");

    // Settings a renderer cannot run are refused, and it keeps running.
    let mismatched = RealtimeSettings {
        packing: vk_denoise::render::SignalPacking::Relax,
        ..resized.clone()
    };
    let e = r.apply(&mismatched).unwrap_err().to_string();
    assert!(e.contains("REBLUR signal packing"), "{e}");
    assert_eq!(r.settings(), &resized);
    r.render_frame(&camera).unwrap();
    common::assert_no_validation_errors(&ctx);
}

/// Resources are retired by fences: frames vk-denoise submits itself, and
/// frames a host recorded and confirmed (`frame_completed`), never make the
/// device wait idle on a resize, a settings change or a drop; a host frame
/// not yet confirmed makes exactly one device-wide wait when resources go.
#[test]
fn resources_are_retired_by_fences_not_device_waits() {
    use vk_denoise::denoise::DenoiserSettings;
    use vk_denoise::render::{GpuScene, RealtimeRenderer, RealtimeSettings};
    let (_lock, ctx) = common::gpu();
    ctx.work_completed();
    let scene = cornell_box();
    let camera = scene.camera(None).unwrap();
    let settings = RealtimeSettings::new(16, 16)
        .with_denoiser(Some(DenoiserSettings::Relax(Default::default())));
    let make = || {
        let gpu_scene = GpuScene::new(ctx.clone(), &scene).expect("scene");
        RealtimeRenderer::new(ctx.clone(), gpu_scene, None, settings.clone()).expect("renderer")
    };
    let waits = ctx.device_waits();
    let mut r = make();
    for i in 0..6 {
        r.render_frame(&camera).unwrap();
        r.resize(16 + i, 16 + i % 3).unwrap();
        let mut s = r.settings().clone();
        s.max_bounces = 2 + i;
        let reblur = Some(DenoiserSettings::Reblur(Default::default()));
        r.apply(&s.with_denoiser(reblur)).unwrap();
    }
    r.render_frame(&camera).unwrap();
    drop(r);
    assert_eq!(
        ctx.device_waits() - waits,
        0,
        "frames vk-denoise waited for itself must retire resources without a device-wide wait"
    );

    // A host's own command buffer, pool and fence.
    let device = &ctx.device;
    let (pool, cmds) = common::host_command_buffers(&ctx, 1);
    let cmd = cmds[0];
    let fence = unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }.unwrap();
    let host_frame = |r: &mut RealtimeRenderer| unsafe {
        device
            .begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default())
            .unwrap();
        r.record(cmd, &camera, None).unwrap();
        device.end_command_buffer(cmd).unwrap();
        let cmds = [cmd];
        let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
        device.queue_submit(ctx.queue, &submit, fence).unwrap();
        device.wait_for_fences(&[fence], true, u64::MAX).unwrap();
        device.reset_fences(&[fence]).unwrap();
    };
    let mut r = make();
    let waits = ctx.device_waits();
    host_frame(&mut r);
    r.frame_completed().unwrap();
    r.resize(20, 20).unwrap();
    assert_eq!(
        ctx.device_waits() - waits,
        0,
        "a confirmed host frame needs no device wait"
    );
    host_frame(&mut r);
    // Not confirmed: vk-denoise cannot know the frame is done.
    r.resize(24, 24).unwrap();
    assert_eq!(
        ctx.device_waits() - waits,
        1,
        "an unconfirmed host frame must be waited for"
    );
    r.render_frame(&camera).unwrap();
    drop(r);
    assert_eq!(ctx.device_waits() - waits, 1);
    unsafe {
        device.destroy_fence(fence, None);
        device.destroy_command_pool(pool, None);
    }
    common::assert_no_validation_errors(&ctx);
}

/// Frames in flight: three real-time frames recorded and submitted back to
/// back, the host waiting for none of them (and, with two frames in flight,
/// for the first before the third, as an engine's frame loop does), give
/// the same pictures bit for bit as frames waited for one at a time, with
/// each denoiser; what the executor, the timer and the NaN watch write per
/// frame has a copy per frame in flight. Synchronization validation clean.
#[test]
fn frames_in_flight_render_what_frames_one_at_a_time_render() {
    use vk_denoise::denoise::DenoiserSettings;
    use vk_denoise::gpu::ContextDesc;
    use vk_denoise::render::RealtimeSettings;
    let denoisers = [
        None,
        Some(DenoiserSettings::Reblur(Default::default())),
        Some(DenoiserSettings::Relax(Default::default())),
    ];
    for fif in [2, 3] {
        let ctx = Arc::new(
            GpuContext::new(&ContextDesc {
                frames_in_flight: fif,
                validation: true,
                ..Default::default()
            })
            .expect("a context"),
        );
        for denoiser in &denoisers {
            let settings = RealtimeSettings::new(32, 32).with_denoiser(*denoiser);
            let alone = common::host_frames(&ctx, settings.clone(), 3, false);
            let waits = ctx.device_waits();
            let in_flight = common::host_frames(&ctx, settings, 3, true);
            assert_eq!(
                ctx.device_waits(),
                waits,
                "a host within its frames in flight needs no device wait"
            );
            for (i, (a, b)) in alone.iter().zip(&in_flight).enumerate() {
                assert!(
                    a == b,
                    "frame {i} with {fif} frames in flight and {denoiser:?} differs from the frame rendered alone"
                );
            }
            // The frames differ from one another (the test would see a frame
            // that rewrote another's constants).
            assert!(alone[0] != alone[2]);
        }
        common::assert_no_validation_errors(&ctx);
    }
}

/// A context's frames in flight are checked at creation: 0 or more than
/// the most it takes is an error naming the setting.
#[test]
fn frames_in_flight_out_of_range_is_refused_by_name() {
    use vk_denoise::gpu::{ContextDesc, MAX_FRAMES_IN_FLIGHT};
    for n in [0, MAX_FRAMES_IN_FLIGHT + 1] {
        let e = GpuContext::new(&ContextDesc {
            frames_in_flight: n,
            ..Default::default()
        })
        .err()
        .expect("refused");
        assert!(e.to_string().contains("frames_in_flight"), "{e}");
    }
}

/// A setting of the running denoiser (reblur's and relax's) is taken in
/// place: nothing is allocated, the history stays (a change made and undone
/// before the next frame leaves that frame exactly what it would have been),
/// and the next frame uses it (it differs from an unchanged twin's).
#[test]
fn a_denoiser_setting_is_taken_in_place() {
    use vk_denoise::denoise::{DenoiserSettings, ReblurSettings, RelaxSettings};
    use vk_denoise::render::{RealtimeSettings, SettingsChange, Signal};
    let (_lock, ctx) = common::gpu();
    let scene = cornell_box();
    let camera = scene.camera(None).unwrap();
    let relax = RelaxSettings::default();
    let reblur = ReblurSettings::default();
    let cases = [
        (
            DenoiserSettings::Relax(relax),
            DenoiserSettings::Relax(RelaxSettings {
                phi_luminance: relax.phi_luminance * 8.0,
                atrous_iterations: relax.atrous_iterations + 1,
                ..relax
            }),
        ),
        (
            DenoiserSettings::Reblur(reblur),
            DenoiserSettings::Reblur(ReblurSettings {
                max_blur_radius: reblur.max_blur_radius * 3.0,
                ..reblur
            }),
        ),
    ];
    for (base, changed) in cases {
        let start = RealtimeSettings::new(24, 24).with_denoiser(Some(base));
        let tuned = start.clone().with_denoiser(Some(changed));
        let mut a = common::realtime_renderer(&ctx, &scene, start.clone());
        let mut twin = common::realtime_renderer(&ctx, &scene, start.clone());
        for _ in 0..4 {
            a.render_frame(&camera).unwrap();
            twin.render_frame(&camera).unwrap();
        }
        let (bytes, allocations) = (ctx.allocated_bytes(), ctx.live_allocations());
        let in_place = SettingsChange {
            denoiser_updated: true,
            ..SettingsChange::default()
        };
        assert_eq!(a.apply(&tuned).unwrap(), in_place, "{changed:?}");
        assert_eq!(a.apply(&start).unwrap(), in_place);
        assert_eq!(ctx.allocated_bytes(), bytes, "{changed:?} allocated");
        assert_eq!(ctx.live_allocations(), allocations);
        a.render_frame(&camera).unwrap();
        twin.render_frame(&camera).unwrap();
        let denoised = Signal::OutDiffRadianceHitDist;
        assert_eq!(
            common::read_rgb(&mut a, denoised).pixels,
            common::read_rgb(&mut twin, denoised).pixels,
            "{changed:?}: the history must survive a setting change"
        );
        assert_eq!(a.apply(&tuned).unwrap(), in_place);
        a.render_frame(&camera).unwrap();
        twin.render_frame(&camera).unwrap();
        assert_ne!(
            common::read_rgb(&mut a, denoised).pixels,
            common::read_rgb(&mut twin, denoised).pixels,
            "{changed:?} must take effect from the next frame"
        );
    }
    common::assert_no_validation_errors(&ctx);
}
