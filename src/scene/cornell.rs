//! The embedded default scene: the Cornell box from the published measurements
//! (Cornell University Program of Computer Graphics, "Cornell Box Data"),
//! in metres, Y up, with the commonly used linear-RGB reflectances.
use super::{Camera, Instance, Material, Mesh, Primitive, Scene, Vertex};
use glam::{Mat4, Vec3};

type Quad = [[f32; 3]; 4];

const FLOOR: Quad = [
    [552.8, 0.0, 0.0],
    [0.0, 0.0, 0.0],
    [0.0, 0.0, 559.2],
    [549.6, 0.0, 559.2],
];
const CEILING: Quad = [
    [556.0, 548.8, 0.0],
    [556.0, 548.8, 559.2],
    [0.0, 548.8, 559.2],
    [0.0, 548.8, 0.0],
];
const BACK: Quad = [
    [549.6, 0.0, 559.2],
    [0.0, 0.0, 559.2],
    [0.0, 548.8, 559.2],
    [556.0, 548.8, 559.2],
];
const GREEN_WALL: Quad = [
    [0.0, 0.0, 559.2],
    [0.0, 0.0, 0.0],
    [0.0, 548.8, 0.0],
    [0.0, 548.8, 559.2],
];
const RED_WALL: Quad = [
    [552.8, 0.0, 0.0],
    [549.6, 0.0, 559.2],
    [556.0, 548.8, 559.2],
    [556.0, 548.8, 0.0],
];
/// Lowered 0.1 mm below the ceiling so the two never share a plane.
const LIGHT: Quad = [
    [343.0, 548.7, 227.0],
    [343.0, 548.7, 332.0],
    [213.0, 548.7, 332.0],
    [213.0, 548.7, 227.0],
];
const SHORT_BLOCK: [Quad; 5] = [
    [
        [130.0, 165.0, 65.0],
        [82.0, 165.0, 225.0],
        [240.0, 165.0, 272.0],
        [290.0, 165.0, 114.0],
    ],
    [
        [290.0, 0.0, 114.0],
        [290.0, 165.0, 114.0],
        [240.0, 165.0, 272.0],
        [240.0, 0.0, 272.0],
    ],
    [
        [130.0, 0.0, 65.0],
        [130.0, 165.0, 65.0],
        [290.0, 165.0, 114.0],
        [290.0, 0.0, 114.0],
    ],
    [
        [82.0, 0.0, 225.0],
        [82.0, 165.0, 225.0],
        [130.0, 165.0, 65.0],
        [130.0, 0.0, 65.0],
    ],
    [
        [240.0, 0.0, 272.0],
        [240.0, 165.0, 272.0],
        [82.0, 165.0, 225.0],
        [82.0, 0.0, 225.0],
    ],
];
const TALL_BLOCK: [Quad; 5] = [
    [
        [423.0, 330.0, 247.0],
        [265.0, 330.0, 296.0],
        [314.0, 330.0, 456.0],
        [472.0, 330.0, 406.0],
    ],
    [
        [423.0, 0.0, 247.0],
        [423.0, 330.0, 247.0],
        [472.0, 330.0, 406.0],
        [472.0, 0.0, 406.0],
    ],
    [
        [472.0, 0.0, 406.0],
        [472.0, 330.0, 406.0],
        [314.0, 330.0, 456.0],
        [314.0, 0.0, 456.0],
    ],
    [
        [314.0, 0.0, 456.0],
        [314.0, 330.0, 456.0],
        [265.0, 330.0, 296.0],
        [265.0, 0.0, 296.0],
    ],
    [
        [265.0, 0.0, 296.0],
        [265.0, 330.0, 296.0],
        [423.0, 330.0, 247.0],
        [423.0, 0.0, 247.0],
    ],
];

/// Reflectances and emission of the box, per surface.
#[derive(Clone, Copy, Debug)]
pub struct CornellColors {
    /// Reflectance of the white walls, floor and ceiling.
    pub white: Vec3,
    /// Reflectance of the red (left) wall.
    pub red: Vec3,
    /// Reflectance of the green (right) wall.
    pub green: Vec3,
    /// Emitted radiance of the light.
    pub light: Vec3,
}

impl Default for CornellColors {
    fn default() -> Self {
        Self {
            white: Vec3::new(0.725, 0.71, 0.68),
            red: Vec3::new(0.63, 0.065, 0.05),
            green: Vec3::new(0.14, 0.45, 0.091),
            light: Vec3::new(17.0, 12.0, 4.0),
        }
    }
}

/// Flat-shaded triangles for quads, wound so the normal points towards `toward`
/// (or away from it when `outward`).
fn quads_mesh(name: &str, quads: &[Quad], material: u32, toward: Vec3, outward: bool) -> Mesh {
    let mut vertices = Vec::new();
    let mut indices = Vec::new();
    for q in quads {
        let p: Vec<Vec3> = q.iter().map(|v| Vec3::from(*v) * 0.001).collect();
        let mut n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        let centroid = (p[0] + p[1] + p[2] + p[3]) * 0.25;
        let mut facing = n.dot(toward - centroid) > 0.0;
        if outward {
            facing = !facing;
        }
        let order: [usize; 4] = if facing { [0, 1, 2, 3] } else { [0, 3, 2, 1] };
        if !facing {
            n = -n;
        }
        let base = vertices.len() as u32;
        for &i in &order {
            vertices.push(Vertex {
                position: p[i].to_array(),
                normal: n.to_array(),
                ..Default::default()
            });
        }
        indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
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

/// The Cornell box with the default colours.
pub fn cornell_box() -> Scene {
    cornell_box_with(CornellColors::default())
}

/// The Cornell box with `colors`.
pub fn cornell_box_with(colors: CornellColors) -> Scene {
    let inside = Vec3::new(0.278, 0.274, 0.280);
    let materials = vec![
        Material::diffuse("white", colors.white),
        Material::diffuse("red", colors.red),
        Material::diffuse("green", colors.green),
        Material {
            name: "light".into(),
            base_color: Vec3::ZERO.extend(1.0),
            metallic: 0.0,
            emissive: colors.light,
            double_sided: false,
            ..Default::default()
        },
    ];
    let short_center = Vec3::new(0.186, 0.0825, 0.1685);
    let tall_center = Vec3::new(0.3685, 0.165, 0.3515);
    let meshes = vec![
        quads_mesh("floor", &[FLOOR], 0, inside, false),
        quads_mesh("ceiling", &[CEILING], 0, inside, false),
        quads_mesh("back_wall", &[BACK], 0, inside, false),
        quads_mesh("red_wall", &[RED_WALL], 1, inside, false),
        quads_mesh("green_wall", &[GREEN_WALL], 2, inside, false),
        quads_mesh("short_block", &SHORT_BLOCK, 0, short_center, true),
        quads_mesh("tall_block", &TALL_BLOCK, 0, tall_center, true),
        quads_mesh("light", &[LIGHT], 3, inside, false),
    ];
    let instances = meshes
        .iter()
        .enumerate()
        .map(|(i, m)| Instance {
            mesh: i,
            transform: Mat4::IDENTITY,
            name: m.name.clone(),
            node: None,
        })
        .collect();
    // 35 mm focal length on a 25 mm film: yfov = 2 atan(12.5 / 35).
    let yfov = 2.0 * (12.5f32 / 35.0).atan();
    Scene {
        name: "Cornell box (embedded)".into(),
        meshes,
        instances,
        materials,
        cameras: vec![Camera {
            position: Vec3::new(0.278, 0.273, -0.8),
            forward: Vec3::Z,
            up: Vec3::Y,
            yfov,
            name: "cornell".into(),
        }],
        ..Default::default()
    }
}
