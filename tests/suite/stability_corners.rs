//! The stability suite's exact corner cases: scenes at the edges of the
//! material and light models whose answer is known (analytically, or as the
//! same scene without the surface that should not change it), each checked in
//! reference mode and, after `Script::Converge`'s frames, in real-time mode
//! with each denoiser. They run with the rest of the suite
//! (`stability::hard_cases_stay_finite_in_every_mode`, which adds them), under
//! the same NaN watch and validation.
use crate::stability::{instance, Case, Frame, Script, Shot};

use glam::{Mat4, Vec3, Vec4};
use std::collections::BTreeMap;
use std::sync::Mutex;
use vk_denoise::scene::procedural::{plane, uv_sphere};
use vk_denoise::scene::{
    Camera, EnvMap, Material, Mesh, Primitive, PunctualLight, SamplerDesc, Scene, Texture,
    TextureRef, Vertex, Volume,
};

/// Real-time frames before a known answer is checked: TAA's mean of that many
/// jittered one-sample frames.
const REALTIME_FRAMES: u32 = 16;

fn luminance(p: &[f32; 3]) -> f64 {
    0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64
}

fn mean(pixels: &[[f32; 3]]) -> f64 {
    pixels.iter().map(luminance).sum::<f64>() / pixels.len() as f64
}

/// Mean luminance of each 4×4 block.
fn block_means(shot: &Shot) -> Vec<f64> {
    let (w, h) = (shot.width as usize, shot.height as usize);
    let mut out = Vec::new();
    for by in 0..h / 4 {
        for bx in 0..w / 4 {
            let mut sum = 0.0;
            for y in 0..4 {
                for x in 0..4 {
                    sum += luminance(&shot.pixels[(by * 4 + y) * w + bx * 4 + x]);
                }
            }
            out.push(sum / 16.0);
        }
    }
    out
}

// --- images of the scenes "without it", by case key and mode ---------------
/// (baseline key, mode) → image.
type Baselines = BTreeMap<(&'static str, String), Vec<[f32; 3]>>;
static BASELINES: Mutex<Baselines> = Mutex::new(BTreeMap::new());

fn store(key: &'static str, shot: &Shot) -> Result<(), String> {
    BASELINES
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .insert((key, shot.mode.clone()), shot.pixels.clone());
    Ok(())
}

/// The baseline's image in the same mode (the baselines' phase ended before
/// this case began).
fn baseline(key: &'static str, mode: &str) -> Result<Vec<[f32; 3]>, String> {
    BASELINES
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .get(&(key, mode.to_string()))
        .cloned()
        .ok_or_else(|| format!("the baseline '{key}' gave no {mode} image (did it fail?)"))
}

/// The image's mean within `mean_tol` of the baseline's, and each 4×4 block's
/// within `block_tol` of the baseline's block (relative to the image mean, so
/// that dark blocks' noise does not dominate).
fn same_as(key: &'static str, shot: &Shot, mean_tol: f64, block_tol: f64) -> Result<(), String> {
    same_as_scaled(key, 1.0, shot, mean_tol, block_tol)
}

/// As [`same_as`], against the baseline's image times `scale`.
fn same_as_scaled(
    key: &'static str,
    scale: f32,
    shot: &Shot,
    mean_tol: f64,
    block_tol: f64,
) -> Result<(), String> {
    let base = baseline(key, &shot.mode)?;
    let base_shot = Shot {
        width: shot.width,
        height: shot.height,
        pixels: base.iter().map(|p| p.map(|c| c * scale)).collect(),
        mode: shot.mode.clone(),
    };
    let (m, mb) = (mean(&shot.pixels), mean(&base_shot.pixels));
    let rel = m / mb - 1.0;
    let want = if scale == 1.0 {
        "the scene without it".to_string()
    } else {
        format!("{scale} × the scene without it")
    };
    let worst = block_means(shot)
        .iter()
        .zip(block_means(&base_shot))
        .map(|(a, b)| (a - b).abs() / mb)
        .fold(0.0, f64::max);
    println!(
        "    {}: mean {m:.5} vs {mb:.5}, {want} ({:+.2} %), worst 4×4 block {:.2} % of the mean",
        shot.mode,
        rel * 100.0,
        worst * 100.0
    );
    if rel.abs() > mean_tol {
        return Err(format!(
            "mean {:+.2} % off {want} (bound {} %)",
            rel * 100.0,
            mean_tol * 100.0
        ));
    }
    if worst > block_tol {
        return Err(format!(
            "a 4×4 block {:.2} % (of the mean) off {want} (bound {} %)",
            worst * 100.0,
            block_tol * 100.0
        ));
    }
    Ok(())
}

/// The primary ray of pixel position (x, y) (pixels, from the top left) of
/// `camera` at `size`, as the renderer's `camera_ray_dir` makes it.
fn camera_ray(camera: &Camera, size: (u32, u32), x: f64, y: f64) -> glam::DVec3 {
    let f = camera.forward.as_dvec3().normalize();
    let right = f.cross(camera.up.as_dvec3()).normalize();
    let up = right.cross(f);
    let t = (camera.yfov as f64 * 0.5).tan();
    let aspect = size.0 as f64 / size.1 as f64;
    let ndc = (2.0 * x / size.0 as f64 - 1.0, 2.0 * y / size.1 as f64 - 1.0);
    (f + ndc.0 * t * aspect * right - ndc.1 * t * up).normalize()
}

/// Each pixel's analytic value: the mean of `radiance` over an 8×8 grid of
/// rays in the pixel (its box-filtered integral); None where a ray's value is
/// not known (`radiance` gives None, e.g. near a silhouette, where a
/// tessellated sphere is not the analytic one).
fn analytic_image(
    camera: &Camera,
    size: (u32, u32),
    radiance: impl Fn(glam::DVec3, glam::DVec3) -> Option<f64>,
) -> Vec<Option<f64>> {
    let o = camera.position.as_dvec3();
    let mut out = Vec::new();
    for py in 0..size.1 {
        for px in 0..size.0 {
            let mut sum = Some(0.0);
            for sy in 0..8 {
                for sx in 0..8 {
                    let (x, y) = (
                        px as f64 + (sx as f64 + 0.5) / 8.0,
                        py as f64 + (sy as f64 + 0.5) / 8.0,
                    );
                    let r = radiance(o, camera_ray(camera, size, x, y));
                    sum = sum.zip(r).map(|(a, b)| a + b);
                }
            }
            out.push(sum.map(|s| s / 64.0));
        }
    }
    // Real-time mode's TAA resamples from the neighbouring pixels, and the
    // denoisers' spatial taps clamp at the image's edge (reblur is 3 % off
    // the nanometre emitter's falling irradiance two pixels from the corner,
    // within 0.1 % further in): a pixel counts only where its 5×5
    // neighbourhood is known and inside the image.
    let (w, h) = (size.0 as i64, size.1 as i64);
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let known = (-2..=2).all(|dy| {
                (-2..=2).all(|dx| {
                    let (nx, ny) = (x + dx, y + dy);
                    (0..w).contains(&nx)
                        && (0..h).contains(&ny)
                        && out[(ny * w + nx) as usize].is_some()
                })
            });
            if known {
                out[i as usize]
            } else {
                None
            }
        })
        .collect()
}

/// Every smooth pixel's luminance within `tol` of the analytic one.
fn matches_analytic(shot: &Shot, want: &[Option<f64>], tol: f64) -> Result<(), String> {
    let mut worst = (0.0f64, 0usize);
    let mut checked = 0;
    for (i, (p, w)) in shot.pixels.iter().zip(want).enumerate() {
        if let Some(w) = w {
            checked += 1;
            let rel = (luminance(p) / w - 1.0).abs();
            if rel > worst.0 {
                worst = (rel, i);
            }
        }
    }
    let (x, y) = (worst.1 as u32 % shot.width, worst.1 as u32 / shot.width);
    println!(
        "    {}: {checked} pixels against the analytic value, worst {:.2} % at ({x}, {y})",
        shot.mode,
        worst.0 * 100.0
    );
    if checked < shot.pixels.len() / 4 {
        return Err(format!("only {checked} pixels could be checked"));
    }
    if worst.0 > tol {
        return Err(format!(
            "pixel ({x}, {y}) {:.2} % off the analytic value (bound {} %)",
            worst.0 * 100.0,
            tol * 100.0
        ));
    }
    Ok(())
}

/// Length of the ray (o, d)'s chord through the sphere (centre c, radius r);
/// None within 2 % of its silhouette.
fn chord(o: glam::DVec3, d: glam::DVec3, c: glam::DVec3, r: f64) -> Option<f64> {
    let oc = c - o;
    let b = oc.dot(d);
    let dist = (oc.length_squared() - b * b).max(0.0).sqrt();
    if (dist / r - 1.0).abs() < 0.02 {
        None
    } else if dist >= r {
        Some(0.0)
    } else {
        Some(2.0 * (r * r - dist * dist).sqrt())
    }
}

/// A clear (white, non-metallic, fully transmitting) volume of `ior`,
/// absorbing to `attenuation` per metre.
fn clear_volume(name: &str, ior: f32, roughness: f32, attenuation: f32) -> Material {
    Material {
        base_color: Vec4::ONE,
        metallic: 0.0,
        roughness,
        transmission: 1.0,
        ior,
        volume: Some(Volume {
            thickness: 1.0,
            attenuation_color: Vec3::splat(attenuation),
            attenuation_distance: if attenuation < 1.0 {
                1.0
            } else {
                f32::INFINITY
            },
        }),
        ..Material::diffuse(name, Vec3::ONE)
    }
}

fn sphere(radius: f32, material: u32) -> Mesh {
    uv_sphere("sphere", radius, 64, 128, material)
}

// --- nested absorbing volumes -------------------------------------------------
const NESTED_CAMERA_Z: f32 = 3.0;
const NESTED_FOV: f32 = 12.0;
const NESTED_OUTER: (f64, f64) = (0.5, 0.5); // radius, transmittance per metre
const NESTED_INNER: (f64, f64) = (0.25, 0.25);

fn nested_camera() -> Camera {
    Camera::look_at(Vec3::new(0.0, 0.0, NESTED_CAMERA_Z), Vec3::ZERO, NESTED_FOV)
}

/// Two concentric index-matched (ior 1) absorbing spheres under a white sky:
/// along each ray the transmittance is the product of the outer medium's over
/// its two shell segments and the inner medium's over the inner chord.
fn nested_volumes() -> Scene {
    Scene {
        name: "nested absorbing volumes".into(),
        meshes: vec![
            sphere(NESTED_OUTER.0 as f32, 0),
            sphere(NESTED_INNER.0 as f32, 1),
        ],
        instances: vec![instance(0, Mat4::IDENTITY), instance(1, Mat4::IDENTITY)],
        materials: vec![
            clear_volume("outer", 1.0, 0.3, NESTED_OUTER.1 as f32),
            clear_volume("inner", 1.0, 0.0, NESTED_INNER.1 as f32),
        ],
        cameras: vec![nested_camera()],
        env: Some(EnvMap::constant([1.0, 1.0, 1.0])),
        ..Default::default()
    }
}

fn nested_transmittance(shot: &Shot) -> Result<(), String> {
    let want = analytic_image(&nested_camera(), (shot.width, shot.height), |o, d| {
        let outer = chord(o, d, glam::DVec3::ZERO, NESTED_OUTER.0)?;
        let inner = chord(o, d, glam::DVec3::ZERO, NESTED_INNER.0)?;
        Some((NESTED_OUTER.1.ln() * (outer - inner) + NESTED_INNER.1.ln() * inner).exp())
    });
    matches_analytic(shot, &want, 0.02)
}

// --- glass around an index-matched sphere ----------------------------------------
fn glass_sphere_on_floor(inner: bool) -> Scene {
    let mut s = lit_floor();
    s.materials.push(clear_volume("glass", 1.5, 0.0, 1.0));
    s.meshes.push(sphere(0.5, 1));
    s.instances.push(instance(
        1,
        Mat4::from_translation(Vec3::new(0.0, 0.5, 0.0)),
    ));
    if inner {
        s.materials
            .push(clear_volume("index-matched core", 1.5, 0.4, 1.0));
        s.meshes.push(sphere(0.25, 2));
        s.instances.push(instance(
            2,
            Mat4::from_translation(Vec3::new(0.05, 0.5, 0.0)),
        ));
    }
    s
}

fn store_glass(shot: &Shot) -> Result<(), String> {
    store("glass sphere", shot)
}

fn same_as_glass(shot: &Shot) -> Result<(), String> {
    same_as("glass sphere", shot, 0.01, 0.05)
}

// --- a white furnace of overlapping glass -----------------------------------------
fn overlapping_glass_furnace() -> Scene {
    Scene {
        name: "overlapping lossless glass in a white furnace".into(),
        meshes: vec![sphere(0.5, 0)],
        instances: vec![
            instance(0, Mat4::from_translation(Vec3::new(-0.25, 0.0, 0.0))),
            instance(0, Mat4::from_translation(Vec3::new(0.25, 0.1, 0.0))),
        ],
        materials: vec![clear_volume("glass", 1.5, 0.0, 1.0)],
        cameras: vec![Camera::look_at(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, 24.0)],
        env: Some(EnvMap::constant([1.0, 1.0, 1.0])),
        ..Default::default()
    }
}

/// Mean within 1 % of 1 and no 4×4 block below 0.95 at 256 spp (reference
/// mode). Real-time mode's 16 one-sample frames, every mode: the mean within
/// 1 % (primary rays go through the smooth glass, so what TAA accumulates is
/// the furnace's own white, not a raw one-sample glass signal: that was
/// +4.9 % with TAA alone), blocks down to 0.92 (noise).
fn furnace_is_white(shot: &Shot) -> Result<(), String> {
    let m = mean(&shot.pixels);
    let lowest = block_means(shot).into_iter().fold(f64::MAX, f64::min);
    println!(
        "    {}: mean {m:.4} (1 is right), darkest 4×4 block {lowest:.4}",
        shot.mode
    );
    let (mean_tol, block_min) = match shot.mode.as_str() {
        "reference" => (0.01, 0.95),
        _ => (0.01, 0.92),
    };
    if (m - 1.0).abs() > mean_tol {
        return Err(format!(
            "mean {m:.4} where 1 is right (bound {} %)",
            mean_tol * 100.0
        ));
    }
    if lowest < block_min {
        return Err(format!("a 4×4 block at {lowest:.4} (bound {block_min})"));
    }
    Ok(())
}

// --- ior 1 and ior 0 ----------------------------------------------------------------
fn lit_floor() -> Scene {
    Scene {
        name: "lit floor".into(),
        meshes: vec![plane("floor", 3.0, 0)],
        instances: vec![instance(0, Mat4::IDENTITY)],
        materials: vec![Material::lambert("grey", Vec3::splat(0.5))],
        lights: vec![PunctualLight {
            kind: vk_denoise::scene::LightKind::Directional,
            radiance: Vec3::splat(3.0),
            position: Vec3::ZERO,
            direction: Vec3::new(0.3, -1.0, 0.2).normalize(),
            range: None,
        }],
        cameras: vec![Camera::look_at(
            Vec3::new(0.0, 1.6, 1.8),
            Vec3::new(0.0, 0.3, 0.0),
            45.0,
        )],
        env: Some(EnvMap::constant([0.2, 0.25, 0.3])),
        ..Default::default()
    }
}

fn with_sphere(material: Material) -> Scene {
    let mut s = lit_floor();
    s.materials.push(material);
    s.meshes.push(sphere(0.4, 1));
    s.instances.push(instance(
        1,
        Mat4::from_translation(Vec3::new(0.0, 0.45, 0.0)),
    ));
    s
}

/// `scene` without its last instance, which is scaled to nothing: its
/// material still counts among the scene's features, so a baseline built so
/// runs the same specialised pipelines as the cases compared with it (one
/// compilation for both; the images then differ by the object alone).
fn without_last(mut scene: Scene) -> Scene {
    if let Some(i) = scene.instances.last_mut() {
        i.transform = Mat4::ZERO;
    }
    scene
}

/// Smooth index-matched glass on the lit floor (its baseline is this scene
/// without the sphere).
fn smooth_ior1_sphere() -> Scene {
    with_sphere(clear_volume("ior 1, smooth", 1.0, 0.0, 1.0))
}

fn store_floor(shot: &Shot) -> Result<(), String> {
    store("floor alone", shot)
}

fn same_as_floor(shot: &Shot) -> Result<(), String> {
    same_as("floor alone", shot, 0.02, 0.05)
}

const IOR0_ROUGHNESS: f32 = 0.35;

fn white_metal() -> Material {
    Material {
        base_color: Vec4::ONE,
        metallic: 1.0,
        roughness: IOR0_ROUGHNESS,
        ..Material::diffuse("white metal", Vec3::ONE)
    }
}

fn ior_zero() -> Material {
    Material {
        base_color: Vec4::new(0.2, 0.5, 0.1, 1.0),
        metallic: 0.0,
        roughness: IOR0_ROUGHNESS,
        ior: 0.0,
        ..Material::diffuse("ior 0", Vec3::ONE)
    }
}

fn store_metal(shot: &Shot) -> Result<(), String> {
    store("white metal", shot)
}

fn same_as_metal(shot: &Shot) -> Result<(), String> {
    same_as("white metal", shot, 0.02, 0.05)
}

// --- sunlight through a smooth thin pane ---------------------------------------------
/// A Lambert floor under the sun straight above, seen from below a pane:
/// direct light only (one bounce), so every pixel is exact.
fn sunlit_floor() -> Scene {
    let mut s = lit_floor();
    s.name = "sunlit floor".into();
    s.lights[0].direction = Vec3::NEG_Y;
    s.cameras = vec![Camera::look_at(Vec3::new(0.0, 1.0, 0.4), Vec3::ZERO, 45.0)];
    s.env = None;
    // Thin-walled (no volume), smooth, IOR 1.5: F(0°) = 0.04.
    s.materials.push(Material {
        name: "thin pane".into(),
        base_color: Vec4::ONE,
        metallic: 0.0,
        roughness: 0.0,
        transmission: 1.0,
        ior: 1.5,
        double_sided: true,
        ..Default::default()
    });
    s.meshes.push(plane("pane", 20.0, 1));
    s.instances.push(instance(
        1,
        Mat4::from_translation(Vec3::new(0.0, 1.5, 0.0)),
    ));
    s
}

fn store_sunlit(shot: &Shot) -> Result<(), String> {
    store("sunlit floor", shot)
}

/// The sun through the pane: (1 - F) base = 0.96 of the floor without it,
/// per 4×4 block within 2 % (a shadow ray that stops at the pane gives 0).
fn through_thin_pane(shot: &Shot) -> Result<(), String> {
    same_as_scaled("sunlit floor", 0.96, shot, 0.01, 0.02)
}

// --- a nanometre emitter ------------------------------------------------------------
const NM_HEIGHT: f64 = 4.0;
const NM_EDGE: f32 = 1e-9;
const NM_RADIANCE: f32 = 1e18;
const NM_ALBEDO: f64 = 0.5;

fn nm_camera() -> Camera {
    Camera::look_at(Vec3::new(0.0, 8.0, 0.0), Vec3::ZERO, 30.0)
}

/// A one-sided triangle 1 nm on a side, facing down 4 m above a Lambert floor:
/// radiance 1e18, i.e. a point-like light of intensity L·A = 0.5 W/sr along
/// its normal; its solid-angle pdf (d² / (A cos θ), above 3e19) squared
/// overflows f32. No other light.
fn nanometre_emitter() -> Scene {
    let e = NM_EDGE;
    let tri = [Vec3::ZERO, Vec3::new(e, 0.0, 0.0), Vec3::new(0.0, 0.0, e)];
    let vertices = tri
        .iter()
        .map(|p| Vertex {
            position: p.to_array(),
            normal: [0.0, -1.0, 0.0],
            ..Default::default()
        })
        .collect();
    Scene {
        name: "nanometre emitter".into(),
        meshes: vec![
            plane("floor", 20.0, 0),
            Mesh {
                name: "emitter".into(),
                primitives: vec![Primitive {
                    vertices,
                    indices: vec![0, 1, 2],
                    material: 1,
                }],
            },
        ],
        instances: vec![
            instance(0, Mat4::IDENTITY),
            instance(
                1,
                Mat4::from_translation(Vec3::new(0.0, NM_HEIGHT as f32, 0.0)),
            ),
        ],
        materials: vec![
            Material::lambert("floor", Vec3::splat(NM_ALBEDO as f32)),
            Material {
                base_color: Vec4::new(0.0, 0.0, 0.0, 1.0),
                emissive: Vec3::splat(NM_RADIANCE),
                double_sided: false,
                ..Material::diffuse("emitter", Vec3::ZERO)
            },
        ],
        cameras: vec![nm_camera()],
        ..Default::default()
    }
}

/// The floor's radiance ρ/π · L A cos θ_l cos θ_f / d² at each pixel.
fn nanometre_irradiance(shot: &Shot) -> Result<(), String> {
    let intensity = NM_RADIANCE as f64 * 0.5 * (NM_EDGE as f64).powi(2);
    let want = analytic_image(&nm_camera(), (shot.width, shot.height), |o, d| {
        if d.y >= 0.0 {
            return Some(0.0);
        }
        let p = o + d * (-o.y / d.y);
        let to_light = glam::DVec3::new(0.0, NM_HEIGHT, 0.0) - p;
        let d2 = to_light.length_squared();
        let cos = NM_HEIGHT / d2.sqrt();
        Some(NM_ALBEDO / std::f64::consts::PI * intensity * cos * cos / d2)
    });
    matches_analytic(shot, &want, 0.02)
}

// --- a texture transform of scale 1e6 -----------------------------------------------
/// The lit floor (a flat Lambert albedo of 0.5) with a black-and-white
/// checkerboard (mean 0.5) repeated `scale` times across it by
/// KHR_texture_transform instead.
fn checker_floor(scale: f32) -> Scene {
    let mut s = lit_floor();
    let n = 64u32;
    let rgba8 = (0..n * n)
        .flat_map(|i| {
            let v = if (i % n + i / n) % 2 == 0 { 255 } else { 0 };
            [v, v, v, 255]
        })
        .collect();
    s.textures.push(Texture {
        name: "checker".into(),
        width: n,
        height: n,
        rgba8,
        srgb: true,
        sampler: SamplerDesc::default(),
    });
    s.materials[0] = Material {
        base_color_texture: Some(TextureRef {
            texture: 0,
            texcoord: 0,
            transform: [scale, 0.0, 0.0, 0.0, scale, 0.0],
        }),
        ..Material::lambert("checker", Vec3::ONE)
    };
    s
}

/// The mean within 2 % of the flat floor's (blocks within 10 %: reference
/// mode samples the full-resolution checker, whose texel noise remains at
/// 64 spp).
fn same_as_flat(shot: &Shot) -> Result<(), String> {
    same_as("floor alone", shot, 0.02, 0.10)
}

// --- Cornell boxes far from the file's origin ---------------------------------------
/// The shared Cornell box file with its nodes put under a parent node of
/// uniform `scale` at `offset` (the file's doubles), written beside a copy
/// of its buffer and imported: the radiance of an emitter-lit box does not
/// change with scale or place. None without ../shared.
fn placed_cornell(scale: f64, offset: [f64; 3]) -> Option<Scene> {
    let shared = crate::common::shared_dir()?;
    let src = shared.join("scenes/CornellBox");
    let text = std::fs::read_to_string(src.join("cornell_box.gltf")).ok()?;
    let mut json: serde_json::Value = serde_json::from_str(&text).ok()?;
    let nodes = json["nodes"].as_array_mut()?;
    let children: Vec<usize> = (0..nodes.len()).collect();
    nodes.push(serde_json::json!({
        "name": "placed",
        "translation": offset,
        "scale": [scale, scale, scale],
        "children": children,
    }));
    let parent = nodes.len() - 1;
    json["scenes"][0]["nodes"] = serde_json::json!([parent]);
    let dir = crate::common::temp_dir(&format!("cornell-{scale:e}-{}", offset[0]));
    std::fs::copy(src.join("cornell_box.bin"), dir.join("cornell_box.bin")).ok()?;
    let path = dir.join("cornell_box.gltf");
    std::fs::write(&path, serde_json::to_string(&json).ok()?).ok()?;
    vk_denoise::scene::load_gltf(&path).ok()
}

fn store_cornell(shot: &Shot) -> Result<(), String> {
    store("Cornell box from the file", shot)
}

/// Mean within 2 % and HDR-FLIP at most 0.12 against the unit box (same seed).
fn same_as_unit_cornell(shot: &Shot) -> Result<(), String> {
    let base = baseline("Cornell box from the file", &shot.mode)?;
    let image = |pixels: Vec<[f32; 3]>| vk_denoise::image_io::RgbImage {
        width: shot.width,
        height: shot.height,
        pixels,
    };
    let (m, mb) = (mean(&shot.pixels), mean(&base));
    let flip = vk_denoise::metrics::hdr_flip(&image(shot.pixels.clone()), &image(base));
    println!(
        "    {}: mean {:+.2} % against the unit box, HDR-FLIP {flip:.4}",
        shot.mode,
        (m / mb - 1.0) * 100.0
    );
    if (m / mb - 1.0).abs() > 0.02 {
        return Err(format!(
            "mean {:+.2} % off the unit box (bound 2 %)",
            (m / mb - 1.0) * 100.0
        ));
    }
    if flip > 0.12 {
        return Err(format!(
            "HDR-FLIP {flip:.4} against the unit box (bound 0.12)"
        ));
    }
    Ok(())
}

// --- a 1e6 m ground triangle beside a 1 cm object ---------------------------------------
const GROUND_TILT_DEG: f64 = 5.0;

/// A point of the tilted ground plane (rotated about x), in f64.
fn on_ground(x: f64, h: f64, z: f64) -> Vec3 {
    let (s, c) = GROUND_TILT_DEG.to_radians().sin_cos();
    glam::DVec3::new(x, c * h - s * z, s * h + c * z).as_vec3()
}

/// A 1 cm sphere resting on a ground tilted by 5°, under a sun and a sky: the
/// ground one triangle 2e6 m across whose vertices carry the tilt (so the
/// interpolated hit point's error is centimetres, normal to the plane), or
/// the same plane as a 4 m patch.
fn ground_beside_a_small_object(huge: bool) -> Scene {
    let mut s = lit_floor();
    let ground = if huge {
        let m = 1e6;
        let tri = [
            on_ground(-m, 0.0, m),
            on_ground(m, 0.0, m),
            on_ground(0.0, 0.0, -m),
        ];
        let n = on_ground(0.0, 1.0, 0.0) - on_ground(0.0, 0.0, 0.0);
        Mesh {
            name: "ground".into(),
            primitives: vec![Primitive {
                vertices: tri
                    .iter()
                    .map(|p| Vertex {
                        position: p.to_array(),
                        normal: n.normalize().to_array(),
                        ..Default::default()
                    })
                    .collect(),
                indices: vec![0, 1, 2],
                material: 0,
            }],
        }
    } else {
        plane("ground", 2.0, 0)
    };
    let tilt = Mat4::from_rotation_x((GROUND_TILT_DEG as f32).to_radians());
    s.meshes = vec![ground, sphere(0.005, 1)];
    s.instances = vec![
        instance(0, if huge { Mat4::IDENTITY } else { tilt }),
        instance(1, Mat4::from_translation(on_ground(0.0, 0.005, 0.0))),
    ];
    s.materials
        .push(Material::diffuse("object", Vec3::new(0.8, 0.3, 0.2)));
    s.cameras = vec![Camera::look_at(
        on_ground(0.0, 0.04, 0.06),
        on_ground(0.0, 0.0, 0.0),
        40.0,
    )];
    s
}

fn store_patch(shot: &Shot) -> Result<(), String> {
    store("tessellated ground", shot)
}

/// The mean within 2 % of the tessellated ground's (+1.2 % measured; −47 %
/// with offsets from |p| alone: the ground shadowed itself). Blocks are not
/// bounded: the interpolated hit point itself is centimetres off on the huge
/// triangle, which moves the object's contact shadow (worst 4×4 block 27 %).
fn same_as_patch(shot: &Shot) -> Result<(), String> {
    same_as("tessellated ground", shot, 0.02, f64::INFINITY)
}

/// The corner cases, baselines before the cases that compare with them.
pub(crate) fn cases() -> Vec<Case> {
    let small = Frame {
        width: 24,
        height: 24,
        spp: 64,
        bounces: 16,
    };
    // Direct light only: one bounce.
    let direct = Frame {
        width: 24,
        height: 24,
        spp: 16,
        bounces: 1,
    };
    let converge = Script::Converge(REALTIME_FRAMES);
    let case = |name, scene, frame, check: fn(&Shot) -> Result<(), String>| Case {
        name,
        scene,
        frame,
        check: Some(check),
        script: converge,
    };
    let mut v = vec![
        case(
            "nested absorbing volumes: product of transmittances",
            nested_volumes(),
            Frame {
                width: 32,
                height: 32,
                spp: 16,
                bounces: 8,
            },
            nested_transmittance,
        ),
        case(
            "glass sphere (baseline)",
            glass_sphere_on_floor(false),
            small,
            store_glass,
        ),
        case(
            "index-matched sphere inside glass of the same ior",
            glass_sphere_on_floor(true),
            small,
            same_as_glass,
        ),
        case(
            "overlapping lossless glass in a white furnace",
            overlapping_glass_furnace(),
            Frame {
                width: 24,
                height: 24,
                spp: 256,
                bounces: 64,
            },
            furnace_is_white,
        ),
        case(
            "floor alone (baseline)",
            without_last(smooth_ior1_sphere()),
            small,
            store_floor,
        ),
        case(
            "smooth ior-1 glass: as if absent",
            smooth_ior1_sphere(),
            small,
            same_as_floor,
        ),
        case(
            "rough ior-1 glass: as if absent",
            with_sphere(clear_volume("ior 1, rough", 1.0, 0.6, 1.0)),
            small,
            same_as_floor,
        ),
        case(
            "white metal sphere (baseline)",
            with_sphere(white_metal()),
            small,
            store_metal,
        ),
        case(
            "ior 0: a white metal",
            with_sphere(ior_zero()),
            small,
            same_as_metal,
        ),
        case(
            "ground as a 4 m patch (baseline)",
            ground_beside_a_small_object(false),
            small,
            store_patch,
        ),
        case(
            "1e6 m tilted ground triangle beside a 1 cm object",
            ground_beside_a_small_object(true),
            small,
            same_as_patch,
        ),
        case(
            "texture transform of scale 1e6: the flat albedo",
            checker_floor(1e6),
            small,
            same_as_flat,
        ),
        case(
            "sunlit floor (baseline)",
            without_last(sunlit_floor()),
            direct,
            store_sunlit,
        ),
        case(
            "the sun through a smooth thin-walled pane: (1 - F) base",
            sunlit_floor(),
            direct,
            through_thin_pane,
        ),
        case(
            "nanometre emitter of finite intensity",
            nanometre_emitter(),
            Frame {
                width: 32,
                height: 32,
                spp: 64,
                bounces: 4,
            },
            nanometre_irradiance,
        ),
    ];
    let cornell = Frame {
        width: 32,
        height: 32,
        spp: 64,
        bounces: 8,
    };
    let placed = [
        (
            "Cornell box from the file (baseline)",
            1.0,
            [0.0; 3],
            store_cornell as fn(&Shot) -> Result<(), String>,
        ),
        (
            "Cornell box file: ×1e-3 at 1e3 m",
            1e-3,
            [1e3, 0.0, 0.0],
            same_as_unit_cornell,
        ),
        (
            "Cornell box file: ×3e-5 at 7e4 m",
            3e-5,
            [7e4, 1e3, -2e4],
            same_as_unit_cornell,
        ),
        (
            "Cornell box file: ×1 at 1e5 m",
            1.0,
            [1e5, 0.0, 1e5],
            same_as_unit_cornell,
        ),
    ];
    for (name, scale, offset, check) in placed {
        if let Some(scene) = placed_cornell(scale, offset) {
            v.push(case(name, scene, cornell, check));
        }
    }
    v
}
