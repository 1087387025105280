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

/// An axis-aligned square in the XZ plane facing +Y, with UVs over [0,1]².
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
        }],
        materials: vec![Material::lambert("lambert", Vec3::splat(albedo))],
        cameras: vec![Camera::look_at(Vec3::new(0.0, 0.0, -3.2), Vec3::ZERO, 45.0)],
        env: Some(EnvMap::constant([1.0, 1.0, 1.0])),
        ..Default::default()
    }
}
