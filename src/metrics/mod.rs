//! Image-comparison metrics used by tests and benchmarks.
mod flip;

pub use flip::{hdr_flip, hdr_flip_map, ldr_flip, ldr_flip_map};

use crate::image_io::{linear_to_srgb, RgbImage};

fn check(a: &RgbImage, b: &RgbImage) {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "images differ in size"
    );
}

/// PSNR in dB on sRGB display values clamped to [0, 1], peak 1.
pub fn psnr_srgb(test: &RgbImage, reference: &RgbImage) -> f64 {
    check(test, reference);
    let mut se = 0f64;
    for (t, r) in test.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let d = linear_to_srgb(t[c]) as f64 - linear_to_srgb(r[c]) as f64;
            se += d * d;
        }
    }
    let mse = se / (test.pixels.len() * 3) as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (1.0 / mse).log10()
    }
}

/// Relative MSE on linear RGB: mean of (t − r)² / (r² + 0.01).
pub fn rel_mse(test: &RgbImage, reference: &RgbImage) -> f64 {
    check(test, reference);
    let mut s = 0f64;
    for (t, r) in test.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let (t, r) = (t[c] as f64, r[c] as f64);
            s += (t - r) * (t - r) / (r * r + 0.01);
        }
    }
    s / (test.pixels.len() * 3) as f64
}

/// Largest per-channel relative difference of the image means.
pub fn mean_rel_diff(test: &RgbImage, reference: &RgbImage) -> f64 {
    let (a, b) = (test.mean(), reference.mean());
    (0..3)
        .map(|c| (a[c] - b[c]).abs() / b[c].abs().max(1e-6))
        .fold(0.0, f64::max)
}

/// Whether every channel of every pixel is finite.
pub fn all_finite(image: &RgbImage) -> bool {
    image.pixels.iter().all(|p| p.iter().all(|c| c.is_finite()))
}
