//! The viewer's event loop and frame: input → settings → render → display
//! pass → blit to the swapchain image → UI → present. Each frame's GPU work is
//! waited for before the next begins (one frame in flight): simple, and on a
//! software rasteriser the trace pass dominates anyway.
use super::camera::{CameraController, CameraMode, MoveKeys};
use super::script::{self, Command};
use super::swapchain::Swapchain;
use super::ui::{self, ErrorDialog, FrameInfo, RenderMode, UiAction, UiState};
use super::{ViewerError, ViewerOptions};
use crate::gpu::graph::{ImageUse, Pass, Work};
use crate::gpu::{Buffer, ContextDesc, GpuContext, VkContext};
use crate::image_io::{linear_to_srgb, write_image, write_png_srgb8, RgbImage};
use crate::render::{
    Accumulation, DisplayPass, DisplaySettings, DisplayView, GpuScene, RealtimeRenderer,
    RealtimeSettings, ReferenceRenderer, RenderSettings, Signal,
};
use crate::scene::{self, Camera, EnvMap, Scene};
use ash::vk;
use raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use std::collections::VecDeque;
use std::ffi::CStr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

/// How long one script command may wait for its condition.
const SCRIPT_TIMEOUT: Duration = Duration::from_secs(120);

pub fn run(options: ViewerOptions) -> Result<(), ViewerError> {
    let script = match &options.script {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| ViewerError::Script(format!("{}: {e}", p.display())))?;
            Some(script::parse(&text, p)?)
        }
        None => None,
    };
    let event_loop = EventLoop::new().map_err(|e| ViewerError::Window(e.to_string()))?;
    let mut app = App {
        options: Some(options),
        viewer: None,
        script: script.map(VecDeque::from),
        result: Ok(()),
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| ViewerError::Window(e.to_string()))?;
    // Tear down GPU objects before the context goes; validation errors fail the run.
    if let Some(v) = app.viewer.take() {
        let ctx = v.ctx.clone();
        drop(v);
        let errors = ctx.validation_errors();
        if errors > 0 && app.result.is_ok() {
            app.result = Err(ViewerError::Unsupported(format!(
                "{errors} Vulkan validation error(s) were reported"
            )));
        }
    }
    app.result
}

struct App {
    options: Option<ViewerOptions>,
    viewer: Option<Viewer>,
    script: Option<VecDeque<Command>>,
    result: Result<(), ViewerError>,
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: ViewerError) {
        if self.result.is_ok() {
            self.result = Err(e);
        }
        event_loop.exit();
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        let Some(options) = self.options.take() else {
            return;
        };
        match Viewer::new(event_loop, options) {
            Ok(v) => {
                v.window.request_redraw();
                self.viewer = Some(v);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(v) = self.viewer.as_mut() else {
            return;
        };
        let consumed = v.egui_state.on_window_event(&v.window, &event).consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(_) => v.swapchain_stale = true,
            WindowEvent::DroppedFile(path) => v.open_file(&path),
            WindowEvent::RedrawRequested => {
                let step = v.frame().and_then(|()| match self.script.as_mut() {
                    Some(s) => v.run_script(s),
                    None => Ok(ScriptState::Running),
                });
                match step {
                    Ok(ScriptState::Quit) => event_loop.exit(),
                    Ok(ScriptState::Running) => v.window.request_redraw(),
                    Err(e) => {
                        self.fail(event_loop, e);
                    }
                }
            }
            other => {
                if !consumed {
                    v.input(&other);
                }
            }
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(v) = self.viewer.as_ref() {
            v.window.request_redraw();
        }
    }
}

enum ScriptState {
    Running,
    Quit,
}

/// The progressive reference: 1 sample per pixel per frame, averaged on the CPU.
/// The progressive reference: path-traced samples summed on the GPU in
/// the reference renderer's own accumulation image, from the real-time
/// renderer's scene upload.
struct Reference {
    renderer: ReferenceRenderer,
    /// Samples per pixel accumulated (0: restart with the next frame).
    samples: u32,
}

struct Input {
    left: bool,
    pan: bool,
    cursor: Option<[f64; 2]>,
    keys: MoveKeys,
}

struct Viewer {
    ctx: Arc<GpuContext>,
    // Declared (and so dropped) before the context.
    egui_renderer: egui_ash_renderer::Renderer,
    egui_state: egui_winit::State,
    egui_ctx: egui::Context,
    display: DisplayPass,
    reference: Option<Reference>,
    renderer: RealtimeRenderer,
    swapchain: Swapchain,
    window: Arc<Window>,
    sync: FrameSync,
    swapchain_stale: bool,

    scene: Scene,
    scene_name: String,
    camera: Camera,
    initial_camera: Camera,
    controller: CameraController,
    backend_choice: Option<crate::gpu::Backend>,
    ui: UiState,
    applied: UiState,
    input: Input,
    error: Option<ErrorDialog>,
    screenshot_dir: PathBuf,
    last_screenshot: Option<String>,
    screenshot_count: u32,
    passes: Vec<(&'static str, f64)>,
    frame_ms: f64,
    last_frame: Instant,
    /// Frames shown since the start (script waits count these).
    frames_shown: u64,
    script_mark: Option<(u64, Instant)>,
    /// A window capture asked for: written after the next present.
    window_shot: Option<PathBuf>,
}

/// The frame's command buffer and its synchronisation, released together
/// (also when the viewer fails half-way through its creation).
struct FrameSync {
    ctx: Arc<GpuContext>,
    command_pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    acquired: vk::Semaphore,
    /// One per swapchain image: presentation may still wait on the last one.
    rendered: Vec<vk::Semaphore>,
}

impl FrameSync {
    fn new(ctx: Arc<GpuContext>) -> Result<Self, ViewerError> {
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
        // Null handles are skipped by Drop, so each step can fail on its own.
        let mut sync = Self {
            ctx: ctx.clone(),
            command_pool,
            cmd: vk::CommandBuffer::null(),
            fence: vk::Fence::null(),
            acquired: vk::Semaphore::null(),
            rendered: Vec::new(),
        };
        sync.cmd = unsafe {
            d.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(command_pool)
                    .level(vk::CommandBufferLevel::PRIMARY)
                    .command_buffer_count(1),
            )
        }
        .vk("vkAllocateCommandBuffers")?[0];
        sync.fence =
            unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None) }.vk("vkCreateFence")?;
        sync.acquired = unsafe { d.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }
            .vk("vkCreateSemaphore")?;
        Ok(sync)
    }

    /// One `rendered` semaphore per swapchain image.
    fn ensure_semaphores(&mut self, images: usize) -> Result<(), ViewerError> {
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
            if self.acquired != vk::Semaphore::null() {
                d.destroy_semaphore(self.acquired, None);
            }
            if self.fence != vk::Fence::null() {
                d.destroy_fence(self.fence, None);
            }
            // Frees the command buffer with it.
            d.destroy_command_pool(self.command_pool, None);
        }
    }
}

fn ui_err(e: egui_ash_renderer::RendererError) -> ViewerError {
    ViewerError::Ui(e.to_string())
}

impl Viewer {
    fn new(event_loop: &ActiveEventLoop, o: ViewerOptions) -> Result<Self, ViewerError> {
        let (w, h) = (o.settings.width.max(1), o.settings.height.max(1));
        let title = match &o.scene_path {
            Some(p) => format!("vk-denoise — {}", p.display()),
            None => format!("vk-denoise — {}", o.scene.name),
        };
        let attributes = Window::default_attributes()
            .with_title(title)
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| ViewerError::Window(e.to_string()))?,
        );
        let display_handle = window
            .display_handle()
            .map_err(|e| ViewerError::Window(e.to_string()))?
            .as_raw();
        let window_handle = window
            .window_handle()
            .map_err(|e| ViewerError::Window(e.to_string()))?
            .as_raw();
        let surface_exts =
            ash_window::enumerate_required_extensions(display_handle).map_err(|e| {
                ViewerError::Unsupported(format!("no Vulkan surface for this display: {e}"))
            })?;
        // SAFETY: ash-window returns pointers to its static extension-name constants.
        let instance_extensions: Vec<&'static CStr> = surface_exts
            .iter()
            .map(|p| unsafe { CStr::from_ptr(*p) })
            .collect();
        let ctx = Arc::new(GpuContext::new(&ContextDesc {
            device_index: o.device,
            instance_extensions,
            device_extensions: vec![ash::khr::swapchain::NAME],
            ..Default::default()
        })?);
        let surface = unsafe {
            ash_window::create_surface(
                &ctx.entry,
                &ctx.instance,
                display_handle,
                window_handle,
                None,
            )
        }
        .vk("vkCreateSurfaceKHR")?;
        let size = window.inner_size();
        let swapchain = Swapchain::new(ctx.clone(), surface, [size.width, size.height], o.vsync)?;

        let gpu_scene = GpuScene::new(ctx.clone(), &o.scene)?;
        let mut settings = o.settings.clone();
        settings.compose_noisy = false;
        let renderer = RealtimeRenderer::new(ctx.clone(), gpu_scene, o.backend, settings.clone())?;
        let display = DisplayPass::new(ctx.clone())?;
        eprintln!(
            "viewer: {} on {} ({} backend, validation {})",
            o.scene.name,
            ctx.caps.device_name,
            renderer.backend.name(),
            if ctx.validation_enabled() {
                "on"
            } else {
                "off"
            }
        );

        let mut sync = FrameSync::new(ctx.clone())?;
        sync.ensure_semaphores(swapchain.images.len())?;

        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            None,
        );
        let egui_renderer = egui_ash_renderer::Renderer::with_default_allocator(
            &ctx.instance,
            ctx.physical_device,
            ctx.device.clone(),
            swapchain.ui_pass,
            egui_ash_renderer::Options {
                in_flight_frames: 1,
                srgb_framebuffer: swapchain.is_srgb(),
                ..Default::default()
            },
        )
        .map_err(ui_err)?;

        let mut ui = ui_state_from(&settings, o.vsync);
        let controller = CameraController::new(&o.camera, o.scene.bounds());
        ui.fly_speed = controller.speed;
        let scene_name = o.scene.name.clone();
        let viewer = Self {
            ctx,
            egui_renderer,
            egui_state,
            egui_ctx,
            display,
            reference: None,
            renderer,
            swapchain,
            window,
            sync,
            swapchain_stale: false,
            scene: o.scene,
            scene_name,
            camera: o.camera.clone(),
            initial_camera: o.camera,
            controller,
            backend_choice: o.backend,
            applied: ui.clone(),
            ui,
            input: Input {
                left: false,
                pan: false,
                cursor: None,
                keys: MoveKeys::default(),
            },
            error: None,
            screenshot_dir: o.screenshot_dir,
            last_screenshot: None,
            screenshot_count: 0,
            passes: Vec::new(),
            frame_ms: 0.0,
            last_frame: Instant::now(),
            frames_shown: 0,
            // The first command starts before the first frame: `frames 16` then
            // `screenshot` shows the 16th frame, as `render --frames 16` writes.
            script_mark: Some((0, Instant::now())),
            window_shot: None,
        };
        Ok(viewer)
    }

    /// The render size for the window's current size and the resolution scale.
    fn render_size(&self) -> [u32; 2] {
        let e = self.swapchain.extent;
        let s = self.ui.render_scale.clamp(0.25, 1.0);
        [
            ((e.width as f32 * s).round() as u32).max(1),
            ((e.height as f32 * s).round() as u32).max(1),
        ]
    }

    /// Brings the renderer in line with the panel: the renderer's
    /// [`RealtimeRenderer::apply`] decides what the change needs; the views
    /// restart where it reset the history (or the mode changed).
    fn apply_settings(&mut self) -> Result<(), ViewerError> {
        if self.ui.vsync != self.applied.vsync {
            self.swapchain.vsync = self.ui.vsync;
            self.swapchain_stale = true;
        }
        if self.ui.camera_mode != self.applied.camera_mode {
            self.controller.mode = self.ui.camera_mode;
        }
        self.controller.speed = self.ui.fly_speed;
        let [width, height] = self.render_size();
        let denoiser = self.ui.realtime.denoiser;
        let new = RealtimeSettings {
            width,
            height,
            paths_per_pixel: self.ui.realtime.paths_per_pixel.max(1),
            compose_noisy: self.ui.split || self.ui.view.needs_noisy_composition(),
            ..self.ui.realtime.clone().with_denoiser(denoiser)
        };
        let resized = (width, height)
            != (
                self.renderer.settings().width,
                self.renderer.settings().height,
            );
        let reset = match self.renderer.apply(&new) {
            Ok(change) => change.history_reset,
            Err(e) if self.renderer.settings().denoiser != new.denoiser => {
                self.show_error(
                    "Could not switch the denoiser",
                    format!("cannot switch the denoiser: {e}"),
                    "The viewer renders without one.",
                );
                true
            }
            Err(e) => return Err(e.into()),
        };
        // The panel shows what runs (the packing follows the denoiser; a
        // denoiser that failed is gone).
        self.ui.realtime = self.renderer.settings().clone();
        if reset || self.ui.mode != self.applied.mode {
            self.restart();
        }
        if resized {
            self.reference = None;
        }
        self.applied = self.ui.clone();
        Ok(())
    }

    /// Puts the camera at `camera`, orbiting the scene's centre, in the panel's
    /// camera mode (the fly speed stays the panel's).
    fn place_camera(&mut self, camera: Camera) {
        self.controller = CameraController::new(&camera, self.scene.bounds());
        self.controller.mode = self.ui.camera_mode;
        self.camera = camera;
    }

    /// Camera moved or lighting changed: restart the histories and the reference.
    fn restart(&mut self) {
        self.renderer.reset_history();
        if let Some(r) = self.reference.as_mut() {
            r.samples = 0;
        }
    }

    fn show_error(&mut self, title: &'static str, message: String, consequence: &'static str) {
        eprintln!("viewer: error: {message}");
        self.error = Some(ErrorDialog {
            title,
            message,
            consequence,
        });
    }

    fn input(&mut self, event: &WindowEvent) {
        match event {
            WindowEvent::MouseInput { state, button, .. } => {
                let down = *state == ElementState::Pressed;
                match button {
                    MouseButton::Left => self.input.left = down,
                    MouseButton::Right | MouseButton::Middle => self.input.pan = down,
                    _ => {}
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let p = [position.x, position.y];
                if let Some(last) = self.input.cursor {
                    let (dx, dy) = ((p[0] - last[0]) as f32, (p[1] - last[1]) as f32);
                    let fly_look = self.controller.mode == CameraMode::Fly && self.input.pan;
                    if self.input.left || fly_look {
                        self.controller.rotate(&mut self.camera, dx, dy);
                        self.restart();
                    } else if self.input.pan {
                        let h = self.swapchain.extent.height as f32;
                        self.controller.pan(&mut self.camera, dx, dy, h);
                        self.restart();
                    }
                }
                self.input.cursor = Some(p);
            }
            WindowEvent::CursorLeft { .. } => self.input.cursor = None,
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => *y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 50.0,
                };
                if steps != 0.0 {
                    self.controller.zoom(&mut self.camera, steps);
                    self.ui.fly_speed = self.controller.speed;
                    self.applied.fly_speed = self.controller.speed;
                    self.restart();
                }
            }
            WindowEvent::KeyboardInput { event, .. } => {
                let down = event.state == ElementState::Pressed;
                let PhysicalKey::Code(code) = event.physical_key else {
                    return;
                };
                let k = &mut self.input.keys;
                match code {
                    KeyCode::KeyW => k.forward = down,
                    KeyCode::KeyS => k.back = down,
                    KeyCode::KeyA => k.left = down,
                    KeyCode::KeyD => k.right = down,
                    KeyCode::KeyE => k.up = down,
                    KeyCode::KeyQ => k.down = down,
                    KeyCode::ShiftLeft | KeyCode::ShiftRight => k.fast = down,
                    KeyCode::F12 if down && !event.repeat => self.screenshot_key(),
                    KeyCode::F1 if down && !event.repeat => {
                        self.ui.show_panel = !self.ui.show_panel
                    }
                    KeyCode::Tab if down && !event.repeat => {
                        self.ui.camera_mode = match self.ui.camera_mode {
                            CameraMode::Orbit => CameraMode::Fly,
                            CameraMode::Fly => CameraMode::Orbit,
                        }
                    }
                    KeyCode::Escape if down => self.error = None,
                    _ => {}
                }
            }
            _ => {}
        }
    }

    /// Opens a dropped (or scripted) file: a scene replaces the scene, an
    /// environment map replaces the environment. Failures leave everything as
    /// it was and show the error.
    fn open_file(&mut self, path: &Path) {
        if let Err(e) = self.try_open(path) {
            // Loader errors name the file already.
            let message = if e.contains(&*path.to_string_lossy()) {
                e
            } else {
                format!("{}: {e}", path.display())
            };
            self.show_error(
                "Could not open the file",
                message,
                "The viewer keeps the scene it had.",
            );
        }
    }

    fn try_open(&mut self, path: &Path) -> Result<(), String> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        let (scene, new_camera) = match ext.as_str() {
            "gltf" | "glb" => {
                let mut s = scene::load_gltf(path).map_err(|e| e.to_string())?;
                for w in &s.report.warnings {
                    eprintln!("warning: {w}");
                }
                // Keep the environment across scene changes.
                if s.env.is_none() {
                    s.env = self.scene.env.clone();
                }
                let camera = s.camera(None).map_err(|e| e.to_string())?;
                (s, Some(camera))
            }
            "hdr" | "exr" => {
                let env = EnvMap::load(path).map_err(|e| e.to_string())?;
                let mut s = self.scene.clone();
                s.env = Some(env);
                (s, None)
            }
            _ => {
                return Err("not a scene or environment map (.gltf, .glb, .hdr, .exr)".into());
            }
        };
        let gpu_scene = GpuScene::new(self.ctx.clone(), &scene).map_err(|e| e.to_string())?;
        let mut settings: RealtimeSettings = self.renderer.settings().clone();
        let size = self.render_size();
        settings.width = size[0];
        settings.height = size[1];
        let renderer =
            RealtimeRenderer::new(self.ctx.clone(), gpu_scene, self.backend_choice, settings)
                .map_err(|e| e.to_string())?;
        self.renderer = renderer;
        self.reference = None;
        self.scene = scene;
        if let Some(c) = new_camera {
            self.place_camera(c.clone());
            // A new scene brings its own scale: the fly speed follows it.
            self.ui.fly_speed = self.controller.speed;
            self.applied.fly_speed = self.controller.speed;
            self.initial_camera = c;
            self.scene_name = self.scene.name.clone();
            self.window
                .set_title(&format!("vk-denoise — {}", path.display()));
        }
        Ok(())
    }

    fn display_settings(&self) -> DisplaySettings {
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

    /// Records one more progressive reference sample per pixel into `cmd`
    /// (the reference renderer made on first use, from the real-time
    /// renderer's scene upload).
    fn record_reference(&mut self, cmd: vk::CommandBuffer) -> Result<(), ViewerError> {
        if self.reference.is_none() {
            let renderer = ReferenceRenderer::new(
                self.ctx.clone(),
                self.renderer.shared_scene(),
                self.backend_choice,
            )?;
            self.reference = Some(Reference {
                renderer,
                samples: 0,
            });
        }
        let Some(r) = self.reference.as_mut() else {
            return Ok(());
        };
        let rt = self.renderer.settings();
        let mut s = RenderSettings::new(rt.width, rt.height, 1, self.camera.clone());
        s.max_bounces = rt.max_bounces;
        s.env = rt.env;
        s.seed = rt.seed;
        s.rr_start = rt.rr_start;
        s.texture_prefilter = rt.texture_prefilter;
        r.renderer.record_samples(cmd, &s, r.samples, 1)?;
        r.samples += 1;
        Ok(())
    }

    fn frame(&mut self) -> Result<(), ViewerError> {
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
        self.apply_settings()?;
        if self.controller.fly(&mut self.camera, self.input.keys, dt) {
            self.restart();
        }

        let cpu_start = Instant::now();
        match self.ui.mode {
            RenderMode::Realtime => {
                let t = self.renderer.render_frame(&self.camera)?;
                self.passes = t.passes;
            }
            // Recorded into this frame's command buffer, before the display.
            RenderMode::Reference => self.passes.clear(),
        }

        // The UI.
        let raw_input = self.egui_state.take_egui_input(&self.window);
        let mut actions = Vec::new();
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
            actions = ui::draw(ctx, ui_state, &info, error);
        });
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

        // Display, blit, UI, present.
        let Some(index) = self.swapchain.acquire(self.sync.acquired)? else {
            self.swapchain_stale = true;
            return Ok(());
        };
        let display_settings = self.display_settings();
        let d = self.ctx.device.clone();
        unsafe {
            d.reset_command_buffer(self.sync.cmd, vk::CommandBufferResetFlags::empty())
                .vk("vkResetCommandBuffer")?;
            d.begin_command_buffer(
                self.sync.cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .vk("vkBeginCommandBuffer")?;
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
        if self.ui.mode == RenderMode::Reference {
            self.record_reference(self.sync.cmd)?;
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
        self.display.record(
            self.sync.cmd,
            &mut self.renderer,
            &display_settings,
            accumulation,
        )?;
        if let Some(a) = accumulation {
            let ctx = self.ctx.clone();
            self.renderer
                .graph_mut()
                .release_image(&ctx, self.sync.cmd, a.image, handover);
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
            let scaled = picture.extent != extent;
            graph.record(
                &ctx,
                self.sync.cmd,
                Pass::new(
                    "blit to window",
                    Work::Blit {
                        src: picture,
                        dst: target,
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
                self.sync.cmd,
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
                    self.sync.cmd,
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
                    self.sync.cmd,
                    Pass::host_read("host read capture", buffer.raw),
                    None,
                );
            }
            graph.record(
                &ctx,
                self.sync.cmd,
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
            d.end_command_buffer(self.sync.cmd)
                .vk("vkEndCommandBuffer")?;
            let cmds = [self.sync.cmd];
            let waits = [self.sync.acquired];
            // The whole submission waits for the image: it holds only display work.
            let stages = [vk::PipelineStageFlags::ALL_COMMANDS];
            let signals = [rendered];
            let submit = [vk::SubmitInfo::default()
                .wait_semaphores(&waits)
                .wait_dst_stage_mask(&stages)
                .command_buffers(&cmds)
                .signal_semaphores(&signals)];
            d.queue_submit(self.ctx.queue, &submit, self.sync.fence)
                .vk("vkQueueSubmit")?;
        }
        let presented = self.swapchain.present(index, rendered)?;
        unsafe {
            d.wait_for_fences(&[self.sync.fence], true, u64::MAX)
                .vk("vkWaitForFences")?;
            d.reset_fences(&[self.sync.fence]).vk("vkResetFences")?;
        }
        if !presented {
            self.swapchain_stale = true;
        }
        if let Some(buffer) = capture {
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
            buffer.free(&self.ctx);
            if let Some(path) = path {
                write_png_srgb8(&path, e.width, e.height, &rgb)
                    .map_err(|e| ViewerError::Io(e.to_string()))?;
                eprintln!("viewer: saved window capture {}", path.display());
            }
        }
        self.egui_renderer
            .free_textures(&output.textures_delta.free)
            .map_err(ui_err)?;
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

    fn screenshot_key(&mut self) {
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
    fn screenshot(&mut self, stem: &Path) -> Result<(), ViewerError> {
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

    /// Runs script commands until one has to wait for later frames.
    fn run_script(&mut self, script: &mut VecDeque<Command>) -> Result<ScriptState, ViewerError> {
        while let Some(cmd) = script.front().cloned() {
            let (start_frame, started) = *self
                .script_mark
                .get_or_insert((self.frames_shown, Instant::now()));
            if started.elapsed() > SCRIPT_TIMEOUT {
                return Err(ViewerError::Script(format!(
                    "'{cmd:?}' did not complete within {} s",
                    SCRIPT_TIMEOUT.as_secs()
                )));
            }
            let done = match &cmd {
                Command::Frames(n) => self.frames_shown >= start_frame + *n as u64,
                Command::Screenshot(stem) => {
                    self.screenshot(stem)?;
                    let what = match (&self.reference, self.ui.mode) {
                        (Some(r), RenderMode::Reference) => {
                            format!(" (reference, {} samples per pixel)", r.samples)
                        }
                        _ => String::new(),
                    };
                    eprintln!("viewer: saved {}.png / .exr{what}", stem.display());
                    true
                }
                Command::Resize(w, h) => {
                    if self.frames_shown == start_frame {
                        let _ = self
                            .window
                            .request_inner_size(winit::dpi::PhysicalSize::new(*w, *h));
                    }
                    // Done once a frame has been shown at the new size.
                    let e = self.swapchain.extent;
                    e.width == *w && e.height == *h && self.frames_shown > start_frame
                }
                Command::WindowShot(path) => {
                    if self.frames_shown == start_frame {
                        self.window_shot = Some(path.clone());
                    }
                    // Done once the frame that captured it has been shown.
                    self.frames_shown > start_frame && self.window_shot.is_none()
                }
                Command::Panel(on) => {
                    self.ui.show_panel = *on;
                    true
                }
                Command::Open(path) => {
                    self.open_file(path);
                    true
                }
                Command::ExpectError => match self.error.take() {
                    Some(ErrorDialog { title, message, .. }) => {
                        eprintln!("viewer: script saw the error dialog: {title}: {message}");
                        true
                    }
                    None => {
                        return Err(ViewerError::Script(
                            "expect-error: no error dialog is shown".into(),
                        ))
                    }
                },
                Command::View(name) => {
                    let v = DisplayView::ALL
                        .iter()
                        .find(|v| {
                            v.name().eq_ignore_ascii_case(name)
                                || v.name().starts_with(name.as_str())
                        })
                        .ok_or_else(|| {
                            ViewerError::Script(format!("view '{name}': no such view"))
                        })?;
                    self.ui.view = *v;
                    true
                }
                Command::Split(on) => {
                    self.ui.split = *on;
                    true
                }
                Command::Reference(on) => {
                    self.ui.mode = if *on {
                        RenderMode::Reference
                    } else {
                        RenderMode::Realtime
                    };
                    true
                }
                Command::Quit => return Ok(ScriptState::Quit),
            };
            if !done {
                return Ok(ScriptState::Running);
            }
            script.pop_front();
            self.script_mark = None;
        }
        Ok(ScriptState::Running)
    }
}

fn ui_state_from(s: &RealtimeSettings, vsync: bool) -> UiState {
    UiState {
        show_panel: true,
        mode: RenderMode::Realtime,
        realtime: s.clone(),
        view: DisplayView::Final,
        split: false,
        split_position: 0.5,
        vsync,
        render_scale: 1.0,
        camera_mode: CameraMode::Orbit,
        fly_speed: 1.0,
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        // The fields release the rest (FrameSync, Swapchain, the renderers).
        self.ctx.wait_idle();
    }
}
