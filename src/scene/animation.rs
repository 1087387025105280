//! glTF node animation: the node hierarchy with local TRS, and channels
//! (translation, rotation, scale) with LINEAR, STEP or CUBICSPLINE samplers.
//! Evaluating at a time gives every instance's world transform.
use glam::{Mat4, Quat, Vec3};

/// A glTF node: its parent and local translation, rotation and scale.
#[derive(Clone, Debug)]
pub struct Node {
    /// The parent node (None for a root).
    pub parent: Option<usize>,
    /// Local translation.
    pub translation: Vec3,
    /// Local rotation.
    pub rotation: Quat,
    /// Local scale.
    pub scale: Vec3,
}

impl Node {
    /// The local transform (T · R · S).
    pub fn local(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// A sampler's interpolation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Linear (spherical linear for rotations).
    Linear,
    /// The earlier key's value, held.
    Step,
    /// Hermite spline with in- and out-tangents per key.
    CubicSpline,
}

/// The keyed values of a channel.
#[derive(Clone, Debug)]
pub enum Values {
    /// Translations.
    Translation(Vec<Vec3>),
    /// Rotations (unit quaternions).
    Rotation(Vec<Quat>),
    /// Scales.
    Scale(Vec<Vec3>),
}

/// One animated property of one node.
#[derive(Clone, Debug)]
pub struct Channel {
    /// The node it animates.
    pub node: usize,
    /// How values between keys are found.
    pub interpolation: Interpolation,
    /// Key times, seconds, non-decreasing.
    pub times: Vec<f32>,
    /// One value per key (three per key for CUBICSPLINE: in-tangent, value, out-tangent).
    pub values: Values,
}

/// A glTF animation: channels played together.
#[derive(Clone, Debug, Default)]
pub struct Animation {
    /// Its name in the file.
    pub name: String,
    /// Its channels.
    pub channels: Vec<Channel>,
}

impl Animation {
    /// Its length: the latest key time of any channel, seconds.
    pub fn duration(&self) -> f32 {
        self.channels
            .iter()
            .filter_map(|c| c.times.last().copied())
            .fold(0.0, f32::max)
    }
}

/// Where `t` falls: key index i and fraction in [0,1] between keys i and i+1.
fn locate(times: &[f32], t: f32) -> (usize, usize, f32, f32) {
    let n = times.len();
    if n == 1 || t <= times[0] {
        return (0, 0, 0.0, 0.0);
    }
    if t >= times[n - 1] {
        return (n - 1, n - 1, 0.0, 0.0);
    }
    let i = times
        .partition_point(|k| *k <= t)
        .saturating_sub(1)
        .min(n - 2);
    let dt = times[i + 1] - times[i];
    let u = if dt > 0.0 { (t - times[i]) / dt } else { 0.0 };
    (i, i + 1, u, dt)
}

fn hermite<T>(p0: T, m0: T, p1: T, m1: T, u: f32) -> T
where
    T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    let (u2, u3) = (u * u, u * u * u);
    p0 * (2.0 * u3 - 3.0 * u2 + 1.0)
        + m0 * (u3 - 2.0 * u2 + u)
        + p1 * (-2.0 * u3 + 3.0 * u2)
        + m1 * (u3 - u2)
}

impl Channel {
    fn sample_vec3(&self, v: &[Vec3], t: f32) -> Vec3 {
        let (i, j, u, dt) = locate(&self.times, t);
        match self.interpolation {
            Interpolation::Step => v[i],
            Interpolation::Linear => v[i].lerp(v[j], u),
            Interpolation::CubicSpline => {
                if i == j {
                    return v[i * 3 + 1];
                }
                hermite(
                    v[i * 3 + 1],
                    v[i * 3 + 2] * dt,
                    v[j * 3 + 1],
                    v[j * 3] * dt,
                    u,
                )
            }
        }
    }

    fn sample_quat(&self, v: &[Quat], t: f32) -> Quat {
        let (i, j, u, dt) = locate(&self.times, t);
        match self.interpolation {
            Interpolation::Step => v[i],
            Interpolation::Linear => v[i].slerp(v[j], u),
            Interpolation::CubicSpline => {
                if i == j {
                    return v[i * 3 + 1].normalize();
                }
                hermite(
                    v[i * 3 + 1],
                    v[i * 3 + 2] * dt,
                    v[j * 3 + 1],
                    v[j * 3] * dt,
                    u,
                )
                .normalize()
            }
        }
    }

    /// Applies this channel at time `t` to the node's local TRS.
    pub fn apply(&self, node: &mut Node, t: f32) {
        match &self.values {
            Values::Translation(v) => node.translation = self.sample_vec3(v, t),
            Values::Scale(v) => node.scale = self.sample_vec3(v, t),
            Values::Rotation(v) => node.rotation = self.sample_quat(v, t),
        }
    }

    /// Checks key and value counts so that sampling can never index out of range.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.times.len();
        if n == 0 {
            return Err("sampler has no keys".into());
        }
        if self.times.iter().any(|t| !t.is_finite()) || self.times.windows(2).any(|w| w[1] < w[0]) {
            return Err("key times are not finite and non-decreasing".into());
        }
        let per_key = if self.interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        let (len, finite) = match &self.values {
            Values::Translation(v) | Values::Scale(v) => (v.len(), v.iter().all(|x| x.is_finite())),
            Values::Rotation(v) => (v.len(), v.iter().all(|x| x.is_finite())),
        };
        if len != n * per_key {
            return Err(format!(
                "{len} output values for {n} keys ({per_key} per key expected)"
            ));
        }
        if !finite {
            return Err("output values are not finite".into());
        }
        Ok(())
    }
}

/// World transforms of `nodes` after applying `animation` at time `t`.
pub fn world_transforms(nodes: &[Node], animation: Option<&Animation>, t: f32) -> Vec<Mat4> {
    let mut local: Vec<Node> = nodes.to_vec();
    if let Some(a) = animation {
        for c in &a.channels {
            if let Some(n) = local.get_mut(c.node) {
                c.apply(n, t);
            }
        }
    }
    let mut world: Vec<Option<Mat4>> = vec![None; nodes.len()];
    fn resolve(i: usize, local: &[Node], world: &mut Vec<Option<Mat4>>, depth: usize) -> Mat4 {
        if let Some(m) = world[i] {
            return m;
        }
        let m = match local[i].parent {
            // Parents were checked acyclic at import; the depth bound is a backstop.
            Some(p) if depth < 512 => resolve(p, local, world, depth + 1) * local[i].local(),
            _ => local[i].local(),
        };
        world[i] = Some(m);
        m
    }
    (0..nodes.len())
        .map(|i| resolve(i, &local, &mut world, 0))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node() -> Node {
        Node {
            parent: None,
            translation: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
        }
    }

    #[test]
    fn linear_step_and_cubic_translation() {
        let times = vec![0.0, 1.0];
        let mut n = node();
        let lin = Channel {
            node: 0,
            interpolation: Interpolation::Linear,
            times: times.clone(),
            values: Values::Translation(vec![Vec3::ZERO, Vec3::X * 2.0]),
        };
        lin.validate().unwrap();
        lin.apply(&mut n, 0.25);
        assert!((n.translation - Vec3::X * 0.5).length() < 1e-6);
        let step = Channel {
            interpolation: Interpolation::Step,
            ..lin.clone()
        };
        step.apply(&mut n, 0.75);
        assert_eq!(n.translation, Vec3::ZERO);
        // Cubic with zero tangents: smoothstep between the values.
        let cubic = Channel {
            interpolation: Interpolation::CubicSpline,
            values: Values::Translation(vec![
                Vec3::ZERO,
                Vec3::ZERO,
                Vec3::ZERO,
                Vec3::ZERO,
                Vec3::X,
                Vec3::ZERO,
            ]),
            ..lin
        };
        cubic.validate().unwrap();
        cubic.apply(&mut n, 0.5);
        assert!((n.translation.x - 0.5).abs() < 1e-6);
        cubic.apply(&mut n, 2.0);
        assert_eq!(n.translation, Vec3::X);
    }

    #[test]
    fn hierarchy_composes_parent_first() {
        let mut a = node();
        a.translation = Vec3::Y;
        let mut b = node();
        b.parent = Some(0);
        b.translation = Vec3::X;
        let w = world_transforms(&[a, b], None, 0.0);
        assert!((w[1].transform_point3(Vec3::ZERO) - Vec3::new(1.0, 1.0, 0.0)).length() < 1e-6);
    }

    #[test]
    fn bad_channels_are_rejected() {
        let c = Channel {
            node: 0,
            interpolation: Interpolation::CubicSpline,
            times: vec![0.0, 1.0],
            values: Values::Scale(vec![Vec3::ONE; 2]),
        };
        assert!(c.validate().is_err());
        let c = Channel {
            node: 0,
            interpolation: Interpolation::Linear,
            times: vec![1.0, 0.0],
            values: Values::Scale(vec![Vec3::ONE; 2]),
        };
        assert!(c.validate().is_err());
    }
}
