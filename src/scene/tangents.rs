//! Tangent generation with MikkTSpace (what glTF's normal maps are baked against).
use super::Vertex;

struct Unwelded<'a> {
    vertices: &'a mut [Vertex],
    texcoord: u32,
}

impl mikktspace::Geometry for Unwelded<'_> {
    fn num_faces(&self) -> usize {
        self.vertices.len() / 3
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.vertices[face * 3 + vert].position
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.vertices[face * 3 + vert].normal
    }
    // glTF's v runs down the image; MikkTSpace, and the tools that bake normal
    // maps with it, take v up. Given glTF's v, every generated handedness sign
    // came out inverted (Khronos' NormalTangentTest: the normal-mapped tiles
    // reflected another way than the geometric ones beside them).
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        let v = &self.vertices[face * 3 + vert];
        let [s, t] = if self.texcoord == 1 { v.uv1 } else { v.uv0 };
        [s, 1.0 - t]
    }
    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        self.vertices[face * 3 + vert].tangent = tangent;
    }
}

/// Unwelds the triangles (MikkTSpace may give a shared vertex different
/// tangents on either side of a UV seam) and fills in tangents.
/// Returns false when MikkTSpace could not run (degenerate input); tangents
/// then stay zero and the shader falls back to the geometric normal.
pub fn generate(vertices: &mut Vec<Vertex>, indices: &mut Vec<u32>, texcoord: u32) -> bool {
    let mut flat: Vec<Vertex> = indices.iter().map(|&i| vertices[i as usize]).collect();
    let ok = mikktspace::generate_tangents(&mut Unwelded {
        vertices: &mut flat,
        texcoord,
    });
    for v in &mut flat {
        if !v.tangent.iter().all(|c| c.is_finite()) {
            v.tangent = [0.0; 4];
        }
    }
    *indices = (0..flat.len() as u32).collect();
    *vertices = flat;
    ok
}
