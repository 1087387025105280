//! The BSDF's sampling routines, tested on the GPU code itself in the style
//! of Mitsuba's and pbrt's chi-square tests: directions drawn by the GLSL
//! samplers (cosine diffuse, GGX visible normals, the one-sample lobe mixture)
//! are binned over the hemisphere and compared with the GLSL pdf integrated
//! per bin; a pdf scaled by 1.1 must fail the same test. Also: BSDF
//! reciprocity, and the mixture's sample weights f·cos/pdf against the
//! albedo integrated by quadrature.
use crate::common;

use vk_denoise::render::selftest::{BsdfKernels, SamplingCase, SamplingMode};

/// Bins: cos θ × φ, equal solid angle each (dω = d cos θ dφ).
const COS_BINS: usize = 10;
const PHI_BINS: usize = 20;
/// Pdf evaluations per bin edge (the pdf is integrated on a finer grid).
const SUB: usize = 24;
const SAMPLES: u32 = 400_000;
const SEED: u32 = 7;
/// Significance level.
const ALPHA: f64 = 0.01;

/// ln Γ(x), Lanczos (g = 7, n = 9).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularised upper incomplete gamma function Q(a, x): series below
/// a + 1, Lentz's continued fraction above (Numerical Recipes §6.2).
fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let ln_pre = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut term, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * ln_pre.exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        ln_pre.exp() * h
    }
}

#[test]
fn gamma_q_matches_known_values() {
    // Chi-square survival function: P(χ²_k > x) = Q(k/2, x/2).
    let sf = |k: f64, x: f64| gamma_q(k / 2.0, x / 2.0);
    assert!((sf(2.0, 2.0) - (-1.0f64).exp()).abs() < 1e-12);
    assert!((sf(1.0, 3.841_458_820_694_124) - 0.05).abs() < 1e-9);
    assert!((sf(10.0, 23.209_251_158_954_36) - 0.01).abs() < 1e-9);
    assert!((sf(100.0, 135.806_723_412_502_3) - 0.01).abs() < 1e-8);
}

/// Pearson's chi-square of observed against expected counts, bins with an
/// expected count under 5 pooled (as Mitsuba does); returns (p-value, dof).
fn chi_square(observed: &[f64], expected: &[f64]) -> (f64, usize) {
    let mut idx: Vec<usize> = (0..observed.len()).collect();
    idx.sort_by(|a, b| expected[*a].total_cmp(&expected[*b]));
    let (mut stat, mut cells) = (0.0, 0usize);
    let (mut pool_o, mut pool_e) = (0.0, 0.0);
    for i in idx {
        if expected[i] < 5.0 {
            pool_o += observed[i];
            pool_e += expected[i];
            if pool_e >= 5.0 {
                stat += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
                cells += 1;
                pool_o = 0.0;
                pool_e = 0.0;
            }
        } else {
            stat += (observed[i] - expected[i]) * (observed[i] - expected[i]) / expected[i];
            cells += 1;
        }
    }
    if pool_e > 0.0 {
        // Leftover pooled mass too small for its own cell: fold it in as a
        // cell anyway when something was observed there (a real mismatch).
        if pool_o > 0.0 || pool_e >= 1.0 {
            stat += (pool_o - pool_e) * (pool_o - pool_e) / pool_e.max(1.0);
            cells += 1;
        }
    }
    let dof = cells.saturating_sub(1).max(1);
    (gamma_q(dof as f64 / 2.0, stat / 2.0), dof)
}

/// Which pdf of the grid a mode's samples follow.
fn pdf_column(mode: SamplingMode) -> usize {
    match mode {
        SamplingMode::Mixture => 0,
        SamplingMode::DiffuseLobe => 1,
        SamplingMode::SpecularLobe => 2,
    }
}

/// Chi-square p-value of `mode`'s samples against its pdf × `pdf_scale`.
fn sampling_p_value(
    ctx: &vk_denoise::gpu::GpuContext,
    kernels: &BsdfKernels,
    case: &SamplingCase,
    mode: SamplingMode,
    pdf_scale: f64,
) -> (f64, usize) {
    let samples = kernels
        .samples(ctx, case, mode, SAMPLES, SEED)
        .expect("samples");
    // Bins over the upper hemisphere, then (for transmission) the lower one;
    // last category: samples that failed.
    let transmits = case.transmission > 0.0;
    let hemispheres = if transmits { 2 } else { 1 };
    let bins = COS_BINS * PHI_BINS;
    let mut observed = vec![0.0f64; hemispheres * bins + 1];
    let failed = hemispheres * bins;
    for s in &samples {
        let below = s[2] < 0.0;
        if (s[0] == 0.0 && s[1] == 0.0 && s[2] == 0.0) || (below && !transmits) {
            observed[failed] += 1.0;
            continue;
        }
        let c = (s[2].abs() as f64).clamp(0.0, 1.0 - 1e-12);
        let phi = (s[1] as f64)
            .atan2(s[0] as f64)
            .rem_euclid(std::f64::consts::TAU);
        let ci = ((c * COS_BINS as f64) as usize).min(COS_BINS - 1);
        let pi = ((phi / std::f64::consts::TAU * PHI_BINS as f64) as usize).min(PHI_BINS - 1);
        observed[below as usize * bins + ci * PHI_BINS + pi] += 1.0;
    }
    let cell = (1.0 / (COS_BINS * SUB) as f64) * (std::f64::consts::TAU / (PHI_BINS * SUB) as f64);
    let col = pdf_column(mode);
    let mut expected = vec![0.0f64; hemispheres * bins + 1];
    for h in 0..hemispheres {
        let (nc, np) = ((COS_BINS * SUB) as u32, (PHI_BINS * SUB) as u32);
        let grid = if h == 0 {
            kernels.pdf_grid(ctx, case, nc, np)
        } else {
            kernels.pdf_grid_below(ctx, case, nc, np)
        }
        .expect("pdf grid");
        for (i, g) in grid.iter().enumerate() {
            let (ci, pi) = (i / (PHI_BINS * SUB), i % (PHI_BINS * SUB));
            let bin = h * bins + (ci / SUB) * PHI_BINS + pi / SUB;
            expected[bin] += g[col] as f64 * cell * pdf_scale * SAMPLES as f64;
        }
    }
    let inside: f64 = expected[..failed].iter().sum();
    expected[failed] = (SAMPLES as f64 - inside).max(0.0);
    chi_square(&observed, &expected)
}

fn cases() -> Vec<(String, SamplingCase)> {
    let mut v = Vec::new();
    for &roughness in &[0.3f32, 0.5, 0.8, 1.0] {
        for &cos_v in &[0.95f32, 0.5, 0.15] {
            for &(metallic, base) in &[(0.0f32, 0.8f32), (1.0, 0.9)] {
                v.push((
                    format!("roughness {roughness}, cos θv {cos_v}, metallic {metallic}"),
                    SamplingCase {
                        base_color: base,
                        metallic,
                        alpha: roughness * roughness,
                        specular: 1.0,
                        cos_theta_v: cos_v,
                        ..Default::default()
                    },
                ));
            }
        }
    }
    // KHR_materials_transmission: thin-walled, and refracting into and out of
    // a volume (relative IOR 1.5 and 1/1.5, with total internal reflection).
    for &(transmission, eta, roughness) in &[
        (1.0f32, 0.0f32, 0.5f32),
        (0.7, 1.5, 0.4),
        (1.0, 1.0 / 1.5, 0.6),
    ] {
        for &cos_v in &[0.9f32, 0.4] {
            v.push((
                format!("transmission {transmission} (eta {eta}), roughness {roughness}, cos θv {cos_v}"),
                SamplingCase {
                    base_color: 0.8,
                    metallic: 0.0,
                    alpha: roughness * roughness,
                    specular: 1.0,
                    cos_theta_v: cos_v,
                    transmission,
                    eta,
                    ..Default::default()
                },
            ));
        }
    }
    // KHR_materials_sheen over a dielectric: the mixture's lobe choice counts it.
    for &(sheen, sheen_roughness) in &[(1.0f32, 0.3f32), (0.5, 0.8)] {
        for &cos_v in &[0.9f32, 0.3] {
            v.push((
                format!("sheen {sheen} (roughness {sheen_roughness}), cos θv {cos_v}"),
                SamplingCase {
                    base_color: 0.5,
                    metallic: 0.0,
                    alpha: 0.25,
                    specular: 1.0,
                    cos_theta_v: cos_v,
                    sheen,
                    sheen_roughness,
                    ..Default::default()
                },
            ));
        }
    }
    // KHR_materials_iridescence on a dielectric and a metal: the film changes
    // the Fresnel terms only, which the sampler's weights must follow.
    for &(metallic, base) in &[(0.0f32, 0.5f32), (1.0, 0.9)] {
        v.push((
            format!("iridescence (400 nm, IOR 1.3), metallic {metallic}"),
            SamplingCase {
                base_color: base,
                metallic,
                alpha: 0.3,
                specular: 1.0,
                cos_theta_v: 0.6,
                iridescence: 1.0,
                iridescence_ior: 1.3,
                iridescence_thickness: 400.0,
                ..Default::default()
            },
        ));
    }
    // KHR_materials_anisotropy: the base lobe stretched along a direction at
    // 0 and 60 degrees from the view's azimuth, a metal and a transmitting
    // dielectric (its BTDF shares the anisotropic lobe).
    for &(metallic, transmission, eta, strength, rotation, cos_v) in &[
        (1.0f32, 0.0f32, 0.0f32, 0.8f32, 0.0f32, 0.5f32),
        (1.0, 0.0, 0.0, 1.0, 1.047, 0.8),
        (0.0, 0.0, 0.0, 0.6, 1.047, 0.3),
        (0.0, 1.0, 1.5, 0.7, 0.5, 0.7),
    ] {
        v.push((
            format!("anisotropy {strength} at {rotation} rad, metallic {metallic}, transmission {transmission} (eta {eta}), cos θv {cos_v}"),
            SamplingCase {
                base_color: 0.8,
                metallic,
                alpha: 0.16,
                specular: 1.0,
                cos_theta_v: cos_v,
                transmission,
                eta,
                anisotropy: strength,
                aniso_rotation: rotation,
                ..Default::default()
            },
        ));
    }
    // KHR_materials_clearcoat over a dielectric and a metal: the specular
    // family mixes the base's lobe with the coat's.
    for &(coat, coat_roughness) in &[(1.0f32, 0.3f32), (0.5, 0.6)] {
        for &cos_v in &[0.95f32, 0.5, 0.15] {
            for &(metallic, base, roughness) in &[(0.0f32, 0.8f32, 0.8f32), (1.0, 0.9, 0.5)] {
                v.push((
                    format!("clearcoat {coat} (roughness {coat_roughness}) over roughness {roughness}, cos θv {cos_v}, metallic {metallic}"),
                    SamplingCase {
                        base_color: base,
                        metallic,
                        alpha: roughness * roughness,
                        specular: 1.0,
                        cos_theta_v: cos_v,
                        clearcoat: coat,
                        coat_alpha: coat_roughness * coat_roughness,
                        ..Default::default()
                    },
                ));
            }
        }
    }
    v
}

#[test]
fn samplers_match_their_pdfs_by_chi_square() {
    let (_lock, ctx) = common::gpu();
    let kernels = BsdfKernels::new(&ctx).expect("sampling kernels");
    let mut failures = Vec::new();
    let mut tests = 0;
    for (name, case) in cases() {
        for mode in [
            SamplingMode::DiffuseLobe,
            SamplingMode::SpecularLobe,
            SamplingMode::Mixture,
        ] {
            if mode == SamplingMode::DiffuseLobe && case.metallic == 1.0 {
                continue; // the same cosine sampler as the dielectric's
            }
            tests += 1;
            let (p, dof) = sampling_p_value(&ctx, &kernels, &case, mode, 1.0);
            println!("{name}, {mode:?}: p = {p:.4} ({dof} dof)");
            if p < ALPHA {
                failures.push(format!("{name}, {mode:?}: p = {p:.2e}"));
            }
        }
    }
    kernels.destroy(&ctx);
    common::assert_no_validation_errors(&ctx);
    assert!(
        failures.is_empty(),
        "{} of {tests} sampling tests rejected their pdf:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn a_pdf_off_by_ten_percent_is_rejected() {
    let (_lock, ctx) = common::gpu();
    let kernels = BsdfKernels::new(&ctx).expect("sampling kernels");
    // The test has the power to see a 10 % pdf error, for every sampler.
    for (name, case) in cases().into_iter().step_by(5) {
        for mode in [
            SamplingMode::DiffuseLobe,
            SamplingMode::SpecularLobe,
            SamplingMode::Mixture,
        ] {
            let (p, _) = sampling_p_value(&ctx, &kernels, &case, mode, 1.1);
            println!("{name}, {mode:?}, pdf × 1.1: p = {p:.2e}");
            assert!(
                p < ALPHA,
                "{name}, {mode:?}: a pdf × 1.1 passed (p = {p:.3})"
            );
        }
    }
    kernels.destroy(&ctx);
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn anisotropic_metal_matches_the_closed_form() {
    // KHR_materials_anisotropy's lobe, evaluated by the GLSL BSDF on a grid of
    // light directions, against the extension's formulas written out here:
    // a grey metal (F Schlick's of its colour), alpha_t = mix(alpha, 1, s^2)
    // along the direction, alpha across it, separable Smith G1.
    let (_lock, ctx) = common::gpu();
    let kernels = BsdfKernels::new(&ctx).expect("sampling kernels");
    let (alpha, strength, rotation, cos_v, base) = (0.16f64, 0.8f64, 0.6f64, 0.7f64, 0.8f64);
    let case = SamplingCase {
        base_color: base as f32,
        metallic: 1.0,
        alpha: alpha as f32,
        specular: 1.0,
        cos_theta_v: cos_v as f32,
        anisotropy: strength as f32,
        aniso_rotation: rotation as f32,
        ..Default::default()
    };
    let (nc, np) = (16u32, 32u32);
    let grid = kernels.pdf_grid(&ctx, &case, nc, np).expect("grid");
    let at = alpha + (1.0 - alpha) * strength * strength;
    let ab = alpha;
    let t = glam::DVec3::new(rotation.cos(), rotation.sin(), 0.0);
    let b = glam::DVec3::Z.cross(t);
    let v = glam::DVec3::new((1.0 - cos_v * cos_v).sqrt(), 0.0, cos_v);
    // In the lobe's frame (t, b, n).
    let local = |x: glam::DVec3| glam::DVec3::new(x.dot(t), x.dot(b), x.z);
    let mut worst = 0.0f64;
    let mut peak = 0.0f64;
    for (i, g) in grid.iter().enumerate() {
        let c = ((i as u32 / np) as f64 + 0.5) / nc as f64;
        let phi = std::f64::consts::TAU * ((i as u32 % np) as f64 + 0.5) / np as f64;
        let s = (1.0 - c * c).sqrt();
        let l = glam::DVec3::new(s * phi.cos(), s * phi.sin(), c);
        let h = (v + l).normalize();
        let f = base + (1.0 - base) * (1.0 - v.dot(h)).powi(5);
        let want = f * common::anisotropic_ggx(local(v), local(l), at, ab) * c;
        peak = peak.max(want);
        worst = worst.max((g[3] as f64 - want).abs() / want.max(1e-3));
    }
    println!("anisotropic metal: f·cos up to {peak:.3}, largest relative difference {worst:.2e}");
    assert!(
        worst < 1e-4,
        "the GLSL lobe differs from the closed form by {worst}"
    );
    // The lobe is anisotropic: swapping the direction by 90 degrees changes it.
    let turned = kernels
        .pdf_grid(
            &ctx,
            &SamplingCase {
                aniso_rotation: (rotation + std::f64::consts::FRAC_PI_2) as f32,
                ..case
            },
            nc,
            np,
        )
        .expect("grid");
    let change = grid
        .iter()
        .zip(&turned)
        .map(|(a, b)| (a[3] - b[3]).abs() as f64)
        .fold(0.0, f64::max);
    assert!(
        change > 0.1 * peak,
        "turning the direction changes nothing ({change})"
    );
    kernels.destroy(&ctx);
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn bsdf_is_reciprocal() {
    let (_lock, ctx) = common::gpu();
    let kernels = BsdfKernels::new(&ctx).expect("sampling kernels");
    // The clearcoat's layering weight is its Fresnel term at the view angle
    // (the extension's fresnel_coat), which is not reciprocal by definition;
    // transmission is checked for reflection only (refraction scales radiance
    // by 1/eta², so f(v, l) and f(l, v) differ by design).
    for (name, case) in cases().into_iter().filter(|(_, c)| c.clearcoat == 0.0) {
        let grid = kernels.reciprocity_grid(&ctx, &case, 32, 64).expect("grid");
        for (i, [f_vl, f_lv]) in grid.iter().enumerate() {
            let scale = f_vl.abs().max(f_lv.abs()).max(1e-6);
            assert!(
                (f_vl - f_lv).abs() <= 1e-4 * scale,
                "{name}: direction {i}: f(v,l) = {f_vl}, f(l,v) = {f_lv}"
            );
        }
    }
    kernels.destroy(&ctx);
    common::assert_no_validation_errors(&ctx);
}

#[test]
fn mixture_weights_integrate_to_the_albedo() {
    let (_lock, ctx) = common::gpu();
    let kernels = BsdfKernels::new(&ctx).expect("sampling kernels");
    // The mean of f·cos/pdf over the mixture's samples is the directional
    // albedo; the same integral by quadrature of the GLSL BSDF on a fine grid
    // must agree (1 %). For a white dielectric the glTF BRDF's albedo is
    // itself slightly above 1 at oblique views (its diffuse weight 1 − F uses
    // F at the half vector), so single weights above 1 are expected; the
    // largest is printed and bounded.
    let mut worst = 0.0f32;
    for &roughness in &[0.3f32, 0.5, 1.0] {
        for &cos_v in &[0.95f32, 0.5, 0.15] {
            for &metallic in &[0.0f32, 1.0] {
                let case = SamplingCase {
                    base_color: 1.0,
                    metallic,
                    alpha: roughness * roughness,
                    specular: 1.0,
                    cos_theta_v: cos_v,
                    ..Default::default()
                };
                let s = kernels
                    .samples(&ctx, &case, SamplingMode::Mixture, 400_000, SEED)
                    .expect("samples");
                let ok: Vec<f32> = s.iter().filter(|s| s[2] > 0.0).map(|s| s[3]).collect();
                assert!(ok.iter().all(|w| w.is_finite() && *w >= 0.0));
                let max = ok.iter().copied().fold(0.0f32, f32::max);
                let mc = ok.iter().map(|w| *w as f64).sum::<f64>() / s.len() as f64;
                let (nc, np) = (400u32, 800u32);
                let grid = kernels.pdf_grid(&ctx, &case, nc, np).expect("grid");
                let cell = (1.0 / nc as f64) * (std::f64::consts::TAU / np as f64);
                let quad: f64 = grid.iter().map(|g| g[3] as f64 * cell).sum();
                println!(
                    "roughness {roughness}, cos θv {cos_v}, metallic {metallic}: albedo {mc:.4} sampled, {quad:.4} by quadrature; largest weight {max:.3}"
                );
                assert!(
                    (mc - quad).abs() <= 0.01 * quad.max(0.05),
                    "sampled albedo {mc} vs quadrature {quad}"
                );
                if metallic == 0.0 {
                    // The glTF BRDF gains energy at grazing views (1.24 at
                    // cos θv 0.15, roughness 0.3): a property of the model
                    // (Mitsuba's glTF BRDF, our reference, shares it).
                    assert!(quad <= 1.3, "white dielectric albedo {quad}");
                    worst = worst.max(max);
                } else {
                    // A white metal only loses energy (single scattering), and
                    // each VNDF sample's weight, G1(l), is at most 1.
                    assert!(quad <= 1.0 + 1e-3, "white metal albedo {quad}");
                    assert!(max <= 1.0 + 1e-3, "white metal sample weight {max}");
                }
            }
        }
    }
    println!("largest single weight of a white dielectric: {worst:.3}");
    assert!(worst <= 2.5, "a single sample weight of {worst}");
    kernels.destroy(&ctx);
    common::assert_no_validation_errors(&ctx);
}

/// A sky that varies in θ and φ, with one bright blob and a black band, so
/// that the alias table has real work to do.
fn test_sky() -> vk_denoise::scene::EnvMap {
    let (w, h) = (64u32, 32u32);
    let mut texels = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let (u, v) = ((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
            let mut l = 0.2 + 0.8 * v + 0.3 * (6.0 * u).sin().abs();
            if (u - 0.3).abs() < 0.05 && (v - 0.3).abs() < 0.08 {
                l += 40.0;
            }
            if (0.7..0.75).contains(&v) {
                l = 0.0;
            }
            texels.push([l, 0.8 * l, 0.6 * l, 1.0]);
        }
    }
    vk_denoise::scene::EnvMap {
        width: w,
        height: h,
        texels,
    }
}

/// Chi-square p-value of the environment sampler against env_pdf × `scale`,
/// binned by texel: within a texel env_pdf falls as 1 / sin θ, so the
/// texel's probability is exactly env_pdf(centre) · 2π² sin θ_centre / (w h).
/// Also the share of samples whose returned pdf differs from env_pdf of the
/// returned direction by more than 1e-3.
fn env_p_value(
    ctx: &std::sync::Arc<vk_denoise::gpu::GpuContext>,
    scene: &vk_denoise::render::GpuScene,
    sky: &vk_denoise::scene::EnvMap,
    scale: f64,
) -> (f64, usize, f64) {
    use std::f64::consts::PI;
    use vk_denoise::render::selftest::env_sampling;
    const N: u32 = 1_000_000;
    let (w, h) = (sky.width as usize, sky.height as usize);
    let out = env_sampling(ctx, scene, 0, N, SEED).expect("samples");
    let (samples, pdfs) = out.split_at(N as usize);
    let mut observed = vec![0.0f64; w * h];
    let mut mismatched = 0usize;
    for (s, e) in samples.iter().zip(pdfs) {
        if s[3] > 0.0 {
            // Mitsuba's lat-long convention, as the renderer's (no rotation).
            let (x, y, z) = (s[0] as f64, s[1] as f64, s[2] as f64);
            let u = (-x).atan2(z) / (2.0 * PI) + 0.5;
            let v = y.clamp(-1.0, 1.0).acos() / PI;
            let tx = ((u * w as f64) as usize).min(w - 1);
            let ty = ((v * h as f64) as usize).min(h - 1);
            observed[ty * w + tx] += 1.0;
        }
        if (s[3] - e[0]).abs() > 1e-3 * s[3].abs().max(e[0].abs()) {
            mismatched += 1;
        }
    }
    let centre = env_sampling(ctx, scene, 1, (w * h) as u32, 0).expect("texel pdfs");
    let expected: Vec<f64> = centre
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let sin_theta = (PI * ((i / w) as f64 + 0.5) / h as f64).sin();
            c[0] as f64 * 2.0 * PI * PI * sin_theta / (w * h) as f64 * scale * N as f64
        })
        .collect();
    let (p, dof) = chi_square(&observed, &expected);
    (p, dof, mismatched as f64 / N as f64)
}

#[test]
fn environment_sampling_matches_its_pdf() {
    let (_lock, ctx) = common::gpu();
    if !ctx.caps.ray_query {
        eprintln!("skipped: the environment self-test kernel needs ray queries");
        return;
    }
    let scene = vk_denoise::scene::Scene {
        env: Some(test_sky()),
        ..vk_denoise::scene::procedural::furnace(0.5)
    };
    let gpu_scene = vk_denoise::render::GpuScene::new(ctx.clone(), &scene).expect("scene");
    let sky = test_sky();
    let (p, dof, mismatched) = env_p_value(&ctx, &gpu_scene, &sky, 1.0);
    println!(
        "environment alias sampling: p = {p:.4} ({dof} dof); returned pdf ≠ env_pdf for {:.4} % of samples",
        mismatched * 100.0
    );
    assert!(
        p >= ALPHA,
        "environment samples reject env_pdf: p = {p:.2e}"
    );
    // Texel-edge rounding may put a rare sample in the neighbouring texel.
    assert!(
        mismatched <= 1e-3,
        "the sampler's pdf and env_pdf disagree on {mismatched:.4} of samples"
    );
    let (p_wrong, _, _) = env_p_value(&ctx, &gpu_scene, &sky, 1.1);
    println!("environment, pdf × 1.1: p = {p_wrong:.2e}");
    assert!(p_wrong < ALPHA, "a pdf × 1.1 passed (p = {p_wrong:.3})");
    drop(gpu_scene);
    common::assert_no_validation_errors(&ctx);
}

// --- emissive triangles ------------------------------------------------------

/// One emitter of the test scene: a triangle list in its own space, its
/// placement, radiance and sidedness.
struct Emitter {
    tris: Vec<[glam::Vec3; 3]>,
    transform: glam::Mat4,
    radiance: glam::Vec3,
    double_sided: bool,
}

/// Emitters above a shading point at the origin, none hiding another from
/// it: a quad facing down, a small bright triangle at a grazing tilt, a
/// double-sided triangle seen from its back, a single-sided one facing away
/// (all of its samples invalid), and a quad under a rotated, non-uniformly
/// scaled instance transform (world-space areas).
fn emitters() -> Vec<Emitter> {
    use glam::{Mat4, Quat, Vec3};
    let v = Vec3::new;
    let down_quad = vec![
        [v(-0.3, 0.0, -0.2), v(0.3, 0.0, -0.2), v(0.3, 0.0, 0.2)],
        [v(-0.3, 0.0, -0.2), v(0.3, 0.0, 0.2), v(-0.3, 0.0, 0.2)],
    ];
    vec![
        Emitter {
            tris: down_quad.clone(),
            transform: Mat4::from_translation(v(0.0, 1.0, 0.0)),
            radiance: v(4.0, 3.0, 2.0),
            double_sided: false,
        },
        Emitter {
            // Facing the origin at about 70° from the line of sight.
            tris: vec![[v(-0.9, 0.5, 0.1), v(-0.7, 0.55, 0.35), v(-0.75, 0.75, 0.15)]],
            transform: Mat4::IDENTITY,
            radiance: v(40.0, 40.0, 40.0),
            double_sided: false,
        },
        Emitter {
            // Its front faces up, away from the origin.
            tris: vec![[v(0.6, 0.8, -0.6), v(0.9, 0.8, -0.4), v(0.8, 0.8, -0.8)]],
            transform: Mat4::IDENTITY,
            radiance: v(2.0, 4.0, 6.0),
            double_sided: true,
        },
        Emitter {
            tris: vec![[v(-0.6, 0.7, -0.7), v(-0.3, 0.7, -0.8), v(-0.5, 0.7, -0.4)]],
            transform: Mat4::IDENTITY,
            radiance: v(5.0, 5.0, 5.0),
            double_sided: false,
        },
        Emitter {
            tris: down_quad,
            transform: Mat4::from_scale_rotation_translation(
                v(0.5, 1.0, 1.5),
                Quat::from_rotation_x(-0.6),
                v(0.3, 0.7, 0.9),
            ),
            radiance: v(1.0, 2.0, 3.0),
            double_sided: false,
        },
    ]
}

fn emitter_scene() -> vk_denoise::scene::Scene {
    use vk_denoise::scene::{Instance, Material, Mesh, Primitive, Scene, Vertex};
    let mut scene = Scene {
        name: "emitters above a point".into(),
        ..Default::default()
    };
    for (i, e) in emitters().into_iter().enumerate() {
        let mut vertices = Vec::new();
        for t in &e.tris {
            let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
            for p in t {
                vertices.push(Vertex {
                    position: p.to_array(),
                    normal: n.to_array(),
                    ..Default::default()
                });
            }
        }
        scene.meshes.push(Mesh {
            name: format!("emitter {i}"),
            primitives: vec![Primitive {
                indices: (0..vertices.len() as u32).collect(),
                vertices,
                material: i as u32,
            }],
        });
        scene.materials.push(Material {
            emissive: e.radiance,
            double_sided: e.double_sided,
            ..Material::diffuse("emitter", glam::Vec3::ZERO)
        });
        scene.instances.push(Instance {
            mesh: i,
            transform: e.transform,
            name: format!("emitter {i}"),
            node: None,
        });
    }
    scene
}

/// The emissive triangles in world space, in the renderer's order (instance,
/// primitive, triangle), with radiance and sidedness.
fn world_triangles() -> Vec<([glam::DVec3; 3], glam::DVec3, bool)> {
    let mut out = Vec::new();
    for e in emitters() {
        for t in &e.tris {
            let w = t.map(|p| e.transform.transform_point3(p).as_dvec3());
            out.push((w, e.radiance.as_dvec3(), e.double_sided));
        }
    }
    out
}

fn luminance(c: glam::DVec3) -> f64 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Irradiance at the origin (normal `n`) from a triangle of constant radiance
/// `l`, by Lambert's polygon formula: E = L/2 Σ_edges θ_k n·ĝ_k, which is
/// exact for a polygon wholly above the tangent plane. Seen from its back, a
/// single-sided triangle gives nothing.
fn lambert_irradiance(
    tri: &[glam::DVec3; 3],
    l: glam::DVec3,
    double_sided: bool,
    n: glam::DVec3,
) -> glam::DVec3 {
    let u = tri.map(|p| p.normalize());
    let mut sum = 0.0;
    for k in 0..3 {
        let (a, b) = (u[k], u[(k + 1) % 3]);
        let theta = a.dot(b).clamp(-1.0, 1.0).acos();
        sum += theta * n.dot(a.cross(b).normalize());
    }
    // Counter-clockwise as seen from the origin (the front faces it) gives a
    // negative sum with this edge order.
    let front_faces_origin = (tri[1] - tri[0]).cross(tri[2] - tri[0]).dot(-tri[0]) > 0.0;
    if !front_faces_origin && !double_sided {
        return glam::DVec3::ZERO;
    }
    l * (0.5 * sum.abs())
}

/// The emissive sampler from the origin: chi-square of where samples land,
/// binned by triangle and by a 6×6 barycentric grid (sampling is uniform in
/// area, so a cell's probability is exactly the triangle's power share times
/// the cell's share of the area; `scale` multiplies the expected counts),
/// the share of valid samples whose pdf differs from the pdf emissive_pdf
/// gives the direction (MIS's view) by more than 1e-4, the share of samples
/// whose traced ray hits a different triangle, and the NEE estimate of the
/// irradiance at two normals against Lambert's formula (estimate, standard
/// error, exact) per normal.
struct EmissiveResult {
    p: f64,
    dof: usize,
    pdf_mismatched: f64,
    off_target: f64,
    irradiance: Vec<(f64, f64, f64)>,
}

fn emissive_check(
    ctx: &std::sync::Arc<vk_denoise::gpu::GpuContext>,
    scene: &vk_denoise::render::GpuScene,
    scale: f64,
) -> EmissiveResult {
    use glam::DVec3;
    const N: u32 = 1_000_000;
    const GRID: usize = 6;
    let tris = world_triangles();
    let out =
        vk_denoise::render::selftest::emissive_sampling(ctx, scene, glam::Vec3::ZERO, N, SEED)
            .expect("emissive samples");
    let power: Vec<f64> = tris
        .iter()
        .map(|(t, l, two)| {
            0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length()
                * luminance(*l)
                * if *two { 2.0 } else { 1.0 }
        })
        .collect();
    let total: f64 = power.iter().sum();
    let cell = |a: usize, b: usize| a * GRID + b;
    let mut observed = vec![0.0f64; tris.len() * GRID * GRID];
    let mut expected = vec![0.0f64; tris.len() * GRID * GRID];
    for (i, p) in power.iter().enumerate() {
        for a in 0..GRID {
            for b in 0..GRID - a {
                // Squares wholly inside b1 + b2 ≤ 1, halves on the diagonal.
                let area = if a + b + 1 < GRID { 1.0 } else { 0.5 } / (GRID * GRID) as f64;
                expected[i * GRID * GRID + cell(a, b)] = N as f64 * p / total * area / 0.5 * scale;
            }
        }
    }
    let normals = [DVec3::Y, DVec3::new(0.3, 1.0, 0.2).normalize()];
    let mut sums = vec![(DVec3::ZERO, DVec3::ZERO); normals.len()];
    let (mut mismatched, mut valid, mut off_target) = (0usize, 0usize, 0usize);
    for s in out.chunks_exact(3) {
        let (dir, traced, li) = (s[0], s[1], s[2]);
        if traced[1] < 0.0 {
            off_target += 1;
            continue;
        }
        let light = traced[1] as usize;
        let (b1, b2) = (traced[2] as f64, traced[3] as f64);
        let a = ((b1 * GRID as f64) as usize).min(GRID - 1);
        let b = ((b2 * GRID as f64) as usize).min(GRID - 1 - a);
        observed[light * GRID * GRID + cell(a, b)] += 1.0;
        if dir[3] > 0.0 {
            valid += 1;
            if (dir[3] - traced[0]).abs() > 1e-4 * dir[3].max(traced[0]) {
                mismatched += 1;
            }
            let wi = DVec3::new(dir[0] as f64, dir[1] as f64, dir[2] as f64);
            let l = DVec3::new(li[0] as f64, li[1] as f64, li[2] as f64);
            for (k, n) in normals.iter().enumerate() {
                let x = l * n.dot(wi).max(0.0) / dir[3] as f64;
                sums[k].0 += x;
                sums[k].1 += x * x;
            }
        }
    }
    let (p, dof) = chi_square(&observed, &expected);
    let irradiance = normals
        .iter()
        .zip(&sums)
        .map(|(n, (s, s2))| {
            let exact: DVec3 = tris
                .iter()
                .map(|(t, l, two)| lambert_irradiance(t, *l, *two, *n))
                .sum();
            let mean = *s / N as f64;
            let var = (*s2 / N as f64 - mean * mean) / N as f64;
            (
                luminance(mean),
                luminance(var.max(DVec3::ZERO)).sqrt(),
                luminance(exact),
            )
        })
        .collect();
    EmissiveResult {
        p,
        dof,
        pdf_mismatched: mismatched as f64 / valid.max(1) as f64,
        off_target: off_target as f64 / N as f64,
        irradiance,
    }
}

#[test]
fn emissive_triangle_sampling_matches_its_pdf_and_lamberts_formula() {
    let (_lock, ctx) = common::gpu();
    if !ctx.caps.ray_query {
        eprintln!("skipped: the emissive self-test kernel needs ray queries");
        return;
    }
    let scene = emitter_scene();
    let gpu_scene = vk_denoise::render::GpuScene::new(ctx.clone(), &scene).expect("scene");
    assert_eq!(gpu_scene.num_emissive as usize, world_triangles().len());
    let r = emissive_check(&ctx, &gpu_scene, 1.0);
    println!(
        "emissive sampling: p = {:.4} ({} dof); pdf ≠ emissive_pdf of the hit for {:.4} % of valid samples; {:.4} % reach another triangle",
        r.p,
        r.dof,
        r.pdf_mismatched * 100.0,
        r.off_target * 100.0
    );
    assert!(
        r.p >= ALPHA,
        "emissive samples reject their pdf: p = {:.2e}",
        r.p
    );
    assert!(
        r.pdf_mismatched <= 1e-3,
        "NEE and MIS pdfs disagree on {:.4} of samples",
        r.pdf_mismatched
    );
    assert!(
        r.off_target <= 1e-3,
        "{:.4} of samples trace to another triangle",
        r.off_target
    );
    for (k, (est, se, exact)) in r.irradiance.iter().enumerate() {
        let rel = est / exact - 1.0;
        println!(
            "  normal {k}: NEE irradiance {est:.5} ± {se:.5} vs Lambert's formula {exact:.5} ({:+.3} %)",
            rel * 100.0
        );
        assert!(
            (est - exact).abs() <= 4.0 * se + 1e-4 * exact,
            "normal {k}: NEE irradiance {est:.5} vs {exact:.5} ({:+.2} %, {:.1} standard errors)",
            rel * 100.0,
            (est - exact).abs() / se
        );
    }
    let wrong = emissive_check(&ctx, &gpu_scene, 1.1);
    println!("emissive, pdf × 1.1: p = {:.2e}", wrong.p);
    assert!(wrong.p < ALPHA, "a pdf × 1.1 passed (p = {:.3})", wrong.p);
    drop(gpu_scene);
    common::assert_no_validation_errors(&ctx);
}
