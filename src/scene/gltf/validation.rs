//! Validation of the JSON before the glTF crate walks it: indices, images
//! and cameras that would make it panic or index out of bounds.
use super::*;
use crate::scene::{SceneError, SceneResult};

impl Importer {
    /// What `gltf::Gltf::from_slice` would panic on instead of reporting: a
    /// mesh attribute or morph target naming an accessor that does not exist.
    pub(super) fn prevalidate(&self, root: &gltf::json::Root) -> SceneResult<()> {
        let accessors = root.accessors.len();
        for (m, mesh) in root.meshes.iter().enumerate() {
            for (p, prim) in mesh.primitives.iter().enumerate() {
                let targets = prim.targets.iter().flatten();
                let target_refs = targets.flat_map(|t| {
                    [&t.positions, &t.normals, &t.tangents]
                        .into_iter()
                        .flatten()
                        .map(|i| i.value())
                });
                let refs = prim
                    .attributes
                    .values()
                    .map(|i| i.value())
                    .chain(prim.indices.iter().map(|i| i.value()))
                    .chain(target_refs);
                for a in refs {
                    if a >= accessors {
                        return Err(SceneError::Primitive {
                            path: self.path.clone(),
                            mesh: m,
                            name: mesh.name.clone().unwrap_or_default(),
                            primitive: p,
                            reason: format!("refers to accessor {a}, but the file has {accessors}"),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Requirements of the spec that the gltf crate does not validate (and
    /// would panic on, for images): an image has a bufferView with a
    /// mimeType, or a uri; a perspective camera has 0 < yfov < π, a positive
    /// aspect ratio when given, 0 < znear < zfar.
    pub(super) fn validate_images_and_cameras(&self, root: &gltf::json::Root) -> SceneResult<()> {
        for (i, image) in root.images.iter().enumerate() {
            let reason = match (&image.buffer_view, &image.mime_type, &image.uri) {
                (Some(_), Some(_), None) | (None, _, Some(_)) => continue,
                (Some(_), None, _) => "has a bufferView but no mimeType",
                (Some(_), Some(_), Some(_)) => "has both a bufferView and a uri",
                (None, _, None) => "has neither a uri nor a bufferView",
            };
            return Err(SceneError::Image {
                path: self.path.clone(),
                index: i,
                reason: reason.into(),
            });
        }
        for (i, cam) in root.cameras.iter().enumerate() {
            let Some(p) = &cam.perspective else { continue };
            let mut bad = Vec::new();
            if !(p.yfov.is_finite() && p.yfov > 0.0 && p.yfov < std::f32::consts::PI) {
                bad.push(format!("yfov {} is not in (0, π)", p.yfov));
            }
            if let Some(a) = p.aspect_ratio {
                if !(a.is_finite() && a > 0.0) {
                    bad.push(format!("aspectRatio {a} is not positive"));
                }
            }
            if !(p.znear.is_finite() && p.znear > 0.0) {
                bad.push(format!("znear {} is not positive", p.znear));
            }
            if let Some(f) = p.zfar {
                if f.is_nan() || f <= p.znear {
                    bad.push(format!("zfar {f} is not beyond znear {}", p.znear));
                }
            }
            if !bad.is_empty() {
                return Err(SceneError::Camera {
                    path: self.path.clone(),
                    index: i,
                    name: cam.name.clone().unwrap_or_default(),
                    reason: bad.join(", "),
                });
            }
        }
        Ok(())
    }
}
