//! The default sky (issue 17) is lit and sampled like any environment map:
//! a white Lambertian floor under it reflects the sky's horizontal
//! irradiance over π, the irradiance integrated on the CPU from the analytic
//! model (Preetham's sky and the attenuated sun's disc), independently of
//! the map and of the renderer's importance sampling (`tests/suite/mis.rs` checks
//! that MIS leaves the mean of a sphere grid under it unchanged).
//!
//! This test found the alias tables' keep-or-alias choice quantized to
//! eighths on a 2048×1024 map (a float's 24 bits, 21 of them spent on the
//! bin): the sun came out 7 % dark (shaders/include/lights.glsl).
use crate::common;

use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::procedural::plane;
use vk_denoise::scene::{Camera, Instance, Material, Scene, Sky};

fn under_sky(sky: &Sky, mut scene: Scene, map_width: u32) -> Scene {
    scene.env = Some(sky.env_map(map_width).expect("a valid sky"));
    scene
}

/// A white floor, seen from straight above: every pixel sees only the floor.
fn white_floor() -> Scene {
    let mut scene = Scene {
        name: "white floor".into(),
        ..Default::default()
    };
    scene.materials.push(Material {
        specular: 0.0,
        ..Material::diffuse("white", glam::Vec3::ONE)
    });
    scene.meshes.push(plane("floor", 50.0, 0));
    scene.instances.push(Instance {
        mesh: 0,
        transform: glam::Mat4::IDENTITY,
        name: "floor".into(),
        node: None,
    });
    scene.cameras.push(Camera::look_at(
        glam::Vec3::new(0.0, 1.0, 0.01),
        glam::Vec3::ZERO,
        20.0,
    ));
    scene
}

#[test]
fn a_white_floor_reflects_the_skys_irradiance_over_pi() {
    let (_lock, ctx) = common::gpu();
    let mut failures = Vec::new();
    for sky in [
        Sky::default(),
        Sky {
            sun_elevation: 10.0,
            sun_azimuth: 200.0,
            turbidity: 6.0,
            ground_albedo: 0.1,
        },
    ] {
        let scene = under_sky(&sky, white_floor(), 2048);
        let s = RenderSettings::new(32, 32, 256, scene.camera(None).unwrap());
        let out = render_reference(&ctx, &scene, &s, None, &mut |_, _| {}).expect("render");
        assert_eq!(out.dropped_samples, 0);
        let mean = out.image().mean();
        let e = sky.horizontal_irradiance();
        for c in 0..3 {
            let expected = e[c] / std::f64::consts::PI;
            let off = mean[c] / expected - 1.0;
            println!(
                "{}: channel {c}: floor {:.5}, E/π {expected:.5} ({:+.3} %)",
                sky.describe(),
                mean[c],
                off * 100.0
            );
            if off.abs() >= 0.01 {
                failures.push(format!(
                    "{}: channel {c} {:+.3} %",
                    sky.describe(),
                    off * 100.0
                ));
            }
        }
    }
    common::assert_no_validation_errors(&ctx);
    assert!(failures.is_empty(), "{failures:?}");
}
