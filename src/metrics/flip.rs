//! FLIP, the perceptual difference evaluator of Andersson et al., "FLIP: A
//! Difference Evaluator for Alternating Images" (HPG 2020), and its HDR form
//! ("Visualizing Errors in Rendered High Dynamic Range Images", Eurographics
//! 2021), written from the papers. The viewing conditions are the papers'
//! default: a 0.7 m wide 4K monitor seen from 0.7 m (67 pixels per degree).
//!
//! LDR-FLIP: a colour pipeline (contrast-sensitivity filtering in YCxCz,
//! Hunt-adjusted L*a*b*, HyAB distance, compressed and redistributed) and a
//! feature pipeline (edge and point detectors on luminance) combine per pixel
//! as ΔE_c^(1 − ΔE_f). HDR-FLIP is the per-pixel maximum of LDR-FLIP over a
//! range of exposures of the ACES-tonemapped images, chosen from the reference.
use crate::image_io::RgbImage;

/// Pixels per visual degree of the papers' default monitor setup.
pub fn default_pixels_per_degree() -> f32 {
    let (distance, width, resolution) = (0.7f32, 0.7f32, 3840.0f32);
    distance * (resolution / width) * std::f32::consts::PI / 180.0
}

const RGB_TO_XYZ: [[f32; 3]; 3] = [
    [0.412_386_56, 0.357_591_5, 0.180_450_5],
    [0.212_636_82, 0.715_183, 0.072_180_2],
    [0.019_330_62, 0.119_197_16, 0.950_372_6],
];
const XYZ_TO_RGB: [[f32; 3]; 3] = [
    [3.240_97, -1.537_383_2, -0.498_610_76],
    [-0.969_243_65, 1.875_967_5, 0.041_555_06],
    [0.055_630_08, -0.203_976_96, 1.056_971_5],
];

fn mul(m: &[[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// The reference white: XYZ of linear RGB (1, 1, 1).
fn white() -> [f32; 3] {
    mul(&RGB_TO_XYZ, [1.0; 3])
}

fn linear_to_ycxcz(rgb: [f32; 3]) -> [f32; 3] {
    let (xyz, w) = (mul(&RGB_TO_XYZ, rgb), white());
    let n = [xyz[0] / w[0], xyz[1] / w[1], xyz[2] / w[2]];
    [
        116.0 * n[1] - 16.0,
        500.0 * (n[0] - n[1]),
        200.0 * (n[1] - n[2]),
    ]
}

fn ycxcz_to_linear(c: [f32; 3]) -> [f32; 3] {
    let w = white();
    let ny = (c[0] + 16.0) / 116.0;
    let xyz = [
        (c[1] / 500.0 + ny) * w[0],
        ny * w[1],
        (ny - c[2] / 200.0) * w[2],
    ];
    mul(&XYZ_TO_RGB, xyz)
}

/// CIELAB of linear RGB, then the Hunt adjustment (chroma scaled by L*/100).
fn linear_to_hunt_lab(rgb: [f32; 3]) -> [f32; 3] {
    let (xyz, w) = (mul(&RGB_TO_XYZ, rgb), white());
    let delta = 6.0f32 / 29.0;
    let f = |t: f32| {
        if t > delta * delta * delta {
            t.cbrt()
        } else {
            t / (3.0 * delta * delta) + 4.0 / 29.0
        }
    };
    let (fx, fy, fz) = (f(xyz[0] / w[0]), f(xyz[1] / w[1]), f(xyz[2] / w[2]));
    let l = 116.0 * fy - 16.0;
    [
        l,
        0.01 * l * 500.0 * (fx - fy),
        0.01 * l * 200.0 * (fy - fz),
    ]
}

fn hyab(a: [f32; 3], b: [f32; 3]) -> f32 {
    (a[0] - b[0]).abs() + ((a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// A single-channel float image with mirrored borders.
struct Plane {
    w: usize,
    h: usize,
    v: Vec<f32>,
}

impl Plane {
    fn at(&self, x: isize, y: isize) -> f32 {
        let m = |i: isize, n: usize| {
            let n = n as isize;
            // Symmetric extension: -1 -> 0, n -> n - 1 (as scipy's "symm").
            let mut i = i;
            loop {
                if i < 0 {
                    i = -i - 1;
                } else if i >= n {
                    i = 2 * n - i - 1;
                } else {
                    return i as usize;
                }
            }
        };
        self.v[m(y, self.h) * self.w + m(x, self.w)]
    }

    /// Separable convolution with `kx` along x and `ky` along y (centred kernels).
    fn convolve(&self, kx: &[f32], ky: &[f32]) -> Plane {
        self.convolve_axis(kx, (1, 0)).convolve_axis(ky, (0, 1))
    }

    /// Convolution with a centred 1D kernel along `axis` ((1, 0): x, (0, 1): y).
    fn convolve_axis(&self, k: &[f32], axis: (isize, isize)) -> Plane {
        let r = (k.len() / 2) as isize;
        let mut out = Plane {
            w: self.w,
            h: self.h,
            v: vec![0.0; self.v.len()],
        };
        for y in 0..self.h as isize {
            for x in 0..self.w as isize {
                out.v[y as usize * self.w + x as usize] = k
                    .iter()
                    .enumerate()
                    .map(|(i, k)| {
                        let o = i as isize - r;
                        k * self.at(x + o * axis.0, y + o * axis.1)
                    })
                    .sum();
            }
        }
        out
    }
}

/// Contrast sensitivity of one opponent channel: a sum of two Gaussians
/// a·sqrt(π/b)·exp(−π²x²/b) in visual degrees (the paper's Table 1).
struct Csf {
    terms: [(f32, f32); 2],
}

const CSF: [Csf; 3] = [
    Csf {
        terms: [(1.0, 0.0047), (0.0, 1e-5)],
    },
    Csf {
        terms: [(1.0, 0.0053), (0.0, 1e-5)],
    },
    Csf {
        terms: [(34.1, 0.04), (13.5, 0.025)],
    },
];

/// Filters one channel with its CSF, normalised over the discrete 2D kernel.
fn csf_filter(plane: &Plane, csf: &Csf, ppd: f32) -> Plane {
    let b_max = 0.04f32;
    let r = (3.0 * (b_max / (2.0 * std::f32::consts::PI.powi(2))).sqrt() * ppd).ceil() as isize;
    let dx = 1.0 / ppd;
    let pi2 = std::f32::consts::PI.powi(2);
    let mut out = Plane {
        w: plane.w,
        h: plane.h,
        v: vec![0.0; plane.v.len()],
    };
    let mut total = 0.0f32;
    let mut parts = Vec::new();
    for &(a, b) in &csf.terms {
        if a == 0.0 {
            continue;
        }
        let e: Vec<f32> = (-r..=r)
            .map(|i| (-pi2 * (i as f32 * dx).powi(2) / b).exp())
            .collect();
        let c = a * (std::f32::consts::PI / b).sqrt();
        let s: f32 = e.iter().sum();
        total += c * s * s;
        parts.push((c, plane.convolve(&e, &e)));
    }
    for (c, p) in parts {
        for (o, v) in out.v.iter_mut().zip(&p.v) {
            *o += c * v / total;
        }
    }
    out
}

/// Edge (first derivative) or point (second derivative) detector of a
/// Gaussian with σ = 0.5·0.082° , positive and negative lobes each
/// normalised to 1. Returns the per-pixel magnitude of the x/y responses.
fn features(y: &Plane, ppd: f32, second: bool) -> Vec<f32> {
    let sd = 0.5 * 0.082 * ppd;
    let r = (3.0 * sd).ceil() as isize;
    let g: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sd * sd)).exp())
        .collect();
    let mut d: Vec<f32> = (-r..=r)
        .zip(&g)
        .map(|(i, g)| {
            let x = i as f32;
            if second {
                (x * x / (sd * sd) - 1.0) * g
            } else {
                -x * g
            }
        })
        .collect();
    // The 2D kernel is d(x)·g(y); normalise its lobes over the 2D sums.
    let gs: f32 = g.iter().sum();
    let pos: f32 = d.iter().filter(|v| **v > 0.0).sum::<f32>() * gs;
    let neg: f32 = -d.iter().filter(|v| **v < 0.0).sum::<f32>() * gs;
    for v in &mut d {
        *v /= if *v > 0.0 { pos } else { neg };
    }
    let fx = y.convolve(&d, &g);
    let fy = y.convolve(&g, &d);
    fx.v.iter().zip(&fy.v).map(|(a, b)| a.hypot(*b)).collect()
}

/// Per-pixel LDR-FLIP of two linear-RGB images with values in [0, 1].
pub fn ldr_flip_map(test: &RgbImage, reference: &RgbImage, ppd: f32) -> Vec<f32> {
    assert_eq!(
        (test.width, test.height),
        (reference.width, reference.height)
    );
    let (w, h) = (test.width as usize, test.height as usize);
    let prepare = |img: &RgbImage| {
        let ycc: Vec<[f32; 3]> = img
            .pixels
            .iter()
            .map(|p| {
                linear_to_ycxcz(p.map(|c| {
                    if c.is_finite() {
                        c.clamp(0.0, 1.0)
                    } else {
                        0.0
                    }
                }))
            })
            .collect();
        let planes: Vec<Plane> = (0..3)
            .map(|c| Plane {
                w,
                h,
                v: ycc.iter().map(|p| p[c]).collect(),
            })
            .collect();
        let filtered: Vec<Plane> = planes
            .iter()
            .zip(&CSF)
            .map(|(p, csf)| csf_filter(p, csf, ppd))
            .collect();
        let lab: Vec<[f32; 3]> = (0..w * h)
            .map(|i| {
                let rgb = ycxcz_to_linear([filtered[0].v[i], filtered[1].v[i], filtered[2].v[i]]);
                linear_to_hunt_lab(rgb.map(|c| c.clamp(0.0, 1.0)))
            })
            .collect();
        // Achromatic channel normalised to [0, 1] for the feature detectors.
        let y = Plane {
            w,
            h,
            v: planes[0].v.iter().map(|v| (v + 16.0) / 116.0).collect(),
        };
        (lab, features(&y, ppd, false), features(&y, ppd, true))
    };
    let (lab_t, edge_t, point_t) = prepare(test);
    let (lab_r, edge_r, point_r) = prepare(reference);
    let (qc, qf, pc, pt) = (0.7f32, 0.5f32, 0.4f32, 0.95f32);
    let cmax = hyab(
        linear_to_hunt_lab([0.0, 1.0, 0.0]),
        linear_to_hunt_lab([0.0, 0.0, 1.0]),
    )
    .powf(qc);
    (0..w * h)
        .map(|i| {
            let e = hyab(lab_t[i], lab_r[i]).powf(qc);
            let color = if e < pc * cmax {
                pt / (pc * cmax) * e
            } else {
                pt + (e - pc * cmax) / (cmax - pc * cmax) * (1.0 - pt)
            };
            let f = (edge_t[i] - edge_r[i])
                .abs()
                .max((point_t[i] - point_r[i]).abs());
            let feature = (f / std::f32::consts::SQRT_2).powf(qf);
            color.powf(1.0 - feature)
        })
        .collect()
}

/// Mean LDR-FLIP of two linear-RGB images (values outside [0, 1] are clamped).
pub fn ldr_flip(test: &RgbImage, reference: &RgbImage) -> f64 {
    mean(&ldr_flip_map(test, reference, default_pixels_per_degree()))
}

/// Narkowicz's ACES fit with its pre-exposure folded in: (k0 x² + k1 x + k2) / (k3 x² + k4 x + k5).
const ACES: [f32; 6] = [
    0.6 * 0.6 * 2.51,
    0.6 * 0.03,
    0.0,
    0.6 * 0.6 * 2.43,
    0.6 * 0.59,
    0.14,
];

/// The ACES fit, clamped to [0, 1].
fn aces(x: f32) -> f32 {
    let k = ACES;
    ((k[0] * x * x + k[1] * x + k[2]) / (k[3] * x * x + k[4] * x + k[5])).clamp(0.0, 1.0)
}

/// The exposure range: the brightest reference luminance maps to 0.85 at the
/// first exposure, the median at the last.
fn exposure_range(reference: &RgbImage) -> (f32, f32) {
    let k = ACES;
    let t = 0.85f32;
    let (a, b, c) = (k[0] - t * k[3], k[1] - t * k[4], k[2] - t * k[5]);
    let x_max = (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
    let mut lum: Vec<f32> = reference
        .pixels
        .iter()
        .map(|p| {
            let y = mul(&RGB_TO_XYZ, *p)[1];
            if y.is_finite() {
                y
            } else {
                0.0
            }
        })
        .collect();
    lum.sort_by(f32::total_cmp);
    let max = lum.last().copied().unwrap_or(0.0);
    // The median, interpolated between the middle two (as a 50th percentile).
    let median = match lum.len() {
        0 => 0.0,
        n if n % 2 == 1 => lum[n / 2],
        n => 0.5 * (lum[n / 2 - 1] + lum[n / 2]),
    };
    if max <= 0.0 {
        return (0.0, 0.0);
    }
    let start = (x_max / max).log2();
    let stop = (x_max / median.max(max * 1e-6)).log2();
    (start, stop)
}

/// Per-pixel HDR-FLIP of two linear HDR images.
pub fn hdr_flip_map(test: &RgbImage, reference: &RgbImage, ppd: f32) -> Vec<f32> {
    let (start, stop) = exposure_range(reference);
    let n = ((stop - start).ceil() as usize).max(2);
    let step = (stop - start) / (n - 1) as f32;
    let mut result = vec![0.0f32; test.pixels.len()];
    for i in 0..n {
        let scale = (start + i as f32 * step).exp2();
        let map = |img: &RgbImage| RgbImage {
            width: img.width,
            height: img.height,
            pixels: img
                .pixels
                .iter()
                .map(|p| {
                    p.map(|c| {
                        if c.is_finite() {
                            aces(c.max(0.0) * scale)
                        } else {
                            0.0
                        }
                    })
                })
                .collect(),
        };
        let m = ldr_flip_map(&map(test), &map(reference), ppd);
        for (r, v) in result.iter_mut().zip(m) {
            *r = r.max(v);
        }
    }
    result
}

/// Mean HDR-FLIP of two linear HDR images: the number our tests quote as "FLIP".
pub fn hdr_flip(test: &RgbImage, reference: &RgbImage) -> f64 {
    mean(&hdr_flip_map(test, reference, default_pixels_per_degree()))
}

fn mean(v: &[f32]) -> f64 {
    v.iter().map(|x| *x as f64).sum::<f64>() / v.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(w: u32, h: u32, c: [f32; 3]) -> RgbImage {
        RgbImage::new(w, h, vec![c; (w * h) as usize]).unwrap()
    }

    #[test]
    fn identical_images_score_zero() {
        let a = flat(16, 16, [0.3, 0.5, 0.2]);
        assert!(ldr_flip(&a, &a) < 1e-6);
        assert!(hdr_flip(&a, &a) < 1e-6);
    }

    #[test]
    fn black_versus_white_is_near_one() {
        let (a, b) = (flat(16, 16, [0.0; 3]), flat(16, 16, [1.0; 3]));
        let f = ldr_flip(&a, &b);
        assert!(f > 0.95 && f <= 1.0, "{f}");
    }

    #[test]
    fn larger_differences_score_higher() {
        let r = flat(16, 16, [0.5; 3]);
        let small = ldr_flip(&flat(16, 16, [0.52; 3]), &r);
        let large = ldr_flip(&flat(16, 16, [0.6; 3]), &r);
        assert!(
            0.0 < small && small < large && large < 1.0,
            "{small} {large}"
        );
    }
}
