//! KHR_lights_punctual against the closed form. A floor lit by one punctual
//! light at a time, no environment and nothing else to bounce off: through a
//! pixel centre the image is exactly f(v, l) cos(theta_l) E, with E the light's
//! intensity over d² (point, spot: times the spec's cone falloff and range
//! window) or its illuminance (directional). The test traces each pixel-centre
//! ray on the CPU (in f64, with the glTF BRDF written again here from the
//! spec's appendix B), and the reference renderer and the real-time
//! composition (no denoiser, no TAA, no jitter) must agree with it per pixel.
//! It checks the light units, inverse-square falloff, the spot cone and range
//! window, shadow-ray visibility, and that both BRDF lobes reach the image
//! (the path tracer once dropped punctual lights' specular lobe), and the
//! dielectric F0 from KHR_materials_ior and KHR_materials_specular's colour.
use crate::common;

use glam::{DVec3, Mat4, Vec3};
use std::sync::Arc;
use vk_denoise::gpu::{Backend, GpuContext};
use vk_denoise::render::{
    render_reference, GpuScene, RealtimeRenderer, RealtimeSettings, RenderSettings, Signal,
};
use vk_denoise::scene::procedural::plane;
use vk_denoise::scene::{Camera, CameraBasis, Instance, LightKind, Material, PunctualLight, Scene};

const WIDTH: u32 = 64;
const HEIGHT: u32 = 48;

fn floor_scene(material: Material, light: PunctualLight) -> Scene {
    Scene {
        name: "floor under a punctual light".into(),
        meshes: vec![plane("floor", 3.0, 0)],
        instances: vec![Instance {
            mesh: 0,
            transform: Mat4::IDENTITY,
            name: "floor".into(),
            node: None,
        }],
        materials: vec![material],
        lights: vec![light],
        cameras: vec![Camera::look_at(
            Vec3::new(0.0, 1.2, 1.6),
            Vec3::new(0.0, 0.0, -0.2),
            50.0,
        )],
        env: None,
        ..Default::default()
    }
}

fn glossy_dielectric() -> Material {
    Material {
        roughness: 0.35,
        ..Material::diffuse("glossy", Vec3::new(0.7, 0.5, 0.3))
    }
}

/// KHR_materials_ior and KHR_materials_specular's colour: a dense, tinted
/// dielectric (F0 = ((2.4 - 1)/(2.4 + 1))² = 0.170 times the tint).
fn tinted_high_ior_dielectric() -> Material {
    Material {
        ior: 2.4,
        specular_color: Vec3::new(1.0, 0.6, 0.3),
        roughness: 0.3,
        ..Material::diffuse("tinted, ior 2.4", Vec3::new(0.2, 0.4, 0.6))
    }
}

fn rough_metal() -> Material {
    Material {
        metallic: 1.0,
        roughness: 0.3,
        ..Material::diffuse("metal", Vec3::new(0.9, 0.6, 0.3))
    }
}

// --- the closed form, in f64 -------------------------------------------------

fn d3(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

/// Which lobes of the BRDF the closed form includes (both, but for the
/// negative check).
#[derive(Clone, Copy)]
struct Lobes {
    diffuse: bool,
    specular: bool,
}

const BOTH: Lobes = Lobes {
    diffuse: true,
    specular: true,
};

/// The glTF metallic-roughness BRDF (spec appendix B).
fn gltf_brdf(m: &Material, lobes: Lobes, n: DVec3, v: DVec3, l: DVec3) -> DVec3 {
    let (nl, nv) = (n.dot(l), n.dot(v));
    if nl <= 0.0 || nv <= 0.0 {
        return DVec3::ZERO;
    }
    let h = (v + l).normalize();
    let (vh, nh) = (v.dot(h).max(0.0), n.dot(h).max(0.0));
    let base = d3(m.base_color.truncate());
    let (metal, alpha) = (m.metallic as f64, (m.roughness as f64).powi(2));
    let a2 = alpha * alpha;
    let d = a2 / (std::f64::consts::PI * (nh * nh * (a2 - 1.0) + 1.0).powi(2));
    let g1 = |c: f64| 2.0 * c / (c + (a2 + (1.0 - a2) * c * c).sqrt());
    let specular = d * g1(nv) * g1(nl) / (4.0 * nl * nv);
    let w = (1.0 - vh).powi(5);
    // KHR_materials_ior and KHR_materials_specular: F0 from the IOR, tinted,
    // at most 1; the diffuse keeps 1 - max(F) (the extension's albedo scaling).
    let r = (m.ior as f64 - 1.0) / (m.ior as f64 + 1.0);
    let f0 = (r * r * d3(m.specular_color)).min(DVec3::ONE);
    let f_dielectric = m.specular as f64 * (f0 + (DVec3::ONE - f0) * w);
    let f_metal = base + (DVec3::ONE - base) * w;
    let diffuse = (1.0 - metal) * (1.0 - f_dielectric.max_element()) * base / std::f64::consts::PI;
    let specular = ((1.0 - metal) * f_dielectric + metal * f_metal) * specular;
    let on = |b: bool| if b { 1.0 } else { 0.0 };
    diffuse * on(lobes.diffuse) + specular * on(lobes.specular)
}

/// Direction to the light, distance and the irradiance-like factor E (before
/// the cosine), as KHR_lights_punctual defines them.
fn light_at(light: &PunctualLight, p: DVec3) -> (DVec3, f64, DVec3) {
    let e = d3(light.radiance);
    match light.kind {
        LightKind::Directional => (-d3(light.direction).normalize(), f64::INFINITY, e),
        LightKind::Point | LightKind::Spot { .. } => {
            let to = d3(light.position) - p;
            let dist = to.length();
            let wi = to / dist;
            let mut e = e / (dist * dist);
            if let Some(range) = light.range {
                let r = dist / range as f64;
                e *= (1.0 - r.powi(4)).clamp(0.0, 1.0).powi(2);
            }
            if let LightKind::Spot {
                inner_cone,
                outer_cone,
            } = light.kind
            {
                let (ci, co) = ((inner_cone as f64).cos(), (outer_cone as f64).cos());
                let cd = d3(light.direction).normalize().dot(-wi);
                let scale = 1.0 / (ci - co).max(1e-3);
                e *= (cd * scale - co * scale).clamp(0.0, 1.0).powi(2);
            }
            (wi, dist, e)
        }
    }
}

/// The image through pixel centres: the floor (y = 0, |x|, |z| ≤ 3) shaded by
/// the one light, black where the ray misses.
fn closed_form(scene: &Scene, lobes: Lobes) -> Vec<DVec3> {
    let camera = &scene.cameras[0];
    let b = CameraBasis::new(camera, WIDTH, HEIGHT);
    let (m, light) = (&scene.materials[0], &scene.lights[0]);
    let mut out = Vec::new();
    for y in 0..HEIGHT {
        for x in 0..WIDTH {
            let ndc_x = (x as f64 + 0.5) / WIDTH as f64 * 2.0 - 1.0;
            let ndc_y = (y as f64 + 0.5) / HEIGHT as f64 * 2.0 - 1.0;
            let t = b.tan_half_fov_y as f64;
            let dir = (d3(b.forward) + ndc_x * t * b.aspect as f64 * d3(b.right)
                - ndc_y * t * d3(b.up))
            .normalize();
            let o = d3(b.position);
            let hit = -o.y / dir.y;
            let p = o + dir * hit;
            if hit.is_nan() || hit <= 0.0 || p.x.abs() > 3.0 || p.z.abs() > 3.0 {
                out.push(DVec3::ZERO);
                continue;
            }
            let (wi, _, e) = light_at(light, p);
            let n = DVec3::Y;
            out.push(gltf_brdf(m, lobes, n, -dir, wi) * n.dot(wi).max(0.0) * e);
        }
    }
    out
}

/// The largest per-pixel difference relative to the image's brightest value
/// (and where it is), and the ratio of the two images' sums.
fn compare(name: &str, rendered: &[[f32; 3]], expected: &[DVec3]) -> (f64, f64) {
    let peak = expected.iter().map(|e| e.max_element()).fold(0.0, f64::max);
    assert!(peak > 0.0, "{name}: the light reaches nothing in view");
    let (mut worst, mut at) = (0f64, 0usize);
    let (mut sum_r, mut sum_e) = (0f64, 0f64);
    for (i, (r, e)) in rendered.iter().zip(expected).enumerate() {
        for c in 0..3 {
            // Relative to the pixel, with a floor at 1 % of the peak so that
            // the dim far floor does not dominate through fp16 rounding.
            let d = (r[c] as f64 - e[c]).abs() / e[c].max(0.01 * peak);
            if d > worst {
                (worst, at) = (d, i);
            }
            sum_r += r[c] as f64;
            sum_e += e[c];
        }
    }
    println!(
        "{name}: worst pixel ({}, {}) off by {:.3} %, sum ratio {:.5}",
        at as u32 % WIDTH,
        at as u32 / WIDTH,
        worst * 100.0,
        sum_r / sum_e
    );
    (worst, sum_r / sum_e)
}

fn cases() -> Vec<(&'static str, Scene)> {
    let point = PunctualLight {
        kind: LightKind::Point,
        radiance: Vec3::new(3.0, 2.4, 1.8),
        position: Vec3::new(0.3, 0.7, -0.4),
        direction: Vec3::NEG_Y,
        range: None,
    };
    // A spot aimed across the view, its cone edge and its range window both
    // inside the image.
    let spot = PunctualLight {
        kind: LightKind::Spot {
            inner_cone: 0.25,
            outer_cone: 0.55,
        },
        radiance: Vec3::new(4.0, 4.0, 5.0),
        position: Vec3::new(-0.6, 0.9, -0.3),
        direction: Vec3::new(0.5, -1.0, -0.2).normalize(),
        range: Some(1.8),
    };
    let sun = PunctualLight {
        kind: LightKind::Directional,
        radiance: Vec3::new(2.0, 1.9, 1.7),
        position: Vec3::ZERO,
        direction: Vec3::new(-0.2, -1.0, 0.9).normalize(),
        range: None,
    };
    vec![
        (
            "point, glossy dielectric",
            floor_scene(glossy_dielectric(), point.clone()),
        ),
        (
            "spot with range, glossy dielectric",
            floor_scene(glossy_dielectric(), spot.clone()),
        ),
        (
            "directional, glossy dielectric",
            floor_scene(glossy_dielectric(), sun.clone()),
        ),
        (
            "point, tinted dielectric of IOR 2.4",
            floor_scene(tinted_high_ior_dielectric(), point.clone()),
        ),
        (
            "directional, tinted dielectric of IOR 2.4",
            floor_scene(tinted_high_ior_dielectric(), sun.clone()),
        ),
        ("point, rough metal", floor_scene(rough_metal(), point)),
        (
            "spot with range, rough metal",
            floor_scene(rough_metal(), spot),
        ),
        ("directional, rough metal", floor_scene(rough_metal(), sun)),
    ]
}

/// Every case on one tracing backend, in reference and real-time mode: the
/// failures.
fn check_backend(ctx: &Arc<GpuContext>, backend: Backend) -> Vec<String> {
    let mut failures = Vec::new();
    for (name, scene) in cases() {
        let expected = closed_form(&scene, BOTH);
        let camera = scene.camera(None).unwrap();
        let mut settings = RenderSettings::new(WIDTH, HEIGHT, 1, camera.clone());
        settings.pixel_centre = true;
        let out = render_reference(ctx, &scene, &settings, Some(backend), &mut |_, _| {}).unwrap();
        assert_eq!(out.dropped_samples, 0);
        // f32 on the GPU against f64 here.
        let label = format!("reference ({backend:?}), {name}");
        let (worst, _) = compare(&label, &out.pixels, &expected);
        if worst > 2e-3 {
            failures.push(format!("{label}: {:.2} %", worst * 100.0));
        }

        let mut s = RealtimeSettings::new(WIDTH, HEIGHT).with_denoiser(None);
        s.jitter = false;
        s.post.taa = false;
        let gpu_scene = GpuScene::new(ctx.clone(), &scene).unwrap();
        let mut r = RealtimeRenderer::new(ctx.clone(), gpu_scene, Some(backend), s).unwrap();
        r.render_frame(&camera).unwrap();
        let composed = r.read(Signal::Composed).unwrap();
        let composed: Vec<[f32; 3]> = composed.iter().map(|p| [p[0], p[1], p[2]]).collect();
        // The direct image is fp16 (11-bit mantissa: 0.05 % rounding).
        let label = format!("real-time ({backend:?}), {name}");
        let (worst, _) = compare(&label, &composed, &expected);
        if worst > 3e-3 {
            failures.push(format!("{label}: {:.2} %", worst * 100.0));
        }
    }
    common::assert_no_validation_errors(ctx);
    failures
}

#[test]
fn punctual_lights_match_the_closed_form_in_both_modes() {
    let (_lock, ctx) = common::gpu();
    // Both tracing backends where the device has them (lavapipe: both), each
    // on a thread with a context of its own (lavapipe compiles each
    // context's pipelines on its own queue thread: two cores instead of one).
    let backends: Vec<Backend> = [
        (ctx.caps.ray_query, Backend::Query),
        (ctx.caps.ray_tracing_pipeline, Backend::Pipeline),
    ]
    .into_iter()
    .filter_map(|(has, b)| has.then_some(b))
    .collect();
    let failures: Vec<String> = std::thread::scope(|s| {
        let handles: Vec<_> = backends
            .iter()
            .enumerate()
            .map(|(i, &backend)| {
                let ctx = &ctx;
                s.spawn(move || {
                    if i == 0 {
                        check_backend(ctx, backend)
                    } else {
                        let (_lease, own) = common::gpu();
                        check_backend(&own, backend)
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    assert!(failures.is_empty(), "{failures:?}");
}

/// The comparison has teeth: the closed form without its specular lobe (the
/// old bug), or with the light 5 % weaker, is far outside the tolerance.
#[test]
fn the_closed_form_check_catches_a_missing_lobe_or_a_wrong_intensity() {
    let as_f32 = |v: Vec<DVec3>| -> Vec<[f32; 3]> {
        v.iter()
            .map(|e| [e.x as f32, e.y as f32, e.z as f32])
            .collect()
    };
    for (name, scene) in cases() {
        let expected = closed_form(&scene, BOTH);
        let diffuse_only = closed_form(
            &scene,
            Lobes {
                diffuse: true,
                specular: false,
            },
        );
        let (worst, _) = compare(
            &format!("{name} without specular"),
            &as_f32(diffuse_only),
            &expected,
        );
        assert!(
            worst > 0.02,
            "{name}: dropping the specular lobe goes unseen"
        );
        let weaker = as_f32(expected.iter().map(|e| 0.95 * *e).collect());
        let (worst, _) = compare(&format!("{name} 5 % weaker"), &weaker, &expected);
        assert!(worst > 0.04, "{name}: a 5 % weaker light goes unseen");
    }
}
