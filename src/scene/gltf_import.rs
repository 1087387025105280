//! glTF 2.0 import (.gltf with external or embedded data, .glb) with
//! validation of everything the GPU will index: buffers, accessors, indices,
//! finite attributes, materials and textures.
use super::{
    animation, tangents, AlphaMode, Camera, ImportReport, Instance, LightKind, Material, Mesh,
    Primitive, PunctualLight, SamplerDesc, Scene, SceneError, SceneResult, Texture, TextureRef,
    Vertex, WrapMode, IDENTITY_UV_TRANSFORM,
};
use base64::Engine;
use glam::{Mat4, Vec3, Vec4};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Extensions we implement; a file may require any of them.
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_texture_transform",
    "KHR_materials_specular",
    "KHR_materials_ior",
    "KHR_materials_pbrSpecularGlossiness",
    "KHR_materials_clearcoat",
    "KHR_materials_unlit",
    "KHR_materials_transmission",
    "KHR_materials_volume",
    "KHR_materials_sheen",
    "KHR_materials_iridescence",
    "KHR_materials_anisotropy",
    // Metadata (licences, authors): nothing to render.
    "KHR_xmp",
    "KHR_xmp_json_ld",
];
/// Extensions real assets use that the importer does not implement, and what
/// is lost: a file that only uses one is imported without it (with a
/// warning); a file that requires one is refused with an error naming it.
pub const UNIMPLEMENTED_EXTENSIONS: &[(&str, &str)] = &[
    ("KHR_texture_basisu", "KTX2 / Basis Universal textures"),
    ("KHR_draco_mesh_compression", "Draco-compressed geometry"),
    (
        "EXT_meshopt_compression",
        "meshoptimizer-compressed buffers",
    ),
    ("KHR_mesh_quantization", "quantized vertex attributes"),
    ("EXT_texture_webp", "WebP textures"),
    ("KHR_materials_dispersion", "dispersion"),
    ("KHR_materials_diffuse_transmission", "diffuse transmission"),
    (
        "KHR_materials_variants",
        "material variants (the default is used)",
    ),
    ("EXT_mesh_gpu_instancing", "GPU instancing of nodes"),
];
/// Node hierarchies deeper than this are treated as hostile (cycles are caught separately).
const MAX_NODE_DEPTH: usize = 256;
/// Refuse textures over this many texels (each RGBA8) to bound memory.
const MAX_TEXTURE_TEXELS: u64 = 8192 * 8192;

struct Importer {
    path: PathBuf,
    base_dir: PathBuf,
    report: ImportReport,
}

/// Loads and validates a .gltf or .glb file.
pub fn load_gltf(path: &Path) -> SceneResult<Scene> {
    let bytes = std::fs::read(path).map_err(|source| SceneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    load_gltf_from_bytes(&bytes, path)
}

/// Loads and validates glTF or GLB bytes already in memory. `path` names the
/// source in error messages, and its folder is where relative URIs resolve.
///
/// Hostile input gets a typed error, never a panic: what the `gltf` crate
/// could panic on is refused before it sees it, and a panic inside it that
/// this validation missed is contained and reported as
/// [`SceneError::ReaderPanic`] (a bug worth reporting, with the file).
pub fn load_gltf_from_bytes(bytes: &[u8], path: &Path) -> SceneResult<Scene> {
    let mut imp = Importer {
        path: path.to_path_buf(),
        base_dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        report: ImportReport::default(),
    };
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| imp.import(bytes))) {
        Ok(result) => result,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(SceneError::ReaderPanic {
                path: path.to_path_buf(),
                reason: what,
            })
        }
    }
}

fn wrap(mode: gltf::texture::WrappingMode) -> WrapMode {
    match mode {
        gltf::texture::WrappingMode::ClampToEdge => WrapMode::ClampToEdge,
        gltf::texture::WrappingMode::MirroredRepeat => WrapMode::MirroredRepeat,
        gltf::texture::WrappingMode::Repeat => WrapMode::Repeat,
    }
}

fn sampler_desc(s: &gltf::texture::Sampler) -> SamplerDesc {
    let (min_linear, mipmaps, mip_linear) = match s.min_filter() {
        Some(gltf::texture::MinFilter::Nearest) => (false, false, false),
        Some(gltf::texture::MinFilter::Linear) => (true, false, false),
        Some(gltf::texture::MinFilter::NearestMipmapNearest) => (false, true, false),
        Some(gltf::texture::MinFilter::LinearMipmapNearest) => (true, true, false),
        Some(gltf::texture::MinFilter::NearestMipmapLinear) => (false, true, true),
        Some(gltf::texture::MinFilter::LinearMipmapLinear) | None => (true, true, true),
    };
    SamplerDesc {
        wrap_s: wrap(s.wrap_s()),
        wrap_t: wrap(s.wrap_t()),
        mag_linear: !matches!(s.mag_filter(), Some(gltf::texture::MagFilter::Nearest)),
        min_linear,
        mip_linear,
        mipmaps,
    }
}

/// A texture reference's KHR_texture_transform, as a row-major 2x3 matrix
/// (T * R * S, with R = [[cos, sin], [-sin, cos]]) and its texCoord override.
#[derive(Clone, Copy)]
struct UvTransform {
    matrix: [f32; 6],
    texcoord: Option<u32>,
}

impl UvTransform {
    const IDENTITY: UvTransform = UvTransform {
        matrix: IDENTITY_UV_TRANSFORM,
        texcoord: None,
    };

    fn new(offset: [f32; 2], rotation: f32, scale: [f32; 2], texcoord: Option<u32>) -> Self {
        let [ox, oy] = offset;
        let [sx, sy] = scale;
        let (s, c) = rotation.sin_cos();
        Self {
            matrix: [c * sx, s * sy, ox, -s * sx, c * sy, oy],
            texcoord,
        }
    }

    fn of(t: Option<gltf::texture::TextureTransform>) -> Self {
        t.map_or(Self::IDENTITY, |t| {
            Self::new(t.offset(), t.rotation(), t.scale(), t.tex_coord())
        })
    }

    /// From a textureInfo's raw `extensions` object (extensions the gltf
    /// crate does not parse, such as KHR_materials_clearcoat).
    fn of_json(info: &serde_json::Value) -> Self {
        let Some(t) = info.pointer("/extensions/KHR_texture_transform") else {
            return Self::IDENTITY;
        };
        let pair = |key: &str, default: [f32; 2]| -> [f32; 2] {
            match t.get(key).and_then(|v| v.as_array()) {
                Some(a) if a.len() == 2 => {
                    [0, 1].map(|i| a[i].as_f64().map_or(f32::NAN, |v| v as f32))
                }
                Some(_) => [f32::NAN; 2],
                None => default,
            }
        };
        let rotation = t
            .get("rotation")
            .map_or(0.0, |v| v.as_f64().map_or(f32::NAN, |v| v as f32));
        let texcoord = t
            .get("texCoord")
            .and_then(|v| v.as_u64())
            .map(|v| v.min(u32::MAX as u64) as u32);
        Self::new(
            pair("offset", [0.0; 2]),
            rotation,
            pair("scale", [1.0; 2]),
            texcoord,
        )
    }
}

/// A typed textureInfo as `texture_ref` takes it.
fn typed(i: gltf::texture::Info<'_>) -> (gltf::Texture<'_>, u32, UvTransform) {
    let tr = UvTransform::of(i.texture_transform());
    (i.texture(), i.tex_coord(), tr)
}

/// What texture references resolve against while the materials are imported.
struct TextureSources<'a> {
    doc: &'a gltf::Document,
    buffers: &'a [Vec<u8>],
    textures: Vec<Texture>,
    /// (glTF texture, sRGB) -> our texture index.
    texture_map: HashMap<(usize, bool), u32>,
    /// glTF image -> decoded RGBA8, shared by its textures.
    image_cache: HashMap<usize, (u32, u32, std::sync::Arc<Vec<u8>>)>,
}

fn finite(v: &[f32]) -> bool {
    v.iter().all(|c| c.is_finite())
}

impl Importer {
    fn invalid(&self, reason: impl Into<String>) -> SceneError {
        SceneError::Invalid {
            path: self.path.clone(),
            reason: reason.into(),
        }
    }

    fn warn(&mut self, w: String) {
        if !self.report.warnings.contains(&w) {
            self.report.warnings.push(w);
        }
    }

    fn import(&mut self, bytes: &[u8]) -> SceneResult<Scene> {
        let looks_glb = bytes.starts_with(b"glTF");
        let looks_json = bytes
            .iter()
            .find(|b| !b.is_ascii_whitespace())
            .is_some_and(|b| *b == b'{');
        if !looks_glb && !looks_json {
            return Err(SceneError::NotGltf {
                path: self.path.clone(),
                reason: "neither a GLB container (magic 'glTF') nor JSON".into(),
            });
        }
        let gltf = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| {
            if looks_glb {
                SceneError::Invalid {
                    path: self.path.clone(),
                    reason: format!("malformed or truncated GLB: {e}"),
                }
            } else {
                SceneError::NotGltf {
                    path: self.path.clone(),
                    reason: format!("JSON does not parse as glTF: {e}"),
                }
            }
        })?;
        for ext in gltf.extensions_required() {
            if !SUPPORTED_EXTENSIONS.contains(&ext) {
                return Err(SceneError::UnsupportedRequiredExtension {
                    path: self.path.clone(),
                    extension: ext.to_string(),
                });
            }
        }
        for ext in gltf.extensions_used() {
            self.report.extensions_used.push(ext.to_string());
            if !SUPPORTED_EXTENSIONS.contains(&ext) {
                self.warn(format!("extension {ext} is not supported and is ignored"));
            } else if ext == "KHR_materials_pbrSpecularGlossiness" {
                self.warn("KHR_materials_pbrSpecularGlossiness is converted to metallic-roughness (approximation)".into());
            }
        }
        // The gltf crate's own validation indexes some references before it
        // range-checks them; those are checked here first.
        self.prevalidate(gltf.document.as_json())?;
        // Validation (index ranges of every reference) after the extension check,
        // so an unsupported required extension is reported as such.
        let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| self.invalid(format!("{e}")))?;
        self.validate_images_and_cameras(gltf.document.as_json())?;
        self.validate_accessor_formats(gltf.document.as_json())?;
        let buffers = self.load_buffers(&gltf)?;
        self.validate_accessors(&gltf.document, &buffers)?;

        let mut sources = TextureSources {
            doc: &gltf.document,
            buffers: &buffers,
            textures: Vec::new(),
            texture_map: HashMap::new(),
            image_cache: HashMap::new(),
        };
        let mut materials = Vec::new();
        for (i, m) in gltf.materials().enumerate() {
            let mat = self.material(i, &m, &mut sources)?;
            materials.push(mat);
        }
        let textures = sources.textures;
        let default_material = materials.len() as u32;
        materials.push(Material::default());

        let mut meshes = Vec::new();
        for mesh in gltf.meshes() {
            meshes.push(self.mesh(&mesh, &buffers, &materials, default_material)?);
        }

        let mut scene = Scene {
            name: self
                .path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            textures,
            materials,
            ..Default::default()
        };
        let roots: Vec<gltf::Node> = match gltf.default_scene().or_else(|| gltf.scenes().next()) {
            Some(s) => s.nodes().collect(),
            None => {
                // No scene: every node that is nobody's child is a root.
                let mut is_child = vec![false; gltf.nodes().count()];
                for n in gltf.nodes() {
                    for c in n.children() {
                        is_child[c.index()] = true;
                    }
                }
                gltf.nodes().filter(|n| !is_child[n.index()]).collect()
            }
        };
        let mut on_stack = vec![false; gltf.nodes().count()];
        for root in roots {
            self.visit(&root, Mat4::IDENTITY, 0, &mut on_stack, &mut scene)?;
        }
        // Drop meshes with no triangles from instances (points/lines only).
        scene
            .instances
            .retain(|inst| meshes[inst.mesh].triangle_count() > 0);
        scene.meshes = meshes;
        scene.nodes = self.nodes(&gltf.document);
        scene.animations = self.animations(&gltf.document, &buffers)?;
        if scene.instances.is_empty() {
            return Err(SceneError::Empty);
        }
        scene.report = std::mem::take(&mut self.report);
        Ok(scene)
    }

    fn nodes(&self, doc: &gltf::Document) -> Vec<animation::Node> {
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

    fn animations(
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

    /// What `gltf::Gltf::from_slice` would panic on instead of reporting: a
    /// mesh attribute or morph target naming an accessor that does not exist.
    fn prevalidate(&self, root: &gltf::json::Root) -> SceneResult<()> {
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
    fn validate_images_and_cameras(&self, root: &gltf::json::Root) -> SceneResult<()> {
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

    /// Each accessor has a component type and element type its use allows
    /// (the spec's attribute, index, animation and sparse tables): the gltf
    /// crate's readers assume these and hit `unreachable!` or read the wrong
    /// element size otherwise.
    fn validate_accessor_formats(&self, root: &gltf::json::Root) -> SceneResult<()> {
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

    fn load_buffers(&mut self, gltf: &gltf::Gltf) -> SceneResult<Vec<Vec<u8>>> {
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

    fn read_uri(&self, uri: &str) -> Result<Vec<u8>, String> {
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
        let file = self.base_dir.join(&decoded);
        std::fs::read(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))
    }

    /// Checks that every accessor (and its sparse parts) lies inside its buffer view
    /// and every view inside its buffer, so that reading can never go out of bounds.
    fn validate_accessors(&self, doc: &gltf::Document, buffers: &[Vec<u8>]) -> SceneResult<()> {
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

    fn texture_ref(
        &mut self,
        material: usize,
        name: &str,
        slot: &str,
        (texture, texcoord, transform): (gltf::Texture, u32, UvTransform),
        srgb: bool,
        src: &mut TextureSources,
    ) -> SceneResult<TextureRef> {
        let mut texcoord = transform.texcoord.unwrap_or(texcoord);
        let m = transform.matrix;
        if !finite(&m) {
            return Err(SceneError::Material {
                path: self.path.clone(),
                index: material,
                name: name.into(),
                reason: format!("{slot}: KHR_texture_transform has non-finite or malformed values"),
            });
        }
        if texcoord > 1 {
            self.warn(format!(
                "material {material} '{name}': {slot} uses TEXCOORD_{texcoord}; only sets 0 and 1 are imported, using 0"
            ));
            texcoord = 0;
        }
        let key = (texture.index(), srgb);
        let index = if let Some(i) = src.texture_map.get(&key) {
            *i
        } else {
            let image = texture.source();
            let (w, h, data) = match src.image_cache.get(&image.index()) {
                Some(v) => v.clone(),
                None => {
                    let v = self.decode_image(&image, src.buffers)?;
                    src.image_cache.insert(image.index(), v.clone());
                    v
                }
            };
            let sampler = sampler_desc(&texture.sampler());
            src.textures.push(Texture {
                name: image.name().unwrap_or("").to_string(),
                width: w,
                height: h,
                rgba8: (*data).clone(),
                srgb,
                sampler,
            });
            let i = src.textures.len() as u32 - 1;
            src.texture_map.insert(key, i);
            i
        };
        Ok(TextureRef {
            texture: index,
            texcoord,
            transform: m,
        })
    }

    fn decode_image(
        &self,
        image: &gltf::Image,
        buffers: &[Vec<u8>],
    ) -> SceneResult<(u32, u32, std::sync::Arc<Vec<u8>>)> {
        let ierr = |reason: String| SceneError::Image {
            path: self.path.clone(),
            index: image.index(),
            reason,
        };
        let bytes: Vec<u8> = match image.source() {
            gltf::image::Source::View { view, .. } => {
                let range = view.offset()..view.offset().saturating_add(view.length());
                buffers
                    .get(view.buffer().index())
                    .and_then(|b| b.get(range))
                    .ok_or_else(|| {
                        ierr(format!(
                            "bufferView {} (offset {}, length {}) lies outside its buffer",
                            view.index(),
                            view.offset(),
                            view.length()
                        ))
                    })?
                    .to_vec()
            }
            gltf::image::Source::Uri { uri, .. } => self
                .read_uri(uri)
                .map_err(|r| ierr(format!("'{}': {r}", short(uri))))?,
        };
        let reader = image::ImageReader::new(std::io::Cursor::new(&bytes))
            .with_guessed_format()
            .map_err(|e| ierr(format!("cannot read: {e}")))?;
        let (w, h) = reader
            .into_dimensions()
            .map_err(|e| ierr(format!("cannot decode: {e}")))?;
        if w == 0 || h == 0 || w as u64 * h as u64 > MAX_TEXTURE_TEXELS {
            return Err(ierr(format!("size {w}x{h} is empty or too large")));
        }
        let img =
            image::load_from_memory(&bytes).map_err(|e| ierr(format!("cannot decode: {e}")))?;
        let rgba = img.into_rgba8();
        Ok((
            rgba.width(),
            rgba.height(),
            std::sync::Arc::new(rgba.into_raw()),
        ))
    }

    fn material(
        &mut self,
        index: usize,
        m: &gltf::Material,
        src: &mut TextureSources,
    ) -> SceneResult<Material> {
        let name = m.name().unwrap_or("").to_string();
        let pbr = m.pbr_metallic_roughness();
        let path = self.path.clone();
        let merr = |reason: String| SceneError::Material {
            path: path.clone(),
            index,
            name: name.clone(),
            reason,
        };
        let base = pbr.base_color_factor();
        let emissive = m.emissive_factor();
        let strength = m.emissive_strength().unwrap_or(1.0);
        let scalars = [
            pbr.metallic_factor(),
            pbr.roughness_factor(),
            strength,
            m.alpha_cutoff().unwrap_or(0.5),
        ];
        if !finite(&base) || !finite(&emissive) || !finite(&scalars) {
            return Err(merr("non-finite factor".into()));
        }
        if strength < 0.0 || emissive.iter().any(|c| *c < 0.0) {
            return Err(merr("negative emission".into()));
        }
        let tex = |this: &mut Self,
                   src: &mut TextureSources,
                   slot: &str,
                   info: Option<(gltf::Texture, u32, UvTransform)>,
                   srgb: bool|
         -> SceneResult<Option<TextureRef>> {
            info.map(|info| this.texture_ref(index, &name, slot, info, srgb, src))
                .transpose()
        };
        let base_color_texture = tex(
            self,
            src,
            "baseColorTexture",
            pbr.base_color_texture().map(typed),
            true,
        )?;
        let metallic_roughness_texture = tex(
            self,
            src,
            "metallicRoughnessTexture",
            pbr.metallic_roughness_texture().map(typed),
            false,
        )?;
        let normal = m.normal_texture();
        let normal_scale = normal.as_ref().map_or(1.0, |n| n.scale());
        let normal_texture = tex(
            self,
            src,
            "normalTexture",
            normal.map(|n| (n.texture(), n.tex_coord(), UvTransform::IDENTITY)),
            false,
        )?;
        let emissive_texture = tex(
            self,
            src,
            "emissiveTexture",
            m.emissive_texture().map(typed),
            true,
        )?;
        let (specular_texture, specular_color_texture) = match m.specular() {
            Some(sp) => (
                tex(
                    self,
                    src,
                    "specularTexture",
                    sp.specular_texture().map(typed),
                    false,
                )?,
                tex(
                    self,
                    src,
                    "specularColorTexture",
                    sp.specular_color_texture().map(typed),
                    true,
                )?,
            ),
            None => (None, None),
        };
        let (transmission, transmission_texture) = match m.transmission() {
            None => (0.0, None),
            Some(t) => {
                let f = t.transmission_factor();
                if !f.is_finite() {
                    return Err(merr(
                        "KHR_materials_transmission transmissionFactor is not finite".into(),
                    ));
                }
                let tex = tex(
                    self,
                    src,
                    "transmissionTexture",
                    t.transmission_texture().map(typed),
                    false,
                )?;
                (f.clamp(0.0, 1.0), tex)
            }
        };
        let volume = match m.volume() {
            Some(v) if v.thickness_factor() > 0.0 => {
                let c = Vec3::from(v.attenuation_color());
                let d = v.attenuation_distance();
                if !v.thickness_factor().is_finite() || !c.is_finite() || d.is_nan() || d <= 0.0 {
                    return Err(merr(
                        "KHR_materials_volume: thicknessFactor and attenuationColor must be finite, attenuationDistance positive".into(),
                    ));
                }
                Some(super::Volume {
                    thickness: v.thickness_factor(),
                    attenuation_color: c.clamp(Vec3::ZERO, Vec3::ONE),
                    attenuation_distance: d,
                })
            }
            _ => None,
        };
        // Extensions the gltf crate does not parse (clearcoat, sheen) are read
        // from the JSON, with the same range checks the typed ones get.
        let raw = m.extensions();
        let number =
            |ext: &str, obj: &serde_json::Value, key: &str, default: f32| -> SceneResult<f32> {
                match obj.get(key) {
                    None => Ok(default),
                    Some(v) => match v.as_f64() {
                        Some(x) if x.is_finite() => Ok(x as f32),
                        _ => Err(merr(format!("{ext} {key} is not a finite number"))),
                    },
                }
            };
        let texture = |this: &mut Self,
                       src: &mut TextureSources,
                       ext: &str,
                       obj: &serde_json::Value,
                       key: &str,
                       srgb: bool|
         -> SceneResult<Option<TextureRef>> {
            let Some(info) = obj.get(key) else {
                return Ok(None);
            };
            let t = info
                .get("index")
                .and_then(|v| v.as_u64())
                .and_then(|i| src.doc.textures().nth(i as usize))
                .ok_or_else(|| merr(format!("{ext} {key} names no texture")))?;
            let texcoord = info.get("texCoord").and_then(|v| v.as_u64()).unwrap_or(0);
            let tr = UvTransform::of_json(info);
            tex(
                this,
                src,
                key,
                Some((t, texcoord.min(u32::MAX as u64) as u32, tr)),
                srgb,
            )
        };
        const CLEARCOAT: &str = "KHR_materials_clearcoat";
        let clearcoat = match raw.and_then(|e| e.get(CLEARCOAT)) {
            None => super::Clearcoat::default(),
            Some(cc) => {
                let scale = match cc.get("clearcoatNormalTexture") {
                    Some(info) => number(CLEARCOAT, info, "scale", 1.0)?,
                    None => 1.0,
                };
                super::Clearcoat {
                    factor: number(CLEARCOAT, cc, "clearcoatFactor", 0.0)?.clamp(0.0, 1.0),
                    texture: texture(self, src, CLEARCOAT, cc, "clearcoatTexture", false)?,
                    roughness: number(CLEARCOAT, cc, "clearcoatRoughnessFactor", 0.0)?
                        .clamp(0.0, 1.0),
                    roughness_texture: texture(
                        self,
                        src,
                        CLEARCOAT,
                        cc,
                        "clearcoatRoughnessTexture",
                        false,
                    )?,
                    normal_texture: texture(
                        self,
                        src,
                        CLEARCOAT,
                        cc,
                        "clearcoatNormalTexture",
                        false,
                    )?,
                    normal_scale: scale,
                }
            }
        };
        const SHEEN: &str = "KHR_materials_sheen";
        let sheen = match raw.and_then(|e| e.get(SHEEN)) {
            None => super::Sheen::default(),
            Some(sh) => {
                let color = match sh.get("sheenColorFactor") {
                    None => Vec3::ZERO,
                    Some(v) => {
                        let c: Option<Vec<f32>> = v.as_array().filter(|a| a.len() == 3).map(|a| {
                            a.iter()
                                .map(|x| x.as_f64().map_or(f32::NAN, |x| x as f32))
                                .collect()
                        });
                        match c {
                            Some(c) if finite(&c) => {
                                Vec3::new(c[0], c[1], c[2]).clamp(Vec3::ZERO, Vec3::ONE)
                            }
                            _ => {
                                return Err(merr(format!(
                                    "{SHEEN} sheenColorFactor is not three finite numbers"
                                )))
                            }
                        }
                    }
                };
                super::Sheen {
                    color,
                    color_texture: texture(self, src, SHEEN, sh, "sheenColorTexture", true)?,
                    roughness: number(SHEEN, sh, "sheenRoughnessFactor", 0.0)?.clamp(0.0, 1.0),
                    roughness_texture: texture(
                        self,
                        src,
                        SHEEN,
                        sh,
                        "sheenRoughnessTexture",
                        false,
                    )?,
                }
            }
        };
        const IRIDESCENCE: &str = "KHR_materials_iridescence";
        let iridescence = match raw.and_then(|e| e.get(IRIDESCENCE)) {
            None => super::Iridescence::default(),
            Some(ir) => {
                let ior = number(IRIDESCENCE, ir, "iridescenceIor", 1.3)?;
                let thickness_min = number(IRIDESCENCE, ir, "iridescenceThicknessMinimum", 100.0)?;
                let thickness_max = number(IRIDESCENCE, ir, "iridescenceThicknessMaximum", 400.0)?;
                if ior < 1.0 {
                    return Err(merr(format!(
                        "{IRIDESCENCE} iridescenceIor {ior} is below 1"
                    )));
                }
                if thickness_min < 0.0 || thickness_max < 0.0 {
                    return Err(merr(format!(
                        "{IRIDESCENCE} has a negative thickness ({thickness_min}, {thickness_max} nm)"
                    )));
                }
                super::Iridescence {
                    factor: number(IRIDESCENCE, ir, "iridescenceFactor", 0.0)?.clamp(0.0, 1.0),
                    texture: texture(self, src, IRIDESCENCE, ir, "iridescenceTexture", false)?,
                    ior,
                    thickness_min,
                    thickness_max,
                    thickness_texture: texture(
                        self,
                        src,
                        IRIDESCENCE,
                        ir,
                        "iridescenceThicknessTexture",
                        false,
                    )?,
                }
            }
        };
        const ANISOTROPY: &str = "KHR_materials_anisotropy";
        let anisotropy = match raw.and_then(|e| e.get(ANISOTROPY)) {
            None => super::Anisotropy::default(),
            Some(an) => super::Anisotropy {
                strength: number(ANISOTROPY, an, "anisotropyStrength", 0.0)?.clamp(0.0, 1.0),
                rotation: number(ANISOTROPY, an, "anisotropyRotation", 0.0)?,
                texture: texture(self, src, ANISOTROPY, an, "anisotropyTexture", false)?,
            },
        };
        let specular_color = m.specular().map_or(Vec3::ONE, |s| {
            let c = Vec3::from(s.specular_color_factor());
            if c.is_finite() {
                c.max(Vec3::ZERO)
            } else {
                Vec3::ONE
            }
        });
        // KHR_materials_ior: 1.5 by default, at least 1 (a non-finite or
        // smaller value is reported and replaced by the default).
        let ior = match m.ior() {
            None => 1.5,
            Some(v) if v.is_finite() && v >= 1.0 => v,
            Some(v) => {
                self.warn(format!(
                    "material {index} '{name}': KHR_materials_ior ior {v} is not a finite value of at least 1; 1.5 is used"
                ));
                1.5
            }
        };
        if m.occlusion_texture().is_some() {
            self.warn("occlusionTexture is ignored (a path tracer computes occlusion)".into());
        }
        let mut base_color = Vec4::from(base);
        let mut metallic = pbr.metallic_factor().clamp(0.0, 1.0);
        let mut roughness = pbr.roughness_factor().clamp(0.0, 1.0);
        let (mut base_color_texture, mut metallic_roughness_texture) =
            (base_color_texture, metallic_roughness_texture);
        if let Some(sg) = m.pbr_specular_glossiness() {
            let converted = self.spec_gloss(index, &name, &sg, src.buffers, &mut src.textures)?;
            base_color = converted.0;
            metallic = converted.1;
            roughness = converted.2;
            base_color_texture = converted.3;
            metallic_roughness_texture = converted.4;
        }
        let alpha_mode = match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => AlphaMode::Mask,
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        };
        Ok(Material {
            name,
            base_color,
            base_color_texture,
            metallic,
            roughness,
            metallic_roughness_texture,
            normal_texture,
            normal_scale,
            emissive: Vec3::from(emissive) * strength,
            emissive_texture,
            alpha_mode,
            alpha_cutoff: m.alpha_cutoff().unwrap_or(0.5),
            double_sided: m.double_sided(),
            specular: m
                .specular()
                .map_or(1.0, |s| s.specular_factor().clamp(0.0, 1.0)),
            specular_color,
            specular_texture,
            specular_color_texture,
            ior,
            clearcoat,
            sheen,
            iridescence,
            anisotropy,
            transmission,
            transmission_texture,
            volume,
            unlit: m.unlit(),
        })
    }

    /// Converts a specular-glossiness material; textured ones are baked
    /// texel by texel into a base-colour and a metallic-roughness texture.
    #[allow(clippy::type_complexity)]
    fn spec_gloss(
        &mut self,
        index: usize,
        name: &str,
        sg: &gltf::material::PbrSpecularGlossiness,
        buffers: &[Vec<u8>],
        textures: &mut Vec<Texture>,
    ) -> SceneResult<(Vec4, f32, f32, Option<TextureRef>, Option<TextureRef>)> {
        use super::spec_gloss::{convert, srgb_decode, srgb_encode};
        let df = Vec4::from(sg.diffuse_factor());
        let sf = Vec3::from(sg.specular_factor());
        let gf = sg.glossiness_factor();
        if !finite(&df.to_array()) || !finite(&sf.to_array()) || !gf.is_finite() {
            return Err(SceneError::Material {
                path: self.path.clone(),
                index,
                name: name.into(),
                reason: "non-finite specular-glossiness factor".into(),
            });
        }
        let dt = sg.diffuse_texture();
        let st = sg.specular_glossiness_texture();
        if dt.is_none() && st.is_none() {
            let (b, m, r) = convert(df.truncate(), sf, gf);
            return Ok((b.extend(df.w), m, r, None, None));
        }
        let d_img = match &dt {
            Some(i) => Some(self.decode_image(&i.texture().source(), buffers)?),
            None => None,
        };
        let s_img = match &st {
            Some(i) => Some(self.decode_image(&i.texture().source(), buffers)?),
            None => None,
        };
        let lead = dt
            .as_ref()
            .or(st.as_ref())
            .map(|i| (i.texture(), i.tex_coord(), i.texture_transform()));
        let Some((lead_tex, texcoord, transform)) = lead else {
            unreachable!("one of the textures exists")
        };
        if let (Some(a), Some(b)) = (&dt, &st) {
            if a.tex_coord() != b.tex_coord() {
                self.warn(format!("material {index} '{name}': spec-gloss textures use different texcoords; the diffuse one is used"));
            }
        }
        let (w, h) = d_img
            .as_ref()
            .or(s_img.as_ref())
            .map(|(w, h, _)| (*w, *h))
            .unwrap_or((1, 1));
        let fetch = |img: &Option<(u32, u32, std::sync::Arc<Vec<u8>>)>,
                     x: u32,
                     y: u32|
         -> Option<[u8; 4]> {
            img.as_ref().map(|(iw, ih, data)| {
                // Nearest texel when the two textures differ in size.
                let sx = (x as u64 * *iw as u64 / w as u64) as usize;
                let sy = (y as u64 * *ih as u64 / h as u64) as usize;
                let o = (sy * *iw as usize + sx) * 4;
                [data[o], data[o + 1], data[o + 2], data[o + 3]]
            })
        };
        let mut base = Vec::with_capacity((w * h * 4) as usize);
        let mut mr = Vec::with_capacity((w * h * 4) as usize);
        for y in 0..h {
            for x in 0..w {
                let (d, alpha) = match fetch(&d_img, x, y) {
                    Some(p) => (
                        Vec3::new(srgb_decode(p[0]), srgb_decode(p[1]), srgb_decode(p[2]))
                            * df.truncate(),
                        p[3] as f32 / 255.0 * df.w,
                    ),
                    None => (df.truncate(), df.w),
                };
                let (s, g) = match fetch(&s_img, x, y) {
                    Some(p) => (
                        Vec3::new(srgb_decode(p[0]), srgb_decode(p[1]), srgb_decode(p[2])) * sf,
                        p[3] as f32 / 255.0 * gf,
                    ),
                    None => (sf, gf),
                };
                let (b, m, r) = convert(d, s, g);
                base.extend_from_slice(&[
                    srgb_encode(b.x),
                    srgb_encode(b.y),
                    srgb_encode(b.z),
                    (alpha.clamp(0.0, 1.0) * 255.0 + 0.5) as u8,
                ]);
                mr.extend_from_slice(&[255, (r * 255.0 + 0.5) as u8, (m * 255.0 + 0.5) as u8, 255]);
            }
        }
        let sampler = sampler_desc(&lead_tex.sampler());
        let transform = UvTransform::of(transform);
        let tref = |t: u32| -> TextureRef {
            TextureRef {
                texture: t,
                texcoord: transform.texcoord.unwrap_or(texcoord),
                transform: transform.matrix,
            }
        };
        textures.push(Texture {
            name: format!("{name} (base colour from spec-gloss)"),
            width: w,
            height: h,
            rgba8: base,
            srgb: true,
            sampler,
        });
        let bt = tref(textures.len() as u32 - 1);
        textures.push(Texture {
            name: format!("{name} (metal-rough from spec-gloss)"),
            width: w,
            height: h,
            rgba8: mr,
            srgb: false,
            sampler,
        });
        let mt = tref(textures.len() as u32 - 1);
        Ok((Vec4::ONE, 1.0, 1.0, Some(bt), Some(mt)))
    }

    fn mesh(
        &mut self,
        mesh: &gltf::Mesh,
        buffers: &[Vec<u8>],
        materials: &[Material],
        default_material: u32,
    ) -> SceneResult<Mesh> {
        let mesh_name = mesh.name().unwrap_or("").to_string();
        let mut primitives = Vec::new();
        for prim in mesh.primitives() {
            let path = self.path.clone();
            let perr = |reason: String| SceneError::Primitive {
                path: path.clone(),
                mesh: mesh.index(),
                name: mesh_name.clone(),
                primitive: prim.index(),
                reason,
            };
            use gltf::mesh::Mode;
            match prim.mode() {
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => {}
                other => {
                    self.warn(format!(
                        "mesh {} '{}' primitive {}: mode {:?} is not triangles and is skipped",
                        mesh.index(),
                        mesh_name,
                        prim.index(),
                        other
                    ));
                    continue;
                }
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|v| v.as_slice()));
            let positions: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| perr("has no POSITION attribute".into()))?
                .collect();
            if let Some(i) = positions.iter().position(|p| !finite(p)) {
                return Err(perr(format!(
                    "POSITION {i} is not finite: {:?}",
                    positions[i]
                )));
            }
            let n = positions.len();
            let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(|r| r.collect());
            let tangents: Option<Vec<[f32; 4]>> = reader.read_tangents().map(|r| r.collect());
            let uv0: Option<Vec<[f32; 2]>> =
                reader.read_tex_coords(0).map(|r| r.into_f32().collect());
            let uv1: Option<Vec<[f32; 2]>> =
                reader.read_tex_coords(1).map(|r| r.into_f32().collect());
            for (label, len, ok) in [
                (
                    "NORMAL",
                    normals.as_ref().map(|v| v.len()),
                    normals.as_ref().map(|v| v.iter().all(|x| finite(x))),
                ),
                (
                    "TANGENT",
                    tangents.as_ref().map(|v| v.len()),
                    tangents.as_ref().map(|v| v.iter().all(|x| finite(x))),
                ),
                (
                    "TEXCOORD_0",
                    uv0.as_ref().map(|v| v.len()),
                    uv0.as_ref().map(|v| v.iter().all(|x| finite(x))),
                ),
                (
                    "TEXCOORD_1",
                    uv1.as_ref().map(|v| v.len()),
                    uv1.as_ref().map(|v| v.iter().all(|x| finite(x))),
                ),
            ] {
                if let Some(l) = len {
                    if l != n {
                        return Err(perr(format!(
                            "{label} has {l} elements but POSITION has {n}"
                        )));
                    }
                }
                if ok == Some(false) {
                    return Err(perr(format!("{label} contains non-finite values")));
                }
            }
            let raw_indices: Vec<u32> = match reader.read_indices() {
                Some(r) => r.into_u32().collect(),
                None => (0..n as u32).collect(),
            };
            if let Some(bad) = raw_indices.iter().find(|&&i| i as usize >= n) {
                return Err(perr(format!("index {bad} is out of range ({n} vertices)")));
            }
            let mut indices = match prim.mode() {
                Mode::TriangleStrip => {
                    let mut out = Vec::new();
                    for i in 2..raw_indices.len() {
                        let (a, b, c) = (raw_indices[i - 2], raw_indices[i - 1], raw_indices[i]);
                        if i % 2 == 0 {
                            out.extend_from_slice(&[a, b, c]);
                        } else {
                            out.extend_from_slice(&[b, a, c]);
                        }
                    }
                    out
                }
                Mode::TriangleFan => {
                    let mut out = Vec::new();
                    for i in 2..raw_indices.len() {
                        out.extend_from_slice(&[
                            raw_indices[i - 1],
                            raw_indices[i],
                            raw_indices[0],
                        ]);
                    }
                    out
                }
                _ => {
                    let mut v = raw_indices;
                    if v.len() % 3 != 0 {
                        self.warn(format!(
                            "mesh {} primitive {}: index count {} is not a multiple of 3; the rest is dropped",
                            mesh.index(),
                            prim.index(),
                            v.len()
                        ));
                        v.truncate(v.len() / 3 * 3);
                    }
                    v
                }
            };
            let material = match prim.material().index() {
                Some(i) if i < materials.len() - 1 => i as u32,
                Some(i) => return Err(perr(format!("material index {i} is out of range"))),
                None => default_material,
            };
            let mat = &materials[material as usize];
            let mut vertices: Vec<Vertex> = (0..n)
                .map(|i| Vertex {
                    position: positions[i],
                    normal: normals.as_ref().map_or([0.0; 3], |v| v[i]),
                    uv0: uv0.as_ref().map_or([0.0; 2], |v| v[i]),
                    uv1: uv1.as_ref().map_or([0.0; 2], |v| v[i]),
                    tangent: tangents.as_ref().map_or([0.0; 4], |v| v[i]),
                })
                .collect();
            for tref in [
                mat.base_color_texture,
                mat.metallic_roughness_texture,
                mat.normal_texture,
                mat.emissive_texture,
            ]
            .into_iter()
            .flatten()
            {
                let has = if tref.texcoord == 0 {
                    uv0.is_some()
                } else {
                    uv1.is_some()
                };
                if !has {
                    self.warn(format!(
                        "mesh {} primitive {}: material '{}' samples TEXCOORD_{} which the primitive lacks (zero UVs used)",
                        mesh.index(),
                        prim.index(),
                        mat.name,
                        tref.texcoord
                    ));
                }
            }
            if normals.is_none() {
                // glTF: without normals, flat normals are used.
                let mut flat = Vec::with_capacity(indices.len());
                for t in indices.chunks_exact(3) {
                    let p: Vec<Vec3> = t
                        .iter()
                        .map(|&i| Vec3::from(vertices[i as usize].position))
                        .collect();
                    let nrm = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
                    for &i in t {
                        let mut v = vertices[i as usize];
                        v.normal = nrm.to_array();
                        flat.push(v);
                    }
                }
                indices = (0..flat.len() as u32).collect();
                vertices = flat;
            } else {
                for v in &mut vertices {
                    let nv = Vec3::from(v.normal);
                    v.normal = nv.normalize_or_zero().to_array();
                }
            }
            // Normal maps and anisotropy need a tangent frame: MikkTSpace's
            // (in the normal map's texture coordinates) where the file has none.
            let tangent_uv = mat.normal_texture.map(|t| t.texcoord).or_else(|| {
                mat.anisotropy
                    .is_present()
                    .then(|| mat.anisotropy.texture.map_or(0, |t| t.texcoord))
            });
            if let Some(uv) = tangent_uv {
                if tangents.is_none()
                    && !indices.is_empty()
                    && !tangents::generate(&mut vertices, &mut indices, uv)
                {
                    self.warn(format!(
                        "mesh {} primitive {}: MikkTSpace could not generate tangents; normal map and anisotropy ignored there",
                        mesh.index(),
                        prim.index()
                    ));
                }
            }
            if indices.is_empty() {
                continue;
            }
            primitives.push(Primitive {
                vertices,
                indices,
                material,
            });
        }
        Ok(Mesh {
            name: mesh_name,
            primitives,
        })
    }

    fn visit(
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

fn short(uri: &str) -> String {
    if uri.len() > 64 {
        format!(
            "{}…",
            &uri[..uri.char_indices().nth(60).map_or(uri.len(), |(i, _)| i)]
        )
    } else {
        uri.to_string()
    }
}

fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let Ok(v) = u8::from_str_radix(&s[i + 1..i + 3], 16) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}
