//! `relax`: our RELAX-style denoiser, written from SVGF (Schied et al. 2017):
//! temporal accumulation with reprojection and luminance moments, variance
//! estimation (spatial for short histories), then à-trous iterations with
//! plane-distance, normal and luminance edge stopping. It eats NRD's inputs in
//! RELAX packing (RGB radiance + hit distance) and writes OUT_DIFF/SPEC_RADIANCE_HITDIST,
//! and it is described in the executor's NRD-shaped form.
use super::executor::{Access, Description, Dispatch, ResourceRef, TextureSpec};
use super::{
    resource, CameraConstants, DenoiseFrame, DenoisedSignals, DenoiserBackend, DenoiserSettings,
    FrameHistory, HistoryLength,
};
use crate::gpu::graph::FrameGraph;
use crate::gpu::{GpuContext, GpuResult, Image};
use crate::shaders;
use ash::vk;
use std::collections::HashMap;
use std::sync::Arc;

/// Settings, named after NRD's RelaxSettings where they mean the same.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelaxSettings {
    /// History length cap (NRD: diffuse/specularMaxAccumulatedFrameNum, 30).
    pub max_accumulated_frames: u32,
    /// Luminance edge stopping in units of the local standard deviation (NRD: phiLuminance, 2).
    pub phi_luminance: f32,
    /// Normal edge-stopping exponent.
    pub phi_normal: f32,
    /// Relative plane-distance threshold for disocclusion and edge stopping (NRD: depthThreshold).
    pub depth_threshold: f32,
    /// Below this history length the variance is estimated spatially (NRD: spatialVarianceEstimationHistoryThreshold, 3).
    pub variance_history_threshold: u32,
    /// À-trous iterations (NRD: atrousIterationNum, 5; 1..=8). 3 measured best at
    /// 64²-128² (Cornell box HDR-FLIP 0.107 against 0.128 with 4 and 0.138 with 5).
    pub atrous_iterations: u32,
    /// Length of the fast history the slow one is clamped to (NRD: diffuse/specularMaxFastAccumulatedFrameNum, 6).
    pub max_fast_accumulated_frames: u32,
    /// Width of the clamp around the fast history, in its standard deviations (NRD: historyClampingColorBoxSigmaScale, 2).
    pub history_clamp_sigma: f32,
    /// Specular roughness edge stopping, relative (NRD: roughnessFraction, 0.15).
    pub roughness_fraction: f32,
    /// Feed the first à-trous iteration back as the history, as SVGF does. Off by
    /// default: it lowers the noise, but the luminance-stopped filter darkens
    /// fireflies' surroundings less than the fireflies themselves, and fed back
    /// that energy loss compounds (Cornell box, 48 frames: −3.7 % with, −1.9 % without).
    pub history_feedback: bool,
    /// Pre-pass blur radii, pixels at 1080p, scaled with the render height
    /// (NRD: diffuse/specularPrepassBlurRadius); 0 skips the pre-pass's blur. The
    /// diffuse one is off: a geometry-only blur of 1-path input turns per-pixel noise
    /// into blotches that the luminance-stopped à-trous cannot tell from lighting
    /// (Cornell box, 128², HDR-FLIP 0.096 without, 0.111 with 30 px).
    pub diffuse_prepass_radius: f32,
    /// Specular pre-pass blur radius, pixels at 1080p (0: off).
    pub specular_prepass_radius: f32,
    /// Allowed normal deviation in the pre-pass as a fraction of the lobe's half-angle.
    pub lobe_angle_fraction: f32,
    /// Histories shorter than this get the disocclusion fix (NRD: historyFixFrameNum, 3).
    pub history_fix_frames: u32,
    /// The fix's tap spacing at a one-frame history, pixels at 1080p (NRD: historyFixStrideBetweenSamples, 14).
    pub history_fix_stride: f32,
}

impl Default for RelaxSettings {
    fn default() -> Self {
        Self {
            max_accumulated_frames: 30,
            phi_luminance: 2.0,
            phi_normal: 64.0,
            depth_threshold: 0.02,
            variance_history_threshold: 3,
            atrous_iterations: 3,
            max_fast_accumulated_frames: 6,
            history_clamp_sigma: 3.0,
            roughness_fraction: 0.15,
            history_feedback: false,
            diffuse_prepass_radius: 0.0,
            specular_prepass_radius: 50.0,
            lobe_angle_fraction: 0.5,
            history_fix_frames: 3,
            history_fix_stride: 14.0,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Constants {
    size: [u32; 2],
    step: u32,
    reset: u32,
    max_accumulated_frames: f32,
    phi_luminance: f32,
    phi_normal: f32,
    depth_threshold: f32,
    variance_history_threshold: f32,
    max_fast_accumulated_frames: f32,
    roughness_fraction: f32,
    history_clamp_sigma: f32,
    diff_prepass_radius: f32,
    spec_prepass_radius: f32,
    lobe_angle_fraction: f32,
    frame_index: u32,
    history_fix_frames: f32,
    history_fix_stride: f32,
    pad: [f32; 2],
    camera: CameraConstants,
}

// std140: the camera block starts on a 16-byte boundary in the shaders.
const _: () = assert!(std::mem::offset_of!(Constants, camera) % 16 == 0);

const TEMPORAL: usize = 0;
const VARIANCE: usize = 1;
const ATROUS: usize = 2;
const ATROUS_FEEDBACK: usize = 3;
const PREPASS: usize = 4;
const HISTORY_CLAMP: usize = 5;
const HISTORY_FIX: usize = 6;

// Permanent pool. One image each for the history, kept by the history-clamp
// pass after the temporal pass has read it, and for last frame's guides,
// copied there too; the fast histories, which carry the luminance variance,
// are read at reprojected positions by the pass that writes them, so they are
// ping-pong pairs (index + frame parity).
const P_DIFF: u16 = 0;
const P_SPEC: u16 = 1;
const P_FAST_DIFF: u16 = 2;
const P_FAST_SPEC: u16 = 4;
const P_VIEWZ: u16 = 6;
const P_NORMAL: u16 = 7;

/// Our SVGF-style RELAX denoiser: pre-pass, temporal accumulation with a
/// fast history, history fix and clamp, variance, à-trous (see the README's Denoising section).
pub struct RelaxDenoiser {
    history: FrameHistory,
    signals: DenoisedSignals,
    /// Its settings; changes apply from the next recorded frame.
    pub settings: RelaxSettings,
}

impl RelaxDenoiser {
    /// The denoiser as data: pipelines, pools and the resources they bind.
    pub fn description(signals: DenoisedSignals) -> Description {
        let f16 = vk::Format::R16G16B16A16_SFLOAT;
        let t = TextureSpec::full;
        let ts = |format| signals.specular_texture(format);
        let p = |shader, textures, storage| signals.pipeline(shader, textures, storage);
        Description {
            pipelines: vec![
                p(shaders::RELAX_TEMPORAL_COMP, 11, 4),
                p(shaders::RELAX_VARIANCE_COMP, 8, 2),
                p(shaders::RELAX_ATROUS_COMP, 4, 2),
                p(shaders::RELAX_ATROUS_FEEDBACK_COMP, 4, 4),
                p(shaders::RELAX_PREPASS_COMP, 4, 2),
                p(shaders::RELAX_HISTORY_CLAMP_COMP, 6, 4),
                p(shaders::RELAX_HISTORY_FIX_COMP, 4, 2),
            ],
            // P_DIFF, P_SPEC, the P_FAST_DIFF and P_FAST_SPEC pairs, P_VIEWZ, P_NORMAL.
            permanent_pool: vec![
                t(f16),
                ts(f16),
                t(f16),
                t(f16),
                ts(f16),
                ts(f16),
                t(vk::Format::R32_SFLOAT),
                // Normal + roughness in the input's own packing.
                t(vk::Format::A2B10G10R10_UNORM_PACK32),
            ],
            // The outputs double as the other half of the scratch (see `record`).
            transient_pool: vec![t(f16), ts(f16)],
            constant_buffer_max_size: std::mem::size_of::<Constants>() as u32,
        }
    }

    /// A denoiser of `signals` for `width` × `height` images.
    pub fn new(
        ctx: Arc<GpuContext>,
        width: u32,
        height: u32,
        settings: RelaxSettings,
        signals: DenoisedSignals,
    ) -> GpuResult<Self> {
        Ok(Self {
            history: FrameHistory::new(ctx, &Self::description(signals), width, height, 16)?,
            signals,
            settings,
        })
    }
}

impl DenoiserBackend for RelaxDenoiser {
    fn name(&self) -> &'static str {
        "relax"
    }

    fn signals(&self) -> DenoisedSignals {
        self.signals
    }

    fn update(&mut self, settings: &DenoiserSettings) -> bool {
        let DenoiserSettings::Relax(s) = settings else {
            return false;
        };
        self.settings = *s;
        true
    }

    fn reset_history(&mut self) {
        self.history.request_reset();
    }

    fn memory_bytes(&self) -> u64 {
        self.history.executor.memory_bytes()
    }

    fn history_length(&self) -> Option<HistoryLength<'_>> {
        // The temporal pass keeps each history's length in its alpha.
        Some(HistoryLength {
            diffuse: self.history.executor.permanent(P_DIFF as usize)?,
            diffuse_channel: 3,
            specular: self.history.executor.permanent(P_SPEC as usize)?,
            specular_channel: 3,
            max_frames: self.settings.max_accumulated_frames.max(1) as f32,
        })
    }

    fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        graph: &mut FrameGraph,
        frame: &DenoiseFrame,
        images: &HashMap<u32, &Image>,
    ) -> GpuResult<()> {
        use resource::*;
        use Access::{StorageTexture as S, Texture as T};
        use ResourceRef::{Permanent as P, Transient as Tr, User as U};
        let (w, h) = (self.history.executor.width, self.history.executor.height);
        let (cur, prev) = self.history.parity();
        let reset = self.history.resetting();
        let s = &self.settings;
        let camera = CameraConstants::new(frame);
        // Radii are pixels at 1080p, as reblur's.
        let px = h as f32 / 1080.0;
        let c = |step: u32, reset: bool| Constants {
            size: [w, h],
            step,
            reset: reset as u32,
            max_accumulated_frames: s.max_accumulated_frames.max(1) as f32,
            phi_luminance: s.phi_luminance,
            phi_normal: s.phi_normal,
            depth_threshold: s.depth_threshold,
            variance_history_threshold: s.variance_history_threshold as f32,
            max_fast_accumulated_frames: s.max_fast_accumulated_frames.max(1) as f32,
            roughness_fraction: s.roughness_fraction,
            history_clamp_sigma: s.history_clamp_sigma,
            diff_prepass_radius: s.diffuse_prepass_radius.max(0.0) * px,
            spec_prepass_radius: s.specular_prepass_radius.max(0.0) * px,
            lobe_angle_fraction: s.lobe_angle_fraction.clamp(0.01, 1.0),
            frame_index: frame.frame_index,
            history_fix_frames: s.history_fix_frames as f32,
            history_fix_stride: s.history_fix_stride.max(0.0) * px,
            pad: [0.0; 2],
            camera,
        };
        let iterations = s.atrous_iterations.clamp(1, 8);
        let mut constants: Vec<Constants> = vec![c(1, reset), c(1, false)];
        for i in 0..iterations {
            constants.push(c(1 << i, false));
        }
        let grid = [w.div_ceil(8), h.div_ceil(8)];
        // Two sets of scratch images: the transients and the outputs (which
        // NRD's REBLUR also uses as scratch). The pre-pass writes the
        // transients, the temporal pass the outputs; from the history fix on,
        // each pass writes the set its input is not in, and the fix picks its
        // set so that the last à-trous iteration lands in the outputs.
        let scratch = [Tr(0), Tr(1)];
        let out = [U(OUT_DIFF_RADIANCE_HITDIST), U(OUT_SPEC_RADIANCE_HITDIST)];
        let (fixed, varied) = if iterations % 2 == 1 {
            (out, scratch)
        } else {
            (scratch, out)
        };
        let mut dispatches = vec![
            Dispatch {
                name: "relax pre-pass",
                pipeline: PREPASS,
                resources: vec![
                    (T, U(IN_DIFF_RADIANCE_HITDIST)),
                    (T, U(IN_SPEC_RADIANCE_HITDIST)),
                    (T, U(IN_VIEWZ)),
                    (T, U(IN_NORMAL_ROUGHNESS)),
                    (S, scratch[0]),
                    (S, scratch[1]),
                ],
                constants: bytemuck::bytes_of(&constants[0]),
                grid,
            },
            Dispatch {
                name: "relax temporal accumulation",
                pipeline: TEMPORAL,
                resources: vec![
                    (T, scratch[0]),
                    (T, scratch[1]),
                    (T, U(IN_MV)),
                    (T, U(IN_VIEWZ)),
                    (T, U(IN_NORMAL_ROUGHNESS)),
                    (T, P(P_DIFF)),
                    (T, P(P_SPEC)),
                    (T, P(P_VIEWZ)),
                    (T, P(P_NORMAL)),
                    (T, P(P_FAST_DIFF + prev)),
                    (T, P(P_FAST_SPEC + prev)),
                    (S, out[0]),
                    (S, out[1]),
                    (S, P(P_FAST_DIFF + cur)),
                    (S, P(P_FAST_SPEC + cur)),
                ],
                constants: bytemuck::bytes_of(&constants[0]),
                grid,
            },
            // Keeps the clamped history and this frame's guides for the next.
            Dispatch {
                name: "relax history clamp",
                pipeline: HISTORY_CLAMP,
                resources: vec![
                    (T, out[0]),
                    (T, out[1]),
                    (T, P(P_FAST_DIFF + cur)),
                    (T, P(P_FAST_SPEC + cur)),
                    (T, U(IN_VIEWZ)),
                    (T, U(IN_NORMAL_ROUGHNESS)),
                    (S, P(P_DIFF)),
                    (S, P(P_SPEC)),
                    (S, P(P_VIEWZ)),
                    (S, P(P_NORMAL)),
                ],
                constants: bytemuck::bytes_of(&constants[0]),
                grid,
            },
            Dispatch {
                name: "relax disocclusion fix",
                pipeline: HISTORY_FIX,
                resources: vec![
                    (T, P(P_DIFF)),
                    (T, P(P_SPEC)),
                    (T, U(IN_VIEWZ)),
                    (T, U(IN_NORMAL_ROUGHNESS)),
                    (S, fixed[0]),
                    (S, fixed[1]),
                ],
                constants: bytemuck::bytes_of(&constants[1]),
                grid,
            },
            Dispatch {
                name: "relax variance",
                pipeline: VARIANCE,
                resources: vec![
                    (T, fixed[0]),
                    (T, fixed[1]),
                    (T, P(P_DIFF)),
                    (T, P(P_SPEC)),
                    (T, P(P_FAST_DIFF + cur)),
                    (T, P(P_FAST_SPEC + cur)),
                    (T, U(IN_VIEWZ)),
                    (T, U(IN_NORMAL_ROUGHNESS)),
                    (S, varied[0]),
                    (S, varied[1]),
                ],
                constants: bytemuck::bytes_of(&constants[1]),
                grid,
            },
        ];
        for i in 0..iterations as usize {
            let (src, dst) = if i % 2 == 0 {
                (varied, fixed)
            } else {
                (fixed, varied)
            };
            let mut resources = vec![
                (T, src[0]),
                (T, src[1]),
                (T, U(IN_VIEWZ)),
                (T, U(IN_NORMAL_ROUGHNESS)),
                (S, dst[0]),
                (S, dst[1]),
            ];
            // SVGF feeds the first iteration's result back as next frame's history.
            let feedback = i == 0 && s.history_feedback;
            if feedback {
                resources.push((S, P(P_DIFF)));
                resources.push((S, P(P_SPEC)));
            }
            dispatches.push(Dispatch {
                name: if feedback {
                    "relax a-trous (history feedback)"
                } else {
                    "relax a-trous"
                },
                pipeline: if feedback { ATROUS_FEEDBACK } else { ATROUS },
                resources,
                constants: bytemuck::bytes_of(&constants[2 + i]),
                grid,
            });
        }
        self.history.record(cmd, graph, &dispatches, images)
    }
}
