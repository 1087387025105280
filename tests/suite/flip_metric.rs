//! Our FLIP implementation against the figures NVIDIA's FLIP tool gave for the
//! shared Mitsuba renders (their JSON files quote HDR-FLIP), plus its use as a
//! regression metric: HDR-FLIP must grow with the error.
use crate::common;

use vk_denoise::image_io::{read_exr, RgbImage};
use vk_denoise::metrics::hdr_flip;

fn quoted_flip(json: &str, key_prefix: &str) -> f64 {
    // The JSON's comparisons block: "<key>": { ..., "flip": value, ... }.
    let at = json.find(key_prefix).expect("comparison present");
    let rest = &json[at..];
    let f = rest.find("\"flip\":").expect("flip value present");
    rest[f + 7..]
        .trim_start()
        .split(|c: char| c == ',' || c.is_whitespace())
        .next()
        .and_then(|s| s.parse().ok())
        .expect("flip value parses")
}

#[test]
fn hdr_flip_matches_the_reference_tool_on_mitsuba_renders() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let dir = shared.join("scenes/CornellBox");
    let json = std::fs::read_to_string(dir.join("mitsuba_ref_gltf_4096spp.json")).unwrap();
    let gltf = read_exr(&dir.join("mitsuba_ref_gltf_4096spp.exr")).unwrap();
    let lambert = read_exr(&dir.join("mitsuba_ref_4096spp.exr")).unwrap();
    let noisy = read_exr(&dir.join("mitsuba_ref_gltf_64spp.exr")).unwrap();
    for (name, test, reference, key) in [
        ("glTF BRDF vs Lambert", &gltf, &lambert, "vs_lambert"),
        ("64 spp vs 4096 spp", &noisy, &gltf, "noise_floor"),
    ] {
        let ours = hdr_flip(test, reference);
        let theirs = quoted_flip(&json, key);
        println!("{name}: HDR-FLIP ours {ours:.4}, FLIP tool {theirs:.4}");
        assert!(
            (ours - theirs).abs() <= 0.01 * theirs,
            "{name}: HDR-FLIP {ours:.4} differs from the tool's {theirs:.4} by more than 1 %"
        );
    }
}

#[test]
fn hdr_flip_grows_with_the_error() {
    let (w, h) = (48u32, 48u32);
    let reference = RgbImage::new(
        w,
        h,
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let v = if (x / 8 + y / 8) % 2 == 0 { 2.0 } else { 0.1 };
                [v, v * 0.8, v * 0.5]
            })
            .collect(),
    )
    .unwrap();
    let noisy = |amp: f32| {
        let mut s = 1u32;
        RgbImage::new(
            w,
            h,
            reference
                .pixels
                .iter()
                .map(|p| {
                    s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    let n = 1.0 + amp * ((s >> 8) as f32 / 16_777_216.0 - 0.5);
                    p.map(|c| c * n)
                })
                .collect(),
        )
        .unwrap()
    };
    let f: Vec<f64> = [0.05, 0.2, 0.8]
        .iter()
        .map(|a| hdr_flip(&noisy(*a), &reference))
        .collect();
    println!("HDR-FLIP for noise 5 %, 20 %, 80 %: {f:?}");
    assert!(hdr_flip(&reference, &reference) < 1e-6);
    assert!(f[0] < f[1] && f[1] < f[2], "{f:?}");
}
