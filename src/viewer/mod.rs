//! The standalone viewer (cargo feature `viewer`): a winit window with a
//! swapchain, the real-time renderer (or a progressive reference), the
//! display pass's debug views, and an egui panel drawn by egui-ash-renderer.
//! It depends on `render`, `scene` and `gpu`; nothing depends on it.
mod app;
mod camera;
mod script;
mod swapchain;
mod ui;

use crate::gpu::{Backend, GpuError};
use crate::render::RealtimeSettings;
use crate::scene::{Camera, Scene};
use std::path::PathBuf;

/// What can stop the viewer.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// No window (no display, or the windowing system refused).
    #[error("cannot open a window: {0}")]
    Window(String),
    /// A GPU error.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// Something the device or surface cannot do.
    #[error("{0}")]
    Unsupported(String),
    /// The egui renderer failed.
    #[error("UI renderer: {0}")]
    Ui(String),
    /// A script line that cannot run, or a script that timed out.
    #[error("script: {0}")]
    Script(String),
    /// A file could not be read or written.
    #[error("{0}")]
    Io(String),
}

/// How to start the viewer.
pub struct ViewerOptions {
    /// The scene shown first.
    pub scene: Scene,
    /// Where `scene` came from (None for a built-in scene); shown in the title.
    pub scene_path: Option<PathBuf>,
    /// The starting camera.
    pub camera: Camera,
    /// The tracing back end (None: the device's best).
    pub backend: Option<Backend>,
    /// The Vulkan device's index (None: the first that can run it).
    pub device: Option<usize>,
    /// Real-time settings; width and height are the picture's (the window
    /// opens wider by the settings panel docked at its side).
    pub settings: RealtimeSettings,
    /// Commands to run (`frames N`, `screenshot STEM`, `resize W H`, `open PATH`,
    /// `view NAME`, `split on|off`, `mode realtime|reference`, `quit`, ...: see
    /// the README's viewer section); the viewer then exits when the script says `quit`.
    pub script: Option<PathBuf>,
    /// Where the screenshot key writes.
    pub screenshot_dir: PathBuf,
    /// Wait for vertical sync when presenting.
    pub vsync: bool,
    /// Meter the exposure from the frames (see `render::auto_exposure_stops`),
    /// smoothed over time, instead of the settings' fixed exposure.
    pub auto_exposure: bool,
    /// Run under the Khronos validation layer with synchronization
    /// validation (the CLI's `--validate` or `VK_DENOISE_VALIDATION=1`);
    /// any validation error then fails the run.
    pub validation: bool,
    /// How scenes opened later (`open PATH`, a dropped file) are imported:
    /// the folder their files must lie in (see `scene::ImportOptions`).
    pub import: crate::scene::ImportOptions,
}

/// Opens the window and runs until it is closed (or the script quits).
pub fn run(options: ViewerOptions) -> Result<(), ViewerError> {
    app::run(options)
}
