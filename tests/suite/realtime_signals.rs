//! Real-time signals: PSR G-buffer, demodulation, motion vectors, NaN-free outputs.
use crate::common;

use glam::Vec3;
use std::sync::Arc;
use vk_denoise::gpu::GpuContext;
use vk_denoise::render::{
    unpack_normal_roughness, GpuScene, RealtimeRenderer, RealtimeSettings, SceneFeatures, Signal,
};
use vk_denoise::scene::animation::{Animation, Channel, Interpolation, Node, Values};
use vk_denoise::scene::{cornell::cornell_box, procedural, Camera, EnvMap, Scene};

fn renderer(ctx: &Arc<GpuContext>, scene: &Scene, size: u32, jitter: bool) -> RealtimeRenderer {
    let mut s = RealtimeSettings::new(size, size);
    s.jitter = jitter;
    RealtimeRenderer::new(
        ctx.clone(),
        GpuScene::new(ctx.clone(), scene).unwrap(),
        None,
        s,
    )
    .unwrap()
}

#[test]
fn psr_records_the_reflected_surface() {
    let (_lock, ctx) = common::gpu();
    let scene = procedural::mirror_scene();
    let size = 64;
    let mut r = renderer(&ctx, &scene, size, false);
    r.render_frame(&scene.camera(None).unwrap()).unwrap();
    let nr = r.read(Signal::NormalRoughness).unwrap();
    let vz = r.read(Signal::ViewZ).unwrap();
    let at = |x: u32, y: u32| (y * size + x) as usize;
    // Centre: camera → mirror (4 m) → green sphere's front (5 m): view Z 9 m,
    // the sphere's normal (0,0,+1) reflected by the mirror to (0,0,-1).
    let (n, _, id) = unpack_normal_roughness(nr[at(32, 32)]);
    let z = vz[at(32, 32)][0];
    println!("centre: normal {n:?}, view Z {z}, material {id}");
    assert_eq!(id, 2, "material ID must mark PSR");
    assert!(n.dot(Vec3::NEG_Z) > 0.98, "virtual normal {n:?}");
    assert!(
        (z - 9.0).abs() < 0.1,
        "view Z {z} is not the unfolded distance 9"
    );
    // Bottom: the floor, seen directly.
    let (n, r_floor, id) = unpack_normal_roughness(nr[at(32, 62)]);
    println!("floor: normal {n:?}, roughness {r_floor}, material {id}");
    assert_eq!(id, 0);
    assert!(n.dot(Vec3::Y) > 0.99, "floor normal {n:?}");
    assert!((r_floor - 1.0).abs() < 0.01);
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn a_replaced_scene_renders_as_in_a_new_renderer() {
    // set_scene keeps the pipelines of a scene with the same features and
    // rewrites the bindings; the frames after it are those of a renderer made
    // for the new scene (bit for bit: same pipelines, same frame numbers).
    let (_lock, ctx) = common::gpu();
    let first = procedural::mirror_scene();
    let mut second = procedural::mirror_scene();
    second.materials[0].base_color = glam::Vec4::new(0.9, 0.3, 0.1, 1.0);
    second.cameras[0] = Camera::look_at(Vec3::new(1.0, 1.5, -3.0), Vec3::new(0.0, 1.0, 1.0), 50.0);
    let camera = second.camera(None).unwrap();
    let frames = |r: &mut RealtimeRenderer| {
        for _ in 0..3 {
            r.render_frame(&camera).unwrap();
        }
        (
            r.read(Signal::Taa).unwrap(),
            r.read(Signal::DiffRadianceHitDist).unwrap(),
        )
    };
    let mut fresh = renderer(&ctx, &second, 32, true);
    let want = frames(&mut fresh);
    drop(fresh);
    let mut r = renderer(&ctx, &first, 32, true);
    r.render_frame(&first.camera(None).unwrap()).unwrap();
    let g = GpuScene::new(ctx.clone(), &second).unwrap();
    assert_eq!(g.features, r.scene().features, "the pipelines are kept");
    r.set_scene(g).unwrap();
    let got = frames(&mut r);
    assert!(
        got == want,
        "frames after set_scene differ from a new renderer's"
    );
    // A scene with other features gets its own pipelines, and renders too.
    let furnace = procedural::furnace(0.5);
    let g = GpuScene::new(ctx.clone(), &furnace).unwrap();
    assert_ne!(g.features, r.scene().features);
    r.set_scene(g).unwrap();
    r.render_frame(&furnace.camera(None).unwrap()).unwrap();
    let px = r.read(Signal::Taa).unwrap();
    let centre = px[16 * 32 + 16];
    assert!(
        centre[0] > 0.1 && centre.iter().all(|c| c.is_finite()),
        "{centre:?}"
    );
    drop(r);
    common::assert_no_validation_errors(&ctx);
}

fn spatial_cv(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    var.sqrt() / mean
}

#[test]
fn demodulation_removes_the_texture() {
    let (_lock, ctx) = common::gpu();
    let scene = procedural::textured_plane(8);
    let size = 48;
    let mut r = renderer(&ctx, &scene, size, false);
    let camera = scene.camera(None).unwrap();
    let frames = 32;
    let mut demod = vec![0f64; (size * size) as usize];
    let mut modulated = vec![0f64; (size * size) as usize];
    for _ in 0..frames {
        r.render_frame(&camera).unwrap();
        let d = r.read(Signal::DiffRadianceHitDist).unwrap();
        let c = r.read(Signal::Composed).unwrap();
        for i in 0..demod.len() {
            demod[i] += (0.2126 * d[i][0] + 0.7152 * d[i][1] + 0.0722 * d[i][2]) as f64;
            modulated[i] += (0.2126 * c[i][0] + 0.7152 * c[i][1] + 0.0722 * c[i][2]) as f64;
        }
    }
    let (cv_d, cv_m) = (spatial_cv(&demod), spatial_cv(&modulated));
    // What is left in the demodulated signal is Monte Carlo noise: the mean over
    // the bright checks equals the mean over the dark ones.
    let median = {
        let mut m = modulated.clone();
        m.sort_by(|a, b| a.partial_cmp(b).unwrap());
        m[m.len() / 2]
    };
    let class_mean = |bright: bool| {
        let v: Vec<f64> = (0..demod.len())
            .filter(|&i| (modulated[i] > median) == bright)
            .map(|i| demod[i])
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (mb, md) = (class_mean(true), class_mean(false));
    println!(
        "spatial variance ratio modulated/demodulated {:.0}x (CV {:.4} vs {:.4}); demodulated mean on bright checks / dark checks = {:.4}",
        (cv_m * cv_m) / (cv_d * cv_d),
        cv_m,
        cv_d,
        mb / md
    );
    common::assert_no_validation_errors(&ctx);
    assert!(
        cv_m > 0.3,
        "the texture should dominate the modulated signal"
    );
    assert!(
        (cv_m * cv_m) / (cv_d * cv_d) > 100.0,
        "demodulation left texture in the signal"
    );
    assert!(
        (mb / md - 1.0).abs() < 0.02,
        "demodulated diffuse differs between checks: {:.4}",
        mb / md
    );
}

/// Fraction of pixels visible in both frames whose previous view Z and normal,
/// fetched through the motion vectors, match the current ones.
fn reprojection_match(
    prev_z: &[[f32; 4]],
    prev_n: &[[f32; 4]],
    z: &[[f32; 4]],
    n: &[[f32; 4]],
    mv: &[[f32; 4]],
    size: u32,
) -> (f64, usize) {
    let (mut ok, mut total) = (0usize, 0usize);
    let s = size as f32;
    for y in 0..size {
        for x in 0..size {
            let i = (y * size + x) as usize;
            if z[i][0] > 1e5 {
                continue; // sky
            }
            let q = [
                (x as f32 + 0.5) / s + mv[i][0],
                (y as f32 + 0.5) / s + mv[i][1],
            ];
            let (px, py) = (q[0] * s - 0.5, q[1] * s - 0.5);
            if px < 0.0 || py < 0.0 || px > s - 1.0 || py > s - 1.0 {
                continue; // off-screen last frame
            }
            let (x0, y0) = (px.floor() as u32, py.floor() as u32);
            let (x1, y1) = ((x0 + 1).min(size - 1), (y0 + 1).min(size - 1));
            let taps = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)]
                .map(|(a, b)| prev_z[(b * size + a) as usize][0]);
            let (lo, hi) = taps
                .iter()
                .fold((f32::MAX, 0f32), |(l, h), v| (l.min(*v), h.max(*v)));
            let tap_normals = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)]
                .map(|(a, b)| unpack_normal_roughness(prev_n[(b * size + a) as usize]).0);
            let one_surface = tap_normals.iter().all(|t| t.dot(tap_normals[0]) > 0.99);
            if hi > 1e5 || hi > lo * 1.02 || !one_surface {
                continue; // an edge in last frame's depth or normals: not a clean reprojection
            }
            let (fx, fy) = (px - x0 as f32, py - y0 as f32);
            let zp = (taps[0] * (1.0 - fx) + taps[1] * fx) * (1.0 - fy)
                + (taps[2] * (1.0 - fx) + taps[3] * fx) * fy;
            let expected = z[i][0] + mv[i][2];
            if zp < expected * 0.98 {
                continue; // occluded last frame (disocclusion)
            }
            total += 1;
            let normal_ok = tap_normals[0].dot(unpack_normal_roughness(n[i]).0) > 0.99;
            if (zp - expected).abs() <= 0.005 * expected && normal_ok {
                ok += 1;
            }
        }
    }
    (ok as f64 / total.max(1) as f64, total)
}

fn check_motion(
    name: &str,
    scene: &Scene,
    cam0: &Camera,
    cam1: &Camera,
    transforms: Option<(Vec<glam::Mat4>, Vec<glam::Mat4>)>,
) {
    let (_lock, ctx) = common::gpu();
    let size = 96;
    let mut r = renderer(&ctx, scene, size, false);
    if let Some((t0, _)) = &transforms {
        r.scene_mut().unwrap().set_instance_transforms(t0).unwrap();
        r.scene_mut().unwrap().settle_instances().unwrap();
    }
    r.render_frame(cam0).unwrap();
    let (z0, n0) = (
        r.read(Signal::ViewZ).unwrap(),
        r.read(Signal::NormalRoughness).unwrap(),
    );
    let mv0 = r.read(Signal::MotionVectors).unwrap();
    assert!(
        mv0.iter()
            .all(|m| m[0] == 0.0 && m[1] == 0.0 && m[2] == 0.0),
        "first frame must have zero motion"
    );
    if let Some((_, t1)) = &transforms {
        r.scene_mut().unwrap().set_instance_transforms(t1).unwrap();
    }
    r.render_frame(cam1).unwrap();
    let (z1, n1, mv1) = (
        r.read(Signal::ViewZ).unwrap(),
        r.read(Signal::NormalRoughness).unwrap(),
        r.read(Signal::MotionVectors).unwrap(),
    );
    let moving = mv1
        .iter()
        .filter(|m| m[0].abs() + m[1].abs() > 1e-4)
        .count();
    let (fraction, total) = reprojection_match(&z0, &n0, &z1, &n1, &mv1, size);
    println!("{name}: {:.2} % of {total} pixels visible in both frames reproject correctly ({moving} pixels moved)", fraction * 100.0);
    common::assert_no_validation_errors(&ctx);
    assert!(moving > 100, "{name}: nothing moved");
    assert!(
        fraction >= 0.99,
        "{name}: only {:.2} % reproject",
        fraction * 100.0
    );
}

#[test]
fn motion_vectors_for_camera_translation() {
    let scene = cornell_box();
    let c0 = scene.camera(None).unwrap();
    let mut c1 = c0.clone();
    c1.position += Vec3::new(0.012, 0.006, 0.02);
    check_motion("camera translation", &scene, &c0, &c1, None);
}

#[test]
fn motion_vectors_for_camera_rotation() {
    let scene = cornell_box();
    let c0 = scene.camera(None).unwrap();
    let mut c1 = c0.clone();
    c1.forward = glam::Quat::from_rotation_y(1.5f32.to_radians())
        * glam::Quat::from_rotation_x(0.7f32.to_radians())
        * c0.forward;
    check_motion("camera rotation", &scene, &c0, &c1, None);
}

#[test]
fn motion_vectors_for_an_animated_node() {
    // The Cornell box's tall block slides and turns, driven by a glTF-style animation.
    let mut scene = cornell_box();
    scene.env = Some(EnvMap::constant([0.0, 0.0, 0.0]));
    let tall = scene
        .instances
        .iter()
        .position(|i| i.name == "tall_block")
        .unwrap();
    let pivot = Vec3::new(0.3685, 0.0, 0.3515);
    scene.nodes = vec![
        Node {
            parent: None,
            translation: pivot,
            rotation: glam::Quat::IDENTITY,
            scale: Vec3::ONE,
        },
        Node {
            parent: Some(0),
            translation: -pivot,
            rotation: glam::Quat::IDENTITY,
            scale: Vec3::ONE,
        },
    ];
    scene.instances[tall].node = Some(1);
    scene.animations = vec![Animation {
        name: "slide".into(),
        channels: vec![
            Channel {
                node: 0,
                interpolation: Interpolation::Linear,
                times: vec![0.0, 1.0],
                values: Values::Translation(vec![pivot, pivot + Vec3::new(-0.05, 0.0, 0.0)]),
            },
            Channel {
                node: 0,
                interpolation: Interpolation::Linear,
                times: vec![0.0, 1.0],
                values: Values::Rotation(vec![
                    glam::Quat::IDENTITY,
                    glam::Quat::from_rotation_y(0.2),
                ]),
            },
        ],
    }];
    let t0 = scene.instance_transforms_at(0.0);
    let t1 = scene.instance_transforms_at(0.25);
    assert!(t0[tall] != t1[tall]);
    let c = scene.camera(None).unwrap();
    check_motion("animated node", &scene, &c, &c, Some((t0, t1)));
}

#[test]
fn no_nan_or_inf_in_any_signal_of_the_shared_scenes() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let env = EnvMap::load(&shared.join("envmaps/venice_sunset_1k.hdr")).unwrap();
    let (_lock, ctx) = common::gpu();
    let mut dirs: Vec<_> = std::fs::read_dir(shared.join("scenes"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    let mut renderer: Option<RealtimeRenderer> = None;
    for dir in dirs {
        for file in std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.path()) {
            if !matches!(
                file.extension().and_then(|e| e.to_str()),
                Some("gltf") | Some("glb")
            ) {
                continue;
            }
            let started = std::time::Instant::now();
            let mut scene = vk_denoise::scene::load_gltf(&file).unwrap();
            scene.env = Some(env.clone());
            let camera = scene.camera(None).unwrap();
            // Every effect compiled in, and one renderer whose scene is
            // replaced (one pipeline set for all scenes, compiled once: 18 s a
            // scene otherwise on lavapipe); tests/suite/specialization.rs shows the
            // specialised pipelines render these scenes the same.
            let mut g = GpuScene::new(ctx.clone(), &scene).unwrap();
            g.features = SceneFeatures::ALL;
            let r = match renderer.as_mut() {
                Some(r) => {
                    r.set_scene(g).unwrap();
                    r
                }
                None => {
                    let mut s = RealtimeSettings::new(32, 32);
                    s.jitter = true;
                    renderer.insert(RealtimeRenderer::new(ctx.clone(), g, None, s).unwrap())
                }
            };
            for _ in 0..2 {
                r.render_frame(&camera).unwrap();
            }
            for s in r.produced_signals() {
                let px = r.read(s).unwrap();
                let bad = px
                    .iter()
                    .filter(|p| !p.iter().all(|c| c.is_finite()))
                    .count();
                assert_eq!(
                    bad,
                    0,
                    "{}: {} has {bad} non-finite texels",
                    file.display(),
                    s.name()
                );
            }
            println!(
                "{}: all signals finite ({:.1} s)",
                file.display(),
                started.elapsed().as_secs_f64()
            );
        }
    }
    drop(renderer);
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn demodulation_factors_include_transmission_and_clearcoat() {
    // Transmitted light is in the specular signal; were it divided by the
    // base's environment BRDF alone (≈ 0.04 for a dielectric), the demodulated
    // signal of glass would be ~25× the radiance behind it, and a smooth coat
    // over a rough base would be divided by the rough base's small factor
    // (~2× too bright). With LAYER_FACTORS in the factors, the demodulated
    // specular of a layered surface is of the order of the light it reflects
    // or passes on: glass's is its composed radiance, the coated block's is
    // that of the same block made a smooth uncoated dielectric (the same
    // mirror-like reflection, demodulated by its own factor).
    let (_lock, ctx) = common::gpu();
    let scene = common::layered_cornell_box();
    let mut smooth = scene.clone();
    let coated_material = smooth
        .materials
        .iter_mut()
        .find(|m| m.clearcoat.is_present())
        .expect("a coated material");
    coated_material.clearcoat = Default::default();
    coated_material.roughness = 0.05;
    let size = 64;
    let frames = 32;
    let camera = scene.camera(None).unwrap();
    // Per pixel: mean luminance of the demodulated specular and of the composition.
    let run = |scene: &Scene| {
        let mut r = renderer(&ctx, scene, size, true);
        let n = (size * size) as usize;
        let (mut spec, mut composed) = (vec![0f64; n], vec![0f64; n]);
        let lum = |p: &[f32; 4]| (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]) as f64;
        for _ in 0..frames {
            r.render_frame(&camera).unwrap();
            let s = r.read(Signal::SpecRadianceHitDist).unwrap();
            let c = r.read(Signal::Composed).unwrap();
            for i in 0..n {
                spec[i] += lum(&s[i]) / frames as f64;
                composed[i] += lum(&c[i]) / frames as f64;
            }
        }
        let layers = r.read(Signal::LayerFactors).unwrap();
        (spec, composed, layers)
    };
    let (spec, composed, layers) = run(&scene);
    let (smooth_spec, _, smooth_layers) = run(&smooth);
    assert!(smooth_layers.iter().all(|l| l[1] == 0.0 && l[2] == 0.0));
    let mean = |v: &[f64], pick: &dyn Fn(usize) -> bool| {
        let (s, n) = (0..v.len())
            .filter(|&i| pick(i))
            .fold((0.0, 0usize), |(s, n), i| (s + v[i], n + 1));
        (s / n.max(1) as f64, n)
    };
    let transmissive = |i: usize| layers[i][0] > 0.99;
    let coated = |i: usize| layers[i][1] > 0.99;
    let (t_spec, t_pixels) = mean(&spec, &transmissive);
    let (t_composed, _) = mean(&composed, &transmissive);
    let (c_spec, c_pixels) = mean(&spec, &coated);
    let (c_smooth, _) = mean(&smooth_spec, &coated);
    let coat_roughness = layers.iter().find(|l| l[1] > 0.99).map_or(0.0, |l| l[2]);
    println!(
        "transmissive pixels {t_pixels}: demodulated specular {t_spec:.4} vs composed {t_composed:.4} (ratio {:.3}); \
         coated pixels {c_pixels}: demodulated specular {c_spec:.4} vs the smooth uncoated block's {c_smooth:.4} (ratio {:.3}); coat roughness {coat_roughness:.3}",
        t_spec / t_composed,
        c_spec / c_smooth
    );
    common::assert_no_validation_errors(&ctx);
    assert!(
        t_pixels > 150 && c_pixels > 150,
        "layered surfaces not in view"
    );
    assert!(
        (coat_roughness - 0.05).abs() < 0.01,
        "coat roughness {coat_roughness}"
    );
    assert!(
        (0.6..1.6).contains(&(t_spec / t_composed)),
        "demodulated specular of transmitters is {:.2}x their radiance",
        t_spec / t_composed
    );
    // The coated block's signal also holds its rough base's reflection, which
    // sees the light: above 1, but far from the 4.4 of base-only factors
    // (glass: 12.7 with them).
    assert!(
        (0.7..2.0).contains(&(c_spec / c_smooth)),
        "demodulated specular of the coated block is {:.2}x the smooth uncoated one's",
        c_spec / c_smooth
    );
}

#[test]
fn every_display_view_draws_and_the_layer_view_shows_the_layers() {
    // The display pass (the viewer's views, headless here) over every view
    // of a frame with a denoiser: none may fall through to the shader's
    // magenta "unknown view", and the layer-factor view shows transmission
    // in red and the coat in green where LAYER_FACTORS holds them.
    use vk_denoise::denoise::DenoiserSettings;
    use vk_denoise::render::{DisplayPass, DisplaySettings, DisplayView};
    let (_lock, ctx) = common::gpu();
    let scene = common::layered_cornell_box();
    let size = 48;
    let settings = RealtimeSettings::new(size, size)
        .with_denoiser(Some(DenoiserSettings::Relax(Default::default())));
    let gpu_scene = GpuScene::new(ctx.clone(), &scene).unwrap();
    let mut r = RealtimeRenderer::new(ctx.clone(), gpu_scene, None, settings).unwrap();
    let camera = scene.camera(None).unwrap();
    for _ in 0..2 {
        r.render_frame(&camera).unwrap();
    }
    let layers = r.read(Signal::LayerFactors).unwrap();
    let mut display = DisplayPass::new(ctx.clone()).unwrap();
    for view in DisplayView::ALL {
        let settings = DisplaySettings {
            view,
            ..Default::default()
        };
        ctx.submit_and_wait(|cmd| display.record(cmd, &mut r, &settings, None))
            .unwrap();
        let out = display.output().expect("a picture");
        let (_, graph) = r.images_and_graph();
        let px = graph.read_image(&ctx, out, 4).unwrap();
        let magenta = px
            .chunks_exact(4)
            .filter(|p| p[0] == 255 && p[1] == 0 && p[2] == 255)
            .count();
        assert!(
            magenta < px.len() / 4 / 2,
            "{}: {magenta} magenta pixels (an unknown view?)",
            view.name()
        );
        if view == DisplayView::LayerFactors {
            let (mut red, mut green, mut layered) = (0, 0, 0);
            for (p, l) in px.chunks_exact(4).zip(&layers) {
                if l[0] > 0.99 {
                    layered += 1;
                    red += (p[0] == 255) as usize;
                }
                if l[1] > 0.99 {
                    layered += 1;
                    green += (p[1] == 255) as usize;
                }
            }
            assert!(layered > 100, "no layered pixels in view");
            assert_eq!(
                red + green,
                layered,
                "the layer view does not show LAYER_FACTORS"
            );
        }
    }
    common::assert_no_validation_errors(&ctx);
}

/// A map of small bright lamps (one texel in 97 at 400× the background) finer
/// than the test's pixels: what one jittered lookup per pixel gets wrong.
fn lamps_map() -> EnvMap {
    let (width, height) = (1024u32, 512u32);
    let texels = (0..width * height)
        .map(|i| {
            let h = i.wrapping_mul(2654435761) >> 7;
            let v = if h % 97 == 0 { 40.0 } else { 0.1 };
            [v, v * 0.9, v * 0.8, 1.0]
        })
        .collect();
    EnvMap {
        width,
        height,
        texels,
    }
}

/// The environment seen directly is the pixel's whole box from the first frame on
/// (not one jittered lookup left to TAA): a camera that sees only a map of small
/// lamps matches reference mode's 1024-spp render after one real-time frame, where one
/// lookup per pixel (reference mode at 1 spp) is far off.
#[test]
fn the_seen_environment_is_the_pixels_box_from_the_first_frame() {
    let (_lock, ctx) = common::gpu();
    let mut scene = procedural::furnace(0.5);
    scene.env = Some(lamps_map());
    // Looking away from the sphere: every pixel sees the map.
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, -3.2), Vec3::new(0.3, 0.2, -10.0), 45.0);
    scene.cameras = vec![camera.clone()];
    let size = 64;
    let reference = |spp: u32| {
        let settings = vk_denoise::render::RenderSettings::new(size, size, spp, camera.clone());
        vk_denoise::render::render_reference(&ctx, &scene, &settings, None, &mut |_, _| {})
            .expect("reference render")
            .pixels
    };
    let truth = reference(1024);
    let mut r = renderer(&ctx, &scene, size, true);
    r.render_frame(&camera).unwrap();
    let frame = r.read(Signal::Taa).unwrap();
    let luminance = |p: &[f32]| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64;
    // Mean absolute difference per pixel, relative to the mean.
    let error = |img: Vec<[f32; 3]>| {
        let (mut diff, mut sum) = (0.0, 0.0);
        for (a, t) in img.iter().zip(&truth) {
            diff += (luminance(a) - luminance(t)).abs();
            sum += luminance(t);
        }
        diff / sum
    };
    let one_frame = error(frame.iter().map(|p| [p[0], p[1], p[2]]).collect());
    let one_lookup = error(reference(1));
    eprintln!(
        "the seen map after one frame: {:.2} % off per pixel (one lookup per pixel: {:.1} %)",
        100.0 * one_frame,
        100.0 * one_lookup
    );
    common::assert_no_validation_errors(&ctx);
    assert!(
        one_lookup > 0.3,
        "the map is not fine enough to test this: {one_lookup}"
    );
    assert!(
        one_frame < 0.05,
        "one frame is {:.1} % off per pixel",
        100.0 * one_frame
    );
}
