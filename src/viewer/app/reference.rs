//! Reference mode: progressive path tracing accumulated on the GPU.
use super::*;

/// The progressive reference: path-traced samples summed on the GPU in
/// the reference renderer's own accumulation image, from the real-time
/// renderer's scene upload.
pub(super) struct Reference {
    pub(super) renderer: ReferenceRenderer,
    /// Samples per pixel accumulated (0: restart with the next frame).
    pub(super) samples: u32,
}

impl Viewer {
    /// Records one more progressive reference sample per pixel into `cmd`
    /// (the reference renderer made on first use, from the real-time
    /// renderer's scene upload).
    pub(super) fn record_reference(&mut self, cmd: vk::CommandBuffer) -> Result<(), ViewerError> {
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
        r.renderer.record_samples(cmd, &s, r.samples, 1)?;
        r.samples += 1;
        Ok(())
    }
}
