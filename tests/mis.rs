//! MIS must not change the mean: environment light sampling + BSDF sampling
//! (power heuristic) equals BSDF sampling alone, on glossy and rough spheres
//! of every metal/roughness under a smooth sky.
mod common;

use vk_denoise::metrics::mean_rel_diff;
use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::procedural::uv_sphere;
use vk_denoise::scene::{Camera, EnvMap, Instance, Material, Scene};

fn sphere_grid() -> Scene {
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
    // A sky brighter towards +Y, so importance sampling matters.
    let (w, h) = (64u32, 32u32);
    let texels = (0..w * h)
        .map(|i| {
            let v = (i / w) as f32 / h as f32;
            let k = 0.2 + 3.0 * (1.0 - v).powi(3);
            [k, k * 0.9, k * 0.8, 1.0]
        })
        .collect();
    scene.env = Some(EnvMap {
        width: w,
        height: h,
        texels,
    });
    scene.cameras.push(Camera::look_at(
        glam::Vec3::new(0.0, 0.0, -4.0),
        glam::Vec3::ZERO,
        40.0,
    ));
    scene
}

#[test]
fn environment_mis_preserves_the_mean() {
    let (_lock, ctx) = common::gpu();
    let scene = sphere_grid();
    let mut s = RenderSettings::new(64, 48, 512, scene.camera(None).unwrap());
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
        "NEE+MIS vs BSDF-only: image means differ by {:.3} %",
        d * 100.0
    );
    common::assert_no_validation_errors(&ctx);
    assert!(d < 0.005, "MIS changed the mean by {:.3} %", d * 100.0);
}
