//! Specialisation changes nothing: every scene renders the same image with
//! the pipelines specialised to its features (`Scene::features`) as with the
//! unspecialised ones (`SceneFeatures::ALL`, `--features all`), bit for bit,
//! in reference mode and in real-time mode (composition and TAA output, with
//! the default denoiser). The built-in scenes, one built here that uses the
//! features they lack (punctual lights, an alpha mask, a normal map, a
//! mirror), and every scene in `../shared/scenes`.
//!
//! Every scene needs its own pipelines compiled twice, which on lavapipe's
//! single-threaded cold compiles takes about 10 minutes for the 28 scenes
//! (all bit-identical, measured 2026-12-17), too long for CI; CI runs the
//! Cornell box (which lacks an environment, punctual lights, textures and
//! alpha testing), and `cargo test --release --test suite specialization::
//! -- --ignored` runs every scene.
use crate::common;

use glam::{Mat4, Vec3};
use std::sync::Arc;
use vk_denoise::gpu::{Backend, GpuContext};
use vk_denoise::render::{
    GpuScene, Kernel, RealtimeRenderer, RealtimeSettings, ReferenceRenderer, RenderSettings,
    SceneFeatures, Signal,
};
use vk_denoise::scene::procedural::{self, plane, uv_sphere};
use vk_denoise::scene::{
    load_gltf, AlphaMode, Camera, EnvMap, Instance, LightKind, Material, PunctualLight, Scene,
    TextureRef, IDENTITY_UV_TRANSFORM,
};

const SIZE: u32 = 32;

fn upload(ctx: &Arc<GpuContext>, scene: &Scene, all: bool) -> GpuScene {
    let mut g = GpuScene::new(ctx.clone(), scene).expect("upload");
    if all {
        g.features = SceneFeatures::ALL;
    }
    g
}

fn reference(ctx: &Arc<GpuContext>, scene: &Scene, all: bool) -> Vec<[f32; 3]> {
    let g = Arc::new(upload(ctx, scene, all));
    let mut r = ReferenceRenderer::new(ctx.clone(), g, Some(Backend::Pipeline)).expect("renderer");
    let settings = RenderSettings::new(SIZE, SIZE, 4, scene.camera(None).unwrap());
    let out = r
        .render(&settings, Kernel::PathTrace, &mut |_, _| {})
        .expect("render");
    assert_eq!(out.dropped_samples, 0);
    out.pixels
}

fn realtime(ctx: &Arc<GpuContext>, scene: &Scene, all: bool) -> Vec<Vec<[f32; 4]>> {
    let g = upload(ctx, scene, all);
    let mut r =
        RealtimeRenderer::new(ctx.clone(), g, None, RealtimeSettings::new(SIZE, SIZE)).unwrap();
    let camera = scene.camera(None).unwrap();
    for _ in 0..2 {
        r.render_frame(&camera).unwrap();
    }
    vec![
        r.read(Signal::Composed).unwrap(),
        r.read(Signal::Taa).unwrap(),
    ]
}

/// The largest difference between the two images relative to the larger
/// value (0 when bit-identical), and the share of values that differ at all.
fn largest_difference<const N: usize>(a: &[[f32; N]], b: &[[f32; N]]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let differing: Vec<f64> = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .filter(|(x, y)| x.to_bits() != y.to_bits())
        .map(|(x, y)| ((*x as f64) - (*y as f64)).abs() / (x.abs().max(y.abs()) as f64).max(1e-30))
        .collect();
    (
        differing.iter().copied().fold(0.0, f64::max),
        differing.len() as f64 / (a.len() * N) as f64,
    )
}

/// Reference and real-time images, specialised against unspecialised; the
/// failures described.
fn compare(ctx: &Arc<GpuContext>, name: &str, scene: &Scene) -> Vec<String> {
    let features = scene.features();
    let mut failures = Vec::new();
    let d = largest_difference(&reference(ctx, scene, false), &reference(ctx, scene, true));
    let rt_specialised = realtime(ctx, scene, false);
    let rt_all = realtime(ctx, scene, true);
    let d_composed = largest_difference(&rt_specialised[0], &rt_all[0]);
    let d_taa = largest_difference(&rt_specialised[1], &rt_all[1]);
    println!(
        "{name} [{}]: reference {:.1e} ({:.2} % of values differ), composed {:.1e} ({:.2} %), TAA {:.1e} ({:.2} %)",
        features.names(),
        d.0,
        d.1 * 100.0,
        d_composed.0,
        d_composed.1 * 100.0,
        d_taa.0,
        d_taa.1 * 100.0
    );
    // Bit-identical is the expectation; 1e-6 allows a compiler that contracts
    // or reorders floating point differently once the other code is gone
    // (NIR fuses a multiply into an add only where it has no other use). The
    // real-time signals are stored as fp16, which turns such a last-bit
    // difference into one fp16 step (2^-11..2^-10 relative) of a few
    // values: for them up to 2e-3 on at most 2 % of the values is allowed;
    // a feature computed differently changes far more, by far more.
    for (what, (d, share), bound) in [
        ("reference", d, 1e-6),
        ("real-time composition", d_composed, 2e-3),
        ("real-time TAA", d_taa, 2e-3),
    ] {
        if d > bound || (bound > 1e-6 && share > 0.02) {
            failures.push(format!(
                "{name}, {what}: differs by {d:.2e} in {:.2} % of its values",
                share * 100.0
            ));
        }
    }
    failures
}

/// A floor with the features the built-in scenes lack: punctual lights, an
/// alpha-masked quad, a normal-mapped sphere and a mirror, under a sky.
fn feature_scene() -> Scene {
    let mut s = Scene {
        name: "features".into(),
        meshes: vec![
            plane("floor", 2.0, 0),
            plane("cutout", 0.4, 1),
            uv_sphere("bumpy", 0.3, 12, 24, 2),
            uv_sphere("mirror", 0.3, 12, 24, 3),
        ],
        materials: vec![
            Material::diffuse("floor", Vec3::splat(0.5)),
            Material {
                base_color: Vec3::splat(0.8).extend(0.4),
                alpha_mode: AlphaMode::Mask,
                ..Material::diffuse("cutout", Vec3::splat(0.8))
            },
            Material {
                normal_texture: Some(TextureRef {
                    texture: 0,
                    texcoord: 0,
                    transform: IDENTITY_UV_TRANSFORM,
                }),
                roughness: 0.4,
                ..Material::diffuse("bumpy", Vec3::new(0.7, 0.4, 0.2))
            },
            Material {
                metallic: 1.0,
                roughness: 0.0,
                ..Material::diffuse("mirror", Vec3::splat(0.95))
            },
        ],
        lights: vec![
            PunctualLight {
                kind: LightKind::Point,
                radiance: Vec3::splat(3.0),
                position: Vec3::new(0.5, 1.0, 0.5),
                direction: Vec3::NEG_Y,
                range: None,
            },
            PunctualLight {
                kind: LightKind::Directional,
                radiance: Vec3::splat(1.5),
                position: Vec3::ZERO,
                direction: Vec3::new(0.3, -1.0, 0.2).normalize(),
                range: None,
            },
        ],
        cameras: vec![Camera::look_at(
            Vec3::new(0.0, 1.2, 1.8),
            Vec3::new(0.0, 0.2, 0.0),
            50.0,
        )],
        env: Some(EnvMap::constant([0.2, 0.25, 0.3])),
        textures: vec![normal_map()],
        ..Default::default()
    };
    let mut place = |mesh, t: Vec3| {
        s.instances.push(Instance {
            mesh,
            transform: Mat4::from_translation(t),
            name: format!("mesh {mesh}"),
            node: None,
        })
    };
    place(0, Vec3::ZERO);
    place(1, Vec3::new(-0.6, 0.3, 0.0));
    place(2, Vec3::new(0.1, 0.3, 0.0));
    place(3, Vec3::new(0.7, 0.3, -0.2));
    for p in &mut s.meshes[2].primitives {
        assert!(p.generate_tangents(0));
    }
    s
}

fn normal_map() -> vk_denoise::scene::Texture {
    let n = 8u32;
    let mut rgba8 = Vec::new();
    for y in 0..n {
        for x in 0..n {
            let t = if (x + y) % 2 == 0 {
                [200, 128]
            } else {
                [56, 128]
            };
            rgba8.extend_from_slice(&[t[0], t[1], 220, 255]);
            let _ = y;
        }
    }
    vk_denoise::scene::Texture {
        name: "checker normals".into(),
        width: n,
        height: n,
        rgba8,
        srgb: false,
        sampler: Default::default(),
    }
}

fn check_all(scenes: &[(String, Scene)]) {
    let (_lock, ctx) = common::gpu();
    let mut failures = Vec::new();
    for (name, scene) in scenes {
        failures.extend(compare(&ctx, name, scene));
    }
    common::assert_no_validation_errors(&ctx);
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn specialised_pipelines_render_what_unspecialised_ones_do_on_the_cornell_box() {
    check_all(&[(
        "Cornell box".into(),
        vk_denoise::scene::cornell::cornell_box(),
    )]);
}

#[test]
#[ignore = "about 10 minutes on lavapipe; run with --ignored"]
fn specialised_pipelines_render_what_unspecialised_ones_do_on_every_scene() {
    let mut scenes: Vec<(String, Scene)> = vec![
        (
            "Cornell box".into(),
            vk_denoise::scene::cornell::cornell_box(),
        ),
        ("mirror scene".into(), procedural::mirror_scene()),
        ("furnace".into(), procedural::furnace(0.5)),
        ("checker".into(), procedural::textured_plane(8)),
        ("glossy scene".into(), procedural::glossy_scene()),
        ("feature scene".into(), feature_scene()),
    ];
    if let Some(shared) = common::shared_dir() {
        let env = EnvMap::load(&shared.join("envmaps/royal_esplanade_1k.hdr")).expect("env map");
        let mut files: Vec<_> = std::fs::read_dir(shared.join("scenes"))
            .expect("scenes")
            .flatten()
            .filter(|e| e.path().is_dir())
            .flat_map(|d| std::fs::read_dir(d.path()).into_iter().flatten().flatten())
            .map(|e| e.path())
            .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("gltf" | "glb")))
            .collect();
        files.sort();
        for f in files {
            let mut scene = load_gltf(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            if scene.lights.is_empty() {
                scene.env = Some(env.clone());
            }
            scenes.push((f.file_name().unwrap().to_string_lossy().into_owned(), scene));
        }
    }
    check_all(&scenes);
}
