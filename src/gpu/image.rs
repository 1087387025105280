//! 2D images with a view and their memory.
use super::context::SharedAllocator;
use super::{GpuContext, GpuResult, VkContext};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

/// A 2D image with its view and memory, freed when dropped (or one of a
/// host's, wrapped by [`Image::external`], which is never freed).
pub struct Image {
    /// The Vulkan image.
    pub raw: vk::Image,
    /// Its view of every mip level.
    pub view: vk::ImageView,
    /// Its format.
    pub format: vk::Format,
    /// Its size, pixels.
    pub extent: vk::Extent2D,
    /// Its mip levels.
    pub mip_levels: u32,
    /// The name it was created with (allocations, NaN-watch reports).
    pub name: String,
    /// The usage it was created with.
    pub usage: vk::ImageUsageFlags,
    /// What its texels may hold, for the NaN watch ([`crate::gpu::NanWatch`]).
    pub values: ValueRange,
    allocation: Option<Allocation>,
    /// Unique among the images of this process: handles are reused once
    /// destroyed, serials never are.
    serial: u64,
    device: ash::Device,
    /// Its context's allocator (None for an external image, whose memory is
    /// someone else's).
    allocator: Option<SharedAllocator>,
}

fn next_serial() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// What an image's texels may legitimately hold, which the NaN watch checks
/// after every pass that writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValueRange {
    /// Not checked (integer and normalised formats cannot hold NaN).
    Unchecked,
    /// Any finite value (guides, motion, YCoCg-packed signals).
    Finite,
    /// Finite and not negative (radiance, colour).
    NonNegative,
}

impl ValueRange {
    /// Floating-point formats are checked for finiteness by default.
    pub fn of_format(format: vk::Format) -> Self {
        match format {
            vk::Format::R16_SFLOAT
            | vk::Format::R16G16_SFLOAT
            | vk::Format::R16G16B16A16_SFLOAT
            | vk::Format::R32_SFLOAT
            | vk::Format::R32G32_SFLOAT
            | vk::Format::R32G32B32A32_SFLOAT
            | vk::Format::B10G11R11_UFLOAT_PACK32 => ValueRange::Finite,
            _ => ValueRange::Unchecked,
        }
    }
}

impl Image {
    /// Declares what the texels may hold (see [`ValueRange`]).
    pub fn with_values(mut self, values: ValueRange) -> Self {
        self.values = values;
        self
    }

    /// Bytes of device memory behind the image (its allocation's size).
    pub fn memory_bytes(&self) -> u64 {
        self.allocation.as_ref().map_or(0, |a| a.size())
    }

    /// An image of `extent` and `format` with `usage` and `mip_levels` levels;
    /// `name` labels it.
    pub fn new(
        ctx: &GpuContext,
        name: &str,
        extent: vk::Extent2D,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        mip_levels: u32,
    ) -> GpuResult<Self> {
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(vk::Extent3D {
                width: extent.width,
                height: extent.height,
                depth: 1,
            })
            .mip_levels(mip_levels)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        let raw = unsafe { ctx.device.create_image(&info, None) }.vk("vkCreateImage")?;
        let requirements = unsafe { ctx.device.get_image_memory_requirements(raw) };
        let allocation = match ctx.allocate(&AllocationCreateDesc {
            name,
            requirements,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        }) {
            Ok(a) => a,
            Err(e) => {
                unsafe { ctx.device.destroy_image(raw, None) };
                return Err(e);
            }
        };
        let mut image = Self {
            raw,
            view: vk::ImageView::null(),
            format,
            extent,
            mip_levels,
            name: name.to_string(),
            usage,
            values: ValueRange::of_format(format),
            allocation: Some(allocation),
            serial: next_serial(),
            device: ctx.device.clone(),
            allocator: Some(ctx.shared_allocator()),
        };
        let a = image
            .allocation
            .as_ref()
            .map(|a| unsafe { (a.memory(), a.offset()) });
        if let Some((mem, off)) = a {
            unsafe { ctx.device.bind_image_memory(raw, mem, off) }.vk("vkBindImageMemory")?;
        }
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format)
            .subresource_range(Self::full_range_of(mip_levels));
        image.view =
            unsafe { ctx.device.create_image_view(&view_info, None) }.vk("vkCreateImageView")?;
        Ok(image)
    }

    /// Wraps an image someone else owns (a swapchain's), with a view the
    /// caller owns too: freeing or dropping it destroys neither.
    pub fn external(
        ctx: &GpuContext,
        raw: vk::Image,
        view: vk::ImageView,
        format: vk::Format,
        extent: vk::Extent2D,
    ) -> Self {
        Self {
            raw,
            view,
            format,
            extent,
            mip_levels: 1,
            name: "external".into(),
            usage: vk::ImageUsageFlags::empty(),
            values: ValueRange::Unchecked,
            allocation: None,
            serial: next_serial(),
            device: ctx.device.clone(),
            allocator: None,
        }
    }

    /// A number no other image of this process has had (what a cache of
    /// objects made for an image is keyed by, as its handles may be reused).
    pub(crate) fn serial(&self) -> u64 {
        self.serial
    }

    /// The colour subresource range of `mip_levels` levels, one layer.
    pub fn full_range_of(mip_levels: u32) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            base_mip_level: 0,
            level_count: mip_levels,
            base_array_layer: 0,
            layer_count: 1,
        }
    }

    /// The colour aspect of one mip level (layer 0), for copies and blits.
    pub fn color_layers(mip_level: u32) -> vk::ImageSubresourceLayers {
        vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level,
            base_array_layer: 0,
            layer_count: 1,
        }
    }

    /// A buffer <-> image copy of the whole of mip 0, tightly packed.
    pub fn copy_region_of(extent: vk::Extent2D) -> vk::BufferImageCopy {
        vk::BufferImageCopy::default()
            .image_subresource(Self::color_layers(0))
            .image_extent(vk::Extent3D {
                width: extent.width,
                height: extent.height,
                depth: 1,
            })
    }

    /// The colour subresource range of all its levels.
    pub fn full_range(&self) -> vk::ImageSubresourceRange {
        Self::full_range_of(self.mip_levels)
    }

    fn release_now(&mut self) {
        if let (Some(a), Some(allocator)) = (self.allocation.take(), self.allocator.as_ref()) {
            let (device, raw, view) = (&self.device, self.raw, self.view);
            allocator.release(a, || unsafe {
                device.destroy_image_view(view, None);
                device.destroy_image(raw, None);
            });
        }
    }
}

impl Drop for Image {
    /// An image holds its context's allocator, so dropping it returns its
    /// memory (an external image destroys nothing).
    fn drop(&mut self) {
        self.release_now();
    }
}

/// Uploads pixel data into a new sampled image, generating the mip chain by
/// blits, and leaves it in SHADER_READ_ONLY_OPTIMAL. This is one-time setup,
/// outside the frame graph, so its barriers live here.
pub fn upload_image(
    ctx: &GpuContext,
    name: &str,
    extent: vk::Extent2D,
    format: vk::Format,
    bytes: &[u8],
    mip_levels: u32,
) -> GpuResult<Image> {
    let staging = super::Buffer::from_data(
        ctx,
        "image staging",
        bytes,
        vk::BufferUsageFlags::TRANSFER_SRC,
    )?;
    let image = Image::new(
        ctx,
        name,
        extent,
        format,
        vk::ImageUsageFlags::SAMPLED
            | vk::ImageUsageFlags::TRANSFER_DST
            | vk::ImageUsageFlags::TRANSFER_SRC,
        mip_levels,
    )?;
    let result = ctx.submit_and_wait(|cmd| {
        let d = &ctx.device;
        let level_barrier = |level: u32,
                             old: vk::ImageLayout,
                             new: vk::ImageLayout,
                             src: vk::AccessFlags,
                             dst: vk::AccessFlags,
                             src_stage: vk::PipelineStageFlags,
                             dst_stage: vk::PipelineStageFlags,
                             count: u32| {
            let b = [vk::ImageMemoryBarrier::default()
                .image(image.raw)
                .old_layout(old)
                .new_layout(new)
                .src_access_mask(src)
                .dst_access_mask(dst)
                .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .subresource_range(vk::ImageSubresourceRange {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    base_mip_level: level,
                    level_count: count,
                    base_array_layer: 0,
                    layer_count: 1,
                })];
            unsafe {
                d.cmd_pipeline_barrier(
                    cmd,
                    src_stage,
                    dst_stage,
                    vk::DependencyFlags::empty(),
                    &[],
                    &[],
                    &b,
                )
            };
        };
        level_barrier(
            0,
            vk::ImageLayout::UNDEFINED,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            vk::AccessFlags::empty(),
            vk::AccessFlags::TRANSFER_WRITE,
            vk::PipelineStageFlags::TOP_OF_PIPE,
            vk::PipelineStageFlags::TRANSFER,
            mip_levels,
        );
        let region = [Image::copy_region_of(extent)];
        unsafe {
            d.cmd_copy_buffer_to_image(
                cmd,
                staging.raw,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &region,
            )
        };
        let (mut w, mut h) = (extent.width as i32, extent.height as i32);
        for level in 1..mip_levels {
            level_barrier(
                level - 1,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                vk::AccessFlags::TRANSFER_WRITE,
                vk::AccessFlags::TRANSFER_READ,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::TRANSFER,
                1,
            );
            let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
            let blit = [vk::ImageBlit::default()
                .src_subresource(Image::color_layers(level - 1))
                .src_offsets([vk::Offset3D::default(), vk::Offset3D { x: w, y: h, z: 1 }])
                .dst_subresource(Image::color_layers(level))
                .dst_offsets([vk::Offset3D::default(), vk::Offset3D { x: nw, y: nh, z: 1 }])];
            unsafe {
                d.cmd_blit_image(
                    cmd,
                    image.raw,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    image.raw,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    &blit,
                    vk::Filter::LINEAR,
                )
            };
            level_barrier(
                level - 1,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                vk::AccessFlags::TRANSFER_READ,
                vk::AccessFlags::SHADER_READ,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::ALL_COMMANDS,
                1,
            );
            w = nw;
            h = nh;
        }
        level_barrier(
            mip_levels - 1,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            vk::AccessFlags::TRANSFER_WRITE,
            vk::AccessFlags::SHADER_READ,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::ALL_COMMANDS,
            1,
        );
        Ok(())
    });
    result.map(|()| image)
}
