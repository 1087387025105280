//! The settings panel, the statistics and the error dialog (egui). The panel
//! edits a [`UiState`]; the app compares it with what runs and applies the
//! difference, so every control has one path into the renderer.
use super::camera::CameraMode;
use crate::denoise::{DenoiserSettings, ReblurSettings, RelaxSettings};
use crate::render::{DisplayView, RealtimeSettings, Tonemapper};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderMode {
    /// Real-time frames: signals, denoiser, TAA, tonemapping.
    Realtime,
    /// Progressive path-traced accumulation (the reference renderer).
    Reference,
}

/// Everything the panel can change.
#[derive(Clone, Debug, PartialEq)]
pub struct UiState {
    pub show_panel: bool,
    pub mode: RenderMode,
    /// What the renderer runs with: the panel edits it in place, and
    /// [`RealtimeRenderer::apply`](crate::render::RealtimeRenderer::apply)
    /// decides what a change needs (its size follows the window).
    pub realtime: RealtimeSettings,
    pub view: DisplayView,
    pub split: bool,
    pub split_position: f32,
    pub vsync: bool,
    /// Render resolution relative to the picture area (the picture is blitted up).
    pub render_scale: f32,
    pub camera_mode: CameraMode,
    pub fly_speed: f32,
    /// The exposure follows the frames' metered log-average luminance.
    pub auto_exposure: bool,
}

/// What the panel shows besides the settings.
pub struct FrameInfo<'a> {
    pub device: &'a str,
    pub backend: &'a str,
    pub scene: &'a str,
    pub render_size: [u32; 2],
    pub window_size: [u32; 2],
    pub frame_ms: f64,
    pub passes: &'a [(&'static str, f64)],
    pub denoiser_mb: f64,
    pub accumulated: u32,
    pub has_env_map: bool,
    pub last_screenshot: Option<&'a str>,
}

/// One-off requests from the panel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UiAction {
    Screenshot,
    ResetHistory,
    ResetCamera,
    DismissError,
}

/// What the error dialog shows: what failed (its title), why, and what the
/// viewer kept instead.
pub struct ErrorDialog {
    pub title: &'static str,
    pub message: String,
    pub consequence: &'static str,
}

/// The settings panel's width when the viewer opens, in points, unless a row
/// needs more (the user can drag its edge); the window opens wider than the
/// picture by the panel ([`measure_panel_width`]).
pub const PANEL_WIDTH: f32 = 300.0;

/// What [`draw`] leaves for the frame.
pub struct UiOutcome {
    pub actions: Vec<UiAction>,
    /// The window's area the panel leaves free, in points: the picture fills it.
    pub picture_area: egui::Rect,
}

/// The panel's width in pixels as it lays out `state` (its widest row can
/// make it wider than [`PANEL_WIDTH`]), measured on a throwaway context before
/// the window opens, so that the window can open wide enough for the picture
/// to have the size asked for.
pub fn measure_panel_width(state: &UiState, pixels_per_point: f32) -> u32 {
    let ctx = egui::Context::default();
    let mut state = state.clone();
    let info = FrameInfo {
        device: "",
        backend: "",
        scene: "",
        render_size: [1, 1],
        window_size: [1, 1],
        frame_ms: 0.0,
        passes: &[],
        denoiser_mb: 0.0,
        accumulated: 0,
        has_env_map: true,
        last_screenshot: None,
    };
    let mut width = PANEL_WIDTH;
    // The second pass lays out with the width the first one stored.
    for _ in 0..2 {
        let mut input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(4096.0, 2048.0),
            )),
            ..Default::default()
        };
        input
            .viewports
            .entry(egui::ViewportId::ROOT)
            .or_default()
            .native_pixels_per_point = Some(pixels_per_point);
        let _ = ctx.run(input, |ctx| {
            width = draw(ctx, &mut state, &info, None).picture_area.min.x;
        });
    }
    (width * pixels_per_point).ceil() as u32
}

pub fn draw(
    ctx: &egui::Context,
    state: &mut UiState,
    info: &FrameInfo,
    error: Option<&ErrorDialog>,
) -> UiOutcome {
    let mut actions = Vec::new();
    if let Some(error) = error {
        egui::Window::new(error.title)
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
            .show(ctx, |ui| {
                ui.label(&error.message);
                ui.label(error.consequence);
                if ui.button("OK").clicked() {
                    actions.push(UiAction::DismissError);
                }
            });
    }
    // Docked at the side, so the picture is never covered: the render area is
    // what the panel leaves (its resolution follows), and F1 gives it the window.
    if state.show_panel {
        egui::SidePanel::left("settings")
            .resizable(true)
            .default_width(PANEL_WIDTH)
            .width_range(200.0..=640.0)
            .show(ctx, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| panel(ui, state, info, &mut actions));
            });
    }
    UiOutcome {
        actions,
        picture_area: ctx.available_rect(),
    }
}

fn panel(ui: &mut egui::Ui, s: &mut UiState, info: &FrameInfo, actions: &mut Vec<UiAction>) {
    ui.label(format!(
        "{} — {} ({} backend)",
        info.scene, info.device, info.backend
    ));
    ui.label(format!(
        "{}×{} (window {}×{}), {:.1} ms/frame ({:.1} fps)",
        info.render_size[0],
        info.render_size[1],
        info.window_size[0],
        info.window_size[1],
        info.frame_ms,
        if info.frame_ms > 0.0 {
            1000.0 / info.frame_ms
        } else {
            0.0
        }
    ));
    ui.horizontal(|ui| {
        if ui.button("Screenshot (F12)").clicked() {
            actions.push(UiAction::Screenshot);
        }
        if ui.button("Reset history").clicked() {
            actions.push(UiAction::ResetHistory);
        }
        if ui.button("Reset camera").clicked() {
            actions.push(UiAction::ResetCamera);
        }
    });
    if let Some(p) = info.last_screenshot {
        ui.small(format!("saved {p}"));
    }

    egui::CollapsingHeader::new("Rendering")
        .default_open(true)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.selectable_value(&mut s.mode, RenderMode::Realtime, "real-time");
                ui.selectable_value(&mut s.mode, RenderMode::Reference, "reference");
            });
            if s.mode == RenderMode::Reference {
                ui.label(format!("{} samples per pixel", info.accumulated));
            }
            let r = &mut s.realtime;
            let current = DenoiserSettings::choice_name(&r.denoiser);
            egui::ComboBox::from_label("denoiser")
                .selected_text(current)
                .show_ui(ui, |ui| {
                    for choice in DenoiserSettings::choices() {
                        if choice.is_some_and(|d| !d.available()) {
                            continue;
                        }
                        let name = DenoiserSettings::choice_name(&choice);
                        if ui.selectable_label(name == current, name).clicked() && name != current {
                            r.denoiser = choice;
                        }
                    }
                });
            ui.add(egui::Slider::new(&mut r.max_bounces, 1..=64).text("bounces"));
            ui.add(egui::Slider::new(&mut r.paths_per_pixel, 1..=16).text("paths per signal"));
            ui.add(egui::Slider::new(&mut r.psr_max_hops, 0..=8).text("PSR mirror hops (0 off)"));
            ui.checkbox(&mut r.lobe_choice, "one path, random lobe");
            ui.checkbox(&mut r.jitter, "sub-pixel jitter");
            ui.add(egui::Slider::new(&mut s.render_scale, 0.25..=1.0).text("resolution scale"));
            ui.checkbox(&mut s.vsync, "vsync");
        });

    egui::CollapsingHeader::new("Frame").show(ui, |ui| {
        let (post, env) = (&mut s.realtime.post, &mut s.realtime.env);
        ui.checkbox(&mut post.taa, "TAA");
        egui::ComboBox::from_label("tonemapper")
            .selected_text(post.tonemapper.name())
            .show_ui(ui, |ui| {
                for t in Tonemapper::ALL {
                    ui.selectable_value(&mut post.tonemapper, t, t.name());
                }
            });
        ui.add_enabled(
            !s.auto_exposure,
            egui::Slider::new(&mut post.exposure_stops, -8.0..=8.0).text("exposure (stops)"),
        );
        ui.checkbox(&mut s.auto_exposure, "auto exposure");
        ui.add_enabled(
            info.has_env_map,
            egui::Slider::new(&mut env.intensity, 0.0..=8.0).text("env intensity"),
        );
        ui.add_enabled(
            info.has_env_map,
            egui::Slider::new(&mut env.rotation_deg, -180.0..=180.0).text("env rotation (°)"),
        );
    });

    egui::CollapsingHeader::new("Debug view").show(ui, |ui| {
        egui::ComboBox::from_label("show")
            .selected_text(s.view.name())
            .show_ui(ui, |ui| {
                for v in DisplayView::ALL {
                    ui.selectable_value(&mut s.view, v, v.name());
                }
            });
        ui.checkbox(&mut s.split, "split screen: undenoised | view");
        if s.split {
            ui.add(egui::Slider::new(&mut s.split_position, 0.0..=1.0).text("split"));
        }
    });

    match &mut s.realtime.denoiser {
        Some(DenoiserSettings::Reblur(r)) => {
            egui::CollapsingHeader::new("reblur settings").show(ui, |ui| reblur(ui, r));
        }
        Some(DenoiserSettings::Relax(r)) => {
            egui::CollapsingHeader::new("relax settings").show(ui, |ui| relax(ui, r));
        }
        _ => {}
    }

    egui::CollapsingHeader::new("Camera").show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.selectable_value(&mut s.camera_mode, CameraMode::Orbit, "orbit");
            ui.selectable_value(&mut s.camera_mode, CameraMode::Fly, "fly");
        });
        ui.add(
            egui::Slider::new(&mut s.fly_speed, 0.001..=100.0)
                .logarithmic(true)
                .text("fly speed (units/s)"),
        );
        ui.small("orbit: drag to orbit, right/middle drag to pan, wheel to dolly");
        ui.small("fly: WASD move, Q/E down/up, Shift faster, drag to look");
        ui.small("Tab: orbit/fly · F1: panel · F12: screenshot · drop .gltf/.glb/.hdr/.exr");
    });

    egui::CollapsingHeader::new("GPU timings")
        .default_open(true)
        .show(ui, |ui| {
            egui::Grid::new("timings").striped(true).show(ui, |ui| {
                let mut total = 0.0;
                for (name, ms) in info.passes {
                    ui.label(*name);
                    ui.label(format!("{ms:.2} ms"));
                    ui.end_row();
                    total += ms;
                }
                ui.label("GPU total");
                ui.label(format!("{total:.2} ms"));
                ui.end_row();
            });
            if info.denoiser_mb > 0.0 {
                ui.label(format!("denoiser memory {:.1} MB", info.denoiser_mb));
            }
        });
}

fn reblur(ui: &mut egui::Ui, r: &mut ReblurSettings) {
    ui.add(egui::Slider::new(&mut r.max_accumulated_frames, 1..=60).text("max accumulated frames"));
    ui.add(egui::Slider::new(&mut r.history_fix_frames, 0..=8).text("history fix frames"));
    ui.add(
        egui::Slider::new(&mut r.max_blur_radius, 0.0..=60.0).text("max blur radius (px @1080p)"),
    );
    ui.add(egui::Slider::new(&mut r.min_blur_radius, 0.0..=10.0).text("min blur radius"));
    ui.add(
        egui::Slider::new(&mut r.diffuse_prepass_radius, 0.0..=60.0)
            .text("diffuse pre-pass radius"),
    );
    ui.add(
        egui::Slider::new(&mut r.specular_prepass_radius, 0.0..=60.0)
            .text("specular pre-pass radius"),
    );
    ui.add(
        egui::Slider::new(&mut r.max_stabilized_frames, 0..=63).text("stabilized frames (0 off)"),
    );
    ui.checkbox(&mut r.stabilize_before_taa, "stabilize before TAA too");
    ui.add(
        egui::Slider::new(&mut r.taa_post_blur_radius_scale, 0.0..=6.0)
            .text("post-blur scale under TAA"),
    );
    ui.add(egui::Slider::new(&mut r.antilag_sigma, 0.5..=8.0).text("anti-lag sigma"));
}

fn relax(ui: &mut egui::Ui, r: &mut RelaxSettings) {
    ui.add(egui::Slider::new(&mut r.max_accumulated_frames, 1..=60).text("max accumulated frames"));
    ui.add(
        egui::Slider::new(&mut r.max_fast_accumulated_frames, 1..=30).text("fast history frames"),
    );
    ui.add(egui::Slider::new(&mut r.atrous_iterations, 1..=8).text("à-trous iterations"));
    ui.add(egui::Slider::new(&mut r.phi_luminance, 0.1..=10.0).text("phi luminance"));
    ui.add(egui::Slider::new(&mut r.phi_normal, 1.0..=256.0).text("phi normal"));
    ui.add(egui::Slider::new(&mut r.history_clamp_sigma, 0.5..=8.0).text("history clamp sigma"));
    ui.add(
        egui::Slider::new(&mut r.specular_prepass_radius, 0.0..=60.0)
            .text("specular pre-pass radius"),
    );
    ui.checkbox(&mut r.history_feedback, "feed à-trous back as history");
}
