//! Buffers with their memory, device address and optional host mapping.
use super::context::SharedAllocator;
use super::{GpuContext, GpuResult, VkContext};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

/// A buffer with its memory, freed when dropped.
pub struct Buffer {
    /// The Vulkan buffer.
    pub raw: vk::Buffer,
    /// Its size, bytes.
    pub size: u64,
    /// Its device address (0 without SHADER_DEVICE_ADDRESS usage).
    pub address: vk::DeviceAddress,
    allocation: Option<Allocation>,
    device: ash::Device,
    allocator: SharedAllocator,
}

impl Buffer {
    /// A buffer of `size` bytes with `usage` in memory at `location`; `name` labels
    /// the allocation.
    pub fn new(
        ctx: &GpuContext,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> GpuResult<Self> {
        Self::with_alignment(ctx, name, size, usage, location, 1)
    }

    /// Like [`Buffer::new`], with the memory aligned to at least `alignment`
    /// (acceleration-structure scratch needs the device's scratch alignment).
    pub fn with_alignment(
        ctx: &GpuContext,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
        alignment: u64,
    ) -> GpuResult<Self> {
        let size = size.max(16);
        let usage = usage | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS;
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        let raw = unsafe { ctx.device.create_buffer(&info, None) }.vk("vkCreateBuffer")?;
        let mut requirements = unsafe { ctx.device.get_buffer_memory_requirements(raw) };
        requirements.alignment = requirements.alignment.max(alignment);
        let allocation = ctx.allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(e) => {
                unsafe { ctx.device.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        let bound = unsafe {
            ctx.device
                .bind_buffer_memory(raw, allocation.memory(), allocation.offset())
        }
        .vk("vkBindBufferMemory");
        if let Err(e) = bound {
            ctx.shared_allocator().release(allocation, || unsafe {
                ctx.device.destroy_buffer(raw, None)
            });
            return Err(e);
        }
        let address = unsafe {
            ctx.device
                .get_buffer_device_address(&vk::BufferDeviceAddressInfo::default().buffer(raw))
        };
        Ok(Self {
            raw,
            size,
            address,
            allocation: Some(allocation),
            device: ctx.device.clone(),
            allocator: ctx.shared_allocator(),
        })
    }

    /// A host-visible buffer filled with `data`.
    pub fn from_data<T: bytemuck::Pod>(
        ctx: &GpuContext,
        name: &str,
        data: &[T],
        usage: vk::BufferUsageFlags,
    ) -> GpuResult<Self> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let mut b = Self::new(
            ctx,
            name,
            bytes.len() as u64,
            usage,
            MemoryLocation::CpuToGpu,
        )?;
        b.write(0, bytes);
        Ok(b)
    }

    /// A device-local buffer filled with `data` through a staging copy.
    pub fn device_local_from_data<T: bytemuck::Pod>(
        ctx: &GpuContext,
        name: &str,
        data: &[T],
        usage: vk::BufferUsageFlags,
    ) -> GpuResult<Self> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let staging = Self::from_data(ctx, "staging", bytes, vk::BufferUsageFlags::TRANSFER_SRC)?;
        let dst = Self::new(
            ctx,
            name,
            bytes.len() as u64,
            usage | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        ctx.submit_and_wait(|cmd| {
            let region = [vk::BufferCopy::default().size(bytes.len().max(1) as u64)];
            unsafe {
                ctx.device
                    .cmd_copy_buffer(cmd, staging.raw, dst.raw, &region);
                let barrier = [vk::MemoryBarrier::default()
                    .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                    .dst_access_mask(vk::AccessFlags::MEMORY_READ)];
                ctx.device.cmd_pipeline_barrier(
                    cmd,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::PipelineStageFlags::ALL_COMMANDS,
                    vk::DependencyFlags::empty(),
                    &barrier,
                    &[],
                    &[],
                );
            }
            Ok(())
        })?;
        Ok(dst)
    }

    /// Writes bytes into a host-visible buffer.
    pub fn write(&mut self, offset: usize, bytes: &[u8]) {
        if let Some(slice) = self.allocation.as_mut().and_then(|a| a.mapped_slice_mut()) {
            slice[offset..offset + bytes.len()].copy_from_slice(bytes);
        } else {
            debug_assert!(false, "write to a buffer that is not host-visible");
        }
    }

    /// Reads a little-endian u32 at `offset` of a host-visible buffer (e.g. a counter).
    pub fn read_u32(&self, offset: usize) -> u32 {
        let b = self.read();
        b.get(offset..offset + 4)
            .map_or(0, |c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
    }

    /// Reads a host-visible buffer.
    pub fn read(&self) -> &[u8] {
        self.allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .unwrap_or(&[])
    }

    fn release_now(&mut self) {
        if let Some(a) = self.allocation.take() {
            let (device, raw) = (&self.device, self.raw);
            self.allocator
                .release(a, || unsafe { device.destroy_buffer(raw, None) });
        }
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // The buffer holds its context's allocator: its memory goes back now
        // (a staging buffer dropped after its copy leaked until it did).
        self.release_now();
    }
}
