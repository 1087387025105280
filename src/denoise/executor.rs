//! Runs NRD-shaped denoiser descriptions on Vulkan.
//!
//! Binding rules (NRD 4.17's SPIR-V offsets s=0, b=2, u=3, t=20):
//! set 0 holds a dispatch's resources — storage images at bindings 3.. and
//! sampled images at 20.., in the order the dispatch lists them (textures
//! first, then storage textures); set 1 holds the nearest-clamp sampler (0),
//! the linear-clamp sampler (1) and the constant buffer (2).
use crate::gpu::graph::{BufferUse, FrameGraph, ImageUse, Pass, Work};
use crate::gpu::{
    create_compute_pipeline, Buffer, DescriptorWriter, GpuContext, GpuError, GpuResult, Image,
    ShaderStage, VkContext,
};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::borrow::Cow;
use std::collections::HashMap;
use std::sync::Arc;

pub const STORAGE_BINDING_OFFSET: u32 = 3;
pub const TEXTURE_BINDING_OFFSET: u32 = 20;
pub const CONSTANT_BUFFER_BINDING: u32 = 2;

/// One pipeline of a description: its SPIR-V (ours are compiled in; NRD's
/// belong to its instance, so they are copied) and its resource counts.
#[derive(Clone, Debug)]
pub struct PipelineSpec {
    pub name: Cow<'static, str>,
    pub spirv: Cow<'static, [u8]>,
    /// Sampled images the pipeline binds (set 0, from binding 20).
    pub textures: u32,
    /// Storage images it binds (set 0, from binding 3).
    pub storage_textures: u32,
    /// Specialization constants (id, 32-bit value); NRD's pipelines have none.
    pub constants: Vec<(u32, u32)>,
}

impl PipelineSpec {
    /// A pipeline of one of our compiled-in shaders.
    pub fn new(shader: ShaderStage, textures: u32, storage_textures: u32) -> Self {
        Self {
            name: Cow::Borrowed(shader.name),
            spirv: Cow::Borrowed(shader.spirv),
            textures,
            storage_textures,
            constants: Vec::new(),
        }
    }

    /// The same with a specialization constant set.
    pub fn with_constant(mut self, id: u32, value: u32) -> Self {
        self.constants.push((id, value));
        self
    }

    /// Everything the pipeline is made from, as the key of the context's
    /// shared pipelines: the SPIR-V itself (a user's NRD hands its own), the
    /// specialization and the layout's image counts. The name only labels it.
    fn key(&self) -> Vec<u8> {
        let mut key = Vec::with_capacity(self.spirv.len() + 16 + 8 * self.constants.len());
        key.extend_from_slice(&self.textures.to_le_bytes());
        key.extend_from_slice(&self.storage_textures.to_le_bytes());
        key.extend_from_slice(&(self.constants.len() as u32).to_le_bytes());
        for (id, value) in &self.constants {
            key.extend_from_slice(&id.to_le_bytes());
            key.extend_from_slice(&value.to_le_bytes());
        }
        key.extend_from_slice(&self.spirv);
        key
    }
}

/// A pool texture: format and downsample factor against the render size.
#[derive(Clone, Copy, Debug)]
pub struct TextureSpec {
    pub format: vk::Format,
    pub downsample: u16,
}

impl TextureSpec {
    /// A full-resolution texture.
    pub fn full(format: vk::Format) -> Self {
        Self {
            format,
            downsample: 1,
        }
    }

    /// A 1×1 stand-in for a texture a variant's passes declare but never
    /// touch (the specular images of a diffuse-only denoiser): bound, so the
    /// layouts stay those of the full variant, but costing no memory.
    pub fn unused(format: vk::Format) -> Self {
        Self {
            format,
            downsample: u16::MAX,
        }
    }

    /// Whether this is an [`unused`](Self::unused) stand-in.
    pub fn is_unused(&self) -> bool {
        self.downsample == u16::MAX
    }
}

#[derive(Clone, Debug)]
pub struct Description {
    pub pipelines: Vec<PipelineSpec>,
    pub permanent_pool: Vec<TextureSpec>,
    pub transient_pool: Vec<TextureSpec>,
    /// Largest constant-buffer payload of any dispatch, bytes.
    pub constant_buffer_max_size: u32,
}

/// Which image a dispatch names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ResourceRef {
    /// History: kept across frames.
    Permanent(u16),
    /// Scratch within a frame.
    Transient(u16),
    /// An image the caller owns (an IN_* or OUT_* resource), by id.
    User(u32),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Sampled image (NRD DescriptorType::TEXTURE).
    Texture,
    /// Storage image, read and/or written (NRD DescriptorType::STORAGE_TEXTURE).
    StorageTexture,
}

#[derive(Clone, Debug)]
pub struct Dispatch<'a> {
    pub name: &'static str,
    pub pipeline: usize,
    /// Textures first, then storage textures, as NRD lists them.
    pub resources: Vec<(Access, ResourceRef)>,
    pub constants: &'a [u8],
    /// Work groups in x and y.
    pub grid: [u32; 2],
}

/// Set 1 of every pipeline: the two immutable samplers and the constant
/// buffer. One per context ([`GpuContext::shared`]), so that pipelines made
/// for one executor serve every other.
struct Set1Layout {
    samplers: [vk::Sampler; 2],
    layout: vk::DescriptorSetLayout,
}

impl Set1Layout {
    fn new(ctx: &GpuContext) -> GpuResult<Self> {
        let d = &ctx.device;
        let sampler = |filter: vk::Filter| {
            let info = vk::SamplerCreateInfo::default()
                .mag_filter(filter)
                .min_filter(filter)
                .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .max_lod(0.0);
            unsafe { d.create_sampler(&info, None) }.vk("vkCreateSampler")
        };
        let nearest = sampler(vk::Filter::NEAREST)?;
        let linear = match sampler(vk::Filter::LINEAR) {
            Ok(s) => s,
            Err(e) => {
                unsafe { d.destroy_sampler(nearest, None) };
                return Err(e);
            }
        };
        let samplers = [nearest, linear];
        let bindings = [
            vk::DescriptorSetLayoutBinding::default()
                .binding(0)
                .descriptor_type(vk::DescriptorType::SAMPLER)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
                .immutable_samplers(&samplers[0..1]),
            vk::DescriptorSetLayoutBinding::default()
                .binding(1)
                .descriptor_type(vk::DescriptorType::SAMPLER)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
                .immutable_samplers(&samplers[1..2]),
            vk::DescriptorSetLayoutBinding::default()
                .binding(CONSTANT_BUFFER_BINDING)
                .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE),
        ];
        let layout = unsafe {
            d.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                None,
            )
        }
        .vk("vkCreateDescriptorSetLayout");
        match layout {
            Ok(layout) => Ok(Self { samplers, layout }),
            Err(e) => {
                unsafe { samplers.iter().for_each(|s| d.destroy_sampler(*s, None)) };
                Err(e)
            }
        }
    }
}

impl crate::gpu::SharedObject for Set1Layout {
    fn destroy(&self, ctx: &GpuContext) {
        unsafe {
            ctx.device.destroy_descriptor_set_layout(self.layout, None);
            for s in self.samplers {
                ctx.device.destroy_sampler(s, None);
            }
        }
    }
}

/// One pipeline of a description with its layouts. Made once per context for
/// each [`PipelineSpec`] ([`PipelineSpec::key`]) and shared by every executor
/// on it: a denoiser made again (another size, the other denoiser and back, a
/// second renderer) compiles nothing, where compiling a denoiser's dozen
/// kernels costs 0.15 s on lavapipe.
struct PipelineObjects {
    set0_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
    textures: u32,
    storage_textures: u32,
}

impl PipelineObjects {
    fn new(ctx: &GpuContext, spec: &PipelineSpec, set1: &Set1Layout) -> GpuResult<Self> {
        let d = &ctx.device;
        let mut bindings = Vec::new();
        for i in 0..spec.textures {
            bindings.push(
                vk::DescriptorSetLayoutBinding::default()
                    .binding(TEXTURE_BINDING_OFFSET + i)
                    .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE),
            );
        }
        for j in 0..spec.storage_textures {
            bindings.push(
                vk::DescriptorSetLayoutBinding::default()
                    .binding(STORAGE_BINDING_OFFSET + j)
                    .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE),
            );
        }
        let set0_layout = unsafe {
            d.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                None,
            )
        }
        .vk("vkCreateDescriptorSetLayout")?;
        // Filled in as it is made: on an error, what exists so far is
        // destroyed by `destroy`, which skips null handles.
        let mut made = Self {
            set0_layout,
            layout: vk::PipelineLayout::null(),
            pipeline: vk::Pipeline::null(),
            textures: spec.textures,
            storage_textures: spec.storage_textures,
        };
        let result = made.make_pipeline(ctx, spec, set1);
        match result {
            Ok(()) => Ok(made),
            Err(e) => {
                crate::gpu::SharedObject::destroy(&made, ctx);
                Err(e)
            }
        }
    }

    fn make_pipeline(
        &mut self,
        ctx: &GpuContext,
        spec: &PipelineSpec,
        set1: &Set1Layout,
    ) -> GpuResult<()> {
        let d = &ctx.device;
        let set_layouts = [self.set0_layout, set1.layout];
        self.layout = unsafe {
            d.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts),
                None,
            )
        }
        .vk("vkCreatePipelineLayout")?;
        let data: Vec<u32> = spec.constants.iter().map(|c| c.1).collect();
        let entries: Vec<vk::SpecializationMapEntry> = (0..data.len())
            .map(|i| vk::SpecializationMapEntry {
                constant_id: spec.constants[i].0,
                offset: (i * 4) as u32,
                size: 4,
            })
            .collect();
        let specialization = vk::SpecializationInfo::default()
            .map_entries(&entries)
            .data(bytemuck::cast_slice(&data));
        self.pipeline = create_compute_pipeline(
            ctx,
            &spec.name,
            &spec.spirv,
            self.layout,
            Some(&specialization),
        )?;
        Ok(())
    }
}

impl crate::gpu::SharedObject for PipelineObjects {
    fn destroy(&self, ctx: &GpuContext) {
        unsafe {
            if self.pipeline != vk::Pipeline::null() {
                ctx.device.destroy_pipeline(self.pipeline, None);
            }
            if self.layout != vk::PipelineLayout::null() {
                ctx.device.destroy_pipeline_layout(self.layout, None);
            }
            ctx.device
                .destroy_descriptor_set_layout(self.set0_layout, None);
        }
    }
}

pub struct Executor {
    ctx: Arc<GpuContext>,
    pipelines: Vec<Arc<PipelineObjects>>,
    set1: Arc<Set1Layout>,
    permanent: Vec<Image>,
    transient: Vec<Image>,
    /// The frames' constants: one region of `max_dispatches` slots per frame
    /// in flight, used in turn as the descriptor pools are.
    constants: Buffer,
    constant_stride: u64,
    max_dispatches: u32,
    /// One descriptor pool per frame in flight ([`GpuContext::frames_in_flight`]):
    /// a frame's sets are reset only when the frame that used them has run.
    pools: Vec<vk::DescriptorPool>,
    /// The pool and constant region the next recorded frame takes.
    slot: usize,
    pub width: u32,
    pub height: u32,
}

/// Pool images are sampled and written as storage images.
fn check_pool_format(
    ctx: &GpuContext,
    pool: &'static str,
    index: usize,
    format: vk::Format,
) -> GpuResult<()> {
    // SAFETY: a valid physical device of this instance.
    let props = unsafe {
        ctx.instance
            .get_physical_device_format_properties(ctx.physical_device, format)
    };
    let need = vk::FormatFeatureFlags::SAMPLED_IMAGE | vk::FormatFeatureFlags::STORAGE_IMAGE;
    if props.optimal_tiling_features.contains(need) {
        Ok(())
    } else {
        Err(GpuError::PoolFormat {
            pool,
            index,
            format,
            device: ctx.caps.device_name.clone(),
        })
    }
}

fn pool_extent(width: u32, height: u32, downsample: u16) -> vk::Extent2D {
    let d = downsample.max(1) as u32;
    vk::Extent2D {
        width: width.div_ceil(d),
        height: height.div_ceil(d),
    }
}

impl Executor {
    pub fn new(
        ctx: Arc<GpuContext>,
        desc: &Description,
        width: u32,
        height: u32,
        max_dispatches: u32,
    ) -> GpuResult<Self> {
        if width == 0 || height == 0 || max_dispatches == 0 {
            return Err(GpuError::Unsupported(
                "executor needs a positive size and dispatch count".into(),
            ));
        }
        // Before anything is created: a pool the device cannot sample and
        // write is an error naming it, not a validation error at vkCreateImage.
        let pools = [
            ("permanent", &desc.permanent_pool),
            ("transient", &desc.transient_pool),
        ];
        for (pool, entries) in pools {
            for (i, t) in entries.iter().enumerate() {
                check_pool_format(&ctx, pool, i, t.format)?;
            }
        }
        let d = &ctx.device;
        let set1 = ctx.shared(Vec::new(), || Set1Layout::new(&ctx))?;
        let props = unsafe {
            ctx.instance
                .get_physical_device_properties(ctx.physical_device)
        };
        let align = props.limits.min_uniform_buffer_offset_alignment.max(16);
        let constant_stride =
            (desc.constant_buffer_max_size.max(16) as u64).div_ceil(align) * align;
        let frames = ctx.frames_in_flight() as u64;
        let constants = Buffer::new(
            &ctx,
            "denoiser constants",
            constant_stride * max_dispatches as u64 * frames,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let max_textures: u32 = desc.pipelines.iter().map(|p| p.textures).max().unwrap_or(0);
        let max_storage: u32 = desc
            .pipelines
            .iter()
            .map(|p| p.storage_textures)
            .max()
            .unwrap_or(0);
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLED_IMAGE,
                descriptor_count: (max_textures.max(1)) * max_dispatches,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_IMAGE,
                descriptor_count: (max_storage.max(1)) * max_dispatches,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLER,
                descriptor_count: 2 * max_dispatches,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::UNIFORM_BUFFER,
                descriptor_count: max_dispatches,
            },
        ];
        let mut ex = Self {
            ctx: ctx.clone(),
            pipelines: Vec::new(),
            set1,
            permanent: Vec::new(),
            transient: Vec::new(),
            constants,
            constant_stride,
            max_dispatches,
            pools: Vec::new(),
            slot: 0,
            width,
            height,
        };
        // Made one by one into `ex`, so that on a failure Drop destroys those made.
        for _ in 0..frames {
            let pool = unsafe {
                d.create_descriptor_pool(
                    &vk::DescriptorPoolCreateInfo::default()
                        .max_sets(2 * max_dispatches)
                        .pool_sizes(&sizes),
                    None,
                )
            }
            .vk("vkCreateDescriptorPool")?;
            ex.pools.push(pool);
        }
        for spec in &desc.pipelines {
            ex.pipelines
                .push(ctx.shared(spec.key(), || PipelineObjects::new(&ctx, spec, &ex.set1))?);
        }
        let usage = vk::ImageUsageFlags::SAMPLED
            | vk::ImageUsageFlags::STORAGE
            | vk::ImageUsageFlags::TRANSFER_SRC;
        // A stand-in is never written (TextureSpec::unused): the NaN watch
        // must not read its uninitialised texel.
        let pool_image = |name: &str, t: &TextureSpec| -> GpuResult<Image> {
            let img = Image::new(
                &ctx,
                name,
                pool_extent(width, height, t.downsample),
                t.format,
                usage,
                1,
            )?;
            Ok(if t.is_unused() {
                img.with_values(crate::gpu::ValueRange::Unchecked)
            } else {
                img
            })
        };
        for t in &desc.permanent_pool {
            ex.permanent.push(pool_image("permanent pool", t)?);
        }
        for t in &desc.transient_pool {
            ex.transient.push(pool_image("transient pool", t)?);
        }
        Ok(ex)
    }

    /// Device memory of the permanent and transient pools.
    pub fn memory_bytes(&self) -> u64 {
        self.permanent
            .iter()
            .chain(&self.transient)
            .map(Image::memory_bytes)
            .sum()
    }

    pub fn permanent(&self, i: usize) -> Option<&Image> {
        self.permanent.get(i)
    }

    pub fn transient(&self, i: usize) -> Option<&Image> {
        self.transient.get(i)
    }

    /// Records one frame's dispatches into `cmd`; `user` resolves IN_*/OUT_*
    /// ids to the caller's images and `graph` is the caller's frame graph (so
    /// barriers follow from what earlier passes did to those images). The
    /// dispatches' descriptor sets and constants are this frame's own until
    /// [`GpuContext::frames_in_flight`] more frames were recorded.
    pub fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        graph: &mut FrameGraph,
        dispatches: &[Dispatch],
        user: &HashMap<u32, &Image>,
    ) -> GpuResult<()> {
        if dispatches.len() as u32 > self.max_dispatches {
            return Err(GpuError::Unsupported(format!(
                "{} dispatches in a frame, the executor was made for {}",
                dispatches.len(),
                self.max_dispatches
            )));
        }
        let ctx = self.ctx.clone();
        let slot = self.slot;
        let pool = self.pools[slot];
        self.slot = (slot + 1) % self.pools.len();
        unsafe {
            ctx.device
                .reset_descriptor_pool(pool, vk::DescriptorPoolResetFlags::empty())
        }
        .vk("vkResetDescriptorPool")?;
        // Resolve every dispatch's images and write its descriptor sets.
        let mut resolved: Vec<Vec<(Access, &Image)>> = Vec::new();
        let mut sets = Vec::new();
        for (k, disp) in dispatches.iter().enumerate() {
            let p = self.pipelines.get(disp.pipeline).ok_or_else(|| {
                GpuError::Unsupported(format!("{}: no pipeline {}", disp.name, disp.pipeline))
            })?;
            let textures = disp
                .resources
                .iter()
                .filter(|r| r.0 == Access::Texture)
                .count() as u32;
            let storage = disp.resources.len() as u32 - textures;
            if textures != p.textures || storage != p.storage_textures {
                return Err(GpuError::Unsupported(format!(
                    "{}: {textures} textures and {storage} storage textures given, pipeline {} binds {} and {}",
                    disp.name, disp.pipeline, p.textures, p.storage_textures
                )));
            }
            if disp.constants.len() as u64 > self.constant_stride {
                return Err(GpuError::Unsupported(format!(
                    "{}: constant data larger than the description's maximum",
                    disp.name
                )));
            }
            let mut images = Vec::new();
            for (access, r) in &disp.resources {
                let img = match r {
                    ResourceRef::Permanent(i) => self.permanent.get(*i as usize),
                    ResourceRef::Transient(i) => self.transient.get(*i as usize),
                    ResourceRef::User(id) => user.get(id).copied(),
                }
                .ok_or_else(|| {
                    GpuError::Unsupported(format!("{}: resource {r:?} is not available", disp.name))
                })?;
                images.push((*access, img));
            }
            let layouts = [p.set0_layout, self.set1.layout];
            let pair = unsafe {
                ctx.device.allocate_descriptor_sets(
                    &vk::DescriptorSetAllocateInfo::default()
                        .descriptor_pool(pool)
                        .set_layouts(&layouts),
                )
            }
            .vk("vkAllocateDescriptorSets")?;
            let mut w0 = DescriptorWriter::default();
            let (mut t, mut s) = (0u32, 0u32);
            for (access, img) in &images {
                match access {
                    Access::Texture => {
                        w0 = w0.sampled_image(TEXTURE_BINDING_OFFSET + t, img.view);
                        t += 1;
                    }
                    Access::StorageTexture => {
                        w0 = w0.storage_image(STORAGE_BINDING_OFFSET + s, img.view);
                        s += 1;
                    }
                }
            }
            w0.apply(&ctx, pair[0]);
            let offset =
                (slot as u64 * self.max_dispatches as u64 + k as u64) * self.constant_stride;
            self.constants.write(offset as usize, disp.constants);
            DescriptorWriter::default()
                .uniform_buffer_range(
                    CONSTANT_BUFFER_BINDING,
                    self.constants.raw,
                    offset,
                    self.constant_stride,
                )
                .apply(&ctx, pair[1]);
            sets.push(pair);
            resolved.push(images);
        }
        for ((disp, images), pair) in dispatches.iter().zip(&resolved).zip(&sets) {
            let p = &self.pipelines[disp.pipeline];
            let mut pass = Pass::new(
                disp.name,
                Work::DispatchSets {
                    pipeline: p.pipeline,
                    layout: p.layout,
                    sets: [pair[0], pair[1]],
                    groups: [disp.grid[0], disp.grid[1], 1],
                },
            )
            .buffer(self.constants.raw, BufferUse::UniformRead);
            for (access, img) in images {
                pass = pass.image(
                    img,
                    if *access == Access::Texture {
                        ImageUse::Sampled
                    } else {
                        ImageUse::StorageReadWrite
                    },
                );
            }
            graph.record(&ctx, cmd, pass, None);
        }
        Ok(())
    }

    /// Records and submits one frame's dispatches (see [`Executor::record`]).
    pub fn run(
        &mut self,
        graph: &mut FrameGraph,
        dispatches: &[Dispatch],
        user: &HashMap<u32, &Image>,
    ) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        ctx.submit_and_wait(|cmd| self.record(cmd, graph, dispatches, user))
    }

    /// Uploads tightly packed texels into a user image (e.g. a test input).
    pub fn upload(&self, graph: &mut FrameGraph, image: &Image, bytes: &[u8]) -> GpuResult<()> {
        graph.write_image(&self.ctx, image, bytes)
    }

    /// Reads an image's texels back (tightly packed).
    pub fn read(
        &self,
        graph: &mut FrameGraph,
        image: &Image,
        bytes_per_texel: u64,
    ) -> GpuResult<Vec<u8>> {
        graph.read_image(&self.ctx, image, bytes_per_texel)
    }
}

impl Drop for Executor {
    fn drop(&mut self) {
        let ctx = self.ctx.clone();
        ctx.retire();
        for pool in self.pools.drain(..) {
            unsafe { ctx.device.destroy_descriptor_pool(pool, None) };
        }
        // The pool images and the constant buffer free themselves after this;
        // the pipelines and layouts are the context's (see `PipelineObjects`).
    }
}
