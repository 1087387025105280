//! Presentation: the frame's command buffer and its synchronisation, and
//! each frame's display pass, blit to the swapchain image, UI, present and
//! captures (screenshots and window shots).
use super::*;

/// Auto exposure meters every this many frames (a read-back of the frame).
const AUTO_EXPOSURE_INTERVAL: u64 = 8;

/// What the window shows where the picture does not reach (linear RGBA).
const WINDOW_BACKGROUND: [f32; 4] = [0.01, 0.01, 0.01, 1.0];

/// An egui rectangle (points) as the whole pixels inside it, within the window.
fn pixel_rect(r: egui::Rect, pixels_per_point: f32, window: vk::Extent2D) -> vk::Rect2D {
    let x0 = ((r.min.x * pixels_per_point).ceil().max(0.0) as u32).min(window.width - 1);
    let y0 = ((r.min.y * pixels_per_point).ceil().max(0.0) as u32).min(window.height - 1);
    let x1 = ((r.max.x * pixels_per_point).floor() as u32).clamp(x0 + 1, window.width);
    let y1 = ((r.max.y * pixels_per_point).floor() as u32).clamp(y0 + 1, window.height);
    vk::Rect2D {
        offset: vk::Offset2D {
            x: x0 as i32,
            y: y0 as i32,
        },
        extent: vk::Extent2D {
            width: x1 - x0,
            height: y1 - y0,
        },
    }
}

/// The largest rectangle of the picture's aspect inside `area`, centred. The
/// picture is rendered at the area's size, so this is the whole area except
/// for the frame after a resize (or at a render scale that rounds unevenly).
fn fit(area: vk::Rect2D, picture: vk::Extent2D) -> vk::Rect2D {
    let (aw, ah) = (area.extent.width as f32, area.extent.height as f32);
    let (pw, ph) = (picture.width.max(1) as f32, picture.height.max(1) as f32);
    let s = (aw / pw).min(ah / ph);
    let w = ((pw * s).round() as u32).clamp(1, area.extent.width);
    let h = ((ph * s).round() as u32).clamp(1, area.extent.height);
    vk::Rect2D {
        offset: vk::Offset2D {
            x: area.offset.x + ((area.extent.width - w) / 2) as i32,
            y: area.offset.y + ((area.extent.height - h) / 2) as i32,
        },
        extent: vk::Extent2D {
            width: w,
            height: h,
        },
    }
}

/// One frame slot: its command buffer, the fence its submission signals and
/// the semaphore its swapchain image is acquired with. A slot is reused
/// once its fence signalled, so as many frames run on the GPU as the
/// context has frames in flight ([`GpuContext::frames_in_flight`]).
pub(super) struct FrameSlot {
    pub(super) cmd: vk::CommandBuffer,
    pub(super) fence: vk::Fence,
    pub(super) acquired: vk::Semaphore,
    /// egui textures this slot's frame stopped using: freed once it ran
    /// (the frame before it may still draw them until then).
    pub(super) textures_to_free: Vec<egui::TextureId>,
}

/// The frame slots and their synchronisation, released together (also when
/// the viewer fails half-way through its creation).
pub(super) struct FrameSync {
    pub(super) ctx: Arc<GpuContext>,
    pub(super) command_pool: vk::CommandPool,
    pub(super) slots: Vec<FrameSlot>,
    /// The slot the next frame takes.
    pub(super) next: usize,
    /// One per swapchain image: presentation may still wait on the last one.
    pub(super) rendered: Vec<vk::Semaphore>,
}

impl FrameSync {
    pub(super) fn new(ctx: Arc<GpuContext>) -> Result<Self, ViewerError> {
        let d = &ctx.device;
        let command_pool = unsafe {
            d.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(ctx.queue_family_index)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )
        }
        .vk("vkCreateCommandPool")?;
        // Each step can fail on its own: Drop releases what was made.
        let mut sync = Self {
            ctx: ctx.clone(),
            command_pool,
            slots: Vec::new(),
            next: 0,
            rendered: Vec::new(),
        };
        for _ in 0..ctx.frames_in_flight() {
            let cmd = unsafe {
                d.allocate_command_buffers(
                    &vk::CommandBufferAllocateInfo::default()
                        .command_pool(command_pool)
                        .level(vk::CommandBufferLevel::PRIMARY)
                        .command_buffer_count(1),
                )
            }
            .vk("vkAllocateCommandBuffers")?[0];
            sync.slots.push(FrameSlot {
                cmd,
                fence: vk::Fence::null(),
                acquired: vk::Semaphore::null(),
                textures_to_free: Vec::new(),
            });
            let slot = sync.slots.len() - 1;
            // Signalled: the first wait on a slot returns at once.
            sync.slots[slot].fence = unsafe {
                d.create_fence(
                    &vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED),
                    None,
                )
            }
            .vk("vkCreateFence")?;
            sync.slots[slot].acquired =
                unsafe { d.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }
                    .vk("vkCreateSemaphore")?;
        }
        Ok(sync)
    }

    /// One `rendered` semaphore per swapchain image.
    pub(super) fn ensure_semaphores(&mut self, images: usize) -> Result<(), ViewerError> {
        while self.rendered.len() < images {
            let s = unsafe {
                self.ctx
                    .device
                    .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
            }
            .vk("vkCreateSemaphore")?;
            self.rendered.push(s);
        }
        Ok(())
    }
}

impl Drop for FrameSync {
    fn drop(&mut self) {
        self.ctx.wait_idle();
        let d = &self.ctx.device;
        unsafe {
            for s in self.rendered.drain(..) {
                d.destroy_semaphore(s, None);
            }
            for slot in self.slots.drain(..) {
                // Null handles are ignored.
                d.destroy_semaphore(slot.acquired, None);
                d.destroy_fence(slot.fence, None);
            }
            // Frees the command buffers with it.
            d.destroy_command_pool(self.command_pool, None);
        }
    }
}

pub(super) fn ui_err(e: egui_ash_renderer::RendererError) -> ViewerError {
    ViewerError::Ui(e.to_string())
}

impl Viewer {
    pub(super) fn display_settings(&self) -> DisplaySettings {
        let view = if self.ui.mode == RenderMode::Reference {
            DisplayView::Reference
        } else {
            self.ui.view
        };
        let extent = self
            .scene
            .bounds()
            .map_or(2.0, |(lo, hi)| ((hi - lo).length() * 0.5).max(1e-3));
        DisplaySettings {
            view,
            split: (self.ui.split && self.ui.mode == RenderMode::Realtime)
                .then_some(self.ui.split_position),
            tonemapper: self.ui.realtime.post.tonemapper,
            exposure_stops: self.ui.realtime.post.exposure_stops,
            distance_scale: extent,
            motion_scale: 8.0,
            linear_output: self.swapchain.is_srgb(),
        }
    }

    /// Auto exposure: reads the frame back and moves the exposure half way to
    /// the metered one (the panel's slider shows it), so it settles within a
    /// few meterings instead of jumping with the noise.
    fn meter_exposure(&mut self) -> Result<(), ViewerError> {
        let px = self.renderer.read(Signal::Taa)?;
        let stops = crate::render::auto_exposure_stops(px.iter().map(|p| [p[0], p[1], p[2]]));
        let e = &mut self.ui.realtime.post.exposure_stops;
        *e += 0.5 * (stops - *e);
        Ok(())
    }

    pub(super) fn frame(&mut self) -> Result<(), ViewerError> {
        let now = Instant::now();
        let dt = now.duration_since(self.last_frame).as_secs_f32();
        self.last_frame = now;
        let size = self.window.inner_size();
        if size.width == 0 || size.height == 0 {
            // Minimised: nothing to present; don't spin.
            std::thread::sleep(Duration::from_millis(50));
            return Ok(());
        }
        if self.swapchain_stale
            || self.swapchain.extent.width != size.width
            || self.swapchain.extent.height != size.height
        {
            for img in &self.swapchain.images {
                self.renderer.graph_mut().forget_image(img);
            }
            if !self.swapchain.recreate([size.width, size.height])? {
                return Ok(());
            }
            self.sync.ensure_semaphores(self.swapchain.images.len())?;
            self.swapchain_stale = false;
        }
        // The UI first: its layout decides the picture's area, which this
        // frame already renders at (the panel shows the last frame's figures).
        let raw_input = self.egui_state.take_egui_input(&self.window);
        let mut outcome = None;
        let denoiser_mb = self.renderer.denoiser_memory_bytes() as f64 / 1e6;
        let device = self.ctx.caps.device_name.clone();
        let info = FrameInfo {
            device: &device,
            backend: self.renderer.backend.name(),
            scene: &self.scene_name,
            render_size: [
                self.renderer.settings().width,
                self.renderer.settings().height,
            ],
            window_size: [self.swapchain.extent.width, self.swapchain.extent.height],
            frame_ms: self.frame_ms,
            passes: &self.passes,
            denoiser_mb,
            accumulated: self.reference.as_ref().map_or(0, |r| r.samples),
            has_env_map: self.scene.env.is_some(),
            last_screenshot: self.last_screenshot.as_deref(),
        };
        let ui_state = &mut self.ui;
        let error = self.error.as_ref();
        let output = self.egui_ctx.run(raw_input, |ctx| {
            outcome = Some(ui::draw(ctx, ui_state, &info, error));
        });
        let (actions, area) = match outcome {
            Some(o) => (o.actions, o.picture_area),
            None => (Vec::new(), self.egui_ctx.screen_rect()),
        };
        self.picture_area = pixel_rect(area, output.pixels_per_point, self.swapchain.extent);
        self.egui_state
            .handle_platform_output(&self.window, output.platform_output);
        let primitives = self
            .egui_ctx
            .tessellate(output.shapes, output.pixels_per_point);
        self.egui_renderer
            .set_textures(
                self.ctx.queue,
                self.sync.command_pool,
                &output.textures_delta.set,
            )
            .map_err(ui_err)?;

        let cpu_start = Instant::now();
        // This frame's slot: the frame it held last has run once its fence
        // signalled (the frame after it may still be running).
        let d = self.ctx.device.clone();
        let slot = self.sync.next;
        let (cmd, fence, acquired) = {
            let s = &self.sync.slots[slot];
            (s.cmd, s.fence, s.acquired)
        };
        unsafe { d.wait_for_fences(&[fence], true, u64::MAX) }.vk("vkWaitForFences")?;
        if let Some(t) = self.renderer.frame_completed_in(cmd)? {
            self.passes = t.passes;
        }
        let to_free = std::mem::take(&mut self.sync.slots[slot].textures_to_free);
        self.egui_renderer.free_textures(&to_free).map_err(ui_err)?;
        self.apply_settings()?;
        if self.controller.fly(&mut self.camera, self.input.keys, dt) {
            self.restart();
        }

        // The frame, display, blit, UI, present, in the slot's command buffer.
        let Some(index) = self.swapchain.acquire(acquired)? else {
            self.swapchain_stale = true;
            return Ok(());
        };
        let display_settings = self.display_settings();
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
                .vk("vkResetCommandBuffer")?;
            d.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .vk("vkBeginCommandBuffer")?;
        }
        let realtime = self.ui.mode == RenderMode::Realtime;
        if realtime {
            self.renderer.record(cmd, &self.camera, None)?;
        } else {
            // Recorded below, before the display.
            self.passes.clear();
        }
        let capture = match (&self.window_shot, self.swapchain.readable) {
            (Some(_), true) => {
                let e = self.swapchain.extent;
                Some(Buffer::new(
                    &self.ctx,
                    "window capture",
                    e.width as u64 * e.height as u64 * 4,
                    vk::BufferUsageFlags::TRANSFER_DST,
                    gpu_allocator::MemoryLocation::GpuToCpu,
                )?)
            }
            (Some(_), false) => {
                self.window_shot = None;
                self.show_error(
                    "Could not capture the window",
                    "this surface's images cannot be read back".into(),
                    "F12 screenshots of the rendered frame still work.",
                );
                None
            }
            _ => None,
        };
        if !realtime {
            self.record_reference(cmd)?;
        }
        // The accumulation is the reference renderer's: the display's graph
        // takes it over for the pass and hands it back as it found it.
        let accumulation = self.reference.as_ref().and_then(|r| {
            let image = r.renderer.accumulation()?;
            Some(Accumulation {
                image,
                samples: r.samples,
            })
        });
        let handover = ReferenceRenderer::ACCUMULATION_STATE;
        if let Some(a) = accumulation {
            self.renderer.graph_mut().import_image(a.image, handover);
        }
        self.display
            .record(cmd, &mut self.renderer, &display_settings, accumulation)?;
        if let Some(a) = accumulation {
            let ctx = self.ctx.clone();
            self.renderer
                .graph_mut()
                .release_image(&ctx, cmd, a.image, handover);
        }
        let Some(picture) = self.display.output() else {
            return Err(ViewerError::Unsupported(
                "display pass made no picture".into(),
            ));
        };
        let target = &self.swapchain.images[index as usize];
        let framebuffer = self.swapchain.framebuffers[index as usize];
        let extent = self.swapchain.extent;
        let ui_pass = self.swapchain.ui_pass;
        let egui_renderer = &mut self.egui_renderer;
        let mut ui_result = Ok(());
        {
            let ctx = self.ctx.clone();
            let graph = self.renderer.graph_mut();
            // Whatever the presentation engine left there is overwritten.
            graph.forget_image(target);
            graph.record(
                &ctx,
                cmd,
                Pass::new(
                    "clear window",
                    Work::ClearColor {
                        image: target,
                        color: WINDOW_BACKGROUND,
                    },
                )
                .image(target, ImageUse::TransferDst),
                None,
            );
            let shown = fit(self.picture_area, picture.extent);
            self.shown_rect = shown;
            let scaled = picture.extent != shown.extent;
            graph.record(
                &ctx,
                cmd,
                Pass::new(
                    "blit to window",
                    Work::Blit {
                        src: picture,
                        dst: target,
                        dst_rect: Some(shown),
                        filter: if scaled {
                            vk::Filter::LINEAR
                        } else {
                            vk::Filter::NEAREST
                        },
                    },
                )
                .image(picture, ImageUse::TransferSrc)
                .image(target, ImageUse::TransferDst),
                None,
            );
            let device = d.clone();
            let ppp = output.pixels_per_point;
            let prims = &primitives;
            let result = &mut ui_result;
            graph.record(
                &ctx,
                cmd,
                Pass::new(
                    "ui",
                    Work::Commands {
                        stage: vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT,
                        record: Box::new(move |cmd| unsafe {
                            let begin = vk::RenderPassBeginInfo::default()
                                .render_pass(ui_pass)
                                .framebuffer(framebuffer)
                                .render_area(vk::Rect2D {
                                    offset: vk::Offset2D::default(),
                                    extent,
                                });
                            device.cmd_begin_render_pass(cmd, &begin, vk::SubpassContents::INLINE);
                            *result = egui_renderer.cmd_draw(cmd, extent, ppp, prims);
                            device.cmd_end_render_pass(cmd);
                        }),
                    },
                )
                .image(target, ImageUse::ColorAttachment),
                None,
            );
            if let (Some(_), Some(buffer)) = (&self.window_shot, capture.as_ref()) {
                graph.record(
                    &ctx,
                    cmd,
                    Pass::new(
                        "window capture",
                        Work::CopyImageToBuffer {
                            image: target,
                            buffer: buffer.raw,
                        },
                    )
                    .image(target, ImageUse::TransferSrc),
                    None,
                );
                graph.record(
                    &ctx,
                    cmd,
                    Pass::host_read("host read capture", buffer.raw),
                    None,
                );
            }
            graph.record(
                &ctx,
                cmd,
                Pass::new(
                    "present",
                    Work::Commands {
                        stage: vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                        record: Box::new(|_| {}),
                    },
                )
                .image(target, ImageUse::Present),
                None,
            );
        }
        ui_result.map_err(ui_err)?;
        let rendered = self.sync.rendered[index as usize];
        unsafe {
            d.end_command_buffer(cmd).vk("vkEndCommandBuffer")?;
            let cmds = [cmd];
            let waits = [acquired];
            // The whole submission waits for the image: it holds only display work.
            let stages = [vk::PipelineStageFlags::ALL_COMMANDS];
            let signals = [rendered];
            let submit = [vk::SubmitInfo::default()
                .wait_semaphores(&waits)
                .wait_dst_stage_mask(&stages)
                .command_buffers(&cmds)
                .signal_semaphores(&signals)];
            d.reset_fences(&[fence]).vk("vkResetFences")?;
            d.queue_submit(self.ctx.queue, &submit, fence)
                .vk("vkQueueSubmit")?;
        }
        self.sync.next = (slot + 1) % self.sync.slots.len();
        let presented = self.swapchain.present(index, rendered)?;
        if !presented {
            self.swapchain_stale = true;
        }
        if realtime && self.ui.auto_exposure && self.frames_shown % AUTO_EXPOSURE_INTERVAL == 0 {
            // Read after the frame (the readback is queued behind it).
            self.meter_exposure()?;
        }
        if let Some(buffer) = capture {
            // The capture is read once this frame ran.
            unsafe { d.wait_for_fences(&[fence], true, u64::MAX) }.vk("vkWaitForFences")?;
            let path = self.window_shot.take();
            let e = self.swapchain.extent;
            let bgra = matches!(
                self.swapchain.format.format,
                vk::Format::B8G8R8A8_UNORM | vk::Format::B8G8R8A8_SRGB
            );
            let rgb: Vec<u8> = buffer.read()[..(e.width * e.height * 4) as usize]
                .chunks_exact(4)
                .flat_map(|p| {
                    if bgra {
                        [p[2], p[1], p[0]]
                    } else {
                        [p[0], p[1], p[2]]
                    }
                })
                .collect();
            drop(buffer);
            if let Some(path) = path {
                write_png_srgb8(&path, e.width, e.height, &rgb)
                    .map_err(|e| ViewerError::Io(e.to_string()))?;
                let r = self.shown_rect;
                eprintln!(
                    "viewer: saved window capture {} (window {}×{}, picture {}×{} at {},{})",
                    path.display(),
                    e.width,
                    e.height,
                    r.extent.width,
                    r.extent.height,
                    r.offset.x,
                    r.offset.y
                );
            }
        }
        // Freed once this frame ran: the frame before it may still draw them.
        self.sync.slots[slot]
            .textures_to_free
            .extend_from_slice(&output.textures_delta.free);
        self.frames_shown += 1;
        self.frame_ms = cpu_start.elapsed().as_secs_f64() * 1e3;

        for a in actions {
            match a {
                UiAction::Screenshot => self.screenshot_key(),
                UiAction::ResetHistory => self.restart(),
                UiAction::ResetCamera => {
                    self.place_camera(self.initial_camera.clone());
                    self.restart();
                }
                UiAction::DismissError => self.error = None,
            }
        }
        Ok(())
    }

    pub(super) fn screenshot_key(&mut self) {
        self.screenshot_count += 1;
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let stem = self
            .screenshot_dir
            .join(format!("vk-denoise-{secs}-{}", self.screenshot_count));
        match self.screenshot(&stem) {
            Ok(()) => {
                let s = format!("{}.png / .exr", stem.display());
                eprintln!("viewer: saved {s}");
                self.last_screenshot = Some(s);
            }
            Err(e) => self.show_error(
                "Could not save the screenshot",
                format!("screenshot failed: {e}"),
                "Nothing was written.",
            ),
        }
    }

    /// Writes STEM.png (the picture as shown, without the UI) and STEM.exr
    /// (linear HDR: after TAA, or the reference mean).
    pub(super) fn screenshot(&mut self, stem: &Path) -> Result<(), ViewerError> {
        let with_ext = |e: &str| {
            let mut s = stem.as_os_str().to_owned();
            s.push(e);
            PathBuf::from(s)
        };
        let (png, exr) = (with_ext(".png"), with_ext(".exr"));
        let linear = self.swapchain.is_srgb();
        let ctx = self.ctx.clone();
        let Some(picture) = self.display.output() else {
            return Err(ViewerError::Io("nothing has been shown yet".into()));
        };
        let (w, h) = (picture.extent.width, picture.extent.height);
        let raw = self.renderer.graph_mut().read_image(&ctx, picture, 4)?;
        let rgb: Vec<u8> = raw
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .map(|v| {
                if linear {
                    (linear_to_srgb(v as f32 / 255.0) * 255.0 + 0.5) as u8
                } else {
                    v
                }
            })
            .collect();
        let io = |e: crate::image_io::ImageIoError| ViewerError::Io(e.to_string());
        write_png_srgb8(&png, w, h, &rgb).map_err(io)?;
        let reference = match (self.reference.as_mut(), self.ui.mode) {
            (Some(r), RenderMode::Reference) if r.samples > 0 => {
                Some(r.renderer.read_mean(r.samples)?)
            }
            _ => None,
        };
        let hdr: Vec<[f32; 3]> = match reference {
            Some(mean) => mean,
            None => self
                .renderer
                .read(Signal::Taa)?
                .iter()
                .map(|p| [p[0], p[1], p[2]])
                .collect(),
        };
        let image = RgbImage::new(w, h, hdr).map_err(io)?;
        write_image(&exr, &image, 0.0).map_err(io)?;
        Ok(())
    }
}
