//! GPU self-tests of the shared GLSL (used by the test suite): NRD encodings
//! packed and unpacked through the real storage-image formats.
use super::frame::FrameUniforms;
use super::pipelines::{self, binding};
use super::realtime::SignalPacking;
use super::scene_gpu::SceneFeatures;
use crate::gpu::graph::{BufferUse, FrameGraph, ImageUse, Pass, Work};
use crate::gpu::{Buffer, DescriptorWriter, GpuContext, GpuResult, Image, VkContext};
use crate::shaders;
use ash::vk;
use gpu_allocator::MemoryLocation;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct EncodingCase {
    pub normal: [f32; 3],
    pub roughness: f32,
    pub radiance: [f32; 3],
    pub hit_t: f32,
    pub view_z: f32,
    pub material_id: f32,
    pub pad: [f32; 2],
}

/// What came back: decoded normal, roughness, radiance, the stored hit
/// distance (.w of the signal), material ID, and the shader's own
/// normalized hit distance for comparison.
#[derive(Clone, Copy, Debug)]
pub struct EncodingResult {
    pub normal: [f32; 3],
    pub roughness: f32,
    pub radiance: [f32; 3],
    pub stored_hit: f32,
    pub material_id: f32,
    pub norm_hit_dist: f32,
}

/// A compute kernel on the tracing set layout, for the self-tests.
struct TestKernel {
    set_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
    set: vk::DescriptorSet,
}

impl TestKernel {
    /// A kernel with the tracing set's layout, its texture array `texture_slots`
    /// long, every feature switch off.
    fn new(
        ctx: &GpuContext,
        shader: crate::gpu::ShaderStage,
        push_bytes: u32,
        texture_slots: u32,
    ) -> GpuResult<Self> {
        Self::with_features(ctx, shader, push_bytes, texture_slots, SceneFeatures::NONE)
    }

    /// The same with the given feature switches.
    fn with_features(
        ctx: &GpuContext,
        shader: crate::gpu::ShaderStage,
        push_bytes: u32,
        texture_slots: u32,
        features: SceneFeatures,
    ) -> GpuResult<Self> {
        let set_layout = pipelines::tracing_set_layout(ctx, texture_slots)?;
        let pool = pipelines::tracing_pool(ctx, texture_slots, 1)?;
        let layout = pipelines::pipeline_layout(ctx, set_layout, push_bytes)?;
        let pipeline = pipelines::compute_pipeline(ctx, layout, shader, features)?;
        let layouts = [set_layout];
        let set = unsafe {
            ctx.device.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(pool)
                    .set_layouts(&layouts),
            )
        }
        .vk("vkAllocateDescriptorSets")?[0];
        Ok(Self {
            set_layout,
            pool,
            layout,
            pipeline,
            set,
        })
    }

    /// Runs the kernel once over `count` invocations (groups of 64) and reads
    /// back the first `entries` vec4s of `output`, which it writes.
    fn run_1d(
        &self,
        ctx: &GpuContext,
        name: &'static str,
        push: &[u8],
        count: u32,
        output: &Buffer,
        entries: usize,
    ) -> GpuResult<Vec<[f32; 4]>> {
        let mut graph = FrameGraph::default();
        ctx.submit_and_wait(|cmd| {
            let work = Work::Dispatch {
                pipeline: self.pipeline,
                layout: self.layout,
                set: self.set,
                push,
                groups: [count.div_ceil(64), 1, 1],
            };
            graph.record(
                ctx,
                cmd,
                Pass::new(name, work).buffer(output.raw, BufferUse::StorageReadWrite),
                None,
            );
            graph.record(ctx, cmd, Pass::host_read("host read", output.raw), None);
            Ok(())
        })?;
        let v: &[f32] = bytemuck::cast_slice(&output.read()[..entries * 16]);
        Ok(v.chunks_exact(4)
            .map(|r| [r[0], r[1], r[2], r[3]])
            .collect())
    }

    fn destroy(self, ctx: &GpuContext) {
        unsafe {
            ctx.device.destroy_pipeline(self.pipeline, None);
            ctx.device.destroy_pipeline_layout(self.layout, None);
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device
                .destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

/// Applies display transform `op` (shaders/include/tonemap.glsl index) to
/// each linear RGB input on the GPU.
pub fn tonemap_curve(ctx: &GpuContext, inputs: &[[f32; 3]], op: u32) -> GpuResult<Vec<[f32; 3]>> {
    let n = inputs.len().max(1) as u32;
    let k = TestKernel::new(ctx, shaders::TONEMAP_TEST_COMP, 8, 1)?;
    let padded: Vec<[f32; 4]> = (0..n as usize)
        .map(|i| {
            let c = inputs.get(i).copied().unwrap_or([0.0; 3]);
            [c[0], c[1], c[2], 0.0]
        })
        .collect();
    let input = Buffer::from_data(
        ctx,
        "tonemap inputs",
        &padded,
        vk::BufferUsageFlags::STORAGE_BUFFER,
    )?;
    let output = Buffer::new(
        ctx,
        "tonemap outputs",
        n as u64 * 16,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::GpuToCpu,
    )?;
    DescriptorWriter::default()
        .storage_buffer(2, input.raw)
        .storage_buffer(3, output.raw)
        .apply(ctx, k.set);
    let push = [n, op];
    let out = k
        .run_1d(
            ctx,
            "tonemap test",
            bytemuck::cast_slice(&push),
            n,
            &output,
            n as usize,
        )
        .map(|v| {
            v.iter()
                .take(inputs.len())
                .map(|r| [r[0], r[1], r[2]])
                .collect()
        });
    k.destroy(ctx);
    out
}

pub fn encoding_round_trip(
    ctx: &GpuContext,
    cases: &[EncodingCase],
    packing: SignalPacking,
) -> GpuResult<Vec<EncodingResult>> {
    let n = cases.len().clamp(1, 64 * 64) as u32;
    let k = TestKernel::new(ctx, shaders::ENCODING_TEST_COMP, 8, 1)?;
    let (pipeline, layout, set) = (k.pipeline, k.layout, k.set);
    let mut u = FrameUniforms::default();
    if let SignalPacking::Reblur { a, b, c } = packing {
        u.signal_flags = 1;
        u.hit_dist_a = a;
        u.hit_dist_b = b;
        u.hit_dist_c = c;
    }
    let ubo = Buffer::from_data(
        ctx,
        "selftest uniforms",
        bytemuck::bytes_of(&u),
        vk::BufferUsageFlags::UNIFORM_BUFFER,
    )?;
    let input = Buffer::from_data(
        ctx,
        "selftest cases",
        &cases[..n as usize],
        vk::BufferUsageFlags::STORAGE_BUFFER,
    )?;
    let output = Buffer::new(
        ctx,
        "selftest results",
        n as u64 * 48,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::GpuToCpu,
    )?;
    let extent = vk::Extent2D {
        width: 64,
        height: 64,
    };
    let signal = Image::new(
        ctx,
        "selftest signal",
        extent,
        vk::Format::R16G16B16A16_SFLOAT,
        vk::ImageUsageFlags::STORAGE,
        1,
    )?;
    let nr = Image::new(
        ctx,
        "selftest normal",
        extent,
        vk::Format::A2B10G10R10_UNORM_PACK32,
        vk::ImageUsageFlags::STORAGE,
        1,
    )?;
    DescriptorWriter::default()
        .uniform_buffer(binding::FRAME, ubo.raw)
        .storage_buffer(2, input.raw)
        .storage_buffer(3, output.raw)
        .storage_image(binding::SIGNALS[0], signal.view)
        .storage_image(binding::SIGNALS[2], nr.view)
        .apply(ctx, set);
    let mut graph = FrameGraph::default();
    let groups = [n.div_ceil(64), 1, 1];
    let p0 = [0u32, n];
    let p1 = [1u32, n];
    let result = ctx.submit_and_wait(|cmd| {
        graph.record(
            ctx,
            cmd,
            Pass::new(
                "pack",
                Work::Dispatch {
                    pipeline,
                    layout,
                    set,
                    push: bytemuck::cast_slice(&p0),
                    groups,
                },
            )
            .image(&signal, ImageUse::StorageWrite)
            .image(&nr, ImageUse::StorageWrite),
            None,
        );
        graph.record(
            ctx,
            cmd,
            Pass::new(
                "unpack",
                Work::Dispatch {
                    pipeline,
                    layout,
                    set,
                    push: bytemuck::cast_slice(&p1),
                    groups,
                },
            )
            .image(&signal, ImageUse::StorageRead)
            .image(&nr, ImageUse::StorageRead)
            .buffer(output.raw, BufferUse::StorageReadWrite),
            None,
        );
        graph.record(ctx, cmd, Pass::host_read("host read", output.raw), None);
        Ok(())
    });
    let out = result.map(|()| {
        let v: &[f32] = bytemuck::cast_slice(&output.read()[..n as usize * 48]);
        v.chunks_exact(12)
            .map(|r| EncodingResult {
                normal: [r[0], r[1], r[2]],
                roughness: r[3],
                radiance: [r[4], r[5], r[6]],
                stored_hit: r[7],
                material_id: r[8],
                norm_hit_dist: r[9],
            })
            .collect()
    });
    k.destroy(ctx);
    out
}

/// A material and view for the sampling self-test (shaders/tests/sampling_test.comp):
/// a grey BSDF seen at `cos_theta_v` from the normal (0, 0, 1).
#[derive(Clone, Copy, Debug, Default)]
pub struct SamplingCase {
    pub base_color: f32,
    pub metallic: f32,
    /// GGX α (roughness²).
    pub alpha: f32,
    pub specular: f32,
    pub cos_theta_v: f32,
    /// KHR_materials_clearcoat weight (0: no coat) and the coat's GGX α; the
    /// coat's normal is the surface normal.
    pub clearcoat: f32,
    pub coat_alpha: f32,
    /// KHR_materials_transmission weight, and the relative IOR of a volume
    /// beyond the surface (0: thin-walled).
    pub transmission: f32,
    pub eta: f32,
    /// KHR_materials_sheen: grey sheen colour (0: none) and roughness.
    pub sheen: f32,
    pub sheen_roughness: f32,
    /// KHR_materials_iridescence: the film's weight (0: none), IOR and
    /// thickness in nanometres.
    pub iridescence: f32,
    pub iridescence_ior: f32,
    pub iridescence_thickness: f32,
    /// KHR_materials_anisotropy strength (0: isotropic) and the direction's
    /// angle from +x in the tangent plane (the view is in the x-z plane).
    pub anisotropy: f32,
    pub aniso_rotation: f32,
}

/// Which sampler the self-test draws from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamplingMode {
    /// `bsdf_sample`: the one-sample lobe mixture.
    Mixture = 0,
    /// `sample_lobe(diffuse)`: cosine-weighted hemisphere.
    DiffuseLobe = 1,
    /// `sample_lobe(specular)`: GGX visible normals, reflected.
    SpecularLobe = 2,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SamplingPush {
    count: u32,
    mode: u32,
    seed: u32,
    phi_cells: u32,
    base_color: f32,
    metallic: f32,
    alpha: f32,
    specular: f32,
    cos_theta_v: f32,
    clearcoat: f32,
    coat_alpha: f32,
    transmission: f32,
    eta: f32,
    sheen: f32,
    sheen_roughness: f32,
    iridescence: f32,
    iridescence_ior: f32,
    iridescence_thickness: f32,
    anisotropy: f32,
    aniso_rotation: f32,
}

/// The sampling self-test kernel (shaders/tests/sampling_test.comp) with every layer
/// of the BSDF compiled in, compiled once and reused for every case: a case is
/// push constants, and a pipeline of the whole layered BSDF takes seconds to
/// compile on lavapipe.
pub struct BsdfKernels {
    kernel: TestKernel,
    sheen_albedo: super::scene_gpu::SheenAlbedoTable,
}

impl BsdfKernels {
    pub fn new(ctx: &GpuContext) -> GpuResult<Self> {
        let sheen_albedo = super::scene_gpu::SheenAlbedoTable::new(ctx)?;
        let kernel = TestKernel::with_features(
            ctx,
            shaders::SAMPLING_TEST_COMP,
            std::mem::size_of::<SamplingPush>() as u32,
            1,
            SceneFeatures {
                clearcoat: true,
                transmission: true,
                volume: true,
                sheen: true,
                iridescence: true,
                anisotropy: true,
                ..SceneFeatures::NONE
            },
        );
        match kernel {
            Ok(kernel) => Ok(Self {
                kernel,
                sheen_albedo,
            }),
            Err(e) => {
                sheen_albedo.free(ctx);
                Err(e)
            }
        }
    }

    /// `count` directions drawn by the GPU's sampler: (l.xyz, f·|cos|/pdf of
    /// the mixture); a failed sample is (0, 0, 0, 0).
    pub fn samples(
        &self,
        ctx: &GpuContext,
        case: &SamplingCase,
        mode: SamplingMode,
        count: u32,
        seed: u32,
    ) -> GpuResult<Vec<[f32; 4]>> {
        self.run(ctx, case, mode as u32, count, seed, 1)
    }

    /// The GPU's pdfs at the centres of a `cos_cells` × `phi_cells` grid over
    /// the upper hemisphere (cos θ, then φ): (mixture pdf, diffuse-lobe pdf,
    /// specular-lobe pdf, f·cos), row-major with φ fastest.
    pub fn pdf_grid(
        &self,
        ctx: &GpuContext,
        case: &SamplingCase,
        cos_cells: u32,
        phi_cells: u32,
    ) -> GpuResult<Vec<[f32; 4]>> {
        self.run(ctx, case, 3, cos_cells * phi_cells, 0, phi_cells)
    }

    /// The same grid mirrored to the lower hemisphere (cos θ from 0 to −1),
    /// where only a transmission lobe has any pdf.
    pub fn pdf_grid_below(
        &self,
        ctx: &GpuContext,
        case: &SamplingCase,
        cos_cells: u32,
        phi_cells: u32,
    ) -> GpuResult<Vec<[f32; 4]>> {
        self.run(ctx, case, 5, cos_cells * phi_cells, 0, phi_cells)
    }

    /// The thin-film Fresnel term (KHR_materials_iridescence) as linear RGB,
    /// seen from air at `case.cos_theta_v` over a base of normal-incidence
    /// reflectance `case.base_color`, for a film of `case.iridescence_ior` and
    /// `count` thicknesses from 0 to `case.iridescence_thickness` nm:
    /// (r, g, b, thickness).
    pub fn thin_film(
        &self,
        ctx: &GpuContext,
        case: &SamplingCase,
        count: u32,
    ) -> GpuResult<Vec<[f32; 4]>> {
        self.run(ctx, case, 6, count, 0, 1)
    }

    /// f(v, l) and f(l, v) (luminance) at the same grid's directions l.
    pub fn reciprocity_grid(
        &self,
        ctx: &GpuContext,
        case: &SamplingCase,
        cos_cells: u32,
        phi_cells: u32,
    ) -> GpuResult<Vec<[f32; 2]>> {
        Ok(self
            .run(ctx, case, 4, cos_cells * phi_cells, 0, phi_cells)?
            .into_iter()
            .map(|r| [r[0], r[1]])
            .collect())
    }

    fn run(
        &self,
        ctx: &GpuContext,
        case: &SamplingCase,
        mode: u32,
        count: u32,
        seed: u32,
        phi_cells: u32,
    ) -> GpuResult<Vec<[f32; 4]>> {
        let push = SamplingPush {
            count,
            mode,
            seed,
            phi_cells,
            base_color: case.base_color,
            metallic: case.metallic,
            alpha: case.alpha,
            specular: case.specular,
            cos_theta_v: case.cos_theta_v,
            clearcoat: case.clearcoat,
            coat_alpha: case.coat_alpha,
            transmission: case.transmission,
            eta: case.eta,
            sheen: case.sheen,
            sheen_roughness: case.sheen_roughness,
            iridescence: case.iridescence,
            iridescence_ior: case.iridescence_ior,
            iridescence_thickness: case.iridescence_thickness,
            anisotropy: case.anisotropy,
            aniso_rotation: case.aniso_rotation,
        };
        let k = &self.kernel;
        let output = Buffer::new(
            ctx,
            "sampling test outputs",
            count.max(1) as u64 * 16,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::GpuToCpu,
        )?;
        // The previous run has completed (run_1d waits), so its set may be
        // rewritten.
        self.sheen_albedo
            .write(DescriptorWriter::default())
            .storage_buffer(3, output.raw)
            .apply(ctx, k.set);
        let out = k.run_1d(
            ctx,
            "sampling test",
            bytemuck::bytes_of(&push),
            count,
            &output,
            count as usize,
        );
        out
    }

    /// Frees the kernel.
    pub fn destroy(self, ctx: &GpuContext) {
        self.kernel.destroy(ctx);
        self.sheen_albedo.free(ctx);
    }
}

/// Runs a scene-reading test kernel once over `count` invocations, with the
/// scene's bindings, frame uniforms for a 1x1 view, and an output buffer of
/// `entries` vec4s at the ray-counter binding, which it returns. Shared by
/// the light-sampling self-tests.
#[allow(clippy::too_many_arguments)]
fn run_scene_kernel(
    ctx: &GpuContext,
    scene: &super::GpuScene,
    shader: crate::gpu::ShaderStage,
    name: &'static str,
    push: &[u8],
    count: u32,
    entries: u32,
) -> GpuResult<Vec<[f32; 4]>> {
    let k = TestKernel::new(ctx, shader, push.len() as u32, scene.texture_count())?;
    let camera = crate::scene::Camera::look_at(glam::Vec3::ZERO, glam::Vec3::Z, 45.0);
    let u = FrameUniforms::new(scene, &camera, 1, 1, Default::default());
    let ubo = Buffer::from_data(
        ctx,
        "test uniforms",
        bytemuck::bytes_of(&u),
        vk::BufferUsageFlags::UNIFORM_BUFFER,
    )?;
    let output = Buffer::new(
        ctx,
        "test outputs",
        entries.max(1) as u64 * 16,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::GpuToCpu,
    )?;
    scene
        .write_bindings(DescriptorWriter::default())
        .uniform_buffer(binding::FRAME, ubo.raw)
        .storage_buffer(binding::RAY_COUNTER, output.raw)
        .apply(ctx, k.set);
    let out = k.run_1d(ctx, name, push, count, &output, entries as usize);
    k.destroy(ctx);
    out
}

/// The environment sampler of `scene` on the GPU (shaders/tests/env_sampling_test.comp).
/// `mode` 0: `count` samples of `sample_env`, each (direction, pdf returned
/// by the sampler), then `count` entries of (env_pdf of that direction, 0, 0, 0);
/// mode 1: (env_pdf at the centre of texel i, 0, 0, 0) for the `count` texels,
/// row-major.
pub fn env_sampling(
    ctx: &GpuContext,
    scene: &super::GpuScene,
    mode: u32,
    count: u32,
    seed: u32,
) -> GpuResult<Vec<[f32; 4]>> {
    let push = [count, mode, seed, 0];
    let entries = if mode == 0 { 2 * count } else { count };
    run_scene_kernel(
        ctx,
        scene,
        shaders::ENV_SAMPLING_TEST_COMP,
        "environment self-test",
        bytemuck::cast_slice(&push),
        count,
        entries,
    )
}

/// The emissive-triangle sampler of `scene` on the GPU
/// (shaders/tests/emissive_sampling_test.comp): `count` light samples from the point
/// `p`, three entries each: (direction, pdf or -1 when the sample is
/// invalid), (the pdf `emissive_pdf` gives the triangle the direction hits,
/// that triangle's index in the emissive list or -1, the hit's barycentrics),
/// (the sample's radiance, 0).
pub fn emissive_sampling(
    ctx: &GpuContext,
    scene: &super::GpuScene,
    p: glam::Vec3,
    count: u32,
    seed: u32,
) -> GpuResult<Vec<[f32; 4]>> {
    let push: [u32; 8] = [
        count,
        seed,
        0,
        0,
        p.x.to_bits(),
        p.y.to_bits(),
        p.z.to_bits(),
        0,
    ];
    run_scene_kernel(
        ctx,
        scene,
        shaders::EMISSIVE_SAMPLING_TEST_COMP,
        "emissive self-test",
        bytemuck::cast_slice(&push),
        count,
        3 * count,
    )
}
