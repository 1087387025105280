//! The viewer's event loop and frame: input → UI layout (the panel docks at
//! the side; the picture gets the rest) → settings → render → display pass →
//! blit into the picture's area of the swapchain image → UI → present. Each frame's GPU work is
//! waited for before the next begins (one frame in flight): simple, and on a
//! software rasteriser the trace pass dominates anyway.
mod present;
mod reference;
mod script_runner;

use present::{ui_err, FrameSync};
use reference::Reference;
use script_runner::ScriptState;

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
    import: scene::ImportOptions,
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
    /// The part of the window the panel leaves free, in pixels: the render
    /// size follows it and the picture is blitted into it.
    picture_area: vk::Rect2D,
    /// Where the last frame's picture went in the window (logged with window shots).
    shown_rect: vk::Rect2D,
}

impl Viewer {
    fn new(event_loop: &ActiveEventLoop, o: ViewerOptions) -> Result<Self, ViewerError> {
        // `--size` is the picture's: the window opens wider by the panel's width.
        let (w, h) = (o.settings.width.max(1), o.settings.height.max(1));
        let scale = event_loop
            .primary_monitor()
            .map_or(1.0, |m| m.scale_factor());
        let mut ui = ui_state_from(&o.settings, o.vsync);
        ui.realtime.compose_noisy = false;
        ui.auto_exposure = o.auto_exposure;
        let panel_px = ui::measure_panel_width(&ui, scale as f32);
        let title = match &o.scene_path {
            Some(p) => format!("vk-denoise — {}", p.display()),
            None => format!("vk-denoise — {}", o.scene.name),
        };
        let attributes = Window::default_attributes()
            .with_title(title)
            .with_inner_size(winit::dpi::PhysicalSize::new(w + panel_px, h));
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
            validation: o.validation,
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
            "viewer: {} on {} ({} backend, {} frames in flight, validation {})",
            o.scene.name,
            ctx.caps.device_name,
            renderer.backend.name(),
            ctx.frames_in_flight(),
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
                in_flight_frames: ctx.frames_in_flight() as usize,
                srgb_framebuffer: swapchain.is_srgb(),
                ..Default::default()
            },
        )
        .map_err(ui_err)?;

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
            import: o.import,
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
            picture_area: vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent: vk::Extent2D {
                    width: w,
                    height: h,
                },
            },
            shown_rect: vk::Rect2D::default(),
        };
        Ok(viewer)
    }

    /// The render size for the picture's area and the resolution scale.
    fn render_size(&self) -> [u32; 2] {
        let e = self.picture_area.extent;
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
                        let h = self.picture_area.extent.height as f32;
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
                let mut s = scene::load_gltf_with(path, &self.import).map_err(|e| e.to_string())?;
                for w in &s.report.warnings {
                    eprintln!("warning: {w}");
                }
                // Keep the environment across scene changes; a model that
                // cannot light itself gets the default sky.
                if s.env.is_none() {
                    s.env = self.scene.env.clone();
                }
                let lighting = s.lighting();
                if s.env.is_none() && !lighting.lights_the_scene() {
                    let sky = scene::Sky::default();
                    s.env = Some(
                        sky.env_map(scene::Sky::MAP_WIDTH)
                            .map_err(|e| e.to_string())?,
                    );
                    eprintln!(
                        "lighting: the scene has no lights of its own ({}), so it is lit by {}",
                        lighting.describe(),
                        sky.describe()
                    );
                } else {
                    eprintln!("lighting: {}", lighting.describe());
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
        auto_exposure: false,
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        // The fields release the rest (FrameSync, Swapchain, the renderers).
        self.ctx.wait_idle();
    }
}
