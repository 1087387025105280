//! Orbit and fly camera control. The camera itself stays the source of truth:
//! input moves it, and no input leaves it bit-for-bit as it was, so a viewer
//! frame matches a headless render from the same camera.
use crate::scene::Camera;
use glam::{Quat, Vec3};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraMode {
    /// Drag to orbit the target, scroll to dolly, right/middle drag to pan.
    Orbit,
    /// WASD to move, Q/E down/up, drag to look.
    Fly,
}

/// Keys held this frame (fly mode).
#[derive(Clone, Copy, Debug, Default)]
pub struct MoveKeys {
    pub forward: bool,
    pub back: bool,
    pub left: bool,
    pub right: bool,
    pub up: bool,
    pub down: bool,
    pub fast: bool,
}

impl MoveKeys {
    pub fn any(&self) -> bool {
        self.forward || self.back || self.left || self.right || self.up || self.down
    }
}

pub struct CameraController {
    pub mode: CameraMode,
    /// Orbit centre.
    pub target: Vec3,
    /// Fly speed, world units per second (scaled by the scene size at start).
    pub speed: f32,
    /// Radians per pixel of drag.
    pub look_sensitivity: f32,
}

impl CameraController {
    /// Orbits `camera`'s view of the scene bounds' centre (or a point ahead).
    pub fn new(camera: &Camera, bounds: Option<(Vec3, Vec3)>) -> Self {
        let (target, size) = match bounds {
            Some((lo, hi)) => {
                let centre = (lo + hi) * 0.5;
                // The point on the view ray nearest the centre keeps the first
                // orbit step from jumping.
                let f = camera.forward.normalize_or(Vec3::Z);
                let t = (centre - camera.position).dot(f).max(1e-3);
                (camera.position + f * t, (hi - lo).length().max(1e-3))
            }
            None => (camera.position + camera.forward.normalize_or(Vec3::Z), 1.0),
        };
        Self {
            mode: CameraMode::Orbit,
            target,
            speed: size * 0.25,
            look_sensitivity: 0.005,
        }
    }

    /// A mouse drag of (dx, dy) pixels: orbit (or look, in fly mode).
    pub fn rotate(&mut self, camera: &mut Camera, dx: f32, dy: f32) {
        if dx == 0.0 && dy == 0.0 {
            return;
        }
        let yaw = Quat::from_axis_angle(Vec3::Y, -dx * self.look_sensitivity);
        let forward = camera.forward.normalize_or(Vec3::Z);
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        // Keep away from the poles so the basis stays defined.
        let pitch_now = forward.y.clamp(-1.0, 1.0).asin();
        let pitch = (pitch_now - dy * self.look_sensitivity).clamp(-1.5, 1.5) - pitch_now;
        let rot = yaw * Quat::from_axis_angle(right, pitch);
        match self.mode {
            CameraMode::Orbit => {
                let offset = camera.position - self.target;
                camera.position = self.target + rot * offset;
                camera.forward = (self.target - camera.position).normalize_or(forward);
            }
            CameraMode::Fly => camera.forward = (rot * forward).normalize_or(forward),
        }
        camera.up = Vec3::Y;
    }

    /// A pan of (dx, dy) pixels in a view `height` pixels tall: moves camera and target.
    pub fn pan(&mut self, camera: &mut Camera, dx: f32, dy: f32, height: f32) {
        let forward = camera.forward.normalize_or(Vec3::Z);
        let right = forward.cross(camera.up).normalize_or(Vec3::X);
        let up = right.cross(forward);
        let distance = (self.target - camera.position).length().max(1e-3);
        let per_pixel = 2.0 * distance * (camera.yfov * 0.5).tan() / height.max(1.0);
        let d = (-right * dx + up * dy) * per_pixel;
        camera.position += d;
        self.target += d;
    }

    /// Scroll by `steps` (positive: closer): dolly in orbit mode, change speed in fly mode.
    pub fn zoom(&mut self, camera: &mut Camera, steps: f32) {
        match self.mode {
            CameraMode::Orbit => {
                let offset = camera.position - self.target;
                let scale = 0.9f32.powf(steps).clamp(0.01, 100.0);
                let new = offset * scale;
                if new.length() > 1e-4 {
                    camera.position = self.target + new;
                }
            }
            CameraMode::Fly => self.speed = (self.speed * 1.1f32.powf(steps)).clamp(1e-4, 1e6),
        }
    }

    /// Fly movement over `dt` seconds; true when the camera moved.
    pub fn fly(&mut self, camera: &mut Camera, keys: MoveKeys, dt: f32) -> bool {
        if !keys.any() || dt.is_nan() || dt <= 0.0 {
            return false;
        }
        let forward = camera.forward.normalize_or(Vec3::Z);
        let right = forward.cross(camera.up).normalize_or(Vec3::X);
        let axis = |p: bool, n: bool| (p as i32 - n as i32) as f32;
        let dir = forward * axis(keys.forward, keys.back)
            + right * axis(keys.right, keys.left)
            + Vec3::Y * axis(keys.up, keys.down);
        let speed = self.speed * if keys.fast { 4.0 } else { 1.0 };
        let step = dir.normalize_or_zero() * speed * dt.min(0.25);
        camera.position += step;
        self.target += step;
        step != Vec3::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Camera {
        Camera::look_at(Vec3::new(0.0, 1.0, 4.0), Vec3::new(0.0, 1.0, 0.0), 40.0)
    }

    #[test]
    fn orbit_keeps_the_distance_and_looks_at_the_target() {
        let mut c = cam();
        let mut ctl = CameraController::new(
            &c,
            Some((Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0))),
        );
        assert!((ctl.target - Vec3::new(0.0, 1.0, 0.0)).length() < 1e-5);
        ctl.rotate(&mut c, 120.0, -40.0);
        assert!(((c.position - ctl.target).length() - 4.0).abs() < 1e-4);
        let to_target = (ctl.target - c.position).normalize();
        assert!(to_target.dot(c.forward) > 0.9999);
        // Pitch stays off the poles however far one drags.
        ctl.rotate(&mut c, 0.0, -1e5);
        assert!(c.forward.y.abs() < 0.999);
        assert!(c.forward.is_finite() && c.position.is_finite());
    }

    #[test]
    fn no_input_leaves_the_camera_untouched() {
        let mut c = cam();
        let before = (c.position, c.forward, c.up);
        let mut ctl = CameraController::new(&c, None);
        ctl.rotate(&mut c, 0.0, 0.0);
        assert!(!ctl.fly(&mut c, MoveKeys::default(), 0.016));
        assert_eq!(before, (c.position, c.forward, c.up));
    }

    #[test]
    fn fly_moves_along_the_view_and_zoom_dollies() {
        let mut c = cam();
        let mut ctl = CameraController::new(&c, None);
        ctl.mode = CameraMode::Fly;
        ctl.speed = 4.0;
        let keys = MoveKeys {
            forward: true,
            ..Default::default()
        };
        assert!(ctl.fly(&mut c, keys, 0.25));
        assert!((c.position - Vec3::new(0.0, 1.0, 3.0)).length() < 1e-5);
        // A long stall (a slow frame) moves at most a quarter second's worth.
        assert!(ctl.fly(&mut c, keys, 5.0));
        assert!((c.position - Vec3::new(0.0, 1.0, 2.0)).length() < 1e-5);
        ctl.mode = CameraMode::Orbit;
        let d0 = (c.position - ctl.target).length();
        ctl.zoom(&mut c, 1.0);
        assert!(((c.position - ctl.target).length() - d0 * 0.9).abs() < 1e-4);
    }
}
