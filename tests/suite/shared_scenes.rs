//! Every scene in ../shared/scenes imports, renders without error, NaN or
//! Inf on both available backends' default, and `info` summarises it; the
//! same file rewritten to require every extension it uses renders the same
//! image, and one that requires an unimplemented extension is refused by name.
use crate::common;

use std::sync::Arc;
use vk_denoise::metrics::all_finite;
use vk_denoise::render::{GpuScene, Kernel, ReferenceRenderer, RenderSettings, SceneFeatures};
use vk_denoise::scene::{load_gltf, load_gltf_from_bytes, EnvMap};

/// A .gltf or .glb file's glTF JSON, to edit and pack back into the same
/// kind of file (a GLB's binary chunk kept as it was).
struct GltfFile<'a> {
    json: serde_json::Value,
    /// A GLB's binary chunk; None for a .gltf.
    glb_bin: Option<&'a [u8]>,
}

impl<'a> GltfFile<'a> {
    fn parse(bytes: &'a [u8]) -> Self {
        if !bytes.starts_with(b"glTF") {
            let json = serde_json::from_slice(bytes).expect("glTF JSON");
            return Self {
                json,
                glb_bin: None,
            };
        }
        let u32_at =
            |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes")) as usize;
        let json_len = u32_at(12);
        assert_eq!(&bytes[16..20], b"JSON", "GLB's first chunk is JSON");
        let bin = 20 + json_len;
        let glb_bin = (bytes.len() >= bin + 8).then(|| &bytes[bin + 8..bin + 8 + u32_at(bin)]);
        Self {
            json: serde_json::from_slice(&bytes[20..bin]).expect("GLB JSON chunk"),
            glb_bin,
        }
    }

    fn pack(&self) -> Vec<u8> {
        let json = serde_json::to_string(&self.json).expect("JSON");
        match self.glb_bin {
            Some(bin) => common::glb(&json, bin),
            None => json.into_bytes(),
        }
    }
}

/// The file's bytes with `extensionsRequired` set to `required` (None: every
/// extension it uses).
fn with_required(bytes: &[u8], required: Option<&[&str]>) -> Vec<u8> {
    let mut file = GltfFile::parse(bytes);
    let list = match required {
        Some(r) => serde_json::json!(r),
        None => file
            .json
            .get("extensionsUsed")
            .cloned()
            .unwrap_or(serde_json::json!([])),
    };
    file.json["extensionsRequired"] = list;
    file.pack()
}

fn scene_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).expect("scenes dir").flatten() {
        let p = entry.path();
        if p.is_dir() {
            out.extend(scene_files(&p));
        } else if matches!(
            p.extension().and_then(|e| e.to_str()),
            Some("gltf") | Some("glb")
        ) {
            out.push(p);
        }
    }
    out.sort();
    out
}

#[test]
fn every_shared_scene_imports_and_renders_finite() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let files = scene_files(&shared.join("scenes"));
    assert!(
        files.len() >= 9,
        "expected the shared scenes, found {}",
        files.len()
    );
    let env = EnvMap::load(&shared.join("envmaps/royal_esplanade_1k.hdr")).expect("env map loads");
    let (_lock, ctx) = common::gpu();
    for file in files {
        let mut scene = load_gltf(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let summary = scene.summary();
        println!("== {}\n{summary}", file.display());
        for key in [
            "triangles:",
            "materials:",
            "textures:",
            "cameras:",
            "bounds:",
        ] {
            assert!(
                summary.contains(key),
                "{}: summary lacks {key}",
                file.display()
            );
        }
        assert!(scene.triangle_count() > 0);
        if scene.lights.is_empty() {
            scene.env = Some(env.clone());
        }
        let settings = RenderSettings::new(48, 48, 4, scene.camera(None).expect("camera"));
        // Every effect compiled in: one pipeline for all scenes instead of one
        // per feature mix (tests/suite/specialization.rs shows the specialised ones
        // render these scenes bit for bit the same).
        let render = |scene: &vk_denoise::scene::Scene| {
            let mut gpu_scene = GpuScene::new(ctx.clone(), scene)
                .unwrap_or_else(|e| panic!("{}: upload failed: {e}", file.display()));
            gpu_scene.features = SceneFeatures::ALL;
            ReferenceRenderer::new(ctx.clone(), Arc::new(gpu_scene), None)
                .and_then(|mut r| r.render(&settings, Kernel::PathTrace, &mut |_, _| {}))
                .unwrap_or_else(|e| panic!("{}: render failed: {e}", file.display()))
        };
        let out = render(&scene);
        // The same file requiring every extension it uses loads and renders
        // the same image (real files mark the extensions their look depends
        // on as required; the importer checks them against its own list).
        let bytes = std::fs::read(&file).expect("scene bytes");
        let mut strict = load_gltf_from_bytes(&with_required(&bytes, None), &file)
            .unwrap_or_else(|e| panic!("{} with its extensions required: {e}", file.display()));
        strict.env = scene.env.clone();
        assert!(
            render(&strict).pixels == out.pixels,
            "{}: requiring its extensions changed the image",
            file.display()
        );
        let image = out.image();
        assert_eq!(
            out.dropped_samples,
            0,
            "{}: NaN/Inf samples",
            file.display()
        );
        assert!(all_finite(&image), "{}: non-finite pixels", file.display());
        let mean = image.mean();
        assert!(
            mean.iter().sum::<f64>() > 0.0,
            "{}: image is black",
            file.display()
        );
        println!("mean radiance {mean:.4?}, {} rays", out.rays);
    }
    common::assert_no_validation_errors(&ctx);
}

/// A real file that requires an extension the importer does not implement
/// is refused with an error naming the extension (and one that requires the
/// extensions it implements loads, above).
#[test]
fn a_required_unimplemented_extension_is_refused_by_name() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let file = shared.join("scenes/DamagedHelmet/DamagedHelmet.glb");
    let bytes = std::fs::read(&file).expect("DamagedHelmet.glb");
    let required = ["KHR_materials_clearcoat", "KHR_draco_mesh_compression"];
    let err = load_gltf_from_bytes(&with_required(&bytes, Some(&required)), &file)
        .expect_err("a file requiring Draco is refused");
    let message = err.to_string();
    assert!(
        message.contains("KHR_draco_mesh_compression")
            && !message.contains("KHR_materials_clearcoat"),
        "{message}"
    );
    let ok = load_gltf_from_bytes(&with_required(&bytes, Some(&required[..1])), &file);
    assert!(ok.is_ok(), "requiring clearcoat: {:?}", ok.err());
}
