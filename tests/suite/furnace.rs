//! White furnace: a Lambert sphere under a uniform environment of radiance 1
//! converges to its albedo everywhere (and the background to exactly 1).
//! The material has no specular layer (KHR_materials_specular factor 0): the
//! glTF BRDF's single-scattering GGX layer is not energy-conserving.
use crate::common;

use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::procedural::furnace;

fn check(albedo: f32, spp: u32) {
    let (_lock, ctx) = common::gpu();
    let scene = furnace(albedo);
    let settings = RenderSettings::new(64, 64, spp, scene.camera(None).unwrap());
    let out = render_reference(&ctx, &scene, &settings, None, &mut |_, _| {}).expect("render");
    assert_eq!(out.dropped_samples, 0);
    let (mut worst_sphere, mut worst_bg, mut sum, mut n) = (0f32, 0f32, 0f64, 0usize);
    for (i, p) in out.pixels.iter().enumerate() {
        let (x, y) = ((i % 64) as f32 + 0.5 - 32.0, (i / 64) as f32 + 0.5 - 32.0);
        let r = (x * x + y * y).sqrt();
        // The sphere (radius 1 at distance 3.2, 45° fov) covers r < ~24.1 px; skip the silhouette.
        if r < 22.0 {
            for c in p {
                worst_sphere = worst_sphere.max((c / albedo - 1.0).abs());
                sum += *c as f64;
                n += 1;
            }
        } else if r > 27.0 {
            for c in p {
                worst_bg = worst_bg.max((c - 1.0).abs());
            }
        }
    }
    let mean = sum / n as f64;
    // Block means (8x8 pixels) fully inside the sphere: "everywhere" at a scale
    // where the Monte Carlo noise is below the tolerance.
    let mut worst_block = 0f64;
    for by in 0..8 {
        for bx in 0..8 {
            let inside = [(0, 0), (7, 0), (0, 7), (7, 7)].iter().all(|(dx, dy)| {
                let (x, y) = (
                    (bx * 8 + dx) as f32 + 0.5 - 32.0,
                    (by * 8 + dy) as f32 + 0.5 - 32.0,
                );
                (x * x + y * y).sqrt() < 22.0
            });
            if !inside {
                continue;
            }
            let mut s = 0f64;
            for y in by * 8..by * 8 + 8 {
                for x in bx * 8..bx * 8 + 8 {
                    s += out.pixels[y * 64 + x]
                        .iter()
                        .map(|c| *c as f64)
                        .sum::<f64>();
                }
            }
            worst_block = worst_block.max((s / (64.0 * 3.0) / albedo as f64 - 1.0).abs());
        }
    }
    println!("worst 8x8 block deviation {:.3} %", worst_block * 100.0);
    println!(
        "furnace albedo {albedo}: sphere mean {mean:.5}, worst pixel deviation {:.3} %, background worst {:.2e}",
        worst_sphere * 100.0,
        worst_bg
    );
    common::assert_no_validation_errors(&ctx);
    // Per-pixel Monte Carlo noise at this sample count is a few percent (reported
    // above); the ±0.5 % requirement is checked where noise is below it: on every
    // 8x8 block inside the sphere, and on the whole sphere's mean (±0.2 %).
    assert!(
        worst_block <= 0.005,
        "an 8x8 block deviates {:.3} % from {albedo}",
        worst_block * 100.0
    );
    assert!(
        (mean / albedo as f64 - 1.0).abs() <= 0.002,
        "sphere mean {mean} is not {albedo} ± 0.2 %"
    );
    assert!(worst_bg <= 1e-5, "background deviates by {worst_bg}");
}

#[test]
fn furnace_albedo_one() {
    check(1.0, 1024);
}

#[test]
fn furnace_albedo_half() {
    check(0.5, 1024);
}

/// Single-scattering albedo E(μ) of a white GGX metal (F = 1) with separable
/// Smith masking, by quadrature on the CPU, from the textbook formulas
/// (Walter et al. 2007), independent of the GLSL.
fn ggx_albedo(mu: f64, alpha: f64) -> f64 {
    let d = |nh: f64| {
        let a2 = alpha * alpha;
        let t = nh * nh * (a2 - 1.0) + 1.0;
        a2 / (std::f64::consts::PI * t * t)
    };
    let g1 = |nx: f64| {
        let a2 = alpha * alpha;
        2.0 * nx / (nx + (a2 + (1.0 - a2) * nx * nx).sqrt())
    };
    let v = [(1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu];
    let (nc, np) = (160usize, 320usize);
    let mut sum = 0.0;
    for i in 0..nc {
        let c = (i as f64 + 0.5) / nc as f64;
        let s = (1.0 - c * c).sqrt();
        for j in 0..np {
            let phi = std::f64::consts::TAU * (j as f64 + 0.5) / np as f64;
            let l = [s * phi.cos(), s * phi.sin(), c];
            let h = [v[0] + l[0], v[1] + l[1], v[2] + l[2]];
            let hn = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
            let f = d(h[2] / hn) * g1(mu) * g1(c) / (4.0 * mu * c);
            sum += f * c;
        }
    }
    sum / nc as f64 * std::f64::consts::TAU / np as f64
}

/// A sphere of `material` under the uniform white sky: each pixel sees the
/// sky through one scattering event (a convex sphere has no
/// interreflection), so it converges to the BSDF's directional albedo at its
/// view angle μ, computed on the CPU by `albedo(μ)`. 8×8 block means are
/// checked against it within 1 %.
fn check_sphere_albedo(
    label: &str,
    material: vk_denoise::scene::Material,
    albedo: impl Fn(f64) -> f64,
) {
    use glam::Vec3;
    let (_lock, ctx) = common::gpu();
    let mut scene = furnace(1.0);
    scene.materials[0] = material;
    let camera = scene.camera(None).unwrap();
    let size = 64u32;
    let mut settings = RenderSettings::new(size, size, 512, camera.clone());
    settings.pixel_centre = true;
    let out = render_reference(&ctx, &scene, &settings, None, &mut |_, _| {}).expect("render");
    assert_eq!(out.dropped_samples, 0);
    let b = vk_denoise::scene::CameraBasis::new(&camera, size, size);
    // μ of the pixel centre's ray on the unit sphere at the origin (None: miss).
    let mu_at = |x: u32, y: u32| -> Option<f64> {
        let ndc = [
            (x as f32 + 0.5) / size as f32 * 2.0 - 1.0,
            (y as f32 + 0.5) / size as f32 * 2.0 - 1.0,
        ];
        let d = (b.forward + ndc[0] * b.tan_half_fov_y * b.aspect * b.right
            - ndc[1] * b.tan_half_fov_y * b.up)
            .normalize();
        let o = b.position;
        let (bq, cq) = (o.dot(d), o.dot(o) - 1.0);
        let disc = bq * bq - cq;
        if disc <= 0.0 {
            return None;
        }
        let t = -bq - disc.sqrt();
        let n: Vec3 = (o + d * t).normalize();
        Some(n.dot(-d) as f64)
    };
    let mut worst = 0f64;
    let mut blocks = 0;
    for by in 0..8 {
        for bx in 0..8 {
            let (mut got, mut want, mut all_inside) = (0f64, 0f64, true);
            for y in by * 8..by * 8 + 8 {
                for x in bx * 8..bx * 8 + 8 {
                    match mu_at(x, y) {
                        Some(mu) if mu > 0.25 => {
                            want += albedo(mu);
                            let p = out.pixels[(y * size + x) as usize];
                            got += (p[0] + p[1] + p[2]) as f64 / 3.0;
                        }
                        _ => all_inside = false,
                    }
                }
            }
            if all_inside {
                blocks += 1;
                worst = worst.max((got / want - 1.0).abs());
            }
        }
    }
    println!(
        "furnace, {label}: {blocks} blocks, worst block {:.3} % off the CPU albedo (at μ = 1: {:.4}, μ = 0.3: {:.4})",
        worst * 100.0,
        albedo(0.999),
        albedo(0.3)
    );
    common::assert_no_validation_errors(&ctx);
    assert!(blocks >= 8, "only {blocks} blocks inside the sphere");
    assert!(
        worst <= 0.01,
        "{label}: a block is {:.2} % off the albedo",
        worst * 100.0
    );
}

/// A white GGX metal: E(μ), which the GGX layer keeps below 1 (single
/// scattering loses energy).
fn check_ggx(roughness: f32) {
    let alpha = (roughness * roughness).max(1e-3) as f64;
    let material = vk_denoise::scene::Material {
        name: "white metal".into(),
        base_color: glam::Vec4::ONE,
        metallic: 1.0,
        roughness,
        ..Default::default()
    };
    check_sphere_albedo(
        &format!("white metal, roughness {roughness}"),
        material,
        |mu| ggx_albedo(mu, alpha),
    );
}

/// KHR_materials_clearcoat over a white Lambert base (albedo 1): the coat
/// takes c·F(μ) of the light, with F Schlick's Fresnel of IOR 1.5 at the view
/// angle, and reflects it through its GGX lobe, so the albedo is
/// (1 − c F(μ)) + c F(μ) E(μ, α_coat), at most 1 (the layer conserves
/// energy; the GGX lobe's single-scattering loss makes it less).
fn check_clearcoat(factor: f32, roughness: f32) {
    let alpha = (roughness * roughness).max(1e-3) as f64;
    let material = vk_denoise::scene::Material {
        clearcoat: vk_denoise::scene::Clearcoat {
            factor,
            roughness,
            ..Default::default()
        },
        ..vk_denoise::scene::Material::lambert("coated white", glam::Vec3::ONE)
    };
    let albedo = |mu: f64| {
        let f = 0.04 + 0.96 * (1.0 - mu).powi(5);
        let c = factor as f64;
        (1.0 - c * f) + c * f * ggx_albedo(mu, alpha)
    };
    for mu in [0.05, 0.3, 0.7, 1.0] {
        assert!(
            albedo(mu) <= 1.0,
            "the coated albedo {} exceeds 1",
            albedo(mu)
        );
    }
    check_sphere_albedo(
        &format!("clearcoat {factor} (roughness {roughness}) over white Lambert"),
        material,
        albedo,
    );
}

/// Without the coat's lobe the albedo would be 3-15 % lower over the
/// sphere, without the base's attenuation as much higher: both are caught.
#[test]
fn clearcoat_furnace() {
    check_clearcoat(0.75, 0.3);
}

#[test]
fn ggx_furnace_roughness_0_3() {
    check_ggx(0.3);
}

#[test]
fn ggx_furnace_roughness_1() {
    check_ggx(1.0);
}

/// KHR_materials_sheen's directional albedo by quadrature (Charlie
/// distribution with α = r², Ashikhmin's visibility, colour 1), from the
/// formulas, independent of the GLSL and of build.rs's table.
fn charlie_albedo(mu: f64, r: f64) -> f64 {
    use std::f64::consts::PI;
    let alpha = r * r;
    let v = [(1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu];
    let (nt, np) = (192usize, 96usize);
    let (dt, dp) = (0.5 * PI / nt as f64, 2.0 * PI / np as f64);
    let mut sum = 0.0;
    for i in 0..nt {
        let theta = (i as f64 + 0.5) * dt;
        for j in 0..np {
            let phi = (j as f64 + 0.5) * dp;
            let l = [
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            ];
            let h = [v[0] + l[0], v[1] + l[1], v[2] + l[2]];
            let len = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
            let sin2h = 1.0 - (h[2] / len).powi(2);
            let d = (2.0 + 1.0 / alpha) * sin2h.max(0.0).powf(0.5 / alpha) / (2.0 * PI);
            let vis = 1.0 / (4.0 * (l[2] + mu - l[2] * mu));
            sum += d * vis * l[2] * theta.sin() * dt * dp;
        }
    }
    sum
}

/// KHR_materials_sheen (grey colour c, roughness 0.5) over a white Lambert
/// base: the albedo is c E(μ) + ∫ (1/π) (1 − c max(E(μ), E(n·l))) cos dω,
/// computed on the CPU from `charlie_albedo` (the extension's albedo
/// scaling), at most 1. Without the sheen lobe it would be c E(μ) lower
/// (6-20 % here), without the scaling as much higher.
#[test]
fn sheen_furnace() {
    let (c, r) = (0.8f64, 0.5f64);
    let n = 129usize;
    let table: Vec<f64> = (0..n)
        .map(|i| charlie_albedo(i as f64 / (n - 1) as f64, r))
        .collect();
    let e = |mu: f64| {
        let x = mu.clamp(0.0, 1.0) * (n - 1) as f64;
        let i = (x as usize).min(n - 2);
        table[i] + (table[i + 1] - table[i]) * (x - i as f64)
    };
    let albedo_table: Vec<f64> = (0..n)
        .map(|i| {
            let mu = i as f64 / (n - 1) as f64;
            let ev = e(mu);
            // ∫ cos/π (1 − c max(E(μ), E(cos))) dω over the hemisphere, in cos θ.
            let steps = 2000;
            let base: f64 = (0..steps)
                .map(|k| {
                    let cl = (k as f64 + 0.5) / steps as f64;
                    2.0 * cl * (1.0 - c * ev.max(e(cl))) / steps as f64
                })
                .sum();
            c * ev + base
        })
        .collect();
    let albedo = |mu: f64| {
        let x = mu.clamp(0.0, 1.0) * (n - 1) as f64;
        let i = (x as usize).min(n - 2);
        albedo_table[i] + (albedo_table[i + 1] - albedo_table[i]) * (x - i as f64)
    };
    for mu in [0.05, 0.3, 0.7, 1.0] {
        assert!(
            albedo(mu) <= 1.0 + 1e-9,
            "sheen albedo {} at μ {mu} exceeds 1",
            albedo(mu)
        );
    }
    let material = vk_denoise::scene::Material {
        sheen: vk_denoise::scene::Sheen {
            color: glam::Vec3::splat(c as f32),
            roughness: r as f32,
            ..Default::default()
        },
        ..vk_denoise::scene::Material::lambert("sheen over white", glam::Vec3::ONE)
    };
    check_sphere_albedo(
        &format!("sheen {c} (roughness {r}) over white Lambert"),
        material,
        albedo,
    );
}
