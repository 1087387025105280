//! Nodes and cameras: the node hierarchy (cycles and depth refused), world
//! transforms, instances, cameras, punctual lights and animations.
use super::*;
use crate::scene::{
    animation, Camera, Instance, LightKind, PunctualLight, Scene, SceneError, SceneResult,
};
use glam::{DMat4, DQuat, DVec3, Mat4, Vec3};

/// Every node's local transform in double precision, from the JSON's own
/// numbers (the gltf crate keeps f32: a translation of 7e4 m is then 8 mm
/// coarse); the crate's f32 values where the JSON cannot be read again.
pub(super) fn node_locals(bytes: &[u8], doc: &gltf::Document) -> Vec<DMat4> {
    let json: Option<serde_json::Value> = if bytes.starts_with(b"glTF") {
        gltf::Glb::from_slice(bytes)
            .ok()
            .and_then(|g| serde_json::from_slice(&g.json).ok())
    } else {
        serde_json::from_slice(bytes).ok()
    };
    let raw = json
        .as_ref()
        .and_then(|j| j.get("nodes"))
        .and_then(|n| n.as_array());
    doc.nodes()
        .map(|n| {
            let single = Mat4::from_cols_array_2d(&n.transform().matrix()).as_dmat4();
            let Some(node) = raw.and_then(|r| r.get(n.index())) else {
                return single;
            };
            let numbers = |key: &str, len: usize| -> Option<Vec<f64>> {
                let a = node.get(key)?.as_array()?;
                let v: Option<Vec<f64>> = a.iter().map(|x| x.as_f64()).collect();
                v.filter(|v| v.len() == len && v.iter().all(|x| x.is_finite()))
            };
            let double = if let Some(m) = numbers("matrix", 16) {
                DMat4::from_cols_slice(&m)
            } else {
                let t = numbers("translation", 3).map_or(DVec3::ZERO, |v| DVec3::from_slice(&v));
                let r = numbers("rotation", 4)
                    .map(|v| DQuat::from_slice(&v))
                    .filter(|q| q.length() > 0.0)
                    .map_or(DQuat::IDENTITY, |q| q.normalize());
                let s = numbers("scale", 3).map_or(DVec3::ONE, |v| DVec3::from_slice(&v));
                DMat4::from_scale_rotation_translation(s, r, t)
            };
            if double.is_finite() {
                double
            } else {
                single
            }
        })
        .collect()
}

/// What the node walk found in the file's coordinates, in double precision:
/// kept beside the scene's single-precision copies until the scene's origin
/// is chosen (see [`Scene::origin`]).
#[derive(Default)]
pub(super) struct WorldPlacement {
    /// Every instance's world transform, in the order of `Scene::instances`.
    pub instances: Vec<DMat4>,
    /// Every camera's position, in the order of `Scene::cameras`.
    pub cameras: Vec<DVec3>,
    /// Every light's position, in the order of `Scene::lights`.
    pub lights: Vec<DVec3>,
}

impl WorldPlacement {
    /// Chooses the scene's origin (the centre of its bounds when that lies
    /// more than twice the scene's radius from the file's origin, else zero)
    /// and writes every position relative to it into `scene`.
    pub(super) fn place(&self, scene: &mut Scene) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for (inst, world) in scene.instances.iter().zip(&self.instances) {
            for p in &scene.meshes[inst.mesh].primitives {
                for v in &p.vertices {
                    let q = world.transform_point3(Vec3::from(v.position).as_dvec3());
                    lo = lo.min(q);
                    hi = hi.max(q);
                }
            }
        }
        let origin = if lo.is_finite() && hi.is_finite() {
            crate::scene::far_origin(lo, hi)
        } else {
            DVec3::ZERO
        };
        let to_origin = DMat4::from_translation(-origin);
        for (inst, world) in scene.instances.iter_mut().zip(&self.instances) {
            inst.transform = (to_origin * *world).as_mat4();
        }
        for (cam, p) in scene.cameras.iter_mut().zip(&self.cameras) {
            cam.position = (*p - origin).as_vec3();
        }
        for (light, p) in scene.lights.iter_mut().zip(&self.lights) {
            light.position = (*p - origin).as_vec3();
        }
        scene.origin = origin;
    }
}

impl Importer {
    pub(super) fn nodes(&self, doc: &gltf::Document) -> Vec<animation::Node> {
        let mut nodes: Vec<animation::Node> = doc
            .nodes()
            .map(|n| {
                let (t, r, sc) = n.transform().decomposed();
                animation::Node {
                    parent: None,
                    translation: Vec3::from(t),
                    rotation: glam::Quat::from_array(r).normalize(),
                    scale: Vec3::from(sc),
                }
            })
            .collect();
        for n in doc.nodes() {
            for c in n.children() {
                nodes[c.index()].parent = Some(n.index());
            }
        }
        nodes
    }

    pub(super) fn animations(
        &mut self,
        doc: &gltf::Document,
        buffers: &[Vec<u8>],
    ) -> SceneResult<Vec<animation::Animation>> {
        use gltf::animation::util::ReadOutputs;
        let mut out = Vec::new();
        let json = doc.as_json();
        for anim in doc.animations() {
            let mut channels = Vec::new();
            for (ci, ch) in anim.channels().enumerate() {
                let aerr = |reason: String| SceneError::Invalid {
                    path: self.path.clone(),
                    reason: format!("animation {} channel {ci}: {reason}", anim.index()),
                };
                // The gltf crate's accessors for these two unwrap without checking.
                let target = &json.animations[anim.index()].channels[ci].target;
                if target.node.value() >= json.nodes.len() {
                    return Err(aerr(format!(
                        "targets node {}, but the file has {}",
                        target.node.value(),
                        json.nodes.len()
                    )));
                }
                if matches!(target.path, gltf::json::validation::Checked::Invalid) {
                    self.warn(format!(
                        "animation {} channel {ci}: unknown target path; the channel is ignored",
                        anim.index()
                    ));
                    continue;
                }
                let reader = ch.reader(|b| buffers.get(b.index()).map(|v| v.as_slice()));
                let times: Vec<f32> = reader
                    .read_inputs()
                    .ok_or_else(|| aerr("no input data".into()))?
                    .collect();
                let values = match reader
                    .read_outputs()
                    .ok_or_else(|| aerr("no output data".into()))?
                {
                    ReadOutputs::Translations(v) => {
                        animation::Values::Translation(v.map(Vec3::from).collect())
                    }
                    ReadOutputs::Scales(v) => animation::Values::Scale(v.map(Vec3::from).collect()),
                    ReadOutputs::Rotations(v) => animation::Values::Rotation(
                        v.into_f32().map(glam::Quat::from_array).collect(),
                    ),
                    ReadOutputs::MorphTargetWeights(_) => {
                        self.warn(format!(
                            "animation {}: morph-target weights are not animated",
                            anim.index()
                        ));
                        continue;
                    }
                };
                let interpolation = match ch.sampler().interpolation() {
                    gltf::animation::Interpolation::Linear => animation::Interpolation::Linear,
                    gltf::animation::Interpolation::Step => animation::Interpolation::Step,
                    gltf::animation::Interpolation::CubicSpline => {
                        animation::Interpolation::CubicSpline
                    }
                };
                let c = animation::Channel {
                    node: ch.target().node().index(),
                    interpolation,
                    times,
                    values,
                };
                c.validate().map_err(aerr)?;
                channels.push(c);
            }
            out.push(animation::Animation {
                name: anim.name().unwrap_or("").to_string(),
                channels,
            });
        }
        Ok(out)
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn visit(
        &mut self,
        node: &gltf::Node,
        parent: DMat4,
        locals: &[DMat4],
        depth: usize,
        on_stack: &mut Vec<bool>,
        scene: &mut Scene,
        placement: &mut WorldPlacement,
    ) -> SceneResult<()> {
        let path = self.path.clone();
        let nerr = |reason: &str| SceneError::Node {
            path: path.clone(),
            index: node.index(),
            reason: reason.into(),
        };
        if depth > MAX_NODE_DEPTH {
            return Err(nerr("node hierarchy is too deep"));
        }
        if on_stack[node.index()] {
            return Err(nerr("node hierarchy has a cycle"));
        }
        on_stack[node.index()] = true;
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        if !finite(&local.to_cols_array()) {
            return Err(nerr("transform is not finite"));
        }
        let world64 = parent
            * locals
                .get(node.index())
                .copied()
                .unwrap_or(local.as_dmat4());
        // Directions and the determinant in single precision; positions are
        // rewritten from world64 once the scene's origin is known.
        let world = world64.as_mat4();
        let name = node.name().unwrap_or("").to_string();
        if let Some(mesh) = node.mesh() {
            if world.determinant().abs() < 1e-20 {
                self.warn(format!(
                    "node {} '{name}': degenerate (zero-scale) transform; skipped",
                    node.index()
                ));
            } else {
                scene.instances.push(Instance {
                    mesh: mesh.index(),
                    transform: world,
                    name: name.clone(),
                    node: Some(node.index()),
                });
                placement.instances.push(world64);
            }
        }
        let position = world.transform_point3(Vec3::ZERO);
        let position64 = world64.transform_point3(DVec3::ZERO);
        // Lights and cameras look down their local -Z.
        let forward = world.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
        if let Some(cam) = node.camera() {
            match cam.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    let up = world.transform_vector3(Vec3::Y).normalize_or(Vec3::Y);
                    scene.cameras.push(Camera {
                        position,
                        forward,
                        up,
                        yfov: p.yfov(),
                        name: cam.name().unwrap_or(&name).to_string(),
                    });
                    placement.cameras.push(position64);
                }
                gltf::camera::Projection::Orthographic(_) => {
                    self.warn(format!(
                        "camera {}: orthographic cameras are not supported",
                        cam.index()
                    ));
                }
            }
        }
        if let Some(light) = node.light() {
            use gltf::khr_lights_punctual::Kind;
            let kind = match light.kind() {
                Kind::Directional => LightKind::Directional,
                Kind::Point => LightKind::Point,
                Kind::Spot {
                    inner_cone_angle,
                    outer_cone_angle,
                } => LightKind::Spot {
                    inner_cone: inner_cone_angle,
                    outer_cone: outer_cone_angle,
                },
            };
            let radiance = Vec3::from(light.color()) * light.intensity();
            if !finite(&radiance.to_array()) || radiance.min_element() < 0.0 {
                return Err(nerr(
                    "light colour or intensity is not a finite non-negative value",
                ));
            }
            scene.lights.push(PunctualLight {
                kind,
                radiance,
                position,
                direction: forward,
                range: light.range(),
            });
            placement.lights.push(position64);
        }
        for child in node.children() {
            self.visit(
                &child,
                world64,
                locals,
                depth + 1,
                on_stack,
                scene,
                placement,
            )?;
        }
        on_stack[node.index()] = false;
        Ok(())
    }
}
