//! Shader modules and descriptor-writing helpers shared by every pass.
use super::{GpuContext, GpuError, GpuResult, VkContext};
use ash::vk;

/// A compiled SPIR-V blob with its name (for error messages).
#[derive(Clone, Copy)]
pub struct ShaderStage {
    /// The shader's file name.
    pub name: &'static str,
    /// Its SPIR-V.
    pub spirv: &'static [u8],
}

impl std::fmt::Debug for ShaderStage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ShaderStage({}, {} bytes)", self.name, self.spirv.len())
    }
}

/// A shader module of `shader`'s SPIR-V.
pub fn create_shader_module(ctx: &GpuContext, shader: ShaderStage) -> GpuResult<vk::ShaderModule> {
    create_shader_module_from(ctx, shader.name, shader.spirv)
}

/// A shader module from SPIR-V bytes (checked for size and magic number).
pub fn create_shader_module_from(
    ctx: &GpuContext,
    name: &str,
    spirv: &[u8],
) -> GpuResult<vk::ShaderModule> {
    if spirv.len() % 4 != 0 || spirv.len() < 20 {
        return Err(GpuError::Spirv(name.into()));
    }
    let words: Vec<u32> = spirv
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    if words[0] != 0x0723_0203 {
        return Err(GpuError::Spirv(name.into()));
    }
    let info = vk::ShaderModuleCreateInfo::default().code(&words);
    unsafe { ctx.device.create_shader_module(&info, None) }.vk("vkCreateShaderModule")
}

/// A compute pipeline of the SPIR-V's `main` on `layout`, specialised by
/// `specialization` where given, through the context's pipeline cache (the
/// shader module lives only while the pipeline is made).
pub(crate) fn create_compute_pipeline(
    ctx: &GpuContext,
    name: &str,
    spirv: &[u8],
    layout: vk::PipelineLayout,
    specialization: Option<&vk::SpecializationInfo>,
) -> GpuResult<vk::Pipeline> {
    let module = create_shader_module_from(ctx, name, spirv)?;
    let mut stage = vk::PipelineShaderStageCreateInfo::default()
        .stage(vk::ShaderStageFlags::COMPUTE)
        .module(module)
        .name(c"main");
    if let Some(s) = specialization {
        stage = stage.specialization_info(s);
    }
    let info = [vk::ComputePipelineCreateInfo::default()
        .stage(stage)
        .layout(layout)];
    let result = unsafe {
        ctx.device
            .create_compute_pipelines(ctx.pipeline_cache(), &info, None)
    };
    unsafe { ctx.device.destroy_shader_module(module, None) };
    result
        .map(|p| p[0])
        .map_err(|(_, e)| e)
        .vk("vkCreateComputePipelines")
}

/// Collects descriptor writes; keeps the info arrays alive until `apply`.
#[derive(Default)]
pub struct DescriptorWriter {
    buffers: Vec<(u32, vk::DescriptorType, vk::DescriptorBufferInfo)>,
    images: Vec<(u32, vk::DescriptorType, Vec<vk::DescriptorImageInfo>)>,
    accels: Vec<(u32, vk::AccelerationStructureKHR)>,
}

impl DescriptorWriter {
    /// A storage buffer at `binding`.
    pub fn storage_buffer(mut self, binding: u32, buffer: vk::Buffer) -> Self {
        self.buffers.push((
            binding,
            vk::DescriptorType::STORAGE_BUFFER,
            vk::DescriptorBufferInfo {
                buffer,
                offset: 0,
                range: vk::WHOLE_SIZE,
            },
        ));
        self
    }

    /// A uniform buffer at `binding`.
    pub fn uniform_buffer(mut self, binding: u32, buffer: vk::Buffer) -> Self {
        self.buffers.push((
            binding,
            vk::DescriptorType::UNIFORM_BUFFER,
            vk::DescriptorBufferInfo {
                buffer,
                offset: 0,
                range: vk::WHOLE_SIZE,
            },
        ));
        self
    }

    /// A storage image (GENERAL) at `binding`.
    pub fn storage_image(mut self, binding: u32, view: vk::ImageView) -> Self {
        self.images.push((
            binding,
            vk::DescriptorType::STORAGE_IMAGE,
            vec![vk::DescriptorImageInfo {
                sampler: vk::Sampler::null(),
                image_view: view,
                image_layout: vk::ImageLayout::GENERAL,
            }],
        ));
        self
    }

    /// Combined image samplers (SHADER_READ_ONLY_OPTIMAL) at `binding`, from
    /// array element 0.
    pub fn sampled_images(mut self, binding: u32, images: &[(vk::ImageView, vk::Sampler)]) -> Self {
        if images.is_empty() {
            return self;
        }
        self.images.push((
            binding,
            vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            images
                .iter()
                .map(|(v, s)| vk::DescriptorImageInfo {
                    sampler: *s,
                    image_view: *v,
                    image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                })
                .collect(),
        ));
        self
    }

    /// Sampled images without a sampler (NRD binds samplers separately), in
    /// SHADER_READ_ONLY_OPTIMAL, at consecutive array elements of one binding each.
    pub fn sampled_image(mut self, binding: u32, view: vk::ImageView) -> Self {
        self.images.push((
            binding,
            vk::DescriptorType::SAMPLED_IMAGE,
            vec![vk::DescriptorImageInfo {
                sampler: vk::Sampler::null(),
                image_view: view,
                image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            }],
        ));
        self
    }

    /// A uniform buffer range.
    pub fn uniform_buffer_range(
        mut self,
        binding: u32,
        buffer: vk::Buffer,
        offset: u64,
        range: u64,
    ) -> Self {
        self.buffers.push((
            binding,
            vk::DescriptorType::UNIFORM_BUFFER,
            vk::DescriptorBufferInfo {
                buffer,
                offset,
                range,
            },
        ));
        self
    }

    /// An acceleration structure at `binding`.
    pub fn acceleration_structure(
        mut self,
        binding: u32,
        tlas: vk::AccelerationStructureKHR,
    ) -> Self {
        self.accels.push((binding, tlas));
        self
    }

    /// Writes every binding into `set`.
    pub fn apply(self, ctx: &GpuContext, set: vk::DescriptorSet) {
        let mut writes = Vec::new();
        let accel_handles: Vec<[vk::AccelerationStructureKHR; 1]> =
            self.accels.iter().map(|(_, a)| [*a]).collect();
        let mut accel_infos: Vec<vk::WriteDescriptorSetAccelerationStructureKHR> = accel_handles
            .iter()
            .map(|h| {
                vk::WriteDescriptorSetAccelerationStructureKHR::default().acceleration_structures(h)
            })
            .collect();
        for (binding, ty, info) in &self.buffers {
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(*binding)
                    .descriptor_type(*ty)
                    .buffer_info(std::slice::from_ref(info)),
            );
        }
        for (binding, ty, infos) in &self.images {
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(*binding)
                    .descriptor_type(*ty)
                    .image_info(infos),
            );
        }
        for ((binding, _), info) in self.accels.iter().zip(accel_infos.iter_mut()) {
            let mut w = vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(*binding)
                .descriptor_type(vk::DescriptorType::ACCELERATION_STRUCTURE_KHR)
                .push_next(info);
            w.descriptor_count = 1;
            writes.push(w);
        }
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
    }
}
