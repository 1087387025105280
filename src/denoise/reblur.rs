//! `reblur`: our ReBLUR-style recurrent denoiser, written from Zhdan, "ReBLUR:
//! A Hierarchical Recurrent Denoiser" (Ray Tracing Gems II, ch. 49) and the
//! pass structure NRD documents. It eats REBLUR-packed signals (YCoCg
//! radiance + normalized hit distance) and writes OUT_DIFF/SPEC_RADIANCE_HITDIST
//! in the same packing.
//!
//! Passes: pre-pass blur → temporal accumulation (surface and virtual-motion
//! reprojection, per-pixel history length, plane-distance/normal disocclusion)
//! → history fix (short histories) → blur → post-blur (next frame's history)
//! → temporal stabilization with anti-lag → keep history (the stabilized
//! history and this frame's guides, for the next). When TAA follows (and
//! stabilizes), the blur's output is the history, the post-blur writes the
//! outputs alone and no stabilization runs. Blur radii follow the hit-distance
//! factor and the specular lobe and shrink as the history grows.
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

/// Settings, named after NRD's ReblurSettings where they mean the same.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReblurSettings {
    /// History length cap (NRD: maxAccumulatedFrameNum, 30).
    pub max_accumulated_frames: u32,
    /// Histories shorter than this get the history fix (NRD: historyFixFrameNum, 3). At 2 the
    /// TAA-resolved frame gains a little (Cornell box against Mitsuba, 128², seeds 0-3, 16
    /// frames: HDR-FLIP 0.1025 mean at 3, 0.1011 at 2) but the unstabilized composed frame 8
    /// frames after a camera cut is 2.14x its steady error (bound 2x).
    pub history_fix_frames: u32,
    /// Blur radius at a full hit-distance factor and a one-frame history (NRD: maxBlurRadius, 30;
    /// ours is wider because its disk lies on the surface, which narrows it on screen wherever a
    /// surface is seen at an angle: Cornell box 128², HDR-FLIP 0.116 at 30 px, 0.111 at 45, 0.113
    /// at 60). All radii are pixels at 1080p and scale with the render height.
    pub max_blur_radius: f32,
    /// Smallest diffuse blur radius, pixels (NRD: minBlurRadius, 1). Kept small:
    /// the blur is recurrent, so a floor under its radius compounds frame after
    /// frame (Cornell box 128² against Mitsuba, 16 / 64 frames: HDR-FLIP 0.113 /
    /// 0.086 at the default, 0.110 / 0.091 at 1 render pixel, 0.108 / 0.108 at 2).
    pub min_blur_radius: f32,
    /// Pre-pass radii (NRD: diffusePrepassBlurRadius 30, specularPrepassBlurRadius 50). The
    /// diffuse one is off by default: the pre-pass sizes its blur by the pixel's own 1-path
    /// hit distance, which correlates with its radiance (long hits find the light), so it
    /// blurs bright pixels more than dark ones and darkens the image (Cornell box, 128²:
    /// mean −1.1 % with 30 px, −0.3 % without; HDR-FLIP 0.132 against 0.124).
    pub diffuse_prepass_radius: f32,
    /// Specular pre-pass blur radius, pixels at 1080p (0: off).
    pub specular_prepass_radius: f32,
    /// Post-blur radius relative to the blur's. A wider post-blur helps a young history and
    /// costs a converged one, whose recurrent blur it compounds (Cornell box against Mitsuba,
    /// 128², seeds 0-3, history fix at 2 frames, 16 / 64 frames: HDR-FLIP 0.1011 / 0.0816 at
    /// 0.5, 0.1000 / 0.0840 at 0.75, 0.0996 / 0.0872 at 1, the mean luminance +0.9 % at 64).
    pub post_blur_radius_scale: f32,
    /// Post-blur radius relative to the blur's when TAA resolves the output and stabilization
    /// is off ([`ReblurSettings::stabilize_before_taa`]). Then the blur's output is the history
    /// and the post-blur filters the displayed frame alone: nothing compounds it, so it can be
    /// wide. Cornell box against Mitsuba, 128², 16 frames, seeds 0-3, HDR-FLIP: 0.1025 with the
    /// recurrent post-blur at 0.5, 0.1031 / 0.1020 / 0.1013 / 0.1009 / 0.1012 / 0.1054 with a
    /// display-only one at 0.5 / 1.5 / 2 / 3 / 4 / 6; the glossy scene (README) 0.0762 →
    /// 0.0716 at 3.
    pub taa_post_blur_radius_scale: f32,
    /// Relative plane-distance tolerance of the disocclusion test and the blur weights
    /// (NRD: disocclusionThreshold, 0.01).
    pub plane_distance: f32,
    /// Stabilized history cap (NRD: maxStabilizedFrameNum, 31; 0 or 1 turns
    /// stabilization off). Without TAA after the denoiser it pays (the 64²
    /// composed frame's steady relMSE 0.00192 with 31, 0.00279 off); with TAA
    /// it costs, see [`ReblurSettings::stabilize_before_taa`].
    pub max_stabilized_frames: u32,
    /// Whether to stabilize when TAA resolves the output
    /// ([`crate::denoise::DenoiseFrame::taa_follows`]); off by default, and
    /// then the post-blur is the output's alone
    /// ([`ReblurSettings::taa_post_blur_radius_scale`]). TAA's
    /// running mean is a stabilizer already: a second running mean before it
    /// keeps the denoiser's first, blurriest outputs in the image twice over
    /// (Cornell box against Mitsuba, TAA on, 16 frames, seed 0: HDR-FLIP 128²
    /// 0.1103 stabilized, 0.1018 not; 256² 0.0851, 0.0799).
    pub stabilize_before_taa: bool,
    /// Caps the stabilized history's length at this fraction of the main
    /// history's, so that it averages only outputs of like quality (0: no
    /// cap). With the Sobol' sampler, three seeds at 16 frames, 128²: 0.114
    /// with no cap, 0.106 with 0.25, 0.103 with stabilization off.
    pub stabilized_history_fraction: f32,
    /// Neighbourhood clamp of the stabilized history, in standard deviations.
    pub antilag_sigma: f32,
    /// Allowed normal deviation as a fraction of the lobe's half-angle (NRD's lobeAngleFraction
    /// is 0.5). 0.35: reblur's wide disk otherwise averaged the reflections of small curved
    /// surfaces over too wide a turn of their normals (glossy scene of the README, 256², HDR-FLIP
    /// after 16 frames, seeds 0–3: 0.0695 at 0.5, 0.0669 at 0.35; 0.0800 → 0.0747 after 64;
    /// 0.25 / 0.3 / 0.4 at 16, seeds 0–1: 0.0687 / 0.0675 / 0.0675); flat walls do not care
    /// (the Cornell box's figures are unchanged).
    pub lobe_angle_fraction: f32,
    /// Specular roughness edge stopping, relative (NRD: roughnessFraction, 0.15).
    pub roughness_fraction: f32,
}

impl Default for ReblurSettings {
    fn default() -> Self {
        Self {
            max_accumulated_frames: 30,
            history_fix_frames: 3,
            max_blur_radius: 45.0,
            min_blur_radius: 1.0,
            diffuse_prepass_radius: 0.0,
            specular_prepass_radius: 50.0,
            post_blur_radius_scale: 0.5,
            taa_post_blur_radius_scale: 3.0,
            plane_distance: 0.02,
            max_stabilized_frames: 31,
            stabilize_before_taa: false,
            stabilized_history_fraction: 0.0,
            antilag_sigma: 1.5,
            lobe_angle_fraction: 0.35,
            roughness_fraction: 0.15,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Constants {
    size: [u32; 2],
    frame_index: u32,
    reset: u32,
    max_accumulated_frames: f32,
    history_fix_frames: f32,
    max_blur_radius: f32,
    min_blur_radius: f32,
    diff_prepass_radius: f32,
    spec_prepass_radius: f32,
    plane_distance: f32,
    max_stabilized_frames: f32,
    antilag_sigma: f32,
    hit_a: f32,
    hit_b: f32,
    hit_c: f32,
    radius_scale: f32,
    pass_kind: u32,
    lobe_angle_fraction: f32,
    roughness_fraction: f32,
    stabilized_history_fraction: f32,
    pad: [f32; 3],
    camera: CameraConstants,
}

// std140: the camera block starts on a 16-byte boundary in the shaders.
const _: () = assert!(std::mem::offset_of!(Constants, camera) % 16 == 0);

/// The render height the radii are given for.
const REFERENCE_HEIGHT: f32 = 1080.0;

const PREPASS: usize = 0;
const TEMPORAL: usize = 1;
const HISTORY_FIX: usize = 2;
const BLUR: usize = 3;
const STABILIZE: usize = 4;
const KEEP_HISTORY: usize = 5;

/// `pass_kind` of the keep-history pass when the output is kept as the
/// stabilized history (reblur_keep_history.comp).
const KEEP_OUTPUT: u32 = 3;
/// `pass_kind` of the post-blur whose output is the displayed frame's alone
/// (reblur_blur.comp: its kernel does not turn from frame to frame).
const DISPLAY_POST_BLUR: u32 = 4;

// Permanent pool, one image each where a later pass can overwrite what an
// earlier one read: the history (read by the temporal pass, overwritten by
// the post-blur, or by the blur under TAA), the stabilized history and last
// frame's guides (read by the temporal and stabilization passes, overwritten
// by the keep-history pass at the end). The history lengths are read at
// reprojected positions by the pass that writes them, so they are a ping-pong
// pair (index + frame parity).
const P_HIST_DIFF: u16 = 0;
const P_HIST_SPEC: u16 = 1;
const P_STAB_DIFF: u16 = 2;
const P_STAB_SPEC: u16 = 3;
const P_DATA: u16 = 4;
const P_VIEWZ: u16 = 6;
const P_NORMAL: u16 = 7;

/// Our ReBLUR-style denoiser: pre-pass, temporal accumulation, history fix,
/// recurrent blur, stabilization (see the README's Denoising section).
pub struct ReblurDenoiser {
    history: FrameHistory,
    signals: DenoisedSignals,
    /// Its settings; changes apply from the next recorded frame.
    pub settings: ReblurSettings,
}

impl ReblurDenoiser {
    /// The denoiser as data: pipelines, pools and the resources they bind.
    pub fn description(signals: DenoisedSignals) -> Description {
        let t = TextureSpec::full;
        let f16 = t(vk::Format::R16G16B16A16_SFLOAT);
        let spec_f16 = signals.specular_texture(vk::Format::R16G16B16A16_SFLOAT);
        let p = |shader, textures, storage| signals.pipeline(shader, textures, storage);
        // History and stabilized history (RGBA16F), history lengths (RG16F), and
        // last frame's guides: view Z (R32F) and normal + roughness in the
        // input's own packing (A2B10G10R10).
        let permanent_pool = vec![
            f16,
            spec_f16,
            f16,
            spec_f16,
            t(vk::Format::R16G16_SFLOAT),
            t(vk::Format::R16G16_SFLOAT),
            t(vk::Format::R32_SFLOAT),
            t(vk::Format::A2B10G10R10_UNORM_PACK32),
        ];
        Description {
            pipelines: vec![
                p(shaders::REBLUR_PREPASS_COMP, 4, 2),
                p(shaders::REBLUR_TEMPORAL_COMP, 10, 3),
                p(shaders::REBLUR_HISTORY_FIX_COMP, 5, 2),
                p(shaders::REBLUR_BLUR_COMP, 5, 2),
                p(shaders::REBLUR_STABILIZE_COMP, 10, 4),
                p(shaders::REBLUR_KEEP_HISTORY_COMP, 4, 4),
            ],
            permanent_pool,
            transient_pool: vec![f16, spec_f16],
            constant_buffer_max_size: std::mem::size_of::<Constants>() as u32,
        }
    }

    /// A denoiser of `signals` for `width` × `height` images.
    pub fn new(
        ctx: Arc<GpuContext>,
        width: u32,
        height: u32,
        settings: ReblurSettings,
        signals: DenoisedSignals,
    ) -> GpuResult<Self> {
        Ok(Self {
            history: FrameHistory::new(ctx, &Self::description(signals), width, height, 8)?,
            signals,
            settings,
        })
    }
}

impl DenoiserBackend for ReblurDenoiser {
    fn name(&self) -> &'static str {
        "reblur"
    }

    fn signals(&self) -> DenoisedSignals {
        self.signals
    }

    fn update(&mut self, settings: &DenoiserSettings) -> bool {
        let DenoiserSettings::Reblur(s) = settings else {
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
        // The temporal pass writes both lengths into P_DATA (x diffuse, y specular).
        let data = self.history.last_written(P_DATA)?;
        Some(HistoryLength {
            diffuse: data,
            diffuse_channel: 0,
            specular: data,
            specular_channel: 1,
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
        let [hit_a, hit_b, hit_c] = frame.hit_dist_params;
        // Radii are pixels at 1080p: the same screen fraction at any size. (NRD
        // keeps pixels; a recurrent blur at NRD's radii over-blurs small images,
        // e.g. the Cornell box at 64²: FLIP 0.33 at 30 px against 0.13 at 2 px.)
        let px = h as f32 / REFERENCE_HEIGHT;
        // TAA's running mean is the stabilizer: no stabilization pass, and the
        // post-blur filters the displayed frame alone (see the dispatches).
        let taa_stabilizes = frame.taa_follows && !s.stabilize_before_taa;
        let c = |pass_kind: u32, radius_scale: f32| Constants {
            size: [w, h],
            frame_index: frame.frame_index,
            reset: reset as u32,
            max_accumulated_frames: s.max_accumulated_frames.max(1) as f32,
            history_fix_frames: s.history_fix_frames as f32,
            max_blur_radius: s.max_blur_radius.max(0.0) * px,
            min_blur_radius: s.min_blur_radius.max(0.0) * px,
            diff_prepass_radius: s.diffuse_prepass_radius.max(0.0) * px,
            spec_prepass_radius: s.specular_prepass_radius.max(0.0) * px,
            plane_distance: s.plane_distance.max(1e-4),
            max_stabilized_frames: s.max_stabilized_frames.max(1) as f32,
            antilag_sigma: s.antilag_sigma.max(0.0),
            hit_a,
            hit_b,
            hit_c,
            radius_scale,
            pass_kind,
            lobe_angle_fraction: s.lobe_angle_fraction.clamp(0.01, 1.0),
            roughness_fraction: s.roughness_fraction.max(0.01),
            stabilized_history_fraction: s.stabilized_history_fraction.max(0.0),
            pad: [0.0; 3],
            camera: CameraConstants::new(frame),
        };
        let prepass = c(0, 1.0);
        let blur = c(1, 1.0);
        let post_blur = if taa_stabilizes {
            c(DISPLAY_POST_BLUR, s.taa_post_blur_radius_scale)
        } else {
            c(2, s.post_blur_radius_scale)
        };
        let keep_output = c(KEEP_OUTPUT, 1.0);
        let grid = [w.div_ceil(8), h.div_ceil(8)];
        let guides = [(T, U(IN_VIEWZ)), (T, U(IN_NORMAL_ROUGHNESS))];
        // The outputs double as scratch between passes, as NRD's REBLUR uses
        // them: with them the frame needs two transients, not four.
        let out = [U(OUT_DIFF_RADIANCE_HITDIST), U(OUT_SPEC_RADIANCE_HITDIST)];
        let scratch = [Tr(0), Tr(1)];
        // A spatial pass: diffuse and specular images `input` in, with the
        // guides and history lengths, two images out.
        let filter =
            |name, pipeline, input: [ResourceRef; 2], out: [ResourceRef; 2], constants| Dispatch {
                name,
                pipeline,
                resources: vec![
                    (T, input[0]),
                    (T, input[1]),
                    guides[0],
                    guides[1],
                    (T, P(P_DATA + cur)),
                    (S, out[0]),
                    (S, out[1]),
                ],
                constants: bytemuck::bytes_of::<Constants>(constants),
                grid,
            };
        let mut dispatches = vec![
            Dispatch {
                name: "reblur pre-pass",
                pipeline: PREPASS,
                resources: vec![
                    (T, U(IN_DIFF_RADIANCE_HITDIST)),
                    (T, U(IN_SPEC_RADIANCE_HITDIST)),
                    guides[0],
                    guides[1],
                    (S, scratch[0]),
                    (S, scratch[1]),
                ],
                constants: bytemuck::bytes_of(&prepass),
                grid,
            },
            Dispatch {
                name: "reblur temporal accumulation",
                pipeline: TEMPORAL,
                resources: vec![
                    (T, scratch[0]),
                    (T, scratch[1]),
                    (T, U(IN_MV)),
                    guides[0],
                    guides[1],
                    (T, P(P_HIST_DIFF)),
                    (T, P(P_HIST_SPEC)),
                    (T, P(P_DATA + prev)),
                    (T, P(P_VIEWZ)),
                    (T, P(P_NORMAL)),
                    (S, out[0]),
                    (S, out[1]),
                    (S, P(P_DATA + cur)),
                ],
                constants: bytemuck::bytes_of(&blur),
                grid,
            },
            filter("reblur history fix", HISTORY_FIX, out, scratch, &blur),
        ];
        let history = [P(P_HIST_DIFF), P(P_HIST_SPEC)];
        let keep_history = |stabilized: [ResourceRef; 2], constants| Dispatch {
            name: "reblur keep history",
            pipeline: KEEP_HISTORY,
            resources: vec![
                (T, stabilized[0]),
                (T, stabilized[1]),
                guides[0],
                guides[1],
                (S, P(P_STAB_DIFF)),
                (S, P(P_STAB_SPEC)),
                (S, P(P_VIEWZ)),
                (S, P(P_NORMAL)),
            ],
            constants: bytemuck::bytes_of::<Constants>(constants),
            grid,
        };
        if taa_stabilizes {
            // The blur's output is next frame's history (recurrent); the
            // post-blur is the displayed frame's alone, so it can be wide
            // without compounding, and the output stands in for the
            // stabilized history.
            dispatches.extend([
                filter("reblur blur", BLUR, scratch, history, &blur),
                filter("reblur post-blur", BLUR, history, out, &post_blur),
                keep_history(out, &keep_output),
            ]);
        } else {
            dispatches.extend([
                filter("reblur blur", BLUR, scratch, out, &blur),
                // The post-blur's output is next frame's history (recurrent).
                filter("reblur post-blur", BLUR, out, history, &post_blur),
                Dispatch {
                    name: "reblur temporal stabilization",
                    pipeline: STABILIZE,
                    resources: vec![
                        (T, history[0]),
                        (T, history[1]),
                        (T, U(IN_MV)),
                        guides[0],
                        guides[1],
                        (T, P(P_STAB_DIFF)),
                        (T, P(P_STAB_SPEC)),
                        (T, P(P_VIEWZ)),
                        (T, P(P_NORMAL)),
                        (T, P(P_DATA + cur)),
                        (S, out[0]),
                        (S, out[1]),
                        (S, scratch[0]),
                        (S, scratch[1]),
                    ],
                    constants: bytemuck::bytes_of(&blur),
                    grid,
                },
                keep_history(scratch, &blur),
            ]);
        }
        self.history.record(cmd, graph, &dispatches, images)
    }
}
