//! The real-time split is unbiased: the mean over K frames of the composed
//! signals (direct + remodulated diffuse + remodulated specular, no denoiser,
//! no TAA) matches the reference path tracer (512 spp, or more where the
//! noise is heavy-tailed).
use crate::common;

use std::sync::{Arc, Mutex};
use vk_denoise::image_io::RgbImage;
use vk_denoise::metrics::{mean_rel_diff, psnr_srgb};
use vk_denoise::render::{
    render_reference, GpuScene, RealtimeRenderer, RealtimeSettings, RenderSettings, Signal,
    SignalPacking,
};
use vk_denoise::scene::{Camera, Scene};

const SIZE: u32 = 64;

fn realtime_mean(
    ctx: &Arc<vk_denoise::gpu::GpuContext>,
    scene: &Scene,
    camera: &Camera,
    frames: u32,
    tweak: impl Fn(&mut RealtimeSettings),
) -> RgbImage {
    let gpu_scene = GpuScene::new(ctx.clone(), scene).expect("scene");
    let mut settings = RealtimeSettings::new(SIZE, SIZE);
    // A jitter sequence as long as the run, so the frames' mean box-filters
    // each pixel like the reference (16 phases alias on the light's edges).
    settings.jitter_period = frames;
    tweak(&mut settings);
    let mut r = RealtimeRenderer::new(ctx.clone(), gpu_scene, None, settings).expect("renderer");
    let mut sum = vec![[0f64; 3]; (SIZE * SIZE) as usize];
    for _ in 0..frames {
        r.render_frame(camera).expect("frame");
        let px = r.read(Signal::Composed).expect("read");
        for (s, p) in sum.iter_mut().zip(&px) {
            assert!(p.iter().all(|c| c.is_finite()), "non-finite composed pixel");
            for c in 0..3 {
                s[c] += p[c] as f64;
            }
        }
    }
    let pixels = sum
        .iter()
        .map(|s| {
            [
                (s[0] / frames as f64) as f32,
                (s[1] / frames as f64) as f32,
                (s[2] / frames as f64) as f32,
            ]
        })
        .collect();
    RgbImage::new(SIZE, SIZE, pixels).unwrap()
}

/// `frames` real-time frames against the 512-spp reference, compared in 2x2
/// blocks (half the frames of a per-pixel check for the same noise).
fn check(name: &str, scene: &Scene, frames: u32, tweak: impl Fn(&mut RealtimeSettings)) {
    check_against(name, scene, frames, 512, 2, tweak)
}

/// The reference image of `scene` at `spp`, rendered once per test process:
/// several tests compare against the same Cornell box reference.
fn reference(
    ctx: &Arc<vk_denoise::gpu::GpuContext>,
    scene: &Scene,
    camera: &Camera,
    spp: u32,
) -> RgbImage {
    static CACHE: Mutex<Vec<(String, u32, RgbImage)>> = Mutex::new(Vec::new());
    let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, _, img)) = cache.iter().find(|c| c.0 == scene.name && c.1 == spp) {
        return img.clone();
    }
    let settings = RenderSettings::new(SIZE, SIZE, spp, camera.clone());
    let img = render_reference(ctx, scene, &settings, None, &mut |_, _| {})
        .unwrap()
        .image();
    cache.push((scene.name.clone(), spp, img.clone()));
    img
}

/// Box-filters an image by `f` in each direction.
fn bin(img: &RgbImage, f: u32) -> RgbImage {
    let (w, h) = (img.width / f, img.height / f);
    let mut px = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let mut s = [0f32; 3];
            for dy in 0..f {
                for dx in 0..f {
                    let p = img.get(x * f + dx, y * f + dy);
                    for c in 0..3 {
                        s[c] += p[c] / (f * f) as f32;
                    }
                }
            }
            px.push(s);
        }
    }
    RgbImage::new(w, h, px).unwrap()
}

/// `reference_spp` above `frames` where the scene's noise is heavy-tailed (tiny,
/// very bright env-map texels): the sample mean of a short run then sits
/// below the true mean, so the comparison needs a converged reference.
/// `binning` > 1 compares f×f pixel blocks: sub-pixel highlights of tiny glossy
/// spheres make per-pixel anti-aliasing noise dominate at CI sample counts.
fn check_against(
    name: &str,
    scene: &Scene,
    frames: u32,
    reference_spp: u32,
    binning: u32,
    tweak: impl Fn(&mut RealtimeSettings),
) {
    let (_lock, ctx) = common::gpu();
    let camera = scene.camera(None).unwrap();
    let rt = realtime_mean(&ctx, scene, &camera, frames, tweak);
    let reference = reference(&ctx, scene, &camera, reference_spp);
    let psnr = psnr_srgb(&bin(&rt, binning), &bin(&reference, binning));
    let mean = mean_rel_diff(&rt, &reference);
    println!("{name}: {frames} real-time frames vs {reference_spp} spp reference: PSNR {psnr:.2} dB ({binning}x{binning} blocks), mean difference {:.3} %", mean * 100.0);
    common::assert_no_validation_errors(&ctx);
    assert!(psnr >= 38.0, "{name}: PSNR {psnr:.2} dB < 38 dB");
    assert!(
        mean < 0.01,
        "{name}: image means differ by {:.2} %",
        mean * 100.0
    );
}

#[test]
fn cornell_box_split_is_unbiased() {
    check(
        "Cornell box",
        &vk_denoise::scene::cornell::cornell_box(),
        256,
        |_| {},
    );
}

#[test]
fn cornell_box_split_is_unbiased_with_reblur_packing_and_lobe_choice() {
    check(
        "Cornell box (REBLUR packing, lobe choice)",
        &vk_denoise::scene::cornell::cornell_box(),
        256,
        |s| {
            s.packing = SignalPacking::REBLUR_DEFAULT;
            s.lobe_choice = true;
        },
    );
}

#[test]
fn mirror_scene_with_clearcoats_split_is_unbiased() {
    // Primary surface replacement through the mirror, and KHR_materials_clearcoat
    // on the floor and the ball: the coat goes into the specular signal (and,
    // for the point light, the direct image).
    use vk_denoise::scene::Clearcoat;
    let mut scene = vk_denoise::scene::procedural::mirror_scene();
    scene.name += " (coated floor and ball)";
    scene.materials[0].clearcoat = Clearcoat {
        factor: 1.0,
        roughness: 0.2,
        ..Default::default()
    };
    scene.materials[3].clearcoat = Clearcoat {
        factor: 0.8,
        roughness: 0.1,
        ..Default::default()
    };
    assert!(scene.features().clearcoat && scene.features().mirrors);
    check("mirror scene (PSR, clearcoats)", &scene, 256, |_| {});
}

#[test]
fn metal_rough_spheres_under_env_map_split_is_unbiased() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let mut scene = common::metal_rough_spheres_under_royal_esplanade(&shared);
    // Box-filtered 64x (16x8 texels): the full map's tiny windows of radiance
    // ~5e4 make the noise so heavy-tailed that a CI-sized run cannot average it.
    scene.env = scene.env.as_ref().map(|env| env.downsample(64));
    check_against(
        "MetalRoughSpheres + royal_esplanade (64x box-filtered)",
        &scene,
        256,
        1024,
        2,
        |_| {},
    );
}

#[test]
fn several_paths_per_pixel_keep_the_split_unbiased() {
    // 128 frames x 4 paths per signal against 512 spp; 2x2 blocks, since the
    // 128 primary rays alias on edges more than the reference's 512.
    let scene = vk_denoise::scene::cornell::cornell_box();
    check_against(
        "Cornell box, 4 paths per signal",
        &scene,
        128,
        512,
        2,
        |s| s.paths_per_pixel = 4,
    );
    // And the setting really traces more paths.
    let (_lock, ctx) = common::gpu();
    let camera = scene.camera(None).unwrap();
    let mut rays = [0u64; 2];
    for (k, paths) in [1u32, 4].iter().enumerate() {
        let mut settings = RealtimeSettings::new(SIZE, SIZE);
        settings.paths_per_pixel = *paths;
        let gpu_scene = GpuScene::new(ctx.clone(), &scene).unwrap();
        let mut r = RealtimeRenderer::new(ctx.clone(), gpu_scene, None, settings).unwrap();
        rays[k] = r.render_frame(&camera).unwrap().rays;
    }
    println!("rays per frame: 1 path {}, 4 paths {}", rays[0], rays[1]);
    assert!(
        rays[1] as f64 > 2.5 * rays[0] as f64,
        "4 paths traced {} rays vs {}",
        rays[1],
        rays[0]
    );
}

#[test]
fn layered_cornell_box_split_is_unbiased() {
    // KHR_materials_transmission (thin-walled, and refracting through an
    // absorbing volume) and a clearcoat: transmitted light and the coat go into
    // the specular signal and are remodulated with LAYER_FACTORS' terms.
    let scene = common::layered_cornell_box();
    let f = scene.features();
    assert!(f.transmission && f.volume && f.clearcoat);
    // The ball's caustic makes the noise heavy: 4x4 blocks (PSNR rose 6.1 dB
    // from 256 to 1024 frames with 2x2, as noise does: no bias is hidden).
    check_against("layered Cornell box", &scene, 512, 2048, 4, |_| {});
}

/// Smooth glass filling most of the view: a refracting ball (IOR 1.5, lightly
/// absorbing) and a thin-walled pane in front of a red floor and a grey wall,
/// under a sky (no sun: its caustics through the ball would be a path
/// tracer's fireflies, in both modes). Real-time primary rays go through both (primary
/// surface replacement along the transmitted ray, the reflected share as a
/// path of its own).
fn glass_scene() -> Scene {
    use glam::{Mat4, Vec3};
    use vk_denoise::scene::procedural::{plane, uv_sphere};
    use vk_denoise::scene::{EnvMap, Instance, Material, Volume};
    let place = |mesh, transform| Instance {
        mesh,
        transform,
        name: format!("instance of mesh {mesh}"),
        node: None,
    };
    let glass = |name: &str, volume: Option<Volume>| Material {
        name: name.into(),
        base_color: glam::Vec4::new(0.95, 0.97, 1.0, 1.0),
        metallic: 0.0,
        roughness: 0.0,
        transmission: 1.0,
        ior: 1.5,
        double_sided: volume.is_none(),
        volume,
        ..Default::default()
    };
    Scene {
        name: "smooth glass ball and pane".into(),
        materials: vec![
            Material::lambert("red floor", Vec3::new(0.7, 0.2, 0.15)),
            Material::lambert("grey wall", Vec3::splat(0.6)),
            glass(
                "glass ball",
                Some(Volume {
                    thickness: 1.0,
                    attenuation_color: Vec3::new(0.8, 0.9, 0.95),
                    attenuation_distance: 2.0,
                }),
            ),
            glass("thin pane", None),
        ],
        meshes: vec![
            plane("floor", 4.0, 0),
            plane("wall", 4.0, 1),
            uv_sphere("ball", 0.5, 32, 64, 2),
            plane("pane", 0.35, 3),
        ],
        instances: vec![
            place(0, Mat4::IDENTITY),
            place(
                1,
                Mat4::from_translation(Vec3::new(0.0, 2.0, -1.5))
                    * Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2),
            ),
            place(2, Mat4::from_translation(Vec3::new(-0.25, 0.5, 0.0))),
            place(
                3,
                Mat4::from_translation(Vec3::new(0.55, 0.45, 0.4))
                    * Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2),
            ),
        ],
        cameras: vec![Camera::look_at(
            Vec3::new(0.1, 0.6, 1.9),
            Vec3::new(0.0, 0.45, 0.0),
            40.0,
        )],
        env: Some(EnvMap::constant([1.0, 1.1, 1.3])),
        ..Default::default()
    }
}

#[test]
fn smooth_glass_split_is_unbiased() {
    let scene = glass_scene();
    assert!(scene.features().transmission && scene.features().volume);
    check_against("smooth glass ball and pane", &scene, 512, 2048, 2, |_| {});
}

/// Through smooth glass the guides are those of what lies behind: the view
/// depth at the ball's centre pixel is the floor's or the wall's, beyond the
/// ball (its front is 1.4 m away, the wall 3.4 m), and the material ID is PSR's.
#[test]
fn smooth_glass_guides_are_what_lies_behind() {
    let scene = glass_scene();
    let (_lock, ctx) = common::gpu();
    let camera = scene.camera(None).unwrap();
    let gpu_scene = GpuScene::new(ctx.clone(), &scene).expect("scene");
    let mut r = RealtimeRenderer::new(
        ctx.clone(),
        gpu_scene,
        None,
        RealtimeSettings::new(SIZE, SIZE),
    )
    .expect("renderer");
    r.render_frame(&camera).expect("frame");
    let z = r.read(Signal::ViewZ).expect("view z");
    let nr = r.read(Signal::NormalRoughness).expect("normal roughness");
    common::assert_no_validation_errors(&ctx);
    // The ball's centre, seen from the camera: the pixel nearest its projection.
    let (x, y) = project(&camera, glam::Vec3::new(-0.25, 0.5, 0.0));
    let i = (y * SIZE + x) as usize;
    let depth = z[i][0];
    let (_, _, material) = vk_denoise::render::unpack_normal_roughness(nr[i]);
    println!("ball centre pixel ({x}, {y}): view z {depth:.3}, material ID {material}");
    assert!(
        depth > 2.0 && depth < 1e4,
        "view z {depth} at the ball's centre: not what lies behind it"
    );
    assert_eq!(material, 2, "material ID {material}, not PSR's (2)");
}

/// The pixel of `camera`'s SIZE² image that sees the world point `p`.
fn project(camera: &Camera, p: glam::Vec3) -> (u32, u32) {
    let b = vk_denoise::scene::CameraBasis::new(camera, SIZE, SIZE);
    let d = p - b.position;
    let z = d.dot(b.forward);
    let u = 0.5 + 0.5 * d.dot(b.right) / (z * b.tan_half_fov_y * b.aspect);
    let v = 0.5 - 0.5 * d.dot(b.up) / (z * b.tan_half_fov_y);
    ((u * SIZE as f32) as u32, (v * SIZE as f32) as u32)
}
