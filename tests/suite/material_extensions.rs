//! Khronos' material-extension test assets (from ../shared/scenes), checked
//! for what their READMEs say they should show, measured on the reference
//! renderer's output.
use crate::common;

use glam::Vec3;
use vk_denoise::render::RenderSettings;
use vk_denoise::scene::{Camera, EnvMap, Scene};

const SIZE: u32 = 48;

/// Mean linear RGB over the disk of `frac` × the image's half-width around
/// the image centre, seen by `camera`.
fn disk_mean(
    ctx: &std::sync::Arc<vk_denoise::gpu::GpuContext>,
    scene: &Scene,
    camera: Camera,
    spp: u32,
    frac: f32,
) -> Vec3 {
    let settings = RenderSettings::new(SIZE, SIZE, spp, camera);
    let out = common::render_unspecialised(ctx, scene, &settings);
    assert_eq!(out.dropped_samples, 0);
    let (mut sum, mut n) = (Vec3::ZERO, 0);
    let half = SIZE as f32 / 2.0;
    for (i, p) in out.pixels.iter().enumerate() {
        let (x, y) = (
            (i as u32 % SIZE) as f32 + 0.5,
            (i as u32 / SIZE) as f32 + 0.5,
        );
        assert!(p.iter().all(|c| c.is_finite()), "non-finite pixel");
        if ((x - half).powi(2) + (y - half).powi(2)).sqrt() < frac * half {
            sum += Vec3::from(*p);
            n += 1;
        }
    }
    sum / n as f32
}

/// The scene with only the instance named `name` (no neighbour to reflect or
/// occlude).
fn isolated(scene: &Scene, name: &str) -> Scene {
    let mut scene = scene.clone();
    scene.instances.retain(|i| i.name == name);
    assert_eq!(scene.instances.len(), 1, "no instance '{name}'");
    scene
}

/// A camera on +Z in front of the scene's (one) object, framing its bounding
/// box's width.
fn sphere_camera(scene: &Scene) -> Camera {
    let (min, max) = scene.bounds().expect("bounds");
    let centre = (min + max) / 2.0;
    let radius = (max.x - min.x) / 2.0;
    Camera::look_at(centre + Vec3::new(0.0, 0.0, 6.0 * radius), centre, 19.0)
}

/// ClearCoatTest: "the center column ... shows evidence of reflected
/// highlights from both of the other columns". Row 0 ("simple coating": a
/// smooth coat over red plastic, and the same coat alone over black) is
/// measured, each sphere alone: seen head-on, the coated sphere is the base
/// sphere, attenuated by the coat's Fresnel term (4 % in the disk measured),
/// plus the coating-only sphere, whose material is the same smooth
/// dielectric lobe.
/// Without the coat the middle sphere would equal the left one, which is
/// off by the coating-only sphere's share (asserted to be at least 20 %;
/// the bound is 4 %, the disks' Monte Carlo noise is about 2 %). The
/// base's attenuation alone (4 %) is the furnace test's to check.
#[test]
fn clearcoat_test_coated_column_combines_base_and_coating() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let mut scene =
        vk_denoise::scene::load_gltf(&shared.join("scenes/ClearCoatTest/ClearCoatTest.glb"))
            .expect("ClearCoatTest");
    assert!(
        !scene
            .report
            .warnings
            .iter()
            .any(|w| w.contains("clearcoat")),
        "{:?}",
        scene.report.warnings
    );
    assert!(scene.features().clearcoat);
    scene.env = Some(
        EnvMap::load(&shared.join("envmaps/royal_esplanade_1k.hdr"))
            .expect("env")
            .downsample(32),
    );
    let (_lock, ctx) = common::gpu();
    let [base, coated, coating] =
        ["BaseLayerSample", "ClearCoatSample", "CoatOnlySample"].map(|name| {
            let sphere = isolated(&scene, name);
            disk_mean(&ctx, &sphere, sphere_camera(&sphere), 256, 0.6)
        });
    // The coat's Fresnel weight is 0.04 to 0.0403 over the disk (n.v >= 0.8).
    let sum = base * 0.96 + coating;
    let lum = |c: Vec3| c.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    let rel = (lum(coated) - lum(sum)).abs() / lum(coated);
    println!(
        "ClearCoatTest row 0, central disk: base {base:.4}, coated {coated:.4}, coating only {coating:.4}; coated vs 0.96 base + coating: {:.2} % (coating's share {:.1} %)",
        rel * 100.0,
        lum(coating) / lum(coated) * 100.0
    );
    common::assert_no_validation_errors(&ctx);
    assert!(
        lum(coating) >= 0.2 * lum(coated),
        "the coating-only sphere is too dim for the test to see a missing coat"
    );
    assert!(
        rel <= 0.04,
        "coated sphere {coated} is not 0.96 base {base} + coating {coating} (off by {:.1} %)",
        rel * 100.0
    );
}

/// A slab scene for the transmission checks: glass quads facing the camera
/// (at z = 0 and, with `thickness`, at z = thickness facing away), a uniform
/// sky of radiance 1 beyond them, and a large black Lambert wall behind the
/// camera that takes the glass's reflections, so a pixel through the glass
/// shows only transmitted light.
fn slab_scene(material: vk_denoise::scene::Material, thickness: Option<f32>) -> Scene {
    use glam::Mat4;
    use std::f32::consts::FRAC_PI_2;
    use vk_denoise::scene::procedural::plane;
    use vk_denoise::scene::{Instance, Material};
    let mut instances = vec![
        Instance {
            mesh: 0,
            transform: Mat4::from_rotation_x(-FRAC_PI_2),
            name: "glass front".into(),
            node: None,
        },
        Instance {
            mesh: 1,
            transform: Mat4::from_translation(Vec3::new(0.0, 0.0, -4.0))
                * Mat4::from_rotation_x(FRAC_PI_2),
            name: "black wall".into(),
            node: None,
        },
    ];
    if let Some(d) = thickness {
        instances.push(Instance {
            mesh: 0,
            transform: Mat4::from_translation(Vec3::new(0.0, 0.0, d))
                * Mat4::from_rotation_x(FRAC_PI_2),
            name: "glass back".into(),
            node: None,
        });
    }
    Scene {
        name: "transmission slab".into(),
        meshes: vec![plane("glass", 1.0, 0), plane("wall", 60.0, 1)],
        instances,
        materials: vec![material, Material::lambert("black", Vec3::ZERO)],
        cameras: vec![Camera::look_at(Vec3::new(0.0, 0.0, -3.0), Vec3::ZERO, 30.0)],
        env: Some(EnvMap::constant([1.0, 1.0, 1.0])),
        ..Default::default()
    }
}

/// Renders `scene` through pixel centres and compares 8×8 block means with
/// `expected(cos θ)` of each pixel's ray against the slab's normal (+Z),
/// over blocks whose rays all pass through the glass (and their mean over all
/// of them, within 0.3 %); the worst block's relative error per channel.
fn slab_check(scene: &Scene, expected: impl Fn(f64) -> [f64; 3]) -> f64 {
    let (_lock, ctx) = common::gpu();
    let camera = scene.camera(None).unwrap();
    let size = 64u32;
    let mut settings = RenderSettings::new(size, size, 1024, camera.clone());
    settings.pixel_centre = true;
    let out = common::render_unspecialised(&ctx, scene, &settings);
    assert_eq!(out.dropped_samples, 0);
    let b = vk_denoise::scene::CameraBasis::new(&camera, size, size);
    let dir = |x: u32, y: u32| {
        let ndc = [
            (x as f32 + 0.5) / size as f32 * 2.0 - 1.0,
            (y as f32 + 0.5) / size as f32 * 2.0 - 1.0,
        ];
        (b.forward + ndc[0] * b.tan_half_fov_y * b.aspect * b.right
            - ndc[1] * b.tan_half_fov_y * b.up)
            .normalize()
    };
    let mut worst = 0f64;
    let mut blocks = 0;
    let (mut all_got, mut all_want) = ([0f64; 3], [0f64; 3]);
    for by in 0..size / 8 {
        for bx in 0..size / 8 {
            let (mut got, mut want, mut inside) = ([0f64; 3], [0f64; 3], true);
            for y in by * 8..by * 8 + 8 {
                for x in bx * 8..bx * 8 + 8 {
                    let d = dir(x, y);
                    // Where the ray meets z = 0 (the camera is at z = -3).
                    let hit = b.position + d * (3.0 / d.z);
                    inside &= hit.x.abs() < 0.8 && hit.y.abs() < 0.8;
                    let e = expected(d.z as f64);
                    let p = out.pixels[(y * size + x) as usize];
                    for c in 0..3 {
                        got[c] += p[c] as f64;
                        want[c] += e[c];
                    }
                }
            }
            if inside {
                blocks += 1;
                for c in 0..3 {
                    worst = worst.max((got[c] / want[c] - 1.0).abs());
                    all_got[c] += got[c];
                    all_want[c] += want[c];
                }
            }
        }
    }
    let mean = [0, 1, 2].map(|c| all_got[c] / all_want[c]);
    println!("{blocks} blocks through the glass; all of them: {mean:.4?} of the expected mean");
    common::assert_no_validation_errors(&ctx);
    assert!(blocks >= 16, "only {blocks} blocks through the glass");
    // Over all blocks the Monte Carlo noise is far below 0.3 %.
    assert!(
        mean.iter().all(|m| (m - 1.0).abs() <= 0.003),
        "the glass's mean is {mean:?} of the expected"
    );
    worst
}

/// Schlick's Fresnel reflectance of a dielectric of IOR `ior` at cos θ = mu.
fn schlick(ior: f64, mu: f64) -> f64 {
    let f0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
    f0 + (1.0 - f0) * (1.0 - mu).powi(5)
}

/// KHR_materials_transmission, thin-walled (no KHR_materials_volume): a smooth
/// slab of IOR 2 passes light straight through, tinted by the base colour
/// and weighted by 1 − F(θ) (glTF's Schlick Fresnel), which the CPU computes
/// per pixel. An opaque slab, or one that ignored the Fresnel term (4-11 %
/// here) or the tint, fails.
#[test]
fn thin_walled_transmission_passes_one_minus_fresnel() {
    let base = [0.9f32, 0.7, 0.5];
    let glass = vk_denoise::scene::Material {
        name: "thin glass".into(),
        base_color: glam::Vec4::new(base[0], base[1], base[2], 1.0),
        metallic: 0.0,
        roughness: 0.0,
        transmission: 1.0,
        ior: 2.0,
        double_sided: true,
        ..Default::default()
    };
    let scene = slab_scene(glass, None);
    assert!(scene.features().transmission && !scene.features().volume);
    let worst = slab_check(&scene, |mu| {
        base.map(|b| b as f64 * (1.0 - schlick(2.0, mu)))
    });
    println!(
        "thin-walled slab, IOR 2: worst 8x8 block {:.3} % off (1 - F) base",
        worst * 100.0
    );
    assert!(
        worst <= 0.01,
        "a block is {:.2} % off (1 - F) base",
        worst * 100.0
    );
}

/// KHR_materials_volume: a smooth slab of IOR 1.5 and thickness d between two
/// parallel faces, absorbing with attenuation colour c at distance D. A ray
/// refracts in (cos θt from Snell's law), is attenuated by exp(−σ L) over its
/// path L = d / cos θt with σ = −ln(c)/D, and leaves through the far face;
/// internal reflections add the geometric series (1 − F)² e^(−σL) /
/// (1 − F² e^(−2σL)) (Schlick's F takes the outside angle at both faces).
/// No absorption, or absorption over d instead of L, fails.
#[test]
fn volume_attenuates_by_beer_lambert_over_the_refracted_path() {
    let (c, dist, thickness, ior) = ([0.5f32, 0.7, 0.9], 1.0f32, 0.5f32, 1.5f64);
    let glass = vk_denoise::scene::Material {
        name: "absorbing glass".into(),
        base_color: glam::Vec4::ONE,
        metallic: 0.0,
        roughness: 0.0,
        transmission: 1.0,
        ior: ior as f32,
        double_sided: true,
        volume: Some(vk_denoise::scene::Volume {
            thickness,
            attenuation_color: Vec3::from(c),
            attenuation_distance: dist,
        }),
        ..Default::default()
    };
    let scene = slab_scene(glass, Some(thickness));
    assert!(scene.features().volume);
    let worst = slab_check(&scene, |mu| {
        let sin_t = (1.0 - mu * mu).max(0.0).sqrt() / ior;
        let cos_t = (1.0 - sin_t * sin_t).sqrt();
        let path = thickness as f64 / cos_t;
        let f = schlick(ior, mu);
        c.map(|ci| {
            let a = (-(-(ci as f64).ln() / dist as f64) * path).exp();
            (1.0 - f).powi(2) * a / (1.0 - f * f * a * a)
        })
    });
    println!(
        "volume slab, IOR 1.5, d 0.5: worst 8x8 block {:.3} % off the Beer-Lambert transmittance",
        worst * 100.0
    );
    assert!(
        worst <= 0.01,
        "a block is {:.2} % off exp(-σL)",
        worst * 100.0
    );
}

/// TransmissionTest (thin-walled KHR_materials_transmission spheres): light
/// passes through the transmissive spheres. The smooth yellow sphere, alone
/// under a uniform sky, is rendered as is and with a black wall right behind
/// it: the difference at its centre is the light that came through both of
/// its walls, (1 − F)² base² with F ≈ 0.04 there (within 5 %); for an opaque
/// sphere it would be zero (its centre sees only the sky in front).
#[test]
fn transmission_test_passes_light_through_its_spheres() {
    use glam::Mat4;
    use vk_denoise::scene::procedural::plane;
    use vk_denoise::scene::{Instance, Material};
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let mut scene =
        vk_denoise::scene::load_gltf(&shared.join("scenes/TransmissionTest/TransmissionTest.glb"))
            .expect("TransmissionTest");
    assert!(
        !scene
            .report
            .warnings
            .iter()
            .any(|w| w.contains("KHR_materials_transmission")),
        "{:?}",
        scene.report.warnings
    );
    assert!(scene.features().transmission);
    scene.env = Some(EnvMap::constant([1.0, 1.0, 1.0]));
    let scene = isolated(&scene, "YellowTrans");
    let camera = sphere_camera(&scene);
    let base = {
        let m = scene.meshes[scene.instances[0].mesh].primitives[0].material as usize;
        let m = &scene.materials[m];
        assert_eq!((m.transmission, m.roughness), (1.0, 0.0));
        m.base_color.truncate()
    };
    let (_lock, ctx) = common::gpu();
    let open = disk_mean(&ctx, &scene, camera.clone(), 64, 0.3);
    // A black wall just behind the sphere, facing it.
    let (min, max) = scene.bounds().unwrap();
    let mut walled = scene.clone();
    walled.meshes.push(plane(
        "wall",
        4.0 * (max.x - min.x),
        walled.materials.len() as u32,
    ));
    walled
        .materials
        .push(Material::lambert("black", Vec3::ZERO));
    walled.instances.push(Instance {
        mesh: walled.meshes.len() - 1,
        transform: Mat4::from_translation(
            Vec3::new(0.0, 0.0, min.z - 0.01) + (min + max) / 2.0 * Vec3::new(1.0, 1.0, 0.0),
        ) * Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2),
        name: "black wall".into(),
        node: None,
    });
    let blocked = disk_mean(&ctx, &walled, camera, 64, 0.3);
    let through = open - blocked;
    let expected = base * base * 0.96 * 0.96;
    println!(
        "TransmissionTest yellow sphere, centre: {open:.4} open, {blocked:.4} walled; through it {through:.4}, expected (1 - F)² base² = {expected:.4}"
    );
    common::assert_no_validation_errors(&ctx);
    for c in 0..3 {
        assert!(
            (through[c] / expected[c] - 1.0).abs() <= 0.05,
            "channel {c}: {} came through the sphere, expected {}",
            through[c],
            expected[c]
        );
    }
}

/// ToyCar (clearcoat on the body, sheen on the fabric, transmission on the
/// glass) imports with none of its extensions reported unsupported and calls
/// for those three effects. (Rendering it is left to `shared_scenes.rs`'s
/// NaN scan: its 1e-4-scaled meshes trace at ~0.2 Mrays/s on lavapipe, so a
/// measured highlight comparison takes over 10 minutes here.)
#[test]
fn toy_car_imports_its_material_extensions() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let scene =
        vk_denoise::scene::load_gltf(&shared.join("scenes/ToyCar/ToyCar.gltf")).expect("ToyCar");
    let unsupported: Vec<&String> = scene
        .report
        .warnings
        .iter()
        .filter(|w| w.contains("not supported"))
        .collect();
    assert!(unsupported.is_empty(), "{unsupported:?}");
    let f = scene.features();
    assert!(f.clearcoat && f.sheen && f.transmission, "{}", f.names());
    let material = |name: &str| {
        scene
            .materials
            .iter()
            .find(|m| m.name == name)
            .unwrap_or_else(|| panic!("no material {name}"))
    };
    let body = material("ToyCar");
    assert_eq!(body.clearcoat.factor, 1.0);
    assert!(body.clearcoat.texture.is_some());
    let fabric = material("Fabric");
    assert_eq!((fabric.sheen.color, fabric.sheen.roughness), (Vec3::X, 0.5));
    assert_eq!(material("Glass").transmission, 1.0);
}

#[test]
fn toy_car_clearcoat_adds_its_reflection_over_the_paint() {
    // What ToyCar's README says its body shows: a clearcoat over the paint.
    // Under a uniform white sky the coat reflects c·F of it and passes the
    // rest to the paint beneath, which absorbs part of it, so the coated body
    // is brighter than the bare one by about c·F·(1 − the paint's albedo),
    // nearly everywhere. (Under an HDRI the coat also dims the paint's own
    // highlights by 1 − c·F while reflecting the sky elsewhere, so which of
    // the two is brighter depends on the pixel.) The body's pixels are found
    // by a render in which only the body shows, unlit white; every render is
    // finite and drops no sample.
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let (_lock, ctx) = common::gpu();
    let mut scene =
        vk_denoise::scene::load_gltf(&shared.join("scenes/ToyCar/ToyCar.gltf")).expect("ToyCar");
    let camera = scene.camera(Some(1)).expect("camera 1");
    let settings = RenderSettings::new(128, 72, 32, camera);
    let body = |m: &vk_denoise::scene::Material| m.name == "ToyCar";
    let mut mask_scene = scene.clone();
    for m in &mut mask_scene.materials {
        m.unlit = true;
        m.base_color_texture = None;
        m.base_color = if body(m) {
            glam::Vec4::ONE
        } else {
            glam::Vec4::new(0.0, 0.0, 0.0, 1.0)
        };
    }
    let mask: Vec<bool> = common::render_unspecialised(&ctx, &mask_scene, &settings)
        .pixels
        .iter()
        .map(|p| p[1] > 0.99)
        .collect();
    let body_pixels = mask.iter().filter(|m| **m).count();
    assert!(body_pixels > 1000, "the body covers {body_pixels} pixels");
    scene.env = Some(EnvMap::constant([1.0, 1.0, 1.0]));
    let body_luminance = |scene: &Scene| -> Vec<f32> {
        let out = common::render_unspecialised(&ctx, scene, &settings);
        assert_eq!(out.dropped_samples, 0);
        out.pixels
            .iter()
            .zip(&mask)
            .filter(|(p, m)| {
                assert!(p.iter().all(|c| c.is_finite()));
                **m
            })
            .map(|(p, _)| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
            .collect()
    };
    let coated = body_luminance(&scene);
    for m in scene.materials.iter_mut().filter(|m| body(m)) {
        m.clearcoat = Default::default();
    }
    let bare = body_luminance(&scene);
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    let brighter = coated.iter().zip(&bare).filter(|(c, b)| c > b).count();
    println!(
        "ToyCar body ({body_pixels} pixels) under a white sky: mean {:.4} with the clearcoat, {:.4} without; {:.1} % of its pixels brighter with it",
        mean(&coated),
        mean(&bare),
        100.0 * brighter as f64 / body_pixels as f64
    );
    assert!(
        mean(&coated) > 1.02 * mean(&bare),
        "the clearcoat does not add its reflection: {} vs {}",
        mean(&coated),
        mean(&bare)
    );
    assert!(
        brighter * 10 >= body_pixels * 7,
        "{brighter} of {body_pixels} pixels brighter"
    );
    common::assert_no_validation_errors(&ctx);
}

/// CIE 1931 2° colour matching functions, the multi-lobe Gaussian fit of
/// Wyman, Sloan and Shirley (JCGT 2013): x̄, ȳ, z̄ at wavelength λ (nm).
fn cie_xyz(lambda: f64) -> [f64; 3] {
    let g = |mu: f64, s1: f64, s2: f64| {
        let t = (lambda - mu) / if lambda < mu { s1 } else { s2 };
        (-0.5 * t * t).exp()
    };
    [
        1.056 * g(599.8, 37.9, 31.0) + 0.362 * g(442.0, 16.0, 26.7) - 0.065 * g(501.1, 20.4, 26.2),
        0.821 * g(568.8, 46.9, 40.5) + 0.286 * g(530.9, 16.3, 31.1),
        1.217 * g(437.0, 11.8, 36.0) + 0.681 * g(459.0, 26.0, 13.8),
    ]
}

/// Reflectance at normal incidence of a film of IOR `n2` and thickness `d`
/// nm on a substrate of IOR `n3`, from air, at wavelength λ: the exact Airy
/// sum of the film's multiple reflections (complex amplitudes).
fn airy_reflectance(n2: f64, n3: f64, d: f64, lambda: f64) -> f64 {
    let r12 = (1.0 - n2) / (1.0 + n2);
    let r23 = (n2 - n3) / (n2 + n3);
    let delta = 4.0 * std::f64::consts::PI * n2 * d / lambda;
    let (c, s) = (delta.cos(), delta.sin());
    // r = (r12 + r23 e^{iδ}) / (1 + r12 r23 e^{iδ})
    let (nr, ni) = (r12 + r23 * c, r23 * s);
    let (dr, di) = (1.0 + r12 * r23 * c, r12 * r23 * s);
    (nr * nr + ni * ni) / (dr * dr + di * di)
}

/// The order-0 (incoherent) reflectance of a film of IOR `n2` on a substrate
/// of IOR `n3` at normal incidence: the exact Airy reflectance averaged over
/// one period of its phase.
fn airy_order0(n2: f64, n3: f64) -> f64 {
    (0..3600)
        .map(|k| {
            let d = 600.0 * (k as f64 + 0.5) / 3600.0 / (2.0 * n2);
            airy_reflectance(n2, n3, d, 600.0)
        })
        .sum::<f64>()
        / 3600.0
}

/// The film's colour at normal incidence as KHR_materials_iridescence maps it
/// to linear Rec.709: its order-0 term `c0` as grey plus what oscillates
/// about it, the exact Airy reflectance integrated against the CIE matching
/// functions every 0.5 nm; negative (out-of-gamut) components clamped to 0.
fn airy_film_rgb(n2: f64, n3: f64, d: f64, c0: f64) -> [f64; 3] {
    const XYZ_TO_REC709: [[f64; 3]; 3] = [
        [3.2404542, -1.5371385, -0.4985314],
        [-0.9692660, 1.8760108, 0.0415560],
        [0.0556434, -0.2040259, 1.0572252],
    ];
    let y_integral: f64 = (0..=940)
        .map(|i| cie_xyz(360.0 + 0.5 * i as f64)[1] * 0.5)
        .sum();
    let mut xyz = [0.0f64; 3];
    for i in 0..=940 {
        let lambda = 360.0 + 0.5 * i as f64;
        let osc = airy_reflectance(n2, n3, d, lambda) - c0;
        for (c, m) in cie_xyz(lambda).iter().enumerate() {
            xyz[c] += osc * m * 0.5 / y_integral;
        }
    }
    std::array::from_fn(|c| {
        (c0 + (0..3).map(|k| XYZ_TO_REC709[c][k] * xyz[k]).sum::<f64>()).max(0.0)
    })
}

#[test]
fn thin_film_fresnel_matches_a_spectral_airy_integration() {
    // KHR_materials_iridescence's film (Belcour and Barla's analytic spectral
    // integration, shaders/include/iridescence.glsl) against a brute-force
    // one: the exact Airy reflectance per wavelength, integrated against the
    // CIE matching functions every 0.5 nm and taken to linear Rec.709. At
    // normal incidence the Fresnel terms of both are exact, so what is
    // compared is the interference colour itself, over 100-1000 nm for three
    // film-base pairs: measured differences are at most 12 % of the colour's
    // amplitude (the red channel, 3.2 X - 1.5 Y - 0.5 Z, magnifies where the
    // two Gaussian fits of the matching functions differ), where an error in
    // the optical path or a phase shift is of the amplitude itself. The
    // extension maps the incoherent (order-0) term to grey, so both sides are
    // compared as order 0 plus the colour of what oscillates about it.
    let (_lock, ctx) = common::gpu();
    let kernels = vk_denoise::render::selftest::BsdfKernels::new(&ctx).expect("kernels");
    let mut worst = 0.0f64;
    // (film IOR, base F0): a soap-like film on glass, a dense film on glass,
    // a film on a bright metal.
    for (film_ior, base_f0) in [(1.3f64, 0.04f64), (2.0, 0.04), (1.5, 0.9)] {
        let s = base_f0.sqrt();
        let n3 = (1.0 + s) / (1.0 - s);
        let case = vk_denoise::render::selftest::SamplingCase {
            base_color: base_f0 as f32,
            cos_theta_v: 1.0,
            iridescence: 1.0,
            iridescence_ior: film_ior as f32,
            iridescence_thickness: 1000.0,
            ..Default::default()
        };
        let sweep = kernels.thin_film(&ctx, &case, 41).expect("thin film sweep");
        let c0 = airy_order0(film_ior, n3);
        let mut amplitude = 0.0f64;
        let mut err = 0.0f64;
        for r in &sweep[4..] {
            let d = r[3] as f64; // 100 .. 1000 nm
            let rgb = airy_film_rgb(film_ior, n3, d, c0);
            for (c, &expected) in rgb.iter().enumerate() {
                let got = r[c] as f64;
                amplitude = amplitude.max((expected - c0).abs());
                err = err.max((got - expected).abs());
            }
        }
        println!(
            "film IOR {film_ior} on F0 {base_f0}: order 0 {c0:.4}, interference colour up to ±{amplitude:.4}, largest difference {err:.4}"
        );
        worst = worst.max(err / amplitude);
        assert!(
            err <= 0.15 * amplitude + 2e-3,
            "film IOR {film_ior} on F0 {base_f0}: the film's colour differs by {err} (amplitude {amplitude})"
        );
        // A vanishing film is no film: the base's own reflectance remains,
        // also at an oblique view (Schlick's, from the base's F0).
        let zero = sweep[0];
        for c in 0..3 {
            assert!((zero[c] as f64 - base_f0).abs() < 1e-5, "{zero:?}");
        }
        let oblique = kernels
            .thin_film(
                &ctx,
                &vk_denoise::render::selftest::SamplingCase {
                    cos_theta_v: 0.5,
                    ..case
                },
                2,
            )
            .expect("oblique");
        let schlick = base_f0 + (1.0 - base_f0) * 0.5f64.powi(5);
        assert!(
            (oblique[0][0] as f64 - schlick).abs() < 1e-5,
            "{:?} vs {schlick}",
            oblique[0]
        );
    }
    println!("largest difference relative to the interference amplitude: {worst:.3}");
    kernels.destroy(&ctx);
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn iridescent_sphere_reflects_the_films_colour() {
    // Through the whole chain (material, its GPU record, the specialised
    // pipeline, the BSDF): a smooth black dielectric sphere with a 300 nm film
    // of IOR 1.3, in a white furnace, seen head-on. What it reflects there is
    // the film's reflectance at normal incidence, from the spectral Airy
    // integration above; without the film it is the grey 0.04 of glass.
    let (_lock, ctx) = common::gpu();
    let thickness = 300.0f64;
    let film_ior = 1.3f64;
    let mut scene = vk_denoise::scene::procedural::furnace(1.0);
    let glass = vk_denoise::scene::Material {
        base_color: glam::Vec4::new(0.0, 0.0, 0.0, 1.0),
        metallic: 0.0,
        roughness: 0.0,
        ..Default::default()
    };
    let film = vk_denoise::scene::Material {
        iridescence: vk_denoise::scene::Iridescence {
            factor: 1.0,
            ior: film_ior as f32,
            thickness_max: thickness as f32,
            ..Default::default()
        },
        ..glass.clone()
    };
    let expected = {
        let n3 = 1.5;
        let c0 = airy_order0(film_ior, n3);
        let rgb = airy_film_rgb(film_ior, n3, thickness, c0);
        (
            Vec3::new(rgb[0] as f32, rgb[1] as f32, rgb[2] as f32),
            c0 as f32,
        )
    };
    let mut centre = |material: vk_denoise::scene::Material| {
        scene.materials[0] = material;
        let camera = scene.camera(None).expect("camera");
        let mut settings = RenderSettings::new(64, 64, 32, camera);
        settings.pixel_centre = true;
        let out =
            vk_denoise::render::render_reference(&ctx, &scene, &settings, None, &mut |_, _| {})
                .expect("render");
        assert_eq!(out.dropped_samples, 0);
        // The 4x4 pixels at the centre: the sphere's normal within 4 degrees
        // of the view direction.
        let mut sum = Vec3::ZERO;
        for y in 30..34 {
            for x in 30..34 {
                sum += Vec3::from(out.pixels[y * 64 + x]);
            }
        }
        sum / 16.0
    };
    let bare = centre(glass);
    let tinted = centre(film);
    let (want, c0) = expected;
    println!("head-on: bare {bare:.4}, with the film {tinted:.4}, spectral integration {want:.4} (order 0 {c0:.4})");
    assert!(
        (bare - Vec3::splat(0.04)).abs().max_element() < 2e-3,
        "bare glass {bare}"
    );
    let amplitude = (want - Vec3::splat(c0)).abs().max_element();
    assert!(amplitude > 0.01, "the film has colour at {thickness} nm");
    let err = (tinted - want).abs().max_element();
    assert!(
        err <= 0.15 * amplitude + 2e-3,
        "film colour {tinted} vs {want} (amplitude {amplitude})"
    );
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn brushed_metal_plane_reflects_its_anisotropic_albedo() {
    // KHR_materials_anisotropy through the whole chain (record, tangent frame
    // from MikkTSpace, rotation, the BSDF, the integrator): a white metal
    // plane in a white furnace reflects its directional albedo, which a CPU
    // quadrature of the extension's lobe gives (single scattering: the masking
    // loses energy, more for the stretched lobe than for the isotropic one).
    use vk_denoise::scene::{procedural, Anisotropy, Instance, Material};
    let (_lock, ctx) = common::gpu();
    let (roughness, strength) = (0.5f64, 1.0f64);
    let mut plane = procedural::plane("plane", 20.0, 0);
    assert!(plane.primitives[0].generate_tangents(0));
    let camera = Camera::look_at(Vec3::new(0.0, 2.0, -2.0), Vec3::ZERO, 20.0);
    let material = |s: f32, rotation: f32| Material {
        base_color: glam::Vec4::ONE,
        metallic: 1.0,
        roughness: roughness as f32,
        anisotropy: Anisotropy {
            strength: s,
            rotation,
            texture: None,
        },
        ..Default::default()
    };
    let scene = |m: Material| Scene {
        name: "brushed plane".into(),
        meshes: vec![plane.clone()],
        instances: vec![Instance {
            mesh: 0,
            transform: glam::Mat4::IDENTITY,
            name: "plane".into(),
            node: None,
        }],
        materials: vec![m],
        cameras: vec![camera.clone()],
        env: Some(EnvMap::constant([1.0, 1.0, 1.0])),
        ..Default::default()
    };
    // Directional albedo of the lobe for the view (0, 1, -1)/sqrt 2 with the
    // direction along +x (rotation 0) or along the view's azimuth (pi/2):
    // in the lobe's frame (t, b, n) the view is across or along t.
    let albedo = |s: f64, along: bool| {
        let alpha = roughness * roughness;
        let at = alpha + (1.0 - alpha) * s * s;
        let ab = alpha;
        let c = std::f64::consts::FRAC_1_SQRT_2;
        let v = if along {
            glam::DVec3::new(c, 0.0, c)
        } else {
            glam::DVec3::new(0.0, c, c)
        };
        let (nt, np) = (400usize, 800usize);
        let mut sum = 0.0;
        for i in 0..nt {
            let cl = (i as f64 + 0.5) / nt as f64;
            let sl = (1.0 - cl * cl).sqrt();
            for j in 0..np {
                let phi = std::f64::consts::TAU * (j as f64 + 0.5) / np as f64;
                let l = glam::DVec3::new(sl * phi.cos(), sl * phi.sin(), cl);
                sum += common::anisotropic_ggx(v, l, at, ab) * cl;
            }
        }
        sum / nt as f64 * std::f64::consts::TAU / np as f64
    };
    let centre = |m: Material| {
        let mut settings = RenderSettings::new(32, 32, 4096, camera.clone());
        settings.pixel_centre = true;
        let out =
            vk_denoise::render::render_reference(&ctx, &scene(m), &settings, None, &mut |_, _| {})
                .expect("render");
        assert_eq!(out.dropped_samples, 0);
        // The 4x4 centre pixels: views within a degree of the centre's.
        let mut sum = 0.0f64;
        for y in 14..18 {
            for x in 14..18 {
                sum += out.pixels[y * 32 + x][1] as f64;
            }
        }
        sum / 16.0
    };
    let mut worst = 0.0f64;
    for (s, rotation, along) in [
        (0.0f32, 0.0f32, false),
        (strength as f32, 0.0, false),
        (strength as f32, std::f32::consts::FRAC_PI_2, true),
    ] {
        let got = centre(material(s, rotation));
        let want = albedo(s as f64, along);
        let err = (got - want).abs() / want;
        worst = worst.max(err);
        println!(
            "white metal, roughness {roughness}, anisotropy {s} at {rotation:.3} rad: {got:.4} rendered, {want:.4} by quadrature ({:.2} %)",
            100.0 * err
        );
        assert!(err < 0.01, "anisotropy {s} at {rotation}: {got} vs {want}");
    }
    println!("largest difference {:.2} %", 100.0 * worst);
    common::assert_no_validation_errors(&ctx);
}
