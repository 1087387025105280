//! The window's surface and swapchain: creation, recreation on resize or when
//! the presentation engine says it is out of date, and the render pass and
//! framebuffers the UI draws into.
use super::ViewerError;
use crate::gpu::{GpuContext, GpuError, Image, VkContext};
use ash::vk;
use std::sync::Arc;

pub struct Swapchain {
    ctx: Arc<GpuContext>,
    surface_loader: ash::khr::surface::Instance,
    loader: ash::khr::swapchain::Device,
    pub surface: vk::SurfaceKHR,
    pub raw: vk::SwapchainKHR,
    pub format: vk::SurfaceFormatKHR,
    pub extent: vk::Extent2D,
    pub vsync: bool,
    /// Whether the images can be read back (window captures).
    pub readable: bool,
    /// The swapchain's images, wrapped so the frame graph can track them.
    /// Their views are ours (destroyed with them); the images are the swapchain's.
    pub images: Vec<Image>,
    /// Loads the blitted picture and draws the UI over it; colour attachment
    /// layout in and out (the frame graph does the transitions around it).
    pub ui_pass: vk::RenderPass,
    pub framebuffers: Vec<vk::Framebuffer>,
}

impl Swapchain {
    /// Takes ownership of `surface`: it is destroyed with the swapchain, or
    /// here when creation fails.
    pub fn new(
        ctx: Arc<GpuContext>,
        surface: vk::SurfaceKHR,
        size: [u32; 2],
        vsync: bool,
    ) -> Result<Self, ViewerError> {
        let surface_loader = ash::khr::surface::Instance::new(&ctx.entry, &ctx.instance);
        let (format, ui_pass) = match Self::choose_format(&ctx, &surface_loader, surface) {
            Ok(chosen) => chosen,
            Err(e) => {
                unsafe { surface_loader.destroy_surface(surface, None) };
                return Err(e);
            }
        };
        let loader = ash::khr::swapchain::Device::new(&ctx.instance, &ctx.device);
        // From here on Drop releases the surface and the render pass.
        let mut s = Self {
            ctx,
            surface_loader,
            loader,
            surface,
            raw: vk::SwapchainKHR::null(),
            format,
            extent: vk::Extent2D::default(),
            vsync,
            readable: false,
            images: Vec::new(),
            ui_pass,
            framebuffers: Vec::new(),
        };
        s.recreate(size)?;
        Ok(s)
    }

    /// Checks that the queue can present to `surface`, picks its format and
    /// makes the UI render pass for it.
    fn choose_format(
        ctx: &GpuContext,
        surface_loader: &ash::khr::surface::Instance,
        surface: vk::SurfaceKHR,
    ) -> Result<(vk::SurfaceFormatKHR, vk::RenderPass), ViewerError> {
        let supported = unsafe {
            surface_loader.get_physical_device_surface_support(
                ctx.physical_device,
                ctx.queue_family_index,
                surface,
            )
        }
        .vk("vkGetPhysicalDeviceSurfaceSupportKHR")?;
        if !supported {
            return Err(ViewerError::Unsupported(format!(
                "{}: its queue cannot present to this window",
                ctx.caps.device_name
            )));
        }
        let formats = unsafe {
            surface_loader.get_physical_device_surface_formats(ctx.physical_device, surface)
        }
        .vk("vkGetPhysicalDeviceSurfaceFormatsKHR")?;
        // UNORM first: the display pass writes sRGB-encoded values and egui
        // blends in gamma space, as it expects on a non-sRGB target.
        let preferred = [vk::Format::B8G8R8A8_UNORM, vk::Format::R8G8B8A8_UNORM];
        let format = preferred
            .iter()
            .find_map(|f| formats.iter().find(|s| s.format == *f))
            .or_else(|| formats.first())
            .copied()
            .ok_or_else(|| ViewerError::Unsupported("the surface offers no format".into()))?;
        Ok((format, create_ui_pass(ctx, format.format)?))
    }

    /// Whether the picture must be written linear (the surface only takes sRGB formats).
    pub fn is_srgb(&self) -> bool {
        matches!(
            self.format.format,
            vk::Format::B8G8R8A8_SRGB
                | vk::Format::R8G8B8A8_SRGB
                | vk::Format::A8B8G8R8_SRGB_PACK32
        )
    }

    /// Makes the swapchain anew for the window's size (in pixels). Returns
    /// false while the window has no area (minimised): nothing can be presented.
    pub fn recreate(&mut self, size: [u32; 2]) -> Result<bool, ViewerError> {
        let ctx = self.ctx.clone();
        ctx.wait_idle();
        let caps = unsafe {
            self.surface_loader
                .get_physical_device_surface_capabilities(ctx.physical_device, self.surface)
        }
        .vk("vkGetPhysicalDeviceSurfaceCapabilitiesKHR")?;
        let extent = if caps.current_extent.width != u32::MAX {
            caps.current_extent
        } else {
            vk::Extent2D {
                width: size[0].clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: size[1].clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        };
        self.destroy_images();
        if extent.width == 0 || extent.height == 0 {
            return Ok(false);
        }
        let modes = unsafe {
            self.surface_loader
                .get_physical_device_surface_present_modes(ctx.physical_device, self.surface)
        }
        .vk("vkGetPhysicalDeviceSurfacePresentModesKHR")?;
        // FIFO is always there (vsync); without vsync prefer mailbox, then immediate.
        let present_mode = if self.vsync {
            vk::PresentModeKHR::FIFO
        } else {
            [vk::PresentModeKHR::MAILBOX, vk::PresentModeKHR::IMMEDIATE]
                .into_iter()
                .find(|m| modes.contains(m))
                .unwrap_or(vk::PresentModeKHR::FIFO)
        };
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let mut usage = vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::COLOR_ATTACHMENT;
        if !caps.supported_usage_flags.contains(usage) {
            return Err(ViewerError::Unsupported(
                "the surface's images cannot be blitted to and drawn on".into(),
            ));
        }
        // Window captures read the presented image back where the surface allows.
        self.readable = caps
            .supported_usage_flags
            .contains(vk::ImageUsageFlags::TRANSFER_SRC);
        if self.readable {
            usage |= vk::ImageUsageFlags::TRANSFER_SRC;
        }
        let old = self.raw;
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(self.surface)
            .min_image_count(count)
            .image_format(self.format.format)
            .image_color_space(self.format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(usage)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(vk::CompositeAlphaFlagsKHR::OPAQUE)
            .present_mode(present_mode)
            .clipped(true)
            .old_swapchain(old);
        let raw =
            unsafe { self.loader.create_swapchain(&info, None) }.vk("vkCreateSwapchainKHR")?;
        if old != vk::SwapchainKHR::null() {
            unsafe { self.loader.destroy_swapchain(old, None) };
        }
        self.raw = raw;
        self.extent = extent;
        let raw_images =
            unsafe { self.loader.get_swapchain_images(raw) }.vk("vkGetSwapchainImagesKHR")?;
        for image in raw_images {
            let view_info = vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(self.format.format)
                .subresource_range(Image::full_range_of(1));
            let view = unsafe { ctx.device.create_image_view(&view_info, None) }
                .vk("vkCreateImageView")?;
            self.images.push(Image::external(
                &ctx,
                image,
                view,
                self.format.format,
                extent,
            ));
            let attachments = [view];
            let fb_info = vk::FramebufferCreateInfo::default()
                .render_pass(self.ui_pass)
                .attachments(&attachments)
                .width(extent.width)
                .height(extent.height)
                .layers(1);
            let fb = unsafe { ctx.device.create_framebuffer(&fb_info, None) }
                .vk("vkCreateFramebuffer")?;
            self.framebuffers.push(fb);
        }
        Ok(true)
    }

    fn destroy_images(&mut self) {
        let d = &self.ctx.device;
        unsafe {
            for fb in self.framebuffers.drain(..) {
                d.destroy_framebuffer(fb, None);
            }
            for image in self.images.drain(..) {
                d.destroy_image_view(image.view, None);
            }
        }
    }

    /// The next image to draw into; None when the swapchain must be recreated.
    pub fn acquire(&self, signal: vk::Semaphore) -> Result<Option<u32>, ViewerError> {
        if self.images.is_empty() {
            return Ok(None);
        }
        match unsafe {
            self.loader
                .acquire_next_image(self.raw, u64::MAX, signal, vk::Fence::null())
        } {
            // Suboptimal still signals the semaphore: draw this one, recreate after.
            Ok((i, _suboptimal)) => Ok(Some(i)),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(None),
            Err(e) => Err(GpuError::Vk {
                call: "vkAcquireNextImageKHR",
                result: e,
            }
            .into()),
        }
    }

    /// Presents image `index`; false when the swapchain must be recreated.
    pub fn present(&self, index: u32, wait: vk::Semaphore) -> Result<bool, ViewerError> {
        let swapchains = [self.raw];
        let indices = [index];
        let waits = [wait];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&waits)
            .swapchains(&swapchains)
            .image_indices(&indices);
        match unsafe { self.loader.queue_present(self.ctx.queue, &info) } {
            Ok(false) => Ok(true),
            Ok(true) | Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(false),
            Err(e) => Err(GpuError::Vk {
                call: "vkQueuePresentKHR",
                result: e,
            }
            .into()),
        }
    }
}

fn create_ui_pass(ctx: &GpuContext, format: vk::Format) -> Result<vk::RenderPass, ViewerError> {
    let attachments = [vk::AttachmentDescription::default()
        .format(format)
        .samples(vk::SampleCountFlags::TYPE_1)
        .load_op(vk::AttachmentLoadOp::LOAD)
        .store_op(vk::AttachmentStoreOp::STORE)
        .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
        .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
        .initial_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .final_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)];
    let refs = [vk::AttachmentReference {
        attachment: 0,
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    }];
    let subpasses = [vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&refs)];
    let info = vk::RenderPassCreateInfo::default()
        .attachments(&attachments)
        .subpasses(&subpasses);
    Ok(unsafe { ctx.device.create_render_pass(&info, None) }.vk("vkCreateRenderPass")?)
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        self.ctx.wait_idle();
        self.destroy_images();
        unsafe {
            if self.raw != vk::SwapchainKHR::null() {
                self.loader.destroy_swapchain(self.raw, None);
            }
            self.ctx.device.destroy_render_pass(self.ui_pass, None);
            self.surface_loader.destroy_surface(self.surface, None);
        }
    }
}
