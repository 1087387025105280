//! Meshes: primitives with finite attributes, valid indices and MikkTSpace
//! tangents where a normal map needs them.
use super::*;
use crate::scene::{tangents, Material, Mesh, Primitive, SceneError, SceneResult, Vertex};
use glam::Vec3;

impl Importer {
    pub(super) fn mesh(
        &mut self,
        mesh: &gltf::Mesh,
        buffers: &[Vec<u8>],
        materials: &[Material],
        default_material: u32,
    ) -> SceneResult<Mesh> {
        let mesh_name = mesh.name().unwrap_or("").to_string();
        let mut primitives = Vec::new();
        for prim in mesh.primitives() {
            let path = self.path.clone();
            let perr = |reason: String| SceneError::Primitive {
                path: path.clone(),
                mesh: mesh.index(),
                name: mesh_name.clone(),
                primitive: prim.index(),
                reason,
            };
            use gltf::mesh::Mode;
            match prim.mode() {
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => {}
                other => {
                    self.warn(format!(
                        "mesh {} '{}' primitive {}: mode {:?} is not triangles and is skipped",
                        mesh.index(),
                        mesh_name,
                        prim.index(),
                        other
                    ));
                    continue;
                }
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|v| v.as_slice()));
            let positions: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| perr("has no POSITION attribute".into()))?
                .collect();
            if let Some(i) = positions.iter().position(|p| !finite(p)) {
                return Err(perr(format!(
                    "POSITION {i} is not finite: {:?}",
                    positions[i]
                )));
            }
            let n = positions.len();
            let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(|r| r.collect());
            let tangents: Option<Vec<[f32; 4]>> = reader.read_tangents().map(|r| r.collect());
            let uv0: Option<Vec<[f32; 2]>> =
                reader.read_tex_coords(0).map(|r| r.into_f32().collect());
            let uv1: Option<Vec<[f32; 2]>> =
                reader.read_tex_coords(1).map(|r| r.into_f32().collect());
            for (label, len, ok) in [
                (
                    "NORMAL",
                    normals.as_ref().map(|v| v.len()),
                    normals.as_ref().map(|v| v.iter().all(|x| finite(x))),
                ),
                (
                    "TANGENT",
                    tangents.as_ref().map(|v| v.len()),
                    tangents.as_ref().map(|v| v.iter().all(|x| finite(x))),
                ),
                (
                    "TEXCOORD_0",
                    uv0.as_ref().map(|v| v.len()),
                    uv0.as_ref().map(|v| v.iter().all(|x| finite(x))),
                ),
                (
                    "TEXCOORD_1",
                    uv1.as_ref().map(|v| v.len()),
                    uv1.as_ref().map(|v| v.iter().all(|x| finite(x))),
                ),
            ] {
                if let Some(l) = len {
                    if l != n {
                        return Err(perr(format!(
                            "{label} has {l} elements but POSITION has {n}"
                        )));
                    }
                }
                if ok == Some(false) {
                    return Err(perr(format!("{label} contains non-finite values")));
                }
            }
            let raw_indices: Vec<u32> = match reader.read_indices() {
                Some(r) => r.into_u32().collect(),
                None => (0..n as u32).collect(),
            };
            if let Some(bad) = raw_indices.iter().find(|&&i| i as usize >= n) {
                return Err(perr(format!("index {bad} is out of range ({n} vertices)")));
            }
            let mut indices = match prim.mode() {
                Mode::TriangleStrip => {
                    let mut out = Vec::new();
                    for i in 2..raw_indices.len() {
                        let (a, b, c) = (raw_indices[i - 2], raw_indices[i - 1], raw_indices[i]);
                        if i % 2 == 0 {
                            out.extend_from_slice(&[a, b, c]);
                        } else {
                            out.extend_from_slice(&[b, a, c]);
                        }
                    }
                    out
                }
                Mode::TriangleFan => {
                    let mut out = Vec::new();
                    for i in 2..raw_indices.len() {
                        out.extend_from_slice(&[
                            raw_indices[i - 1],
                            raw_indices[i],
                            raw_indices[0],
                        ]);
                    }
                    out
                }
                _ => {
                    let mut v = raw_indices;
                    if v.len() % 3 != 0 {
                        self.warn(format!(
                            "mesh {} primitive {}: index count {} is not a multiple of 3; the rest is dropped",
                            mesh.index(),
                            prim.index(),
                            v.len()
                        ));
                        v.truncate(v.len() / 3 * 3);
                    }
                    v
                }
            };
            let material = match prim.material().index() {
                Some(i) if i < materials.len() - 1 => i as u32,
                Some(i) => return Err(perr(format!("material index {i} is out of range"))),
                None => default_material,
            };
            let mat = &materials[material as usize];
            let mut vertices: Vec<Vertex> = (0..n)
                .map(|i| Vertex {
                    position: positions[i],
                    normal: normals.as_ref().map_or([0.0; 3], |v| v[i]),
                    uv0: uv0.as_ref().map_or([0.0; 2], |v| v[i]),
                    uv1: uv1.as_ref().map_or([0.0; 2], |v| v[i]),
                    tangent: tangents.as_ref().map_or([0.0; 4], |v| v[i]),
                })
                .collect();
            for tref in [
                mat.base_color_texture,
                mat.metallic_roughness_texture,
                mat.normal_texture,
                mat.emissive_texture,
            ]
            .into_iter()
            .flatten()
            {
                let has = if tref.texcoord == 0 {
                    uv0.is_some()
                } else {
                    uv1.is_some()
                };
                if !has {
                    self.warn(format!(
                        "mesh {} primitive {}: material '{}' samples TEXCOORD_{} which the primitive lacks (zero UVs used)",
                        mesh.index(),
                        prim.index(),
                        mat.name,
                        tref.texcoord
                    ));
                }
            }
            if normals.is_none() {
                // glTF: without normals, flat normals are used.
                let mut flat = Vec::with_capacity(indices.len());
                for t in indices.chunks_exact(3) {
                    let p: Vec<Vec3> = t
                        .iter()
                        .map(|&i| Vec3::from(vertices[i as usize].position))
                        .collect();
                    let nrm = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
                    for &i in t {
                        let mut v = vertices[i as usize];
                        v.normal = nrm.to_array();
                        flat.push(v);
                    }
                }
                indices = (0..flat.len() as u32).collect();
                vertices = flat;
            } else {
                for v in &mut vertices {
                    let nv = Vec3::from(v.normal);
                    v.normal = nv.normalize_or_zero().to_array();
                }
            }
            // Normal maps and anisotropy need a tangent frame: MikkTSpace's
            // (in the normal map's texture coordinates) where the file has none.
            let tangent_uv = mat.normal_texture.map(|t| t.texcoord).or_else(|| {
                mat.anisotropy
                    .is_present()
                    .then(|| mat.anisotropy.texture.map_or(0, |t| t.texcoord))
            });
            if let Some(uv) = tangent_uv {
                if tangents.is_none()
                    && !indices.is_empty()
                    && !tangents::generate(&mut vertices, &mut indices, uv)
                {
                    self.warn(format!(
                        "mesh {} primitive {}: MikkTSpace could not generate tangents; normal map and anisotropy ignored there",
                        mesh.index(),
                        prim.index()
                    ));
                }
            }
            if indices.is_empty() {
                continue;
            }
            primitives.push(Primitive {
                vertices,
                indices,
                material,
            });
        }
        Ok(Mesh {
            name: mesh_name,
            primitives,
        })
    }
}
