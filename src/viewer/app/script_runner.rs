//! The script runner: `--script` commands run in order, each done once its
//! condition holds (see [`super::script`] for the commands).
use super::*;

/// How long one script command may wait for its condition.
pub(super) const SCRIPT_TIMEOUT: Duration = Duration::from_secs(120);

pub(super) enum ScriptState {
    Running,
    Quit,
}

impl Viewer {
    /// Runs script commands until one has to wait for later frames.
    pub(super) fn run_script(
        &mut self,
        script: &mut VecDeque<Command>,
    ) -> Result<ScriptState, ViewerError> {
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
