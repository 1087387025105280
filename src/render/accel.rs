//! Acceleration structures: one BLAS per mesh (one geometry per primitive),
//! one TLAS with an instance per scene instance.
use crate::gpu::{Buffer, GpuContext, GpuError, GpuResult, VkContext};
use ash::vk;
use gpu_allocator::MemoryLocation;

pub struct AccelStruct {
    pub raw: vk::AccelerationStructureKHR,
    pub address: vk::DeviceAddress,
    pub buffer: Buffer,
}

impl AccelStruct {
    pub fn free(self, ctx: &GpuContext) {
        unsafe { ctx.accel.destroy_acceleration_structure(self.raw, None) };
        self.buffer.free(ctx);
    }
}

/// One triangle geometry of a BLAS.
pub struct TriangleGeometry {
    pub vertex_address: vk::DeviceAddress,
    pub vertex_stride: u64,
    pub vertex_count: u32,
    pub index_address: vk::DeviceAddress,
    pub triangle_count: u32,
    pub opaque: bool,
}

const AS_USAGE: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::ACCELERATION_STRUCTURE_STORAGE_KHR.as_raw()
        | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS.as_raw(),
);

/// Builds an acceleration structure, or rebuilds `existing` in place (its
/// size must suffice; then every descriptor that names it stays valid).
fn build(
    ctx: &GpuContext,
    ty: vk::AccelerationStructureTypeKHR,
    geometries: &[vk::AccelerationStructureGeometryKHR],
    primitive_counts: &[u32],
    name: &str,
    existing: Option<&AccelStruct>,
) -> GpuResult<Option<AccelStruct>> {
    let mut info = vk::AccelerationStructureBuildGeometryInfoKHR::default()
        .ty(ty)
        .flags(vk::BuildAccelerationStructureFlagsKHR::PREFER_FAST_TRACE)
        .mode(vk::BuildAccelerationStructureModeKHR::BUILD)
        .geometries(geometries);
    let mut sizes = vk::AccelerationStructureBuildSizesInfoKHR::default();
    unsafe {
        ctx.accel.get_acceleration_structure_build_sizes(
            vk::AccelerationStructureBuildTypeKHR::DEVICE,
            &info,
            primitive_counts,
            &mut sizes,
        )
    };
    let created = match existing {
        Some(e) => {
            if e.buffer.size < sizes.acceleration_structure_size {
                return Err(GpuError::Unsupported(format!(
                    "{name}: in-place rebuild needs more memory"
                )));
            }
            None
        }
        None => {
            let buffer = Buffer::new(
                ctx,
                name,
                sizes.acceleration_structure_size,
                AS_USAGE,
                MemoryLocation::GpuOnly,
            )?;
            let create = vk::AccelerationStructureCreateInfoKHR::default()
                .buffer(buffer.raw)
                .size(sizes.acceleration_structure_size)
                .ty(ty);
            match unsafe { ctx.accel.create_acceleration_structure(&create, None) }
                .vk("vkCreateAccelerationStructureKHR")
            {
                Ok(raw) => Some(AccelStruct {
                    raw,
                    address: 0,
                    buffer,
                }),
                Err(e) => {
                    buffer.free(ctx);
                    return Err(e);
                }
            }
        }
    };
    let raw = existing
        .or(created.as_ref())
        .map_or(vk::AccelerationStructureKHR::null(), |a| a.raw);
    let fail = |created: Option<AccelStruct>| {
        if let Some(a) = created {
            a.free(ctx);
        }
    };
    // Scratch offsets must honour the device's alignment (8 on lavapipe, 128 on NVIDIA).
    let align = ctx.caps.scratch_alignment;
    let scratch = match Buffer::with_alignment(
        ctx,
        "as scratch",
        sizes.build_scratch_size + align,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::GpuOnly,
        align,
    ) {
        Ok(s) => s,
        Err(e) => {
            fail(created);
            return Err(e);
        }
    };
    let scratch_address = scratch.address.div_ceil(align) * align;
    info = info
        .dst_acceleration_structure(raw)
        .scratch_data(vk::DeviceOrHostAddressKHR {
            device_address: scratch_address,
        });
    let ranges: Vec<vk::AccelerationStructureBuildRangeInfoKHR> = primitive_counts
        .iter()
        .map(|&c| vk::AccelerationStructureBuildRangeInfoKHR::default().primitive_count(c))
        .collect();
    let result = ctx.submit_and_wait(|cmd| {
        unsafe {
            ctx.accel
                .cmd_build_acceleration_structures(cmd, &[info], &[&ranges]);
            let barrier = [vk::MemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::ACCELERATION_STRUCTURE_WRITE_KHR)
                .dst_access_mask(
                    vk::AccessFlags::ACCELERATION_STRUCTURE_READ_KHR | vk::AccessFlags::SHADER_READ,
                )];
            ctx.device.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR,
                vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR
                    | vk::PipelineStageFlags::ALL_COMMANDS,
                vk::DependencyFlags::empty(),
                &barrier,
                &[],
                &[],
            );
        }
        Ok(())
    });
    scratch.free(ctx);
    if let Err(e) = result {
        fail(created);
        return Err(e);
    }
    Ok(created.map(|a| {
        let address = unsafe {
            ctx.accel.get_acceleration_structure_device_address(
                &vk::AccelerationStructureDeviceAddressInfoKHR::default()
                    .acceleration_structure(a.raw),
            )
        };
        AccelStruct { address, ..a }
    }))
}

pub fn build_blas(
    ctx: &GpuContext,
    geometries: &[TriangleGeometry],
    name: &str,
) -> GpuResult<AccelStruct> {
    let geos: Vec<vk::AccelerationStructureGeometryKHR> = geometries
        .iter()
        .map(|g| {
            let tri = vk::AccelerationStructureGeometryTrianglesDataKHR::default()
                .vertex_format(vk::Format::R32G32B32_SFLOAT)
                .vertex_data(vk::DeviceOrHostAddressConstKHR {
                    device_address: g.vertex_address,
                })
                .vertex_stride(g.vertex_stride)
                .max_vertex(g.vertex_count.saturating_sub(1))
                .index_type(vk::IndexType::UINT32)
                .index_data(vk::DeviceOrHostAddressConstKHR {
                    device_address: g.index_address,
                });
            vk::AccelerationStructureGeometryKHR::default()
                .geometry_type(vk::GeometryTypeKHR::TRIANGLES)
                .geometry(vk::AccelerationStructureGeometryDataKHR { triangles: tri })
                .flags(if g.opaque {
                    vk::GeometryFlagsKHR::OPAQUE
                } else {
                    vk::GeometryFlagsKHR::NO_DUPLICATE_ANY_HIT_INVOCATION
                })
        })
        .collect();
    let counts: Vec<u32> = geometries.iter().map(|g| g.triangle_count).collect();
    build(
        ctx,
        vk::AccelerationStructureTypeKHR::BOTTOM_LEVEL,
        &geos,
        &counts,
        name,
        None,
    )?
    .ok_or_else(|| GpuError::Unsupported("BLAS build returned nothing".into()))
}

/// Builds the TLAS; `instances` are (row-major 3x4 transform, BLAS address,
/// custom index). With `existing`, rebuilds it in place (same instance count)
/// and returns None.
pub fn build_tlas(
    ctx: &GpuContext,
    instances: &[([f32; 12], vk::DeviceAddress, u32)],
    existing: Option<&AccelStruct>,
) -> GpuResult<Option<AccelStruct>> {
    let raw: Vec<vk::AccelerationStructureInstanceKHR> = instances
        .iter()
        .map(|(m, blas, custom)| vk::AccelerationStructureInstanceKHR {
            transform: vk::TransformMatrixKHR { matrix: *m },
            instance_custom_index_and_mask: vk::Packed24_8::new(*custom, 0xFF),
            instance_shader_binding_table_record_offset_and_flags: vk::Packed24_8::new(
                0,
                vk::GeometryInstanceFlagsKHR::TRIANGLE_FACING_CULL_DISABLE.as_raw() as u8,
            ),
            acceleration_structure_reference: vk::AccelerationStructureReferenceKHR {
                device_handle: *blas,
            },
        })
        .collect();
    let bytes: &[u8] = unsafe {
        std::slice::from_raw_parts(
            raw.as_ptr() as *const u8,
            std::mem::size_of_val(raw.as_slice()),
        )
    };
    let instance_buffer = Buffer::from_data(
        ctx,
        "tlas instances",
        bytes,
        vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR,
    )?;
    let data = vk::AccelerationStructureGeometryInstancesDataKHR::default().data(
        vk::DeviceOrHostAddressConstKHR {
            device_address: instance_buffer.address,
        },
    );
    let geo = [vk::AccelerationStructureGeometryKHR::default()
        .geometry_type(vk::GeometryTypeKHR::INSTANCES)
        .geometry(vk::AccelerationStructureGeometryDataKHR { instances: data })];
    let result = build(
        ctx,
        vk::AccelerationStructureTypeKHR::TOP_LEVEL,
        &geo,
        &[instances.len() as u32],
        "tlas",
        existing,
    );
    instance_buffer.free(ctx);
    result
}
