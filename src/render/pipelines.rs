//! The shared descriptor-set layout of the tracing passes, and pipeline
//! creation for both backends (compute with ray queries; ray-tracing pipeline
//! with its shader binding table).
use super::scene_gpu::SceneFeatures;
use crate::gpu::graph::{ImageUse, Pass};
use crate::gpu::{
    create_shader_module, Buffer, DescriptorWriter, GpuContext, GpuError, GpuResult, Image,
    ShaderStage, VkContext,
};
use ash::vk;
use gpu_allocator::MemoryLocation;

/// Binding numbers, mirrored in shaders/include/scene.glsl and integrator.glsl.
pub mod binding {
    pub const TLAS: u32 = 0;
    pub const FRAME: u32 = 1;
    pub const ACCUM: u32 = 12;
    pub const TEXTURES: u32 = 13;
    pub const RAY_COUNTER: u32 = 14;
    /// Real-time signals (storage images), in `realtime::Signal` order.
    pub const SIGNALS: [u32; 8] = [15, 16, 17, 18, 19, 20, 21, 22];
    pub const COMPOSED: u32 = 23;
    /// The denoiser's outputs (OUT_DIFF/SPEC_RADIANCE_HITDIST), storage images.
    pub const DENOISED: [u32; 2] = [24, 25];
    /// KHR_materials_sheen's albedo table (`SHEEN_ALBEDO_BINDING` in
    /// shaders/include/bsdf.glsl), a combined image sampler.
    pub const SHEEN_ALBEDO: u32 = 26;
    /// The noisy composition beside a denoised one (the viewer's split screen).
    pub const COMPOSED_NOISY: u32 = 27;
}

pub fn tracing_set_layout(
    ctx: &GpuContext,
    texture_count: u32,
) -> GpuResult<vk::DescriptorSetLayout> {
    let all = vk::ShaderStageFlags::COMPUTE
        | vk::ShaderStageFlags::RAYGEN_KHR
        | vk::ShaderStageFlags::CLOSEST_HIT_KHR
        | vk::ShaderStageFlags::ANY_HIT_KHR
        | vk::ShaderStageFlags::MISS_KHR;
    let b = |binding: u32, ty: vk::DescriptorType, count: u32| {
        vk::DescriptorSetLayoutBinding::default()
            .binding(binding)
            .descriptor_type(ty)
            .descriptor_count(count)
            .stage_flags(all)
    };
    let mut bindings = vec![
        b(
            binding::TLAS,
            vk::DescriptorType::ACCELERATION_STRUCTURE_KHR,
            1,
        ),
        b(binding::FRAME, vk::DescriptorType::UNIFORM_BUFFER, 1),
    ];
    for i in 2..=10 {
        bindings.push(b(i, vk::DescriptorType::STORAGE_BUFFER, 1));
    }
    bindings.push(b(11, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, 1));
    bindings.push(b(
        binding::SHEEN_ALBEDO,
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        1,
    ));
    bindings.push(b(binding::ACCUM, vk::DescriptorType::STORAGE_IMAGE, 1));
    bindings.push(b(
        binding::TEXTURES,
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        texture_count.max(1),
    ));
    bindings.push(b(
        binding::RAY_COUNTER,
        vk::DescriptorType::STORAGE_BUFFER,
        1,
    ));
    for i in binding::SIGNALS
        .iter()
        .chain([&binding::COMPOSED])
        .chain(binding::DENOISED.iter())
        .chain([&binding::COMPOSED_NOISY])
    {
        bindings.push(b(*i, vk::DescriptorType::STORAGE_IMAGE, 1));
    }
    let mut flags = vec![vk::DescriptorBindingFlags::empty(); bindings.len()];
    if let Some(i) = bindings.iter().position(|x| x.binding == binding::TEXTURES) {
        flags[i] = vk::DescriptorBindingFlags::PARTIALLY_BOUND;
    }
    let mut flag_info =
        vk::DescriptorSetLayoutBindingFlagsCreateInfo::default().binding_flags(&flags);
    let info = vk::DescriptorSetLayoutCreateInfo::default()
        .bindings(&bindings)
        .push_next(&mut flag_info);
    unsafe { ctx.device.create_descriptor_set_layout(&info, None) }
        .vk("vkCreateDescriptorSetLayout")
}

pub fn tracing_pool(
    ctx: &GpuContext,
    texture_count: u32,
    sets: u32,
) -> GpuResult<vk::DescriptorPool> {
    let sizes = [
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::ACCELERATION_STRUCTURE_KHR,
            descriptor_count: sets,
        },
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::UNIFORM_BUFFER,
            descriptor_count: sets,
        },
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::STORAGE_BUFFER,
            descriptor_count: 10 * sets,
        },
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::STORAGE_IMAGE,
            descriptor_count: 11 * sets,
        },
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            descriptor_count: (texture_count.max(1) + 2) * sets,
        },
    ];
    let info = vk::DescriptorPoolCreateInfo::default()
        .max_sets(sets)
        .pool_sizes(&sizes);
    unsafe { ctx.device.create_descriptor_pool(&info, None) }.vk("vkCreateDescriptorPool")
}

pub fn pipeline_layout(
    ctx: &GpuContext,
    set_layout: vk::DescriptorSetLayout,
    push_bytes: u32,
) -> GpuResult<vk::PipelineLayout> {
    let ranges = [vk::PushConstantRange {
        stage_flags: vk::ShaderStageFlags::ALL,
        offset: 0,
        size: push_bytes,
    }];
    let layouts = [set_layout];
    let info = vk::PipelineLayoutCreateInfo::default()
        .set_layouts(&layouts)
        .push_constant_ranges(&ranges);
    unsafe { ctx.device.create_pipeline_layout(&info, None) }.vk("vkCreatePipelineLayout")
}

/// Specialization constant ids, as named in `shaders/include/features.glsl`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
enum SpecId {
    AlphaTest = 0,
    EnvMap = 1,
    EmissiveTriangles = 2,
    PunctualLights = 3,
    Textures = 4,
    NormalMaps = 5,
    Mirrors = 6,
    Clearcoat = 7,
    Transmission = 8,
    Volume = 9,
    Sheen = 10,
    Iridescence = 11,
    Anisotropy = 12,
    SpecularLobes = 13,
    Profile = 14,
}

impl SpecId {
    const ALL: [SpecId; 15] = [
        SpecId::AlphaTest,
        SpecId::EnvMap,
        SpecId::EmissiveTriangles,
        SpecId::PunctualLights,
        SpecId::Textures,
        SpecId::NormalMaps,
        SpecId::Mirrors,
        SpecId::Clearcoat,
        SpecId::Transmission,
        SpecId::Volume,
        SpecId::Sheen,
        SpecId::Iridescence,
        SpecId::Anisotropy,
        SpecId::SpecularLobes,
        SpecId::Profile,
    ];

    /// The GLSL name of the id's `#define` (`SC_ID_...`).
    #[cfg(test)]
    fn glsl_name(self) -> &'static str {
        match self {
            SpecId::AlphaTest => "SC_ID_ALPHA_TEST",
            SpecId::EnvMap => "SC_ID_ENV_MAP",
            SpecId::EmissiveTriangles => "SC_ID_EMISSIVE_TRIANGLES",
            SpecId::PunctualLights => "SC_ID_PUNCTUAL_LIGHTS",
            SpecId::Textures => "SC_ID_TEXTURES",
            SpecId::NormalMaps => "SC_ID_NORMAL_MAPS",
            SpecId::Mirrors => "SC_ID_MIRRORS",
            SpecId::Clearcoat => "SC_ID_CLEARCOAT",
            SpecId::Transmission => "SC_ID_TRANSMISSION",
            SpecId::Volume => "SC_ID_VOLUME",
            SpecId::Sheen => "SC_ID_SHEEN",
            SpecId::Iridescence => "SC_ID_IRIDESCENCE",
            SpecId::Anisotropy => "SC_ID_ANISOTROPY",
            SpecId::SpecularLobes => "SC_ID_SPECULAR_LOBES",
            SpecId::Profile => "SC_ID_PROFILE",
        }
    }

    fn value(self, f: &SceneFeatures) -> bool {
        match self {
            SpecId::AlphaTest => f.alpha_test,
            SpecId::EnvMap => f.env_map,
            SpecId::EmissiveTriangles => f.emissive_triangles,
            SpecId::PunctualLights => f.punctual_lights,
            SpecId::Textures => f.textures,
            SpecId::NormalMaps => f.normal_maps,
            SpecId::Mirrors => f.mirrors,
            SpecId::Clearcoat => f.clearcoat,
            SpecId::Transmission => f.transmission,
            SpecId::Volume => f.volume,
            SpecId::Sheen => f.sheen,
            SpecId::Iridescence => f.iridescence,
            SpecId::Anisotropy => f.anisotropy,
            SpecId::SpecularLobes => f.specular_lobes,
            SpecId::Profile => f.profile,
        }
    }
}

/// Specialization data for the feature switches, one entry per [`SpecId`].
struct Specialization {
    data: [u32; SpecId::ALL.len()],
    entries: [vk::SpecializationMapEntry; SpecId::ALL.len()],
}

impl Specialization {
    fn new(f: SceneFeatures) -> Self {
        let data = SpecId::ALL.map(|id| id.value(&f) as u32);
        let entries = std::array::from_fn(|i| vk::SpecializationMapEntry {
            constant_id: SpecId::ALL[i] as u32,
            offset: (i * 4) as u32,
            size: 4,
        });
        Self { data, entries }
    }
    fn info(&self) -> vk::SpecializationInfo<'_> {
        vk::SpecializationInfo::default()
            .map_entries(&self.entries)
            .data(bytemuck::cast_slice(&self.data))
    }
}

pub fn compute_pipeline(
    ctx: &GpuContext,
    layout: vk::PipelineLayout,
    shader: ShaderStage,
    features: SceneFeatures,
) -> GpuResult<vk::Pipeline> {
    let spec = Specialization::new(features);
    crate::gpu::create_compute_pipeline(ctx, shader.name, shader.spirv, layout, Some(&spec.info()))
}

/// A ray-tracing pipeline with its shader binding table:
/// raygen, one miss, one hit group (closest hit + any hit).
pub struct RtPipeline {
    pub pipeline: vk::Pipeline,
    /// The table `regions` point into: held only to keep it alive.
    #[allow(dead_code)]
    sbt: Buffer,
    /// raygen, miss, hit, callable.
    pub regions: [vk::StridedDeviceAddressRegionKHR; 4],
}

pub struct RtShaders {
    pub raygen: ShaderStage,
    pub miss: ShaderStage,
    pub closest_hit: ShaderStage,
    pub any_hit: ShaderStage,
}

fn align_up(v: u64, a: u64) -> u64 {
    v.div_ceil(a) * a
}

pub fn rt_pipeline(
    ctx: &GpuContext,
    layout: vk::PipelineLayout,
    shaders: &RtShaders,
    features: SceneFeatures,
) -> GpuResult<RtPipeline> {
    let rt = ctx
        .rt_pipeline
        .as_ref()
        .ok_or_else(|| GpuError::BackendUnsupported {
            requested: "pipeline",
            device: ctx.caps.device_name.clone(),
            reason: "VK_KHR_ray_tracing_pipeline is not enabled".into(),
        })?;
    let stages_src = [
        (shaders.raygen, vk::ShaderStageFlags::RAYGEN_KHR),
        (shaders.miss, vk::ShaderStageFlags::MISS_KHR),
        (shaders.closest_hit, vk::ShaderStageFlags::CLOSEST_HIT_KHR),
        (shaders.any_hit, vk::ShaderStageFlags::ANY_HIT_KHR),
    ];
    let mut modules = Vec::new();
    for (s, _) in &stages_src {
        match create_shader_module(ctx, *s) {
            Ok(m) => modules.push(m),
            Err(e) => {
                for m in modules {
                    unsafe { ctx.device.destroy_shader_module(m, None) };
                }
                return Err(e);
            }
        }
    }
    let spec = Specialization::new(features);
    let spec_info = spec.info();
    let stages: Vec<vk::PipelineShaderStageCreateInfo> = stages_src
        .iter()
        .zip(&modules)
        .map(|((_, flag), m)| {
            vk::PipelineShaderStageCreateInfo::default()
                .stage(*flag)
                .module(*m)
                .name(c"main")
                .specialization_info(&spec_info)
        })
        .collect();
    let general = |i: u32| {
        vk::RayTracingShaderGroupCreateInfoKHR::default()
            .ty(vk::RayTracingShaderGroupTypeKHR::GENERAL)
            .general_shader(i)
            .closest_hit_shader(vk::SHADER_UNUSED_KHR)
            .any_hit_shader(vk::SHADER_UNUSED_KHR)
            .intersection_shader(vk::SHADER_UNUSED_KHR)
    };
    let groups = [
        general(0),
        general(1),
        vk::RayTracingShaderGroupCreateInfoKHR::default()
            .ty(vk::RayTracingShaderGroupTypeKHR::TRIANGLES_HIT_GROUP)
            .general_shader(vk::SHADER_UNUSED_KHR)
            .closest_hit_shader(2)
            .any_hit_shader(3)
            .intersection_shader(vk::SHADER_UNUSED_KHR),
    ];
    let info = [vk::RayTracingPipelineCreateInfoKHR::default()
        .stages(&stages)
        .groups(&groups)
        .max_pipeline_ray_recursion_depth(1)
        .layout(layout)];
    let result = unsafe {
        rt.create_ray_tracing_pipelines(
            vk::DeferredOperationKHR::null(),
            ctx.pipeline_cache(),
            &info,
            None,
        )
    };
    for m in modules {
        unsafe { ctx.device.destroy_shader_module(m, None) };
    }
    let pipeline = result.map(|p| p[0]).map_err(|(_, e)| GpuError::Vk {
        call: "vkCreateRayTracingPipelinesKHR",
        result: e,
    })?;

    // Shader binding table: handle size and alignments are the device's
    // (32/32 on lavapipe, 32/64 on NVIDIA); never assumed.
    let handle_size = ctx.caps.shader_group_handle_size as u64;
    let handle_align = ctx.caps.shader_group_handle_alignment as u64;
    let base_align = ctx.caps.shader_group_base_alignment as u64;
    let stride = align_up(handle_size, handle_align);
    let region_size = align_up(stride, base_align);
    let group_count = groups.len() as u32;
    let handles = match unsafe {
        rt.get_ray_tracing_shader_group_handles(
            pipeline,
            0,
            group_count,
            (handle_size * group_count as u64) as usize,
        )
    } {
        Ok(h) => h,
        Err(e) => {
            unsafe { ctx.device.destroy_pipeline(pipeline, None) };
            return Err(GpuError::Vk {
                call: "vkGetRayTracingShaderGroupHandlesKHR",
                result: e,
            });
        }
    };
    let mut table = vec![0u8; (region_size * 3) as usize];
    for g in 0..3usize {
        let src = &handles[g * handle_size as usize..(g + 1) * handle_size as usize];
        let dst = g * region_size as usize;
        table[dst..dst + handle_size as usize].copy_from_slice(src);
    }
    let mut sbt = match Buffer::with_alignment(
        ctx,
        "shader binding table",
        table.len() as u64,
        vk::BufferUsageFlags::SHADER_BINDING_TABLE_KHR,
        MemoryLocation::CpuToGpu,
        base_align,
    ) {
        Ok(b) => b,
        Err(e) => {
            unsafe { ctx.device.destroy_pipeline(pipeline, None) };
            return Err(e);
        }
    };
    sbt.write(0, &table);
    let base = sbt.address;
    debug_assert_eq!(base % base_align, 0);
    let region = |i: u64, size: u64| vk::StridedDeviceAddressRegionKHR {
        device_address: base + i * region_size,
        stride: if i == 0 { region_size } else { stride },
        size,
    };
    let regions = [
        region(0, region_size),
        region(1, stride),
        region(2, stride),
        vk::StridedDeviceAddressRegionKHR::default(),
    ];
    Ok(RtPipeline {
        pipeline,
        sbt,
        regions,
    })
}

/// A tracing pass on either backend: a compute pipeline with ray queries, or a
/// ray-tracing pipeline (ray generation + the shared miss/hit shaders).
pub enum TraceKernel {
    Compute(vk::Pipeline),
    RayTracing(Box<RtPipeline>),
}

/// A [`TraceKernel`] kept in the context's shared store, with the layout it
/// was created with (its own copy of the tracing layout: a renderer binds
/// the kernel with its own, identically defined one, which Vulkan accepts as
/// compatible).
pub struct SharedTraceKernel {
    kernel: TraceKernel,
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
}

impl std::ops::Deref for SharedTraceKernel {
    type Target = TraceKernel;
    fn deref(&self) -> &TraceKernel {
        &self.kernel
    }
}

impl crate::gpu::SharedObject for SharedTraceKernel {
    fn destroy(&self, ctx: &GpuContext) {
        unsafe {
            match &self.kernel {
                TraceKernel::Compute(p) => ctx.device.destroy_pipeline(*p, None),
                // Its shader binding table frees itself when the store drops it.
                TraceKernel::RayTracing(rt) => ctx.device.destroy_pipeline(rt.pipeline, None),
            }
            ctx.device.destroy_pipeline_layout(self.layout, None);
            ctx.device
                .destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

impl TraceKernel {
    /// The kernel for `compute` (query backend) or `raygen` (pipeline
    /// backend) specialised to `features`, for the tracing layout of
    /// [`tracing_set_layout`]`(texture_count)` and [`pipeline_layout`] with
    /// `push_bytes` of constants. Compiled once per context and shared by
    /// every renderer that asks for the same kernel: on lavapipe compiling a
    /// path-tracing kernel is 2.5 s, nearly all of a renderer's creation, and
    /// a renderer made again (another denoiser, a scene with the same
    /// features, the next test) would compile the same code again.
    pub fn shared(
        ctx: &GpuContext,
        texture_count: u32,
        push_bytes: u32,
        backend: crate::gpu::Backend,
        compute: ShaderStage,
        raygen: ShaderStage,
        features: SceneFeatures,
    ) -> GpuResult<std::sync::Arc<SharedTraceKernel>> {
        let shader = match backend {
            crate::gpu::Backend::Query => compute,
            crate::gpu::Backend::Pipeline => raygen,
        };
        // Everything the pipeline is made from: the shader (embedded, so its
        // address names its bytes), the backend, the specialization and the
        // layout's two parameters.
        let mut key = Vec::with_capacity(128);
        key.extend_from_slice(shader.name.as_bytes());
        key.push(0);
        key.extend_from_slice(&(shader.spirv.as_ptr() as usize).to_le_bytes());
        key.extend_from_slice(&shader.spirv.len().to_le_bytes());
        key.push(matches!(backend, crate::gpu::Backend::Pipeline) as u8);
        key.extend_from_slice(bytemuck::cast_slice(&Specialization::new(features).data));
        key.extend_from_slice(&texture_count.to_le_bytes());
        key.extend_from_slice(&push_bytes.to_le_bytes());
        ctx.shared(key, || {
            let set_layout = tracing_set_layout(ctx, texture_count)?;
            let layout = match pipeline_layout(ctx, set_layout, push_bytes) {
                Ok(l) => l,
                Err(e) => {
                    unsafe { ctx.device.destroy_descriptor_set_layout(set_layout, None) };
                    return Err(e);
                }
            };
            let kernel = match backend {
                crate::gpu::Backend::Query => {
                    compute_pipeline(ctx, layout, compute, features).map(TraceKernel::Compute)
                }
                crate::gpu::Backend::Pipeline => rt_pipeline(
                    ctx,
                    layout,
                    &RtShaders {
                        raygen,
                        miss: crate::shaders::MISS_RMISS,
                        closest_hit: crate::shaders::HIT_RCHIT,
                        any_hit: crate::shaders::ALPHA_RAHIT,
                    },
                    features,
                )
                .map(|rt| TraceKernel::RayTracing(Box::new(rt))),
            };
            match kernel {
                Ok(kernel) => Ok(SharedTraceKernel {
                    kernel,
                    set_layout,
                    layout,
                }),
                Err(e) => {
                    unsafe {
                        ctx.device.destroy_pipeline_layout(layout, None);
                        ctx.device.destroy_descriptor_set_layout(set_layout, None);
                    }
                    Err(e)
                }
            }
        })
    }

    /// The graph work that runs the kernel over `size` pixels.
    pub fn work<'a>(
        &'a self,
        layout: vk::PipelineLayout,
        set: vk::DescriptorSet,
        push: &'a [u8],
        size: [u32; 2],
    ) -> crate::gpu::graph::Work<'a> {
        match self {
            TraceKernel::Compute(pipeline) => crate::gpu::graph::Work::Dispatch {
                pipeline: *pipeline,
                layout,
                set,
                push,
                groups: [size[0].div_ceil(8), size[1].div_ceil(8), 1],
            },
            TraceKernel::RayTracing(rt) => crate::gpu::graph::Work::TraceRays {
                pipeline: rt.pipeline,
                layout,
                set,
                push,
                regions: &rt.regions,
                size,
            },
        }
    }
}

/// Compute passes that share one descriptor set of storage images (bindings
/// `0..count`) and one push-constant block: the post and display passes.
/// A pass's storage images in binding order (binding i is the i-th, as the
/// shader declares them): the one list its descriptor set is written from
/// ([`StorageImageKernels::write`]) and its frame-graph uses are declared
/// from ([`StorageBindings::declare`]), so a pass states each image once.
#[derive(Default)]
pub struct StorageBindings<'a> {
    images: Vec<(&'a Image, ImageUse)>,
}

impl<'a> StorageBindings<'a> {
    /// The next binding: `image`, used as `usage`.
    pub fn bind(mut self, image: &'a Image, usage: ImageUse) -> Self {
        self.images.push((image, usage));
        self
    }

    /// How many bindings.
    pub fn len(&self) -> u32 {
        self.images.len() as u32
    }

    /// `pass` with each bound image's use declared (an image bound at
    /// several bindings once, with its first use: every bound image is in
    /// GENERAL while the set is used).
    pub fn declare(&self, mut pass: Pass<'a>) -> Pass<'a> {
        let mut seen = std::collections::HashSet::new();
        for &(image, usage) in &self.images {
            if seen.insert(image.raw) {
                pass = pass.image(image, usage);
            }
        }
        pass
    }
}

pub struct StorageImageKernels {
    /// Storage images in the set (bindings 0..count).
    pub count: u32,
    pub set_layout: vk::DescriptorSetLayout,
    pub pool: vk::DescriptorPool,
    /// One set per frame in flight ([`GpuContext::frames_in_flight`]): a
    /// pass that binds other images each frame writes the next one
    /// ([`Self::write_next`]) while earlier frames may still read theirs.
    sets: Vec<vk::DescriptorSet>,
    current: usize,
    pub layout: vk::PipelineLayout,
    /// One per shader given to `new`, in that order.
    pub pipelines: Vec<vk::Pipeline>,
}

impl StorageImageKernels {
    pub fn new(
        ctx: &GpuContext,
        count: u32,
        push_bytes: u32,
        shaders: &[ShaderStage],
        features: SceneFeatures,
    ) -> GpuResult<Self> {
        let mut k = Self {
            count,
            set_layout: vk::DescriptorSetLayout::null(),
            pool: vk::DescriptorPool::null(),
            sets: Vec::new(),
            current: 0,
            layout: vk::PipelineLayout::null(),
            pipelines: Vec::new(),
        };
        // On failure, what was made is destroyed (null handles are ignored).
        match k.build(ctx, count, push_bytes, shaders, features) {
            Ok(()) => Ok(k),
            Err(e) => {
                k.destroy(ctx);
                Err(e)
            }
        }
    }

    fn build(
        &mut self,
        ctx: &GpuContext,
        count: u32,
        push_bytes: u32,
        shaders: &[ShaderStage],
        features: SceneFeatures,
    ) -> GpuResult<()> {
        let d = &ctx.device;
        let bindings: Vec<vk::DescriptorSetLayoutBinding> = (0..count)
            .map(|i| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i)
                    .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        self.set_layout = unsafe {
            d.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                None,
            )
        }
        .vk("vkCreateDescriptorSetLayout")?;
        let frames = ctx.frames_in_flight();
        let sizes = [vk::DescriptorPoolSize {
            ty: vk::DescriptorType::STORAGE_IMAGE,
            descriptor_count: count * frames,
        }];
        self.pool = unsafe {
            d.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(frames)
                    .pool_sizes(&sizes),
                None,
            )
        }
        .vk("vkCreateDescriptorPool")?;
        let layouts = vec![self.set_layout; frames as usize];
        self.sets = unsafe {
            d.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(self.pool)
                    .set_layouts(&layouts),
            )
        }
        .vk("vkAllocateDescriptorSets")?;
        self.layout = pipeline_layout(ctx, self.set_layout, push_bytes)?;
        for shader in shaders {
            let p = compute_pipeline(ctx, self.layout, *shader, features)?;
            self.pipelines.push(p);
        }
        Ok(())
    }

    /// The set the next dispatch binds.
    pub fn set(&self) -> vk::DescriptorSet {
        self.sets[self.current]
    }

    /// Points every set at `bindings` (binding i at the i-th image; they must
    /// be as many as the set has), for bindings that stay from frame to
    /// frame; written while no frame that uses the sets is in flight.
    pub fn write(&self, ctx: &GpuContext, bindings: &StorageBindings) -> GpuResult<()> {
        for &set in &self.sets {
            self.write_set(ctx, set, bindings)?;
        }
        Ok(())
    }

    /// Moves on to the next set and points it at `bindings`, for a pass
    /// whose images change from frame to frame: the sets of the other frames
    /// in flight stay as they were.
    pub fn write_next(&mut self, ctx: &GpuContext, bindings: &StorageBindings) -> GpuResult<()> {
        self.current = (self.current + 1) % self.sets.len();
        self.write_set(ctx, self.set(), bindings)
    }

    fn write_set(
        &self,
        ctx: &GpuContext,
        set: vk::DescriptorSet,
        bindings: &StorageBindings,
    ) -> GpuResult<()> {
        if bindings.len() != self.count {
            return Err(GpuError::Unsupported(format!(
                "{} storage images bound to a set of {}",
                bindings.len(),
                self.count
            )));
        }
        bindings
            .images
            .iter()
            .enumerate()
            .fold(DescriptorWriter::default(), |w, (i, (image, _))| {
                w.storage_image(i as u32, image.view)
            })
            .apply(ctx, set);
        Ok(())
    }

    /// The caller waits for the GPU first.
    pub fn destroy(&mut self, ctx: &GpuContext) {
        unsafe {
            for p in self.pipelines.drain(..) {
                ctx.device.destroy_pipeline(p, None);
            }
            ctx.device.destroy_pipeline_layout(self.layout, None);
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device
                .destroy_descriptor_set_layout(self.set_layout, None);
        }
        self.layout = vk::PipelineLayout::null();
        self.pool = vk::DescriptorPool::null();
        self.set_layout = vk::DescriptorSetLayout::null();
    }
}

#[cfg(test)]
mod tests {
    use super::SpecId;

    /// The ids agree with the `#define SC_ID_... n` lines of features.glsl,
    /// and every id there has a Rust name.
    #[test]
    fn spec_ids_match_the_glsl_defines() {
        let glsl = include_str!("../../shaders/include/features.glsl");
        let defines: Vec<(&str, u32)> = glsl
            .lines()
            .filter_map(|l| {
                let mut w = l.split_whitespace();
                match (w.next(), w.next(), w.next()) {
                    (Some("#define"), Some(name), Some(v)) if name.starts_with("SC_ID_") => {
                        Some((name, v.parse().expect("a numeric id")))
                    }
                    _ => None,
                }
            })
            .collect();
        assert_eq!(defines.len(), SpecId::ALL.len());
        for id in SpecId::ALL {
            assert!(
                defines.contains(&(id.glsl_name(), id as u32)),
                "{id:?}: {} = {} not in features.glsl",
                id.glsl_name(),
                id as u32
            );
        }
    }
}
