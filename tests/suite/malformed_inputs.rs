//! Bad input gets a clear, typed error naming the problem; nothing panics.
use crate::common;

use common::*;
use vk_denoise::scene::{load_gltf, SceneError};

fn write(dir: &std::path::Path, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write fixture");
    p
}

fn message(e: &SceneError) -> String {
    e.to_string()
}

/// Loads a one-triangle .glb written to `dir` as `file`, whose one material
/// is named `material` and has `extensions` as the body of its extensions
/// object, with `used` declared in extensionsUsed.
fn load_material_extensions(
    dir: &std::path::Path,
    file: &str,
    material: &str,
    used: &[&str],
    extensions: &str,
) -> Result<vk_denoise::scene::Scene, SceneError> {
    let bin = triangle_bin(UNIT_TRIANGLE, [0, 1, 2]);
    let material = format!(r#"{{"name": "{material}", "extensions": {{{extensions}}}}}"#);
    let used: Vec<String> = used.iter().map(|e| format!(r#""{e}""#)).collect();
    let root = format!(r#""extensionsUsed": [{}],"#, used.join(", "));
    let p = write(
        dir,
        file,
        &glb(&triangle_json(None, &root, &material), &bin),
    );
    load_gltf(&p)
}

/// [`load_material_extensions`] with one extension, declared used, whose
/// object has `body` as its members.
fn load_material_extension(
    dir: &std::path::Path,
    file: &str,
    material: &str,
    extension: &str,
    body: &str,
) -> Result<vk_denoise::scene::Scene, SceneError> {
    let extensions = format!(r#""{extension}": {{{body}}}"#);
    load_material_extensions(dir, file, material, &[extension], &extensions)
}

#[test]
fn valid_fixtures_load() {
    let dir = temp_dir("valid");
    let bin = triangle_bin(UNIT_TRIANGLE, [0, 1, 2]);
    std::fs::write(dir.join("tri.bin"), &bin).unwrap();
    let gltf = write(
        &dir,
        "tri.gltf",
        triangle_json(Some("tri.bin"), "", PLAIN_MATERIAL).as_bytes(),
    );
    let scene = load_gltf(&gltf).expect("valid .gltf loads");
    assert_eq!(scene.triangle_count(), 1);
    let glb_path = write(
        &dir,
        "tri.glb",
        &glb(&triangle_json(None, "", PLAIN_MATERIAL), &bin),
    );
    assert_eq!(
        load_gltf(&glb_path)
            .expect("valid .glb loads")
            .triangle_count(),
        1
    );
}

#[test]
fn truncated_glb() {
    let dir = temp_dir("truncated");
    let bin = triangle_bin(UNIT_TRIANGLE, [0, 1, 2]);
    let full = glb(&triangle_json(None, "", PLAIN_MATERIAL), &bin);
    for cut in [10, 40, full.len() - 20] {
        let p = write(&dir, "cut.glb", &full[..cut]);
        let e = load_gltf(&p).expect_err("truncated GLB must fail");
        let m = message(&e);
        assert!(m.contains("cut.glb"), "{m}");
        assert!(
            m.contains("truncated") || m.contains("malformed") || m.contains("byteLength"),
            "{m}"
        );
    }
}

#[test]
fn index_out_of_range() {
    let dir = temp_dir("index");
    let bin = triangle_bin(UNIT_TRIANGLE, [0, 1, 7]);
    let p = write(
        &dir,
        "bad.glb",
        &glb(&triangle_json(None, "", PLAIN_MATERIAL), &bin),
    );
    let e = load_gltf(&p).expect_err("out-of-range index must fail");
    let m = message(&e);
    assert!(matches!(e, SceneError::Primitive { .. }), "{m}");
    assert!(
        m.contains("index 7 is out of range") && m.contains("mesh 0"),
        "{m}"
    );
}

#[test]
fn nan_position() {
    let dir = temp_dir("nan");
    let bin = triangle_bin(
        [[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]],
        [0, 1, 2],
    );
    let p = write(
        &dir,
        "nan.glb",
        &glb(&triangle_json(None, "", PLAIN_MATERIAL), &bin),
    );
    let m = message(&load_gltf(&p).expect_err("NaN position must fail"));
    assert!(m.contains("POSITION 1 is not finite"), "{m}");
}

#[test]
fn missing_buffer_file() {
    let dir = temp_dir("nobuf");
    let p = write(
        &dir,
        "nobuf.gltf",
        triangle_json(Some("missing.bin"), "", PLAIN_MATERIAL).as_bytes(),
    );
    let m = message(&load_gltf(&p).expect_err("missing buffer must fail"));
    assert!(m.contains("buffer 0") && m.contains("missing.bin"), "{m}");
}

#[test]
fn missing_texture_file() {
    let dir = temp_dir("notex");
    std::fs::write(dir.join("tri.bin"), triangle_bin(UNIT_TRIANGLE, [0, 1, 2])).unwrap();
    let extra = r#""images": [{"uri": "missing.png"}], "textures": [{"source": 0}],"#;
    let material = r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}"#;
    let p = write(
        &dir,
        "notex.gltf",
        triangle_json(Some("tri.bin"), extra, material).as_bytes(),
    );
    let m = message(&load_gltf(&p).expect_err("missing texture must fail"));
    assert!(m.contains("image 0") && m.contains("missing.png"), "{m}");
}

#[test]
fn unsupported_required_extension() {
    // Every extension the importer names as not implemented: required, it is
    // an error naming it; only used, the file loads with a warning and the
    // summary (`info`) marks it as ignored.
    let dir = temp_dir("ext");
    std::fs::write(dir.join("tri.bin"), triangle_bin(UNIT_TRIANGLE, [0, 1, 2])).unwrap();
    assert!(vk_denoise::scene::UNIMPLEMENTED_EXTENSIONS
        .iter()
        .any(|(e, _)| *e == "KHR_draco_mesh_compression"));
    for (ext, _) in vk_denoise::scene::UNIMPLEMENTED_EXTENSIONS {
        assert!(!vk_denoise::scene::SUPPORTED_EXTENSIONS.contains(ext));
        let extra = format!(r#""extensionsUsed": ["{ext}"], "extensionsRequired": ["{ext}"],"#);
        let p = write(
            &dir,
            "ext.gltf",
            triangle_json(Some("tri.bin"), &extra, PLAIN_MATERIAL).as_bytes(),
        );
        let e = load_gltf(&p).expect_err("unsupported required extension must fail");
        assert!(matches!(e, SceneError::UnsupportedRequiredExtension { .. }));
        assert!(message(&e).contains(ext), "{ext}: {}", message(&e));
        let extra = format!(r#""extensionsUsed": ["{ext}"],"#);
        let p = write(
            &dir,
            "used.gltf",
            triangle_json(Some("tri.bin"), &extra, PLAIN_MATERIAL).as_bytes(),
        );
        let scene = load_gltf(&p).expect("an extension only used is ignored");
        assert!(scene.report.warnings.iter().any(|w| w.contains(ext)));
        assert!(
            scene
                .summary()
                .contains(&format!("{ext} (not implemented, ignored)")),
            "{}",
            scene.summary()
        );
    }
}

#[test]
fn not_gltf_at_all() {
    let dir = temp_dir("notgltf");
    for (name, bytes) in [
        ("noise.glb", vec![0x89u8, b'P', b'N', b'G', 1, 2, 3, 4]),
        ("text.gltf", b"hello, this is not json".to_vec()),
        ("array.gltf", b"[1, 2, 3]".to_vec()),
        ("empty.gltf", Vec::new()),
    ] {
        let p = write(&dir, name, &bytes);
        let e = load_gltf(&p).expect_err("non-glTF must fail");
        let m = message(&e);
        assert!(m.contains(name), "{m}");
        assert!(m.contains("not a glTF file"), "{m}");
    }
}

#[test]
fn missing_scene_file() {
    let e = load_gltf(std::path::Path::new("/nonexistent/scene.gltf")).expect_err("missing file");
    assert!(matches!(e, SceneError::Io { .. }));
    assert!(message(&e).contains("/nonexistent/scene.gltf"));
}

#[test]
fn accessor_past_end_of_buffer() {
    let dir = temp_dir("accessor");
    let bin = triangle_bin(UNIT_TRIANGLE, [0, 1, 2]);
    let json = triangle_json(None, "", PLAIN_MATERIAL).replace(
        r#""count": 3, "type": "VEC3""#,
        r#""count": 300, "type": "VEC3""#,
    );
    let p = write(&dir, "acc.glb", &glb(&json, &bin));
    let m = message(&load_gltf(&p).expect_err("oversized accessor must fail"));
    assert!(m.contains("accessor 0") && m.contains("do not fit"), "{m}");
}

#[test]
fn node_cycle() {
    let dir = temp_dir("cycle");
    let bin = triangle_bin(UNIT_TRIANGLE, [0, 1, 2]);
    let json = triangle_json(None, "", PLAIN_MATERIAL).replace(
        r#""nodes": [{"mesh": 0}]"#,
        r#""nodes": [{"mesh": 0, "children": [1]}, {"children": [0]}]"#,
    );
    let p = write(&dir, "cycle.glb", &glb(&json, &bin));
    // Either gltf's validation or our traversal must reject it, without overflowing the stack.
    assert!(load_gltf(&p).is_err());
}

#[test]
fn bad_environment_maps() {
    use vk_denoise::scene::EnvMap;
    let dir = temp_dir("env");
    let p = write(&dir, "bad.hdr", b"#?RADIANCE\nthis is not an image");
    let m = EnvMap::load(&p).expect_err("broken HDR").to_string();
    assert!(m.contains("bad.hdr"), "{m}");
    let p = write(&dir, "env.jpg", b"whatever");
    assert!(EnvMap::load(&p)
        .expect_err("wrong format")
        .to_string()
        .contains("unsupported format"));
    assert!(EnvMap::load(&dir.join("absent.hdr")).is_err());
    // NaN texels in an EXR are named.
    let nan = dir.join("nan.exr");
    exr::prelude::write_rgb_file(&nan, 4, 2, |x, _| {
        if x == 1 {
            (f32::NAN, 0.0, 0.0)
        } else {
            (1.0, 1.0, 1.0)
        }
    })
    .unwrap();
    let m = EnvMap::load(&nan).expect_err("NaN env").to_string();
    assert!(m.contains("NaN"), "{m}");
}

/// KHR_materials_ior and KHR_materials_specular's colour factor are read; an
/// IOR below 1 is reported and replaced by the default; without them the
/// glTF defaults hold (IOR 1.5, an untinted F0).
#[test]
fn ior_and_specular_colour_are_imported() {
    let dir = temp_dir("material-ior");
    let load = |name: &str, extensions: &str| {
        let used = ["KHR_materials_ior", "KHR_materials_specular"];
        load_material_extensions(&dir, name, "m", &used, extensions)
            .unwrap_or_else(|e| panic!("{name}: {e}"))
    };
    let s = load(
        "ior.glb",
        r#""KHR_materials_ior": {"ior": 2.0}, "KHR_materials_specular": {"specularFactor": 0.5, "specularColorFactor": [1.0, 0.5, 0.25]}"#,
    );
    let m = &s.materials[0];
    assert_eq!(m.ior, 2.0);
    assert_eq!(m.specular, 0.5);
    assert_eq!(m.specular_color, glam::Vec3::new(1.0, 0.5, 0.25));
    assert!(
        !s.report
            .warnings
            .iter()
            .any(|w| w.contains("ior") || w.contains("specular")),
        "the extensions were not taken: {:?}",
        s.report.warnings
    );

    let s = load("bad-ior.glb", r#""KHR_materials_ior": {"ior": 0.5}"#);
    assert_eq!(s.materials[0].ior, 1.5);
    assert!(
        s.report.warnings.iter().any(|w| w.contains("ior 0.5")),
        "{:?}",
        s.report.warnings
    );

    // ior 0 is the extension's own value for a Fresnel term of exactly 1.
    let s = load("ior-0.glb", r#""KHR_materials_ior": {"ior": 0.0}"#);
    assert_eq!(s.materials[0].ior, 0.0);
    assert!(
        !s.report.warnings.iter().any(|w| w.contains("ior")),
        "{:?}",
        s.report.warnings
    );

    let s = load("default.glb", "");
    assert_eq!(s.materials[0].ior, 1.5);
    assert_eq!(s.materials[0].specular_color, glam::Vec3::ONE);
}

/// KHR_materials_clearcoat (read from the JSON: the gltf crate does not parse
/// it) and KHR_materials_unlit: factors are taken and clamped, a texture
/// reference that names no texture or a non-finite factor is a clear error
/// naming the material, and neither extension is reported as unsupported.
#[test]
fn clearcoat_and_unlit_are_imported() {
    let dir = temp_dir("material-clearcoat");
    let load = |name: &str, extensions: &str| {
        load_material_extensions(
            &dir,
            name,
            "m",
            &["KHR_materials_clearcoat", "KHR_materials_unlit"],
            extensions,
        )
    };
    let s = load(
        "coat.glb",
        r#""KHR_materials_clearcoat": {"clearcoatFactor": 0.75, "clearcoatRoughnessFactor": 1.5}"#,
    )
    .expect("coat.glb");
    let c = &s.materials[0].clearcoat;
    assert_eq!((c.factor, c.roughness), (0.75, 1.0));
    assert!(c.texture.is_none() && c.normal_texture.is_none());
    assert!(s.features().clearcoat);
    assert!(
        !s.report
            .warnings
            .iter()
            .any(|w| w.contains("not supported")),
        "{:?}",
        s.report.warnings
    );

    let s = load("unlit.glb", r#""KHR_materials_unlit": {}"#).expect("unlit.glb");
    assert!(s.materials[0].unlit && s.features().unlit);

    let e = load(
        "bad-texture.glb",
        r#""KHR_materials_clearcoat": {"clearcoatFactor": 1.0, "clearcoatTexture": {"index": 7}}"#,
    )
    .expect_err("a clearcoat texture that does not exist");
    let msg = message(&e);
    assert!(
        msg.contains("clearcoatTexture") && msg.contains("'m'"),
        "{msg}"
    );

    let e = load(
        "bad-factor.glb",
        r#""KHR_materials_clearcoat": {"clearcoatFactor": "much"}"#,
    )
    .expect_err("a clearcoat factor that is not a number");
    assert!(message(&e).contains("clearcoatFactor"), "{}", message(&e));
}

#[test]
fn anisotropy_is_imported_and_checked() {
    let dir = temp_dir("material-anisotropy");
    let load = |name: &str, body: &str| {
        load_material_extension(&dir, name, "brushed", "KHR_materials_anisotropy", body)
    };
    let s = load(
        "brushed.glb",
        r#""anisotropyStrength": 1.5, "anisotropyRotation": 0.25"#,
    )
    .expect("brushed.glb");
    let a = &s.materials[0].anisotropy;
    assert_eq!((a.strength, a.rotation), (1.0, 0.25));
    assert!(s.features().anisotropy);
    assert!(
        !s.report
            .warnings
            .iter()
            .any(|w| w.contains("not supported")),
        "{:?}",
        s.report.warnings
    );
    let e = load("bad.glb", r#""anisotropyStrength": "strong""#).expect_err("non-numeric strength");
    let msg = message(&e);
    assert!(
        msg.contains("anisotropyStrength") && msg.contains("'brushed'"),
        "{msg}"
    );
}

#[test]
fn iridescence_is_imported_and_checked() {
    let dir = temp_dir("material-iridescence");
    let load = |name: &str, body: &str| {
        load_material_extension(&dir, name, "film", "KHR_materials_iridescence", body)
    };
    let s = load(
        "film.glb",
        r#""iridescenceFactor": 0.5, "iridescenceIor": 1.8, "iridescenceThicknessMaximum": 650"#,
    )
    .expect("film.glb");
    let f = &s.materials[0].iridescence;
    assert_eq!(
        (f.factor, f.ior, f.thickness_min, f.thickness_max),
        (0.5, 1.8, 100.0, 650.0)
    );
    assert!(s.features().iridescence && s.report.warnings.is_empty());
    // Defaults: no factor is no film.
    let s = load("none.glb", "").expect("none.glb");
    assert!(!s.materials[0].iridescence.is_present() && !s.features().iridescence);
    for (name, json, key) in [
        (
            "neg.glb",
            r#""iridescenceFactor": 1, "iridescenceThicknessMinimum": -5"#,
            "thickness",
        ),
        (
            "ior.glb",
            r#""iridescenceFactor": 1, "iridescenceIor": 0.5"#,
            "iridescenceIor",
        ),
        (
            "nan.glb",
            r#""iridescenceFactor": "x""#,
            "iridescenceFactor",
        ),
        (
            "tex.glb",
            r#""iridescenceFactor": 1, "iridescenceThicknessTexture": {"index": 3}"#,
            "iridescenceThicknessTexture",
        ),
    ] {
        let e = load(name, json).expect_err(name);
        let msg = message(&e);
        assert!(msg.contains(key) && msg.contains("'film'"), "{name}: {msg}");
    }
}
