//! Normal maps are oriented as they were baked. Khronos' NormalTangentTest
//! (../shared/scenes; no TANGENT attribute, so our MikkTSpace tangents are
//! what is tested) puts each normal-mapped tile beside the real geometry it
//! imitates: rendered face-on under an environment, the two must look alike.
//! An inverted handedness sign (what generating tangents from glTF's v-down
//! UVs gave) makes the mapped bumps reflect the room another way.
use crate::common;

use glam::Vec3;
use vk_denoise::image_io::RgbImage;
use vk_denoise::render::{render_reference, RenderSettings};
use vk_denoise::scene::{load_gltf, Camera, EnvMap};

const SIZE: u32 = 256;

/// Tiles in the 256² face-on frame below: (geometric x range, normal-mapped x
/// range) per column and the y range per row, found by eye and shrunk by 3 px.
const COLUMNS: [((usize, usize), (usize, usize)); 3] = [
    ((23, 47), (55, 77)),
    ((101, 124), (132, 154)),
    ((178, 201), (210, 232)),
];
const ROWS: [(usize, usize); 5] = [(27, 49), (66, 88), (105, 127), (143, 166), (182, 204)];

/// Mean over 4×4 cells of |geometric − mapped| relative to the geometric tile's mean,
/// radiance clamped at 4 (the sun's reflection would otherwise decide alone).
fn tile_difference(
    img: &RgbImage,
    geo: (usize, usize),
    map: (usize, usize),
    rows: (usize, usize),
) -> f64 {
    let w = (geo.1 - geo.0).min(map.1 - map.0) / 4;
    let h = (rows.1 - rows.0) / 4;
    let cell = |x0: usize, cx: usize, cy: usize| -> [f64; 3] {
        let mut s = [0.0f64; 3];
        for y in 0..4 {
            for x in 0..4 {
                let p = img.pixels[(rows.0 + cy * 4 + y) * img.width as usize + x0 + cx * 4 + x];
                for c in 0..3 {
                    s[c] += f64::from(p[c].min(4.0)) / 16.0;
                }
            }
        }
        s
    };
    let (mut diff, mut mean) = (0.0, 0.0);
    for cy in 0..h {
        for cx in 0..w {
            let g = cell(geo.0, cx, cy);
            let m = cell(map.0, cx, cy);
            for c in 0..3 {
                diff += (g[c] - m[c]).abs();
                mean += g[c];
            }
        }
    }
    diff / mean
}

#[test]
fn generated_tangents_make_normal_mapped_tiles_match_their_geometry() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let mut scene = load_gltf(&shared.join("scenes/NormalTangentTest/NormalTangentTest.glb"))
        .expect("NormalTangentTest loads");
    scene.env =
        Some(EnvMap::load(&shared.join("envmaps/royal_esplanade_1k.hdr")).expect("env map loads"));
    let camera = Camera::look_at(
        Vec3::new(0.0, -0.125, 3.2),
        Vec3::new(0.0, -0.125, 0.0),
        45.0,
    );
    let mut settings = RenderSettings::new(SIZE, SIZE, 64, camera);
    settings.texture_prefilter = false;
    let (_lock, ctx) = common::gpu();
    let image = render_reference(&ctx, &scene, &settings, None, &mut |_, _| {})
        .expect("render")
        .image();
    let mut diffs: Vec<f64> = COLUMNS
        .iter()
        .flat_map(|&(geo, map)| ROWS.iter().map(move |&rows| (geo, map, rows)))
        .map(|(geo, map, rows)| tile_difference(&image, geo, map, rows))
        .collect();
    diffs.sort_by(f64::total_cmp);
    let median = diffs[diffs.len() / 2];
    println!("geometric vs normal-mapped tiles: median difference {median:.3}, all {diffs:.2?}");
    // Measured: 0.35-0.37 over two seeds (parallax, self-shadowing and noise
    // remain: a normal map is not geometry); 0.68 with the handedness inverted.
    assert!(
        median < 0.5,
        "normal-mapped tiles do not look like their geometry: median difference {median:.3}"
    );
    common::assert_no_validation_errors(&ctx);
}
