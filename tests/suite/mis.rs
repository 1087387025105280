//! MIS must not change the mean: environment light sampling + BSDF sampling
//! (power heuristic) equals BSDF sampling alone, on glossy and rough spheres
//! of every metal/roughness under a smooth sky.
use crate::common;

use vk_denoise::metrics::mean_rel_diff;
use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::procedural::uv_sphere;
use vk_denoise::scene::{Camera, EnvMap, Instance, Material, Scene, Sky};

fn sphere_grid(env: EnvMap) -> Scene {
    let mut scene = Scene {
        name: "sphere grid".into(),
        ..Default::default()
    };
    scene.meshes.push(uv_sphere("sphere", 0.4, 24, 48, 0));
    for (i, (metal, rough)) in [
        (0.0, 0.05),
        (0.0, 0.4),
        (0.0, 1.0),
        (1.0, 0.05),
        (1.0, 0.4),
        (1.0, 1.0),
    ]
    .iter()
    .enumerate()
    {
        scene.materials.push(Material {
            metallic: *metal,
            roughness: *rough,
            ..Material::diffuse("m", glam::Vec3::new(0.9, 0.6, 0.3))
        });
        scene.meshes.push(uv_sphere("s", 0.4, 24, 48, i as u32));
        let (x, y) = ((i % 3) as f32 - 1.0, (i / 3) as f32 - 0.5);
        scene.instances.push(Instance {
            mesh: i + 1,
            transform: glam::Mat4::from_translation(glam::Vec3::new(x, y, 0.0)),
            name: "s".into(),
            node: None,
        });
    }
    scene.env = Some(env);
    scene.cameras.push(Camera::look_at(
        glam::Vec3::new(0.0, 0.0, -4.0),
        glam::Vec3::ZERO,
        40.0,
    ));
    scene
}

/// A sky brighter towards +Y, so importance sampling matters.
fn smooth_sky() -> EnvMap {
    let (w, h) = (64u32, 32u32);
    let texels = (0..w * h)
        .map(|i| {
            let v = (i / w) as f32 / h as f32;
            let k = 0.2 + 3.0 * (1.0 - v).powi(3);
            [k, k * 0.9, k * 0.8, 1.0]
        })
        .collect();
    EnvMap {
        width: w,
        height: h,
        texels,
    }
}

fn check(name: &str, env: EnvMap, spp: u32, tolerance: f64) {
    let (_lock, ctx) = common::gpu();
    let scene = sphere_grid(env);
    let mut s = RenderSettings::new(64, 48, spp, scene.camera(None).unwrap());
    let mis = render_reference(&ctx, &scene, &s, None, &mut |_, _| {})
        .unwrap()
        .image();
    s.env_light_sampling = false;
    let same_seed = render_reference(&ctx, &scene, &s, None, &mut |_, _| {})
        .unwrap()
        .image();
    assert!(
        same_seed.pixels != mis.pixels,
        "turning environment light sampling off changed nothing"
    );
    s.seed = 1;
    let bsdf_only = render_reference(&ctx, &scene, &s, None, &mut |_, _| {})
        .unwrap()
        .image();
    let d = mean_rel_diff(&mis, &bsdf_only);
    println!(
        "{name}: NEE+MIS vs BSDF-only: image means differ by {:.3} %",
        d * 100.0
    );
    common::assert_no_validation_errors(&ctx);
    assert!(
        d < tolerance,
        "{name}: MIS changed the mean by {:.3} %",
        d * 100.0
    );
}

#[test]
fn environment_mis_preserves_the_mean() {
    check("smooth sky", smooth_sky(), 512, 0.005);
}

/// The default sky (issue 17), box-filtered to 64×32 (5.6° texels, energy
/// kept), so that BSDF sampling alone finds its sun often enough in 2048
/// samples a pixel for its mean to settle (measured 0.20 %).
#[test]
fn environment_mis_preserves_the_mean_under_the_default_sky() {
    let sky = Sky::default()
        .env_map(Sky::MAP_WIDTH)
        .expect("default sky")
        .downsample(32);
    check("default sky", sky, 2048, 0.005);
}
