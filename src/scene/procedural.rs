//! Scenes built in code for tests and benchmarks (furnace spheres, planes).
use super::{Camera, EnvMap, Instance, Material, Mesh, Primitive, Scene, Vertex};
use glam::{Mat4, Vec3};
use std::f32::consts::PI;

/// A UV sphere with smooth normals.
pub fn uv_sphere(name: &str, radius: f32, rings: u32, segments: u32, material: u32) -> Mesh {
    let mut vertices = Vec::new();
    let mut indices = Vec::new();
    for r in 0..=rings {
        let theta = PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = 2.0 * PI * s as f32 / segments as f32;
            let n = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            vertices.push(Vertex {
                position: (n * radius).to_array(),
                normal: n.to_array(),
                uv0: [s as f32 / segments as f32, r as f32 / rings as f32],
                ..Default::default()
            });
        }
    }
    let row = segments + 1;
    for r in 0..rings {
        for s in 0..segments {
            let a = r * row + s;
            let b = a + row;
            if r != 0 {
                indices.extend_from_slice(&[a, a + 1, b]);
            }
            if r != rings - 1 {
                indices.extend_from_slice(&[a + 1, b + 1, b]);
            }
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

/// An axis-aligned square in the XZ plane facing +Y, with UVs over \[0,1\]².
pub fn plane(name: &str, half_size: f32, material: u32) -> Mesh {
    let h = half_size;
    let corners = [[-h, 0.0, -h], [h, 0.0, -h], [h, 0.0, h], [-h, 0.0, h]];
    let uvs = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let vertices = corners
        .iter()
        .zip(uvs)
        .map(|(p, uv)| Vertex {
            position: *p,
            normal: [0.0, 1.0, 0.0],
            uv0: uv,
            uv1: uv,
            ..Default::default()
        })
        .collect();
    Mesh {
        name: name.into(),
        primitives: vec![Primitive {
            vertices,
            indices: vec![0, 2, 1, 0, 3, 2],
            material,
        }],
    }
}

/// White-furnace scene: one Lambert sphere of the given albedo under a
/// uniform environment of radiance 1. Every converged pixel equals albedo
/// on the sphere and 1 on the background.
pub fn furnace(albedo: f32) -> Scene {
    Scene {
        name: format!("white furnace, albedo {albedo}"),
        meshes: vec![uv_sphere("sphere", 1.0, 96, 192, 0)],
        instances: vec![Instance {
            mesh: 0,
            transform: Mat4::IDENTITY,
            name: "sphere".into(),
            node: None,
        }],
        materials: vec![Material::lambert("lambert", Vec3::splat(albedo))],
        cameras: vec![Camera::look_at(Vec3::new(0.0, 0.0, -3.2), Vec3::ZERO, 45.0)],
        env: Some(EnvMap::constant([1.0, 1.0, 1.0])),
        ..Default::default()
    }
}

/// A floor, a perfect mirror facing the camera and a sphere behind the camera
/// that is seen only through the mirror; lit by a uniform sky and a point light.
/// The camera looks along +Z from (0, 1, -3); the mirror is the plane z = 1.
pub fn mirror_scene() -> Scene {
    use super::{LightKind, PunctualLight};
    let mirror = Material {
        name: "mirror".into(),
        base_color: Vec3::splat(0.9).extend(1.0),
        metallic: 1.0,
        roughness: 0.0,
        double_sided: true,
        ..Default::default()
    };
    let floor_mesh = plane("floor", 4.0, 0);
    let mirror_mesh = plane("mirror", 1.5, 1);
    // Stand the mirror up: the plane's +Y normal becomes -Z (towards the camera).
    let mirror_transform = Mat4::from_translation(Vec3::new(0.0, 1.5, 1.0))
        * Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2);
    Scene {
        name: "mirror test scene".into(),
        meshes: vec![
            floor_mesh,
            mirror_mesh,
            uv_sphere("sphere", 0.5, 32, 64, 2),
            uv_sphere("ball", 0.35, 32, 64, 3),
        ],
        instances: vec![
            Instance {
                mesh: 0,
                transform: Mat4::IDENTITY,
                name: "floor".into(),
                node: None,
            },
            Instance {
                mesh: 1,
                transform: mirror_transform,
                name: "mirror".into(),
                node: None,
            },
            Instance {
                mesh: 2,
                transform: Mat4::from_translation(Vec3::new(0.0, 1.0, -4.5)),
                name: "sphere behind the camera".into(),
                node: None,
            },
            Instance {
                mesh: 3,
                transform: Mat4::from_translation(Vec3::new(-0.9, 0.35, -0.5)),
                name: "ball".into(),
                node: None,
            },
        ],
        materials: vec![
            Material::diffuse("floor", Vec3::new(0.6, 0.6, 0.55)),
            mirror,
            Material::diffuse("green", Vec3::new(0.1, 0.6, 0.15)),
            Material {
                metallic: 0.0,
                roughness: 0.35,
                ..Material::diffuse("red plastic", Vec3::new(0.7, 0.1, 0.08))
            },
        ],
        lights: vec![PunctualLight {
            kind: LightKind::Point,
            radiance: Vec3::splat(6.0),
            position: Vec3::new(1.5, 2.5, -1.5),
            direction: Vec3::NEG_Y,
            range: None,
        }],
        cameras: vec![Camera::look_at(
            Vec3::new(0.0, 1.0, -3.0),
            Vec3::new(0.0, 1.0, 0.0),
            50.0,
        )],
        env: Some(EnvMap::constant([0.4, 0.45, 0.5])),
        ..Default::default()
    }
}

/// Glossy spheres (rough gold, a smoother copper, glossy plastic) on a glossy
/// floor under a procedural sky with a sun: the denoisers' specular test scene.
pub fn glossy_scene() -> Scene {
    let metal = |name: &str, color: Vec3, roughness: f32| Material {
        metallic: 1.0,
        roughness,
        ..Material::diffuse(name, color)
    };
    let sphere = |mesh: usize, x: f32, r: f32, name: &str| Instance {
        mesh,
        transform: Mat4::from_translation(Vec3::new(x, r, 0.0)),
        name: name.into(),
        node: None,
    };
    Scene {
        name: "glossy test scene".into(),
        meshes: vec![
            plane("floor", 4.0, 0),
            uv_sphere("gold", 0.5, 32, 64, 1),
            uv_sphere("copper", 0.4, 32, 64, 2),
            uv_sphere("plastic", 0.45, 32, 64, 3),
        ],
        instances: vec![
            Instance {
                mesh: 0,
                transform: Mat4::IDENTITY,
                name: "floor".into(),
                node: None,
            },
            sphere(1, -1.1, 0.5, "gold sphere"),
            sphere(2, 0.0, 0.4, "copper sphere"),
            sphere(3, 1.05, 0.45, "plastic sphere"),
        ],
        materials: vec![
            Material {
                roughness: 0.45,
                ..Material::diffuse("glossy floor", Vec3::new(0.35, 0.35, 0.38))
            },
            metal("rough gold", Vec3::new(1.0, 0.78, 0.34), 0.5),
            metal("copper", Vec3::new(0.95, 0.64, 0.54), 0.3),
            Material {
                roughness: 0.25,
                ..Material::diffuse("blue plastic", Vec3::new(0.1, 0.2, 0.6))
            },
        ],
        cameras: vec![Camera::look_at(
            Vec3::new(0.0, 1.2, -3.2),
            Vec3::new(0.0, 0.35, 0.0),
            45.0,
        )],
        env: Some(EnvMap::sky([0.5, 0.6, -0.6], 40.0)),
        ..Default::default()
    }
}

/// A diffuse plane with a high-contrast checker texture under a uniform sky,
/// seen from above (for demodulation tests).
pub fn textured_plane(checks: u32) -> Scene {
    use super::{SamplerDesc, Texture, TextureRef, IDENTITY_UV_TRANSFORM};
    let n = 64u32;
    let mut rgba8 = Vec::with_capacity((n * n * 4) as usize);
    for y in 0..n {
        for x in 0..n {
            let on = ((x * checks / n) + (y * checks / n)) % 2 == 0;
            let c = if on {
                [230u8, 200, 120]
            } else {
                [70u8, 90, 200]
            };
            rgba8.extend_from_slice(&[c[0], c[1], c[2], 255]);
        }
    }
    let material = Material {
        base_color_texture: Some(TextureRef {
            texture: 0,
            texcoord: 0,
            transform: IDENTITY_UV_TRANSFORM,
        }),
        specular: 0.0,
        ..Material::diffuse("checker", Vec3::ONE)
    };
    Scene {
        name: "textured plane".into(),
        meshes: vec![plane("plane", 1.0, 0)],
        instances: vec![Instance {
            mesh: 0,
            transform: Mat4::IDENTITY,
            name: "plane".into(),
            node: None,
        }],
        materials: vec![material],
        textures: vec![Texture {
            name: "checker".into(),
            width: n,
            height: n,
            rgba8,
            srgb: true,
            sampler: SamplerDesc {
                mag_linear: false,
                min_linear: false,
                mip_linear: false,
                mipmaps: false,
                ..Default::default()
            },
        }],
        cameras: vec![Camera {
            position: Vec3::new(0.0, 2.0, 0.0),
            forward: Vec3::NEG_Y,
            up: Vec3::Z,
            yfov: 40f32.to_radians(),
            name: "top".into(),
        }],
        env: Some(EnvMap::constant([1.0, 1.0, 1.0])),
        ..Default::default()
    }
}

/// A diffuse UV sphere of about `triangles` triangles (at least 8), stored in
/// a scrambled triangle order (a fixed permutation, as exported assets are in
/// vertex-cache or arbitrary order), filling a camera's view under a uniform
/// sky: the scene of the traversal-cost-against-size benchmark.
pub fn scrambled_sphere(triangles: u32) -> Scene {
    // A UV sphere of r rings and 2r segments has 2r·(2r-2)+... ≈ 4r² triangles.
    let rings = ((triangles.max(8) as f64 / 4.0).sqrt().round() as u32).max(2);
    let mut mesh = uv_sphere("sphere", 1.0, rings, 2 * rings, 0);
    let prim = &mut mesh.primitives[0];
    let mut tris: Vec<[u32; 3]> = prim
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect();
    // Fisher–Yates with a fixed 64-bit LCG: the same scene on every run.
    let mut state = 0x853c_49e6_748f_ea9bu64;
    for i in (1..tris.len()).rev() {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let j = ((state >> 33) % (i as u64 + 1)) as usize;
        tris.swap(i, j);
    }
    prim.indices = tris.into_iter().flatten().collect();
    Scene {
        name: format!("scrambled sphere, {} triangles", prim.indices.len() / 3),
        meshes: vec![mesh],
        instances: vec![Instance {
            mesh: 0,
            transform: Mat4::IDENTITY,
            name: "sphere".into(),
            node: None,
        }],
        materials: vec![Material::lambert("lambert", Vec3::splat(0.5))],
        cameras: vec![Camera::look_at(Vec3::new(0.0, 0.0, -2.2), Vec3::ZERO, 60.0)],
        env: Some(EnvMap::constant([1.0, 1.0, 1.0])),
        ..Default::default()
    }
}
