//! Hard cases stay numerically stable. Each case is a scene built here, at
//! the edge of what a path tracer meets: grazing views, degenerate geometry,
//! extreme scales and lights, zero and one material parameters, odd image
//! sizes and sample counts. Every case renders in reference mode and in
//! real-time mode with no denoiser, reblur and relax, under the NaN watch,
//! and must give: no dropped (non-finite) reference sample, no NaN/Inf/
//! negative texel in any watched image of any pass, no sanitised texel, no
//! validation error, and its known answer where it has one.
use crate::common;

use glam::{Mat4, Vec3};
use std::sync::Arc;
use vk_denoise::denoise::DenoiserSettings;
use vk_denoise::gpu::GpuContext;
use vk_denoise::render::{
    render_reference, GpuScene, RealtimeRenderer, RealtimeSettings, RenderOutput, RenderSettings,
    SceneFeatures, Signal,
};
use vk_denoise::scene::procedural::{plane, uv_sphere};
use vk_denoise::scene::{
    AlphaMode, Camera, EnvMap, Instance, LightKind, Material, Mesh, Primitive, PunctualLight,
    SamplerDesc, Scene, Texture, TextureRef, Vertex, IDENTITY_UV_TRANSFORM,
};

/// Frame options of a case.
#[derive(Clone, Copy)]
pub(crate) struct Frame {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub bounces: u32,
}

const SMALL: Frame = Frame {
    width: 24,
    height: 24,
    spp: 16,
    bounces: 8,
};

/// A case's known answer, checked on an image of one mode.
pub(crate) type Check = fn(&Shot) -> Result<(), String>;

/// An image a check looks at: reference mode's, or real-time mode's displayed
/// frame (linear, after TAA) at the end of its script.
pub(crate) struct Shot {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 3]>,
    /// "reference", or "real-time, " and the denoiser.
    pub mode: String,
}

/// What the real-time run does between its frames.
#[derive(Clone, Copy)]
pub(crate) enum Script {
    /// Two frames from the scene's camera.
    Still,
    /// This many frames from the scene's camera, and the case's known answer
    /// checked on the last displayed frame too (reference mode's alone
    /// otherwise).
    Converge(u32),
    /// Four frames, each from a camera far from the last (no history reset:
    /// every texel is disoccluded).
    CameraCutEveryFrame,
    /// Four frames with the denoisers' and TAA's history reset before each.
    HistoryResetEveryFrame,
    /// One frame at each animation time (seconds), the instances moved there.
    AnimationAt(&'static [f32]),
}

pub(crate) struct Case {
    pub name: &'static str,
    pub scene: Scene,
    pub frame: Frame,
    pub check: Option<Check>,
    pub script: Script,
}

impl Case {
    /// A baseline (named "… (baseline)") stores an image or a figure that
    /// other cases compare with: baselines run first, as a phase of their own.
    pub fn is_baseline(&self) -> bool {
        self.name.ends_with("(baseline)")
    }
}

pub(crate) fn instance(mesh: usize, transform: Mat4) -> Instance {
    Instance {
        mesh,
        transform,
        name: format!("instance of mesh {mesh}"),
        node: None,
    }
}

fn sun(direction: Vec3, illuminance: f32) -> PunctualLight {
    PunctualLight {
        kind: LightKind::Directional,
        radiance: Vec3::splat(illuminance),
        position: Vec3::ZERO,
        direction: direction.normalize(),
        range: None,
    }
}

fn point(position: Vec3, intensity: f32) -> PunctualLight {
    PunctualLight {
        kind: LightKind::Point,
        radiance: Vec3::splat(intensity),
        position,
        direction: Vec3::NEG_Y,
        range: None,
    }
}

fn grey() -> Material {
    Material::diffuse("grey", Vec3::splat(0.5))
}

/// A mesh of explicit triangles with face normals.
fn triangles(name: &str, tris: &[[Vec3; 3]], material: u32) -> Mesh {
    let mut vertices = Vec::new();
    let mut indices = Vec::new();
    for t in tris {
        let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or(Vec3::Y);
        for p in t {
            indices.push(vertices.len() as u32);
            vertices.push(Vertex {
                position: p.to_array(),
                normal: n.to_array(),
                ..Default::default()
            });
        }
    }
    Mesh {
        name: name.into(),
        primitives: vec![Primitive {
            vertices,
            indices,
            material,
        }],
    }
}

/// A floor lit by a sun and a sky, seen from above at 45°: the base of many
/// cases. `scale` and `offset` move the whole scene (camera included).
fn lit_floor(scale: f32, offset: Vec3) -> Scene {
    Scene {
        name: format!("lit floor ×{scale} at {offset}"),
        meshes: vec![plane("floor", 2.0 * scale, 0)],
        instances: vec![instance(0, Mat4::from_translation(offset))],
        materials: vec![grey()],
        lights: vec![sun(Vec3::new(0.3, -1.0, 0.2), 3.0)],
        cameras: vec![Camera::look_at(
            offset + Vec3::new(0.0, 1.5, 1.5) * scale,
            offset,
            50.0,
        )],
        env: Some(EnvMap::constant([0.2, 0.25, 0.3])),
        ..Default::default()
    }
}

/// The lit floor seen from steeply above, so that every pixel is floor.
fn lit_floor_from_above(scale: f32, offset: Vec3) -> Scene {
    let mut s = lit_floor(scale, offset);
    s.cameras = vec![Camera::look_at(
        offset + Vec3::new(0.0, 1.5, 0.6) * scale,
        offset,
        40.0,
    )];
    s
}

/// The embedded Cornell box scaled by `scale` and moved by `offset`: radiance
/// does not change, so neither may the image.
fn cornell_moved(scale: f32, offset: Vec3) -> Scene {
    let mut s = vk_denoise::scene::cornell::cornell_box();
    let m = Mat4::from_translation(offset) * Mat4::from_scale(Vec3::splat(scale));
    for i in &mut s.instances {
        i.transform = m * i.transform;
    }
    for c in &mut s.cameras {
        c.position = m.transform_point3(c.position);
    }
    for l in &mut s.lights {
        l.position = m.transform_point3(l.position);
        l.radiance *= scale * scale;
    }
    s.name = format!("Cornell box ×{scale} at {offset}");
    s
}

static CORNELL_MEAN: std::sync::OnceLock<f64> = std::sync::OnceLock::new();

fn mean_luminance(out: &Shot) -> f64 {
    out.pixels
        .iter()
        .map(|p| (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]) as f64)
        .sum::<f64>()
        / out.pixels.len() as f64
}

/// The unit-scale Cornell box: its mean is what the moved ones must match.
fn cornell_unit(out: &Shot) -> Result<(), String> {
    let _ = CORNELL_MEAN.set(mean_luminance(out));
    Ok(())
}

/// Same mean as the unit box within 2 % (same seed: the same samples).
fn cornell_same_as_unit(out: &Shot) -> Result<(), String> {
    // The unit box is a baseline: its phase ended before this case began.
    let Some(&unit) = CORNELL_MEAN.get() else {
        return Err("the unit-scale box gave no mean (did it fail?)".into());
    };
    let m = mean_luminance(out);
    let rel = m / unit - 1.0;
    println!(
        "    mean {m:.5} vs unit scale {unit:.5}: {:+.2} %",
        rel * 100.0
    );
    if rel.abs() <= 0.02 {
        Ok(())
    } else {
        Err(format!("mean {:+.1} % off the unit-scale box", rel * 100.0))
    }
}

/// Share of floor pixels darker than half the median: shadow acne (or rays
/// that leak through) on a plane every pixel of which is lit.
fn dark_fraction(out: &Shot) -> f64 {
    let mut lum: Vec<f32> = out
        .pixels
        .iter()
        .map(|p| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
        .collect();
    lum.sort_by(f32::total_cmp);
    let median = lum[lum.len() / 2];
    lum.iter().filter(|l| **l < 0.5 * median).count() as f64 / lum.len() as f64
}

fn no_acne(out: &Shot) -> Result<(), String> {
    let f = dark_fraction(out);
    println!("    dark fraction of the lit floor: {:.4} %", f * 100.0);
    if f <= 0.001 {
        Ok(())
    } else {
        Err(format!(
            "{:.3} % of the lit floor is dark (acne or leaks)",
            f * 100.0
        ))
    }
}

const RADIOSITY_LE: f32 = 0.1;
const RADIOSITY_RHO: f32 = 0.5;

/// Every pixel of the closed glowing box: Le / (1 − ρ); the image mean within 1 %.
fn radiosity(out: &Shot) -> Result<(), String> {
    let want = (RADIOSITY_LE / (1.0 - RADIOSITY_RHO)) as f64;
    let got = out
        .pixels
        .iter()
        .flat_map(|p| p.iter())
        .map(|c| *c as f64)
        .sum::<f64>()
        / (3 * out.pixels.len()) as f64;
    println!(
        "    radiance {got:.5}, analytic Le/(1−ρ) = {want:.5} ({:+.2} %)",
        (got / want - 1.0) * 100.0
    );
    if (got / want - 1.0).abs() <= 0.01 {
        Ok(())
    } else {
        Err(format!("radiance {got} against the analytic {want}"))
    }
}

fn exactly_black(out: &Shot) -> Result<(), String> {
    match out.pixels.iter().find(|p| p.iter().any(|c| *c != 0.0)) {
        None => Ok(()),
        Some(p) => Err(format!("a scene with no light has a pixel {p:?}")),
    }
}

fn some_light(out: &Shot) -> Result<(), String> {
    let sum: f64 = out
        .pixels
        .iter()
        .flat_map(|p| p.iter())
        .map(|c| *c as f64)
        .sum();
    if sum > 0.0 {
        Ok(())
    } else {
        Err("the image is black".into())
    }
}

/// The cases (≥ 30), each named for what it stresses.
fn cases() -> Vec<Case> {
    let mut v = Vec::new();
    let mut add = |name, scene, frame, check| {
        v.push(Case {
            name,
            scene,
            frame,
            check,
            script: Script::Still,
        })
    };
    // --- geometry ---
    {
        // The view 89.9° from the floor's normal.
        let mut s = lit_floor(1.0, Vec3::ZERO);
        let a = 89.9f32.to_radians();
        s.cameras = vec![Camera::look_at(
            Vec3::new(0.0, 3.0 * a.cos(), 3.0 * a.sin()),
            Vec3::ZERO,
            30.0,
        )];
        add("grazing camera", s, SMALL, None);
    }
    {
        // A closed box of six inward-facing walls with a point light inside.
        let mut s = Scene {
            name: "camera inside a closed box".into(),
            materials: vec![grey()],
            lights: vec![point(Vec3::new(0.3, 0.5, 0.2), 5.0)],
            cameras: vec![Camera::look_at(Vec3::ZERO, Vec3::new(1.0, -0.3, 0.5), 90.0)],
            ..Default::default()
        };
        s.meshes.push(plane("wall", 1.0, 0));
        let faces = [
            Mat4::from_translation(Vec3::new(0.0, -1.0, 0.0)),
            Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0))
                * Mat4::from_rotation_x(std::f32::consts::PI),
            Mat4::from_translation(Vec3::new(1.0, 0.0, 0.0))
                * Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2),
            Mat4::from_translation(Vec3::new(-1.0, 0.0, 0.0))
                * Mat4::from_rotation_z(-std::f32::consts::FRAC_PI_2),
            Mat4::from_translation(Vec3::new(0.0, 0.0, 1.0))
                * Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2),
            Mat4::from_translation(Vec3::new(0.0, 0.0, -1.0))
                * Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2),
        ];
        s.instances = faces.iter().map(|t| instance(0, *t)).collect();
        add(
            "camera inside a closed box",
            s.clone(),
            SMALL,
            Some(some_light),
        );
        // The same box with every wall emitting Le and reflecting ρ: radiance
        // is Le / (1 − ρ) everywhere (the radiosity equation's closed form).
        s.lights.clear();
        s.materials = vec![Material {
            emissive: Vec3::splat(RADIOSITY_LE),
            ..Material::lambert("glowing wall", Vec3::splat(RADIOSITY_RHO))
        }];
        s.name = "closed emissive Lambert box".into();
        let frame = Frame {
            width: 16,
            height: 16,
            spp: 256,
            bounces: 64,
        };
        add("closed emissive box: radiosity", s, frame, Some(radiosity));
    }
    {
        // Two coincident quads with different materials (z-fighting).
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.materials
            .push(Material::diffuse("red", Vec3::new(0.8, 0.1, 0.1)));
        s.meshes.push(plane("twin", 2.0, 1));
        s.instances.push(instance(1, Mat4::IDENTITY));
        add("coincident quads", s, SMALL, None);
    }
    {
        // Degenerate (zero-area, repeated-vertex, collinear) and sliver
        // triangles among good ones.
        let mut s = lit_floor(1.0, Vec3::ZERO);
        let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        s.meshes.push(triangles(
            "degenerate",
            &[
                [p(0.0, 0.5, 0.0), p(0.0, 0.5, 0.0), p(0.0, 0.5, 0.0)],
                [p(-1.0, 0.5, 0.0), p(0.0, 0.5, 0.0), p(1.0, 0.5, 0.0)],
                [
                    p(-1.0, 0.3, -0.5),
                    p(1.0, 0.3, -0.5),
                    p(0.0, 0.3 + 1e-7, -0.5),
                ],
                [p(-1.0, 0.2, 0.0), p(1.0, 0.2, 1e-6), p(1.0, 0.2, 0.0)],
                [p(-0.5, 0.4, -0.5), p(0.5, 0.4, -0.5), p(0.0, 0.4, 0.5)],
            ],
            0,
        ));
        s.instances.push(instance(1, Mat4::IDENTITY));
        add("degenerate and sliver triangles", s, SMALL, None);
    }
    {
        // About a million triangles in one mesh.
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.meshes.push(uv_sphere("dense sphere", 0.5, 708, 708, 0));
        s.instances.push(instance(
            1,
            Mat4::from_translation(Vec3::new(0.0, 0.5, 0.0)),
        ));
        add("a million triangles", s, SMALL, None);
    }
    {
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.meshes.push(uv_sphere("sphere", 0.4, 16, 32, 0));
        s.instances.push(instance(
            1,
            Mat4::from_translation(Vec3::new(0.0, 0.4, 0.0))
                * Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
        ));
        add("mirrored (negative scale) instance", s, SMALL, None);
    }
    {
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.meshes.push(uv_sphere("sphere", 0.4, 16, 32, 0));
        s.instances.push(instance(1, Mat4::from_scale(Vec3::ZERO)));
        add("zero-scale instance", s, SMALL, None);
    }
    add(
        "floor 1e-4 m across: acne",
        lit_floor_from_above(1e-4, Vec3::ZERO),
        SMALL,
        Some(no_acne),
    );
    add(
        "floor 1e4 m across: acne",
        lit_floor_from_above(1e4, Vec3::ZERO),
        SMALL,
        Some(no_acne),
    );
    add(
        "floor 1e5 m from the origin: acne",
        lit_floor_from_above(1.0, Vec3::new(1e5, 0.0, 0.0)),
        SMALL,
        Some(no_acne),
    );
    let cornell_frame = Frame {
        width: 32,
        height: 32,
        spp: 64,
        bounces: 8,
    };
    add(
        "Cornell box at unit scale (baseline)",
        cornell_moved(1.0, Vec3::ZERO),
        cornell_frame,
        Some(cornell_unit),
    );
    add(
        "Cornell box ×1e-4",
        cornell_moved(1e-4, Vec3::ZERO),
        cornell_frame,
        Some(cornell_same_as_unit),
    );
    add(
        "Cornell box ×1e4",
        cornell_moved(1e4, Vec3::ZERO),
        cornell_frame,
        Some(cornell_same_as_unit),
    );
    // 1e5 m from the origin a float's step is 7.8 mm and the 256-ulp offset
    // 2 m: traced in world coordinates the blocks' faces darkened (-9.4 %).
    // The GPU now works relative to the scene's render origin.
    add(
        "Cornell box 1e5 m from the origin",
        cornell_moved(1.0, Vec3::new(1e5, 0.0, 0.0)),
        cornell_frame,
        Some(cornell_same_as_unit),
    );
    add(
        "Cornell box 1e5 m from the origin on every axis",
        cornell_moved(1.0, Vec3::new(1e5, -1e5, 1e5)),
        cornell_frame,
        Some(cornell_same_as_unit),
    );
    // --- materials ---
    let sphere_with = |name: &'static str, m: Material| {
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.materials.push(m);
        s.meshes.push(uv_sphere("sphere", 0.5, 24, 48, 1));
        s.instances.push(instance(
            1,
            Mat4::from_translation(Vec3::new(0.0, 0.5, 0.0)),
        ));
        s.name = name.into();
        s
    };
    let mat = |metallic: f32, roughness: f32, color: f32| Material {
        name: "test".into(),
        base_color: Vec3::splat(color).extend(1.0),
        metallic,
        roughness,
        ..Default::default()
    };
    add(
        "roughness 0 dielectric",
        sphere_with("r0 dielectric", mat(0.0, 0.0, 0.8)),
        SMALL,
        None,
    );
    add(
        "roughness 0 metal 0.98 (not PSR)",
        sphere_with("r0 metal", mat(0.98, 0.0, 0.9)),
        SMALL,
        None,
    );
    add(
        "roughness 1 metal",
        sphere_with("r1 metal", mat(1.0, 1.0, 0.9)),
        SMALL,
        None,
    );
    add(
        "base colour 0",
        sphere_with("black", mat(0.0, 0.5, 0.0)),
        SMALL,
        None,
    );
    add(
        "base colour 1 metal",
        sphere_with("white metal", mat(1.0, 0.3, 1.0)),
        SMALL,
        None,
    );
    add(
        "metallic 0.5",
        sphere_with("half metal", mat(0.5, 0.4, 0.7)),
        SMALL,
        None,
    );
    {
        // Shading normals tilted below the geometric horizon: vertex normals
        // that lean 80° away from the faces.
        let mut s = lit_floor(1.0, Vec3::ZERO);
        let mut m = uv_sphere("tilted", 0.5, 16, 32, 0);
        for v in &mut m.primitives[0].vertices {
            let n = Vec3::from(v.normal);
            let t = n.cross(Vec3::Y).normalize_or(Vec3::X);
            v.normal = (n * 0.17 + t * 0.98).normalize().to_array();
        }
        s.meshes.push(m);
        s.instances.push(instance(
            1,
            Mat4::from_translation(Vec3::new(0.0, 0.5, 0.0)),
        ));
        add("shading normals below the horizon", s, SMALL, None);
    }
    {
        // A normal-mapped sphere without tangents, given MikkTSpace's across
        // its UV seam (u = 0 and u = 1 meet), the map tilting normals 60°.
        let mut m = uv_sphere("seamed", 0.5, 16, 32, 1);
        assert!(m.primitives[0].generate_tangents(0), "MikkTSpace ran");
        add(
            "normal map across a UV seam, generated tangents",
            normal_mapped(m, mat(0.0, 0.4, 0.6)),
            SMALL,
            None,
        );
        // The same map on a mesh whose tangents are all zero (none given,
        // none generated): the renderer must fall back, not divide by zero.
        add(
            "normal map on a tangent-less mesh",
            normal_mapped(
                uv_sphere("tangent-less", 0.5, 16, 32, 1),
                mat(0.0, 0.4, 0.6),
            ),
            SMALL,
            None,
        );
    }
    {
        // Alpha mask with alpha exactly at the cutoff.
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.materials.push(Material {
            base_color: Vec3::splat(0.7).extend(0.5),
            alpha_mode: AlphaMode::Mask,
            alpha_cutoff: 0.5,
            ..mat(0.0, 0.5, 0.7)
        });
        s.meshes.push(plane("cutout", 0.6, 1));
        s.instances.push(instance(
            1,
            Mat4::from_translation(Vec3::new(0.0, 0.5, 0.0)),
        ));
        add("alpha exactly at the cutoff", s, SMALL, None);
    }
    // --- lights ---
    {
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.lights = vec![point(
            Vec3::new(0.0, 1e-3, 0.0),
            1e6 / (4.0 * std::f32::consts::PI),
        )];
        add("1e6 W point light 1 mm above the floor", s, SMALL, None);
    }
    {
        // Zero-area and zero-power emissive triangles.
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.materials.push(Material {
            emissive: Vec3::splat(5.0),
            ..grey()
        });
        s.materials.push(Material {
            emissive: Vec3::ZERO,
            ..grey()
        });
        let p = Vec3::new(0.0, 0.5, 0.0);
        let mut m = triangles("zero-area emitter", &[[p, p, p]], 1);
        m.primitives.push(
            triangles(
                "dark emitter",
                &[[
                    Vec3::new(-0.5, 0.6, 0.0),
                    Vec3::new(0.5, 0.6, 0.0),
                    Vec3::new(0.0, 0.6, 0.5),
                ]],
                2,
            )
            .primitives
            .remove(0),
        );
        s.meshes.push(m);
        s.instances.push(instance(1, Mat4::IDENTITY));
        add("zero-area and zero-power emitters", s, SMALL, None);
    }
    {
        // 10 000 small emissive triangles.
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.materials.push(Material {
            emissive: Vec3::new(2.0, 1.5, 1.0),
            ..grey()
        });
        let mut tris = Vec::new();
        for i in 0..100 {
            for j in 0..100 {
                let o = Vec3::new(-1.0 + 0.02 * i as f32, 1.0, -1.0 + 0.02 * j as f32);
                tris.push([
                    o,
                    o + Vec3::new(0.015, 0.0, 0.0),
                    o + Vec3::new(0.0, 0.0, 0.015),
                ]);
            }
        }
        s.meshes.push(triangles("emitters", &tris, 1));
        s.instances.push(instance(1, Mat4::IDENTITY));
        add("10 000 emissive triangles", s, SMALL, Some(some_light));
    }
    {
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.lights = vec![PunctualLight {
            kind: LightKind::Spot {
                inner_cone: 0.4,
                outer_cone: 0.4,
            },
            radiance: Vec3::splat(20.0),
            position: Vec3::new(0.0, 1.0, 0.0),
            direction: Vec3::NEG_Y,
            range: None,
        }];
        add("spot light with inner = outer", s, SMALL, None);
    }
    {
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.lights = vec![sun(Vec3::new(1.0, -1e-4, 0.0), 3.0)];
        add("directional light grazing the floor", s, SMALL, None);
    }
    {
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.lights.clear();
        s.env = None;
        add("no light at all", s, SMALL, Some(exactly_black));
    }
    {
        // A 5e4 peak texel (a sun) in a full-resolution sky, not box-filtered.
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.lights.clear();
        let (w, h) = (512u32, 256u32);
        let mut texels = vec![[0.3f32, 0.4, 0.5, 1.0]; (w * h) as usize];
        texels[(40 * w + 100) as usize] = [5e4, 4.5e4, 4e4, 1.0];
        s.env = Some(EnvMap {
            width: w,
            height: h,
            texels,
        });
        add("env map with a 5e4 sun texel", s, SMALL, Some(some_light));
    }
    {
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.lights.clear();
        s.env = Some(EnvMap::constant([0.0, 0.0, 0.0]));
        add("constant black env map", s, SMALL, Some(exactly_black));
    }
    {
        let mut s = lit_floor(1.0, Vec3::ZERO);
        s.env = Some(EnvMap {
            width: 1,
            height: 1,
            texels: vec![[0.5, 0.6, 0.7, 1.0]],
        });
        add("1×1 env map", s, SMALL, Some(some_light));
    }
    // --- frames ---
    let frame = |width, height, spp, bounces| Frame {
        width,
        height,
        spp,
        bounces,
    };
    let base = || lit_floor(1.0, Vec3::ZERO);
    add("1×1 image", base(), frame(1, 1, 16, 8), None);
    add("3×7 image", base(), frame(3, 7, 16, 8), None);
    add("4097×1 image", base(), frame(4097, 1, 4, 8), None);
    add("1 spp", base(), frame(24, 24, 1, 8), None);
    add("10 000 spp", base(), frame(4, 4, 10_000, 8), None);
    add("max bounces 0", base(), frame(24, 24, 16, 0), None);
    add("max bounces 1", base(), frame(24, 24, 16, 1), None);
    // --- real-time sequences ---
    let mut scripted = |name, scene, script| {
        v.push(Case {
            name,
            scene,
            frame: SMALL,
            check: None,
            script,
        })
    };
    scripted(
        "a camera cut every frame",
        sphere_on_floor(),
        Script::CameraCutEveryFrame,
    );
    scripted(
        "history reset every frame",
        sphere_on_floor(),
        Script::HistoryResetEveryFrame,
    );
    // The clip lasts 1 s; the times run far past its end (f32::MAX included).
    scripted(
        "animation time far past the clip's end",
        animated_sphere(),
        Script::AnimationAt(&[0.0, 0.5, 1.0, 1e4, 1e30, f32::MAX]),
    );
    v.extend(crate::stability_corners::cases());
    v
}

/// `mesh` (material 1) on the lit floor, `material` with the bumpy normal map.
fn normal_mapped(mesh: Mesh, material: Material) -> Scene {
    let mut s = lit_floor(1.0, Vec3::ZERO);
    s.textures.push(bumpy_normal_map());
    s.materials.push(Material {
        normal_texture: Some(TextureRef {
            texture: 0,
            texcoord: 0,
            transform: IDENTITY_UV_TRANSFORM,
        }),
        ..material
    });
    s.meshes.push(mesh);
    s.instances.push(instance(
        1,
        Mat4::from_translation(Vec3::new(0.0, 0.5, 0.0)),
    ));
    s
}

/// A 16×16 tangent-space normal map of bumps tilting the normal up to 60°.
fn bumpy_normal_map() -> Texture {
    let n = 16u32;
    let mut rgba8 = Vec::new();
    for y in 0..n {
        for x in 0..n {
            let a = std::f32::consts::TAU * x as f32 / n as f32;
            let b = std::f32::consts::TAU * y as f32 / n as f32;
            let t = Vec3::new(a.sin(), b.cos(), 0.0) * 60f32.to_radians().sin();
            let d = Vec3::new(t.x, t.y, (1.0 - t.length_squared()).max(0.0).sqrt()).normalize();
            let e = |c: f32| ((c * 0.5 + 0.5) * 255.0).round() as u8;
            rgba8.extend_from_slice(&[e(d.x), e(d.y), e(d.z), 255]);
        }
    }
    Texture {
        name: "bumps".into(),
        width: n,
        height: n,
        rgba8,
        srgb: false,
        sampler: SamplerDesc::default(),
    }
}

/// A glossy sphere on the lit floor.
fn sphere_on_floor() -> Scene {
    let mut s = lit_floor(1.0, Vec3::ZERO);
    s.materials.push(Material {
        metallic: 0.0,
        roughness: 0.3,
        ..Material::diffuse("glossy", Vec3::new(0.8, 0.3, 0.2))
    });
    s.meshes.push(uv_sphere("sphere", 0.4, 16, 32, 1));
    s.instances.push(instance(
        1,
        Mat4::from_translation(Vec3::new(0.0, 0.4, 0.0)),
    ));
    s
}

/// The sphere on its node, sliding 1 m in the clip's one second.
fn animated_sphere() -> Scene {
    use vk_denoise::scene::animation::{Animation, Channel, Interpolation, Node, Values};
    let mut s = sphere_on_floor();
    let start = Vec3::new(-0.5, 0.4, 0.0);
    s.nodes = vec![Node {
        parent: None,
        translation: start,
        rotation: glam::Quat::IDENTITY,
        scale: Vec3::ONE,
    }];
    s.instances[1].node = Some(0);
    s.animations = vec![Animation {
        name: "slide".into(),
        channels: vec![Channel {
            node: 0,
            interpolation: Interpolation::Linear,
            times: vec![0.0, 1.0],
            values: Values::Translation(vec![start, start + Vec3::X]),
        }],
    }];
    s
}

/// Cameras around the scene's target, 120° apart: each frame of a cut
/// sequence sees the scene from somewhere else.
fn cut_cameras(c: &Camera) -> [Camera; 3] {
    let target = c.position + c.forward * 1.5;
    std::array::from_fn(|k| {
        let r = glam::Quat::from_rotation_y(k as f32 * std::f32::consts::TAU / 3.0);
        Camera::look_at(target + r * (c.position - target), target, 50.0)
    })
}

fn check_reference(ctx: &Arc<GpuContext>, case: &Case) -> Result<RenderOutput, String> {
    let camera = case.scene.camera(None).map_err(|e| e.to_string())?;
    let f = case.frame;
    let mut settings = RenderSettings::new(f.width, f.height, f.spp, camera);
    settings.max_bounces = f.bounces;
    let out = render_reference(ctx, &case.scene, &settings, None, &mut |_, _| {})
        .map_err(|e| format!("reference render failed: {e}"))?;
    if out.dropped_samples > 0 {
        return Err(format!(
            "{} non-finite samples dropped",
            out.dropped_samples
        ));
    }
    if let Some(p) = out
        .pixels
        .iter()
        .find(|p| !p.iter().all(|c| c.is_finite() && *c >= 0.0))
    {
        return Err(format!("reference pixel {p:?}"));
    }
    if let Some(check) = case.check {
        check(&Shot {
            width: out.width,
            height: out.height,
            pixels: out.pixels.clone(),
            mode: "reference".into(),
        })?;
    }
    Ok(out)
}

/// The case's real-time renderer, first without a denoiser: the modes run one
/// after another on it (see [`check_realtime`]).
fn realtime_renderer(ctx: &Arc<GpuContext>, case: &Case) -> Result<RealtimeRenderer, String> {
    let s = realtime_settings(ctx, case, None);
    let scene = GpuScene::new(ctx.clone(), &case.scene).map_err(|e| format!("upload: {e}"))?;
    RealtimeRenderer::new(ctx.clone(), scene, None, s).map_err(|e| format!("renderer: {e}"))
}

fn realtime_settings(
    ctx: &GpuContext,
    case: &Case,
    denoiser: Option<DenoiserSettings>,
) -> RealtimeSettings {
    let f = case.frame;
    let mut s = RealtimeSettings::new(f.width, f.height).with_denoiser(denoiser);
    s.max_bounces = f.bounces;
    s.nan_watch = ctx.caps.storage_image_without_format;
    s
}

/// One real-time mode of a case on the case's renderer `r`, switched to
/// `denoiser` and restarted, so that it draws the frames a new renderer with
/// that denoiser would ([`RealtimeRenderer::restart`]); instances an
/// animation script moved go back to their rest pose first. The three modes
/// share the scene upload and the renderer's images.
fn check_realtime(
    ctx: &GpuContext,
    r: &mut RealtimeRenderer,
    case: &Case,
    denoiser: Option<DenoiserSettings>,
) -> Result<(), String> {
    let camera = case.scene.camera(None).map_err(|e| e.to_string())?;
    let f = case.frame;
    let settings = realtime_settings(ctx, case, denoiser);
    r.apply(&settings).map_err(|e| format!("denoiser: {e}"))?;
    if matches!(case.script, Script::AnimationAt(_)) {
        // What a new renderer's scene upload holds.
        let rest: Vec<Mat4> = case.scene.instances.iter().map(|i| i.transform).collect();
        r.scene_mut()
            .and_then(|scene| scene.set_instance_transforms(&rest))
            .map_err(|e| format!("rest pose: {e}"))?;
    }
    r.restart();
    let mut problems = Vec::new();
    let cuts = cut_cameras(&camera);
    let frames: Vec<(Camera, Option<f32>)> = match case.script {
        Script::Still => vec![(camera.clone(), None); 2],
        Script::Converge(n) => vec![(camera.clone(), None); n as usize],
        Script::CameraCutEveryFrame | Script::HistoryResetEveryFrame => {
            (0..4).map(|k| (cuts[k % 3].clone(), None)).collect()
        }
        Script::AnimationAt(times) => times.iter().map(|t| (camera.clone(), Some(*t))).collect(),
    };
    for (frame, (camera, time)) in frames.iter().enumerate() {
        if matches!(case.script, Script::HistoryResetEveryFrame) {
            r.reset_history();
        }
        if let Some(t) = time {
            let transforms = case.scene.instance_transforms_at(*t);
            if transforms.iter().any(|m| !m.is_finite()) {
                problems.push(format!("t = {t}: non-finite instance transform"));
            }
            if *t >= 1.0 && transforms != case.scene.instance_transforms_at(1.0) {
                problems.push(format!("t = {t}: not held at the clip's last key"));
            }
            r.scene_mut()
                .and_then(|scene| scene.set_instance_transforms(&transforms))
                .map_err(|e| format!("t = {t}: {e}"))?;
        }
        let t = r
            .render_frame(camera)
            .map_err(|e| format!("frame {frame}: {e}"))?;
        if t.sanitized > 0 {
            problems.push(format!("frame {frame}: {} texels sanitised", t.sanitized));
        }
        problems.extend(
            t.nan_problems()
                .iter()
                .map(|c| format!("frame {frame}: {c}")),
        );
    }
    let taa = r.read(Signal::Taa).map_err(|e| e.to_string())?;
    if let Some(p) = taa
        .iter()
        .find(|p| !p[..3].iter().all(|c| c.is_finite() && *c >= 0.0))
    {
        problems.push(format!("displayed texel {p:?}"));
    }
    if let (Script::Converge(_), Some(check)) = (case.script, case.check) {
        let shot = Shot {
            width: f.width,
            height: f.height,
            pixels: taa.iter().map(|p| [p[0], p[1], p[2]]).collect(),
            mode: format!(
                "real-time, {}",
                denoiser.map_or("no denoiser", |d| d.name())
            ),
        };
        if let Err(e) = check(&shot) {
            problems.push(e);
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems.join("; "))
    }
}

/// Every mode of one case: the failures, and whether validation complained.
fn check_case(ctx: &Arc<GpuContext>, case: &Case) -> Vec<String> {
    let started = std::time::Instant::now();
    let mut failures = Vec::new();
    if let Err(e) = check_reference(ctx, case) {
        failures.push(format!("{} / reference: {e}", case.name));
    }
    match realtime_renderer(ctx, case) {
        Ok(mut r) => {
            for d in [
                None,
                Some(DenoiserSettings::Reblur(Default::default())),
                Some(DenoiserSettings::Relax(Default::default())),
            ] {
                let mode = d.map_or("no denoiser", |d| d.name());
                if let Err(e) = check_realtime(ctx, &mut r, case, d) {
                    failures.push(format!("{} / real-time, {mode}: {e}", case.name));
                }
            }
        }
        Err(e) => failures.push(format!("{} / real-time: {e}", case.name)),
    }
    println!(
        "{} ({}×{}, {} spp, {} bounces): {:.1} s",
        case.name,
        case.frame.width,
        case.frame.height,
        case.frame.spp,
        case.frame.bounces,
        started.elapsed().as_secs_f64()
    );
    failures
}

/// The cases in groups of the same specialised pipelines (scene features),
/// each with its features, the largest groups first; within a group, the
/// cases' own order. A group of more than a worker's share is split into
/// `workers` parts (a compilation per part buys the parallelism).
fn feature_groups<'a>(cases: &[&'a Case], workers: usize) -> Vec<(SceneFeatures, Vec<&'a Case>)> {
    let mut groups: Vec<(SceneFeatures, Vec<&Case>)> = Vec::new();
    for &case in cases {
        let key = SceneFeatures::of(&case.scene.features());
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, g)) => g.push(case),
            None => groups.push((key, vec![case])),
        }
    }
    let share = cases.len().div_ceil(workers.max(1));
    let mut parts: Vec<(SceneFeatures, Vec<&Case>)> = Vec::new();
    for (key, g) in groups {
        if g.len() > share {
            parts.extend(
                g.chunks(g.len().div_ceil(workers))
                    .map(|c| (key, c.to_vec())),
            );
        } else {
            parts.push((key, g));
        }
    }
    parts.sort_by_key(|(_, g)| std::cmp::Reverse(g.len()));
    parts
}

#[test]
fn hard_cases_stay_finite_in_every_mode() {
    let cases = cases();
    assert!(cases.len() >= 30, "only {} cases", cases.len());
    // STABILITY_CASE=text runs only the cases whose name contains it, and
    // the baselines (which the picked cases may compare with).
    let only = std::env::var("STABILITY_CASE").ok();
    let cases: Vec<Case> = cases
        .into_iter()
        .filter(|c| {
            only.as_deref()
                .is_none_or(|o| c.name.contains(o) || c.is_baseline())
        })
        .collect();
    // The cases are small (most 24×24), so one context leaves a core idle
    // while it compiles and records: a worker per core, each with a context
    // of its own. Compiling a scene's specialised pipelines costs more than
    // rendering a case, and a context compiles them once, so a worker takes a
    // whole group of cases with the same scene features at a time. Baselines
    // run first, as a phase of their own, so that a case compares with a
    // finished image and never waits.
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get().min(4));
    let leases: Vec<_> = (0..workers).map(|_| common::gpu()).collect();
    let stop = std::sync::atomic::AtomicBool::new(false);
    // The scene features each worker's context has compiled pipelines for:
    // a worker takes a group it has compiled for before any other, so that
    // a group after the baselines' phase goes where its baseline ran.
    let compiled: Vec<std::sync::Mutex<Vec<SceneFeatures>>> =
        leases.iter().map(|_| Default::default()).collect();
    let mut failures = Vec::new();
    for baselines in [true, false] {
        let phase: Vec<&Case> = cases
            .iter()
            .filter(|c| c.is_baseline() == baselines)
            .collect();
        let queue = std::sync::Mutex::new(feature_groups(&phase, workers));
        let phase_failures: Vec<String> = std::thread::scope(|s| {
            let handles: Vec<_> = leases
                .iter()
                .zip(&compiled)
                .map(|((_, ctx), compiled)| {
                    let (queue, stop) = (&queue, &stop);
                    s.spawn(move || {
                        let mut failures = Vec::new();
                        let mut compiled = compiled.lock().unwrap_or_else(|p| p.into_inner());
                        while !stop.load(std::sync::atomic::Ordering::SeqCst) {
                            let (features, group) = {
                                let mut queue = queue.lock().unwrap_or_else(|p| p.into_inner());
                                let own = queue.iter().position(|(f, _)| compiled.contains(f));
                                match own.or((!queue.is_empty()).then_some(0)) {
                                    Some(i) => queue.remove(i),
                                    None => break,
                                }
                            };
                            if !compiled.contains(&features) {
                                compiled.push(features);
                            }
                            for case in &group {
                                failures.extend(check_case(ctx, case));
                                if ctx.validation_errors() > 0 {
                                    failures.push(format!(
                                        "{}: validation errors (see stderr)",
                                        case.name
                                    ));
                                    // The rest would only repeat it.
                                    stop.store(true, std::sync::atomic::Ordering::SeqCst);
                                    break;
                                }
                            }
                        }
                        failures
                    })
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                .collect()
        });
        failures.extend(phase_failures);
    }
    for (_, ctx) in &leases {
        common::assert_no_validation_errors(ctx);
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
