//! glTF 2.0 import (.gltf with external or embedded data, .glb) with
//! validation of everything the GPU will index: buffers, accessors, indices,
//! finite attributes, materials and textures. This file holds the entry
//! points and the order of the import; each step has its own file:
//! [`validation`] (the JSON before the glTF crate walks it), [`buffers`]
//! (buffers and accessors), [`materials`] (materials, textures and the
//! spec-gloss conversion), [`meshes`], and [`nodes`] (the hierarchy, cameras,
//! lights and animations).

mod buffers;
mod materials;
mod meshes;
mod nodes;
mod spec_gloss;
mod validation;

use materials::TextureSources;

use super::{ImportReport, Material, Scene, SceneError, SceneResult};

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
    /// The folder every buffer and image file must lie in (see [`ImportOptions`]).
    asset_root: PathBuf,
    report: ImportReport,
}

/// How a glTF file is imported.
#[derive(Clone, Debug, Default)]
pub struct ImportOptions {
    /// The folder that the file's buffers and images must lie in, once their
    /// URIs are resolved (`..`, absolute paths and symbolic links included);
    /// `None`: the scene file's own folder. A file that names a buffer or
    /// image outside it is refused with an error naming the URI, so a file
    /// from elsewhere (a golden-image job on a pull request, a conversion
    /// service) cannot read other files of the process into its output.
    /// Widen it for assets that share a parent folder.
    pub asset_root: Option<PathBuf>,
}

/// Loads and validates a .gltf or .glb file; its buffers and images must lie
/// in its own folder or below (see [`ImportOptions`]).
pub fn load_gltf(path: &Path) -> SceneResult<Scene> {
    load_gltf_with(path, &ImportOptions::default())
}

/// [`load_gltf`] with options.
pub fn load_gltf_with(path: &Path, options: &ImportOptions) -> SceneResult<Scene> {
    let bytes = std::fs::read(path).map_err(|source| SceneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    load_gltf_from_bytes_with(&bytes, path, options)
}

/// Loads and validates glTF or GLB bytes already in memory. `path` names the
/// source in error messages, and its folder is where relative URIs resolve.
///
/// Hostile input gets a typed error, never a panic: what the `gltf` crate
/// could panic on is refused before it sees it, and a panic inside it that
/// this validation missed is contained and reported as
/// [`SceneError::ReaderPanic`] (a bug worth reporting, with the file).
pub fn load_gltf_from_bytes(bytes: &[u8], path: &Path) -> SceneResult<Scene> {
    load_gltf_from_bytes_with(bytes, path, &ImportOptions::default())
}

/// [`load_gltf_from_bytes`] with options.
pub fn load_gltf_from_bytes_with(
    bytes: &[u8],
    path: &Path,
    options: &ImportOptions,
) -> SceneResult<Scene> {
    let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut imp = Importer {
        path: path.to_path_buf(),
        asset_root: options
            .asset_root
            .clone()
            .unwrap_or_else(|| base_dir.clone()),
        base_dir,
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

impl Importer {
    /// The gltf crate's validation of everything but `extensionsRequired`
    /// (see `import`), its errors listed by JSON path.
    fn validated(&self, gltf: gltf::Gltf) -> SceneResult<gltf::Gltf> {
        let gltf::Gltf { document, blob } = gltf;
        let mut json = document.into_json();
        json.extensions_required.clear();
        let document = gltf::Document::from_json(json).map_err(|e| match e {
            gltf::Error::Validation(errors) => self.invalid(
                errors
                    .iter()
                    .map(|(path, error)| format!("{path}: {error}"))
                    .collect::<Vec<_>>()
                    .join("; "),
            ),
            other => self.invalid(other.to_string()),
        })?;
        Ok(gltf::Gltf { document, blob })
    }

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
        // so an unsupported required extension is reported as such. The gltf
        // crate also checks `extensionsRequired`, against its own list, which
        // lacks extensions implemented here (clearcoat, sheen, iridescence,
        // anisotropy): a file that required them was refused. That list was
        // checked above against ours, and is left out of the crate's check.
        let gltf = self.validated(gltf)?;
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
        let locals = nodes::node_locals(bytes, &gltf.document);
        let mut placement = nodes::WorldPlacement::default();
        for root in roots {
            self.visit(
                &root,
                glam::DMat4::IDENTITY,
                &locals,
                0,
                &mut on_stack,
                &mut scene,
                &mut placement,
            )?;
        }
        // Drop meshes with no triangles from instances (points/lines only).
        let keep: Vec<bool> = scene
            .instances
            .iter()
            .map(|inst| meshes[inst.mesh].triangle_count() > 0)
            .collect();
        let mut kept = keep.iter();
        placement
            .instances
            .retain(|_| *kept.next().unwrap_or(&false));
        scene
            .instances
            .retain(|inst| meshes[inst.mesh].triangle_count() > 0);
        scene.meshes = meshes;
        placement.place(&mut scene);
        scene.nodes = self.nodes(&gltf.document);
        scene.animations = self.animations(&gltf.document, &buffers)?;
        if scene.instances.is_empty() {
            return Err(SceneError::Empty);
        }
        scene.report = std::mem::take(&mut self.report);
        Ok(scene)
    }
}

/// Whether every value is finite.
pub(super) fn finite(v: &[f32]) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// A URI shortened for messages.
pub(super) fn short(uri: &str) -> String {
    if uri.len() > 64 {
        format!(
            "{}…",
            &uri[..uri.char_indices().nth(60).map_or(uri.len(), |(i, _)| i)]
        )
    } else {
        uri.to_string()
    }
}

/// A URI's %XX escapes decoded.
pub(super) fn percent_decode(s: &str) -> String {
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
