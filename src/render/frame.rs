//! Per-frame constants shared by every pass (binding 1, shaders/include/frame.glsl).
use super::scene_gpu::{EnvParams, GpuScene};
use crate::scene::Camera;

/// `flags` bit: no environment next-event estimation (BSDF sampling only).
pub const FLAG_NO_ENV_LIGHT_SAMPLING: u32 = 1;
/// `flags` bit: every camera ray through the pixel centre (no pixel filter).
pub const FLAG_PIXEL_CENTRE: u32 = 2;
/// `flags` bit: reference mode draws white-noise samples (PCG) instead of
/// the padded Owen-scrambled Sobol' sequence.
pub const FLAG_INDEPENDENT_SAMPLES: u32 = 4;

/// Bounces before Russian roulette may end a path (the integrator's default).
pub const DEFAULT_RR_START: u32 = 3;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct FrameUniforms {
    pub cam_position: [f32; 3],
    pub tan_half_fov_y: f32,
    pub cam_right: [f32; 3],
    pub aspect: f32,
    pub cam_up: [f32; 3],
    pub env_intensity: f32,
    pub cam_forward: [f32; 3],
    pub env_rotation: f32,
    pub image_size: [u32; 2],
    pub max_bounces: u32,
    pub seed: u32,
    pub num_lights: u32,
    pub num_emissive: u32,
    pub env_width: u32,
    pub env_height: u32,
    pub pixel_spread: f32,
    pub flags: u32,
    pub frame_index: u32,
    pub psr_max_hops: u32,
    pub prev_cam_position: [f32; 3],
    pub prev_tan_half_fov_y: f32,
    pub prev_cam_right: [f32; 3],
    pub prev_aspect: f32,
    pub prev_cam_up: [f32; 3],
    pub hit_dist_a: f32,
    pub prev_cam_forward: [f32; 3],
    pub hit_dist_b: f32,
    pub jitter: [f32; 2],
    pub hit_dist_c: f32,
    pub signal_flags: u32,
    /// Russian roulette starts after this many bounces.
    pub rr_start: u32,
    /// Scale of the self-intersection offsets near the origin (see
    /// [`GpuScene::ray_offset_scale`]).
    pub ray_offset_scale: f32,
}

pub use crate::scene::CameraBasis;

impl FrameUniforms {
    pub fn new(scene: &GpuScene, camera: &Camera, width: u32, height: u32, env: EnvParams) -> Self {
        // The GPU works relative to the scene's render origin.
        let b = CameraBasis::new(camera, width, height).relative_to(scene.render_origin);
        let mut u = Self {
            image_size: [width, height],
            num_lights: scene.num_lights,
            num_emissive: scene.num_emissive,
            env_width: scene.env_size.0,
            env_height: scene.env_size.1,
            env_intensity: env.intensity,
            env_rotation: env.rotation_deg.to_radians(),
            pixel_spread: (2.0 * b.tan_half_fov_y / height as f32).atan(),
            hit_dist_a: 3.0,
            hit_dist_b: 0.1,
            hit_dist_c: 20.0,
            rr_start: DEFAULT_RR_START,
            ray_offset_scale: scene.ray_offset_scale,
            // No environment, nothing to sample: the unspecialised pipeline
            // (`SceneFeatures::ALL`) then skips env NEE at run time as the
            // specialised one does at compile time, so both draw the same
            // random numbers and render the same image.
            flags: if scene.has_env {
                0
            } else {
                FLAG_NO_ENV_LIGHT_SAMPLING
            },
            ..Default::default()
        };
        u.set_camera(&b);
        u.set_prev_camera(&b);
        u
    }

    /// Russian roulette's start and texture prefiltering, which both renderers set.
    pub fn set_path_options(&mut self, rr_start: u32, texture_prefilter: bool) {
        self.rr_start = rr_start;
        if !texture_prefilter {
            // A zero cone: every texture lookup at the base level.
            self.pixel_spread = 0.0;
        }
    }

    pub fn set_camera(&mut self, b: &CameraBasis) {
        self.cam_position = b.position.to_array();
        self.cam_right = b.right.to_array();
        self.cam_up = b.up.to_array();
        self.cam_forward = b.forward.to_array();
        self.tan_half_fov_y = b.tan_half_fov_y;
        self.aspect = b.aspect;
    }

    pub fn set_prev_camera(&mut self, b: &CameraBasis) {
        self.prev_cam_position = b.position.to_array();
        self.prev_cam_right = b.right.to_array();
        self.prev_cam_up = b.up.to_array();
        self.prev_cam_forward = b.forward.to_array();
        self.prev_tan_half_fov_y = b.tan_half_fov_y;
        self.prev_aspect = b.aspect;
    }
}
