//! Buffers and accessors: the binary chunk, data URIs and files beside the
//! .gltf, and every accessor checked against its buffer view before it is read.
use super::*;
use crate::scene::{SceneError, SceneResult};
use base64::Engine;

impl Importer {
    /// Each accessor has a component type and element type its use allows
    /// (the spec's attribute, index, animation and sparse tables): the gltf
    /// crate's readers assume these and hit `unreachable!` or read the wrong
    /// element size otherwise.
    pub(super) fn validate_accessor_formats(&self, root: &gltf::json::Root) -> SceneResult<()> {
        use gltf::json::accessor::{ComponentType as C, Type as T};
        use gltf::json::animation::Property;
        use gltf::json::mesh::Semantic;
        use gltf::json::validation::Checked;
        const FLOAT: &[C] = &[C::F32];
        const FLOAT_OR_UNORM: &[C] = &[C::F32, C::U8, C::U16];
        const FLOAT_OR_NORM: &[C] = &[C::F32, C::I8, C::U8, C::I16, C::U16];
        const UINT: &[C] = &[C::U8, C::U16, C::U32];
        let check = |index: usize, components: &[C], types: &[T], what: &dyn Fn() -> String| {
            let Some(a) = root.accessors.get(index) else {
                return Err(self.invalid(format!("{}: accessor {index} does not exist", what())));
            };
            let (Checked::Valid(c), Checked::Valid(t)) = (&a.component_type, &a.type_) else {
                return Err(
                    self.invalid(format!("{}: accessor {index} has an invalid type", what()))
                );
            };
            if !components.contains(&c.0) || !types.contains(t) {
                return Err(self.invalid(format!(
                    "{}: accessor {index} holds {:?} {:?}; allowed are {components:?} {types:?}",
                    what(),
                    c.0,
                    t
                )));
            }
            Ok(())
        };
        for (m, mesh) in root.meshes.iter().enumerate() {
            for (p, prim) in mesh.primitives.iter().enumerate() {
                for (semantic, index) in &prim.attributes {
                    let (components, types): (&[C], &[T]) = match semantic {
                        Checked::Valid(Semantic::Positions) | Checked::Valid(Semantic::Normals) => {
                            (FLOAT, &[T::Vec3])
                        }
                        Checked::Valid(Semantic::Tangents) => (FLOAT, &[T::Vec4]),
                        Checked::Valid(Semantic::TexCoords(_)) => (FLOAT_OR_UNORM, &[T::Vec2]),
                        Checked::Valid(Semantic::Colors(_)) => {
                            (FLOAT_OR_UNORM, &[T::Vec3, T::Vec4])
                        }
                        Checked::Valid(Semantic::Joints(_)) => (&[C::U8, C::U16], &[T::Vec4]),
                        Checked::Valid(Semantic::Weights(_)) => (FLOAT_OR_UNORM, &[T::Vec4]),
                        _ => continue,
                    };
                    check(index.value(), components, types, &|| {
                        format!("mesh {m} primitive {p} attribute {semantic:?}")
                    })?;
                }
                if let Some(i) = &prim.indices {
                    check(i.value(), UINT, &[T::Scalar], &|| {
                        format!("mesh {m} primitive {p} indices")
                    })?;
                }
                for (t, target) in prim.targets.iter().flatten().enumerate() {
                    let vec3 = [&target.positions, &target.normals, &target.tangents];
                    for i in vec3.into_iter().flatten() {
                        check(i.value(), FLOAT, &[T::Vec3], &|| {
                            format!("mesh {m} primitive {p} morph target {t}")
                        })?;
                    }
                }
            }
        }
        for (a, anim) in root.animations.iter().enumerate() {
            for (c, ch) in anim.channels.iter().enumerate() {
                let Some(sampler) = anim.samplers.get(ch.sampler.value()) else {
                    continue; // reported by the gltf crate's validation
                };
                let what = || format!("animation {a} channel {c}");
                check(sampler.input.value(), FLOAT, &[T::Scalar], &what)?;
                let (components, types): (&[C], &[T]) = match ch.target.path {
                    Checked::Valid(Property::Translation) | Checked::Valid(Property::Scale) => {
                        (FLOAT, &[T::Vec3])
                    }
                    Checked::Valid(Property::Rotation) => (FLOAT_OR_NORM, &[T::Vec4]),
                    Checked::Valid(Property::MorphTargetWeights) => (FLOAT_OR_NORM, &[T::Scalar]),
                    Checked::Invalid => continue,
                };
                check(sampler.output.value(), components, types, &what)?;
            }
        }
        for (i, a) in root.accessors.iter().enumerate() {
            if let Some(sparse) = &a.sparse {
                let ok = matches!(
                    &sparse.indices.component_type,
                    Checked::Valid(t) if UINT.contains(&t.0)
                );
                if !ok {
                    return Err(self.invalid(format!(
                        "accessor {i}: sparse indices must be unsigned byte, short or int"
                    )));
                }
            }
        }
        Ok(())
    }

    pub(super) fn load_buffers(&mut self, gltf: &gltf::Gltf) -> SceneResult<Vec<Vec<u8>>> {
        let mut out = Vec::new();
        for b in gltf.buffers() {
            let berr = |reason: String| SceneError::Buffer {
                path: self.path.clone(),
                index: b.index(),
                reason,
            };
            let data = match b.source() {
                gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                    berr("refers to the GLB binary chunk, which is missing".into())
                })?,
                gltf::buffer::Source::Uri(uri) => self
                    .read_uri(uri)
                    .map_err(|reason| berr(format!("'{}': {reason}", short(uri))))?,
            };
            if data.len() < b.length() {
                return Err(berr(format!(
                    "holds {} bytes but declares byteLength {} (truncated?)",
                    data.len(),
                    b.length()
                )));
            }
            out.push(data);
        }
        Ok(out)
    }

    pub(super) fn read_uri(&self, uri: &str) -> Result<Vec<u8>, String> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (_, payload) = rest
                .split_once(";base64,")
                .ok_or_else(|| "data URI is not base64".to_string())?;
            return base64::engine::general_purpose::STANDARD
                .decode(payload)
                .map_err(|e| format!("bad base64 in data URI: {e}"));
        }
        if uri.contains("://") {
            return Err("remote URIs are not fetched".into());
        }
        let decoded = percent_decode(uri);
        let file = self.inside_asset_root(&self.base_dir.join(&decoded))?;
        std::fs::read(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))
    }

    /// The file resolved (`..`, an absolute path, a symbolic link), refused
    /// when that lies outside the asset root (`ImportOptions::asset_root`).
    fn inside_asset_root(&self, file: &Path) -> Result<PathBuf, String> {
        let root = if self.asset_root.as_os_str().is_empty() {
            Path::new(".")
        } else {
            self.asset_root.as_path()
        };
        let root = root
            .canonicalize()
            .map_err(|e| format!("asset root {}: {e}", root.display()))?;
        let resolved = file
            .canonicalize()
            .map_err(|e| format!("cannot read {}: {e}", file.display()))?;
        if resolved.starts_with(&root) {
            Ok(resolved)
        } else {
            Err(format!(
                "resolves to {}, outside {} (files a scene reads must lie in its folder \
                 or below; --asset-root widens that)",
                resolved.display(),
                root.display()
            ))
        }
    }

    /// Checks that every accessor (and its sparse parts) lies inside its buffer view
    /// and every view inside its buffer, so that reading can never go out of bounds.
    pub(super) fn validate_accessors(
        &self,
        doc: &gltf::Document,
        buffers: &[Vec<u8>],
    ) -> SceneResult<()> {
        let view_ok = |view: &gltf::buffer::View| -> Result<(), String> {
            let buf = &buffers[view.buffer().index()];
            let end = view.offset().checked_add(view.length());
            match end {
                Some(e) if e <= buf.len() => Ok(()),
                _ => Err(format!(
                    "bufferView {} (offset {}, length {}) exceeds buffer {} of {} bytes",
                    view.index(),
                    view.offset(),
                    view.length(),
                    view.buffer().index(),
                    buf.len()
                )),
            }
        };
        for a in doc.accessors() {
            let aerr = |r: String| self.invalid(format!("accessor {}: {r}", a.index()));
            if let Some(view) = a.view() {
                view_ok(&view).map_err(aerr)?;
                let elem = a.size();
                let stride = view.stride().unwrap_or(elem);
                if stride < elem && view.stride().is_some() {
                    return Err(aerr(format!(
                        "byteStride {stride} is smaller than the element size {elem}"
                    )));
                }
                if a.count() > 0 {
                    let need = (a.count() as u64 - 1)
                        .checked_mul(stride as u64)
                        .and_then(|v| v.checked_add(a.offset() as u64 + elem as u64));
                    match need {
                        Some(n) if n <= view.length() as u64 => {}
                        _ => {
                            return Err(aerr(format!(
                                "{} elements of {elem} bytes (stride {stride}, offset {}) do not fit bufferView {} of {} bytes",
                                a.count(),
                                a.offset(),
                                view.index(),
                                view.length()
                            )))
                        }
                    }
                }
            }
            if let Some(sparse) = a.sparse() {
                let iv = sparse.indices().view();
                let vv = sparse.values().view();
                view_ok(&iv).map_err(aerr)?;
                view_ok(&vv).map_err(aerr)?;
                let isize = match sparse.indices().index_type() {
                    gltf::accessor::sparse::IndexType::U8 => 1,
                    gltf::accessor::sparse::IndexType::U16 => 2,
                    gltf::accessor::sparse::IndexType::U32 => 4,
                };
                let n = sparse.count();
                if sparse.indices().offset() + n * isize > iv.length()
                    || sparse.values().offset() + n * a.size() > vv.length()
                {
                    return Err(aerr(
                        "sparse indices or values exceed their bufferView".into(),
                    ));
                }
            }
        }
        Ok(())
    }
}
