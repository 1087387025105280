//! The standalone viewer (cargo feature `viewer`): a winit window with a
//! swapchain, the real-time renderer (or a progressive reference), the
//! display pass's debug views, and an egui panel drawn by egui-ash-renderer.
//! It depends on `render`, `scene` and `gpu`; nothing depends on it.
mod app;
pub mod camera;
pub mod script;
mod swapchain;
pub mod ui;

use crate::gpu::{Backend, GpuError};
use crate::render::RealtimeSettings;
use crate::scene::{Camera, Scene};
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    #[error("cannot open a window: {0}")]
    Window(String),
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error("{0}")]
    Unsupported(String),
    #[error("UI renderer: {0}")]
    Ui(String),
    #[error("script: {0}")]
    Script(String),
    #[error("{0}")]
    Io(String),
}

/// How to start the viewer.
pub struct ViewerOptions {
    pub scene: Scene,
    /// Where `scene` came from (None for a built-in scene); shown in the title.
    pub scene_path: Option<PathBuf>,
    pub camera: Camera,
    pub backend: Option<Backend>,
    pub device: Option<usize>,
    /// Real-time settings; width and height are the window's inner size.
    pub settings: RealtimeSettings,
    /// Commands to run (see [`script`]); the viewer then exits when the script says `quit`.
    pub script: Option<PathBuf>,
    /// Where the screenshot key writes.
    pub screenshot_dir: PathBuf,
    pub vsync: bool,
}

/// Opens the window and runs until it is closed (or the script quits).
pub fn run(options: ViewerOptions) -> Result<(), ViewerError> {
    app::run(options)
}
