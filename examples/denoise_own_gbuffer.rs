//! A host engine that has its own G-buffer and wants only denoising.
//!
//! The host's own compute pass (`shaders/examples/example_host_gbuffer.comp`, its
//! pipeline made here with plain ash) writes NRD's inputs for an analytic
//! scene — a unit sphere on a checkered plane under a white sky, one
//! ambient-occlusion ray per pixel and frame — into the host's images. A
//! vk-denoise relax, in its diffuse-only variant (the scene has no specular
//! lobes), denoises them: the host hands its images over in
//! SHADER_READ_ONLY_OPTIMAL and takes them back the same way. On the plane the
//! true visibility is known in closed form (1 - 1/d³, d the distance to the
//! sphere's centre), so the example prints the error of the noisy and of the
//! denoised signal against it, and writes both, remodulated by the albedo,
//! side by side as PNG.
//!
//! ```sh
//! cargo run --release --example denoise_own_gbuffer -- [--size WxH] [--frames N] [--out FILE.png]
//! ```
use anyhow::{bail, Context, Result};
use ash::vk;
use glam::Vec3;
use std::collections::HashMap;
use std::sync::Arc;
use vk_denoise::denoise::{resource, DenoiseFrame, DenoisedSignals, Denoiser, DenoiserSettings};
use vk_denoise::gpu::graph::{FrameGraph, ImageState};
use vk_denoise::gpu::{ContextDesc, GpuContext, Image};
use vk_denoise::scene::{Camera, CameraBasis};

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct HostConstants {
    cam_position: [f32; 4],
    cam_forward: [f32; 4],
    cam_right: [f32; 4],
    cam_up: [f32; 4],
    size: [u32; 2],
    frame_index: u32,
    tan_half_fov_y: f32,
}

fn main() -> Result<()> {
    let (mut w, mut h, mut frames, mut out) =
        (160u32, 120u32, 32u32, "own_gbuffer.png".to_string());
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().with_context(|| format!("{a} needs a value"));
        match a.as_str() {
            "--size" => {
                let v = value()?;
                let (x, y) = v.split_once('x').context("--size is WxH")?;
                (w, h) = (x.parse()?, y.parse()?);
            }
            "--frames" => frames = value()?.parse()?,
            "--out" => out = value()?,
            s => bail!("unknown option {s}"),
        }
    }
    let ctx = Arc::new(GpuContext::new(&ContextDesc::default())?);
    let d = &ctx.device;
    let extent = vk::Extent2D {
        width: w,
        height: h,
    };

    // The host's images: its G-buffer (NRD's inputs and its own albedo) and
    // the denoiser's output. IN_SPEC / OUT_SPEC are bound by a diffuse-only
    // denoiser but never touched: 1×1 images do.
    let usage = vk::ImageUsageFlags::STORAGE
        | vk::ImageUsageFlags::SAMPLED
        | vk::ImageUsageFlags::TRANSFER_SRC;
    let image = |name: &str, format, e| Image::new(&ctx, name, e, format, usage, 1);
    let one = vk::Extent2D {
        width: 1,
        height: 1,
    };
    let f16 = vk::Format::R16G16B16A16_SFLOAT;
    let gbuffer = [
        image("IN_MV", f16, extent)?,
        image(
            "IN_NORMAL_ROUGHNESS",
            vk::Format::A2B10G10R10_UNORM_PACK32,
            extent,
        )?,
        image("IN_VIEWZ", vk::Format::R32_SFLOAT, extent)?,
        image("IN_DIFF_RADIANCE_HITDIST", f16, extent)?,
        image("albedo", vk::Format::R8G8B8A8_UNORM, extent)?,
    ];
    let unused_spec_in = image("IN_SPEC (unused)", f16, one)?;
    let unused_spec_out = image("OUT_SPEC (unused)", f16, one)?;
    let denoised = image("OUT_DIFF_RADIANCE_HITDIST", f16, extent)?;

    // The host's G-buffer pipeline, in plain ash.
    let bindings: Vec<vk::DescriptorSetLayoutBinding> = (0..gbuffer.len() as u32)
        .map(|b| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
        })
        .collect();
    let set_layout = unsafe {
        d.create_descriptor_set_layout(
            &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
            None,
        )
    }?;
    let push = [vk::PushConstantRange::default()
        .stage_flags(vk::ShaderStageFlags::COMPUTE)
        .size(std::mem::size_of::<HostConstants>() as u32)];
    let layouts = [set_layout];
    let layout = unsafe {
        d.create_pipeline_layout(
            &vk::PipelineLayoutCreateInfo::default()
                .set_layouts(&layouts)
                .push_constant_ranges(&push),
            None,
        )
    }?;
    let code = ash::util::read_spv(&mut std::io::Cursor::new(
        vk_denoise::shaders::EXAMPLE_HOST_GBUFFER_COMP.spirv,
    ))?;
    let module = unsafe {
        d.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&code), None)
    }?;
    let stage = vk::PipelineShaderStageCreateInfo::default()
        .stage(vk::ShaderStageFlags::COMPUTE)
        .module(module)
        .name(c"main");
    let pipeline = unsafe {
        d.create_compute_pipelines(
            vk::PipelineCache::null(),
            &[vk::ComputePipelineCreateInfo::default()
                .stage(stage)
                .layout(layout)],
            None,
        )
    }
    .map_err(|(_, e)| e)?[0];
    unsafe { d.destroy_shader_module(module, None) };
    let sizes = [vk::DescriptorPoolSize::default()
        .ty(vk::DescriptorType::STORAGE_IMAGE)
        .descriptor_count(gbuffer.len() as u32)];
    let pool = unsafe {
        d.create_descriptor_pool(
            &vk::DescriptorPoolCreateInfo::default()
                .max_sets(1)
                .pool_sizes(&sizes),
            None,
        )
    }?;
    let set = unsafe {
        d.allocate_descriptor_sets(
            &vk::DescriptorSetAllocateInfo::default()
                .descriptor_pool(pool)
                .set_layouts(&layouts),
        )
    }?[0];
    let infos: Vec<[vk::DescriptorImageInfo; 1]> = gbuffer
        .iter()
        .map(|img| {
            [vk::DescriptorImageInfo::default()
                .image_view(img.view)
                .image_layout(vk::ImageLayout::GENERAL)]
        })
        .collect();
    let writes: Vec<vk::WriteDescriptorSet> = infos
        .iter()
        .enumerate()
        .map(|(b, info)| {
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(b as u32)
                .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                .image_info(info)
        })
        .collect();
    unsafe { d.update_descriptor_sets(&writes, &[]) };

    // The camera, which the denoiser needs as the host's G-buffer used it.
    let camera = Camera {
        position: Vec3::new(0.0, 1.6, 5.0),
        forward: Vec3::new(0.0, -0.25, -1.0).normalize(),
        up: Vec3::Y,
        yfov: 45f32.to_radians(),
        name: "host".into(),
    };
    let basis = CameraBasis::new(&camera, w, h);
    let v4 = |v: Vec3| [v.x, v.y, v.z, 0.0];
    let mut denoiser = Denoiser::new(
        ctx.clone(),
        w,
        h,
        DenoiserSettings::Relax(Default::default()),
        DenoisedSignals::Diffuse,
    )?;
    let mut graph = FrameGraph::default();
    let range = vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::COLOR,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: 1,
    };
    let read_only = ImageState {
        layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        access: vk::AccessFlags::SHADER_READ,
        stage: vk::PipelineStageFlags::COMPUTE_SHADER,
    };
    let barrier = |img: &Image, from: vk::ImageLayout, to: vk::ImageLayout, src, dst| {
        vk::ImageMemoryBarrier::default()
            .image(img.raw)
            .old_layout(from)
            .new_layout(to)
            .src_access_mask(src)
            .dst_access_mask(dst)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .subresource_range(range)
    };
    for frame in 0..frames {
        ctx.submit_and_wait(|cmd| {
            // The host's pass: its images to GENERAL (from where the last
            // frame's hand-back left them), write, then shader-readable.
            let from = if frame == 0 {
                vk::ImageLayout::UNDEFINED
            } else {
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL
            };
            let to_general: Vec<_> = gbuffer
                .iter()
                .map(|img| {
                    barrier(
                        img,
                        from,
                        vk::ImageLayout::GENERAL,
                        vk::AccessFlags::empty(),
                        vk::AccessFlags::SHADER_WRITE,
                    )
                })
                .collect();
            let constants = HostConstants {
                cam_position: v4(basis.position),
                cam_forward: v4(basis.forward),
                cam_right: v4(basis.right),
                cam_up: v4(basis.up),
                size: [w, h],
                frame_index: frame,
                tan_half_fov_y: basis.tan_half_fov_y,
            };
            let to_read: Vec<_> = gbuffer
                .iter()
                .map(|img| {
                    barrier(
                        img,
                        vk::ImageLayout::GENERAL,
                        vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                        vk::AccessFlags::SHADER_WRITE,
                        vk::AccessFlags::SHADER_READ,
                    )
                })
                .collect();
            let compute_to_compute = |barriers: &[vk::ImageMemoryBarrier]| unsafe {
                d.cmd_pipeline_barrier(
                    cmd,
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::DependencyFlags::empty(),
                    &[],
                    &[],
                    barriers,
                )
            };
            compute_to_compute(&to_general);
            unsafe {
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::COMPUTE,
                    layout,
                    0,
                    &[set],
                    &[],
                );
                d.cmd_push_constants(
                    cmd,
                    layout,
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    bytemuck::bytes_of(&constants),
                );
                d.cmd_dispatch(cmd, w.div_ceil(8), h.div_ceil(8), 1);
            }
            compute_to_compute(&to_read);
            // vk-denoise: take the signals over as they are, denoise, hand back.
            for img in &gbuffer[..4] {
                graph.import_image(img, read_only);
            }
            let images: HashMap<u32, &Image> = [
                (resource::IN_MV, &gbuffer[0]),
                (resource::IN_NORMAL_ROUGHNESS, &gbuffer[1]),
                (resource::IN_VIEWZ, &gbuffer[2]),
                (resource::IN_DIFF_RADIANCE_HITDIST, &gbuffer[3]),
                (resource::IN_SPEC_RADIANCE_HITDIST, &unused_spec_in),
                (resource::OUT_DIFF_RADIANCE_HITDIST, &denoised),
                (resource::OUT_SPEC_RADIANCE_HITDIST, &unused_spec_out),
            ]
            .into_iter()
            .collect();
            let frame_info = DenoiseFrame {
                camera: &basis,
                prev_camera: &basis,
                frame_index: frame,
                jitter: [0.0; 2],
                prev_jitter: [0.0; 2],
                hit_dist_params: [0.0; 3],
                taa_follows: false,
            };
            denoiser.record(cmd, &mut graph, &frame_info, &images)?;
            for img in &gbuffer[..4] {
                graph.release_image(&ctx, cmd, img, read_only);
            }
            Ok(())
        })?;
    }

    // Read back the last frame: noisy and denoised visibility, albedo.
    for img in &gbuffer[3..] {
        graph.import_image(img, read_only);
    }
    let f16s = |bytes: Vec<u8>| -> Vec<f32> {
        bytes
            .chunks_exact(2)
            .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32())
            .collect()
    };
    let noisy = f16s(graph.read_image(&ctx, &gbuffer[3], 8)?);
    let clean = f16s(graph.read_image(&ctx, &denoised, 8)?);
    let albedo = graph.read_image(&ctx, &gbuffer[4], 4)?;

    // Error against the closed form on the plane's pixels.
    let (mut err_noisy, mut err_clean, mut n) = (0.0f64, 0.0f64, 0usize);
    let mut rgb = vec![0u8; (w * h * 3 * 2) as usize];
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let a = &albedo[i * 4..i * 4 + 4];
            let base = [a[0], a[1], a[2]].map(|c| c as f32 / 255.0);
            for (k, v) in [noisy[i * 4], clean[i * 4]].iter().enumerate() {
                for c in 0..3 {
                    let lin = (base[c] * v).clamp(0.0, 1.0);
                    let srgb = vk_denoise::image_io::linear_to_srgb(lin);
                    rgb[((y * w * 2 + x + k as u32 * w) * 3) as usize + c] =
                        (srgb * 255.0).round() as u8;
                }
            }
            if a[3] == 255 {
                // The plane: the pixel centre's ray meets y = 0 here.
                let ndc = glam::Vec2::new(
                    (x as f32 + 0.5) / w as f32 * 2.0 - 1.0,
                    (y as f32 + 0.5) / h as f32 * 2.0 - 1.0,
                );
                let dir = (basis.forward
                    + ndc.x * basis.tan_half_fov_y * basis.aspect * basis.right
                    - ndc.y * basis.tan_half_fov_y * basis.up)
                    .normalize();
                let p = basis.position + dir * (-basis.position.y / dir.y);
                let dist = (p - Vec3::Y).length() as f64;
                let truth = 1.0 - 1.0 / (dist * dist * dist);
                err_noisy += (noisy[i * 4] as f64 - truth).powi(2);
                err_clean += (clean[i * 4] as f64 - truth).powi(2);
                n += 1;
            }
        }
    }
    let (rmse_noisy, rmse_clean) = ((err_noisy / n as f64).sqrt(), (err_clean / n as f64).sqrt());
    println!(
        "after {frames} frames at {w}x{h}: RMSE of the sky's visibility on {n} plane pixels, \
         noisy {rmse_noisy:.4}, denoised {rmse_clean:.4} ({:.1}x lower)",
        rmse_noisy / rmse_clean
    );
    vk_denoise::image_io::write_png_srgb8(std::path::Path::new(&out), w * 2, h, &rgb)?;
    println!("wrote {out} (noisy left, denoised right)");

    unsafe {
        ctx.wait_idle();
        d.destroy_descriptor_pool(pool, None);
        d.destroy_pipeline(pipeline, None);
        d.destroy_pipeline_layout(layout, None);
        d.destroy_descriptor_set_layout(set_layout, None);
    }
    if ctx.validation_errors() > 0 || ctx.validation_warnings() > 0 {
        bail!("the validation layer reported problems (see above)");
    }
    Ok(())
}
