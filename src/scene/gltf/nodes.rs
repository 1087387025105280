//! Nodes and cameras: the node hierarchy (cycles and depth refused), world
//! transforms, instances, cameras, punctual lights and animations.
use super::*;
use crate::scene::{
    animation, Camera, Instance, LightKind, PunctualLight, Scene, SceneError, SceneResult,
};
use glam::{Mat4, Vec3};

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

    pub(super) fn visit(
        &mut self,
        node: &gltf::Node,
        parent: Mat4,
        depth: usize,
        on_stack: &mut Vec<bool>,
        scene: &mut Scene,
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
        let world = parent * local;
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
            }
        }
        let position = world.transform_point3(Vec3::ZERO);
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
        }
        for child in node.children() {
            self.visit(&child, world, depth + 1, on_stack, scene)?;
        }
        on_stack[node.index()] = false;
        Ok(())
    }
}
