//! Every scene in ../shared/scenes imports, renders without error, NaN or
//! Inf on both available backends' default, and `info` summarises it.
use crate::common;

use std::sync::Arc;
use vk_denoise::metrics::all_finite;
use vk_denoise::render::{GpuScene, Kernel, ReferenceRenderer, RenderSettings, SceneFeatures};
use vk_denoise::scene::{load_gltf, EnvMap};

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
        let mut gpu_scene = GpuScene::new(ctx.clone(), &scene)
            .unwrap_or_else(|e| panic!("{}: upload failed: {e}", file.display()));
        gpu_scene.features = SceneFeatures::ALL;
        let out = ReferenceRenderer::new(ctx.clone(), Arc::new(gpu_scene), None)
            .and_then(|mut r| r.render(&settings, Kernel::PathTrace, &mut |_, _| {}))
            .unwrap_or_else(|e| panic!("{}: render failed: {e}", file.display()));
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
