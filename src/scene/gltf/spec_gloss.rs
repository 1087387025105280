//! KHR_materials_pbrSpecularGlossiness (archived) converted to metallic-roughness,
//! per texel when textured. The conversion solves for the metallic value that
//! reproduces the specular colour's brightness with the 4 % dielectric F0:
//! with D = brightness of the diffuse colour, S = that of the specular colour
//! and k = 1 − max(specular),
//!   0.04 m² + (D k / 0.96 + S − 0.08) m + (0.04 − S) = 0,
//! then blends the base colour implied by the diffuse lobe with the one implied
//! by the specular lobe by m², and takes roughness = 1 − glossiness.
use glam::Vec3;

const DIELECTRIC_F0: f32 = 0.04;

fn perceived_brightness(c: Vec3) -> f32 {
    (0.299 * c.x * c.x + 0.587 * c.y * c.y + 0.114 * c.z * c.z).sqrt()
}

fn solve_metallic(diffuse: f32, specular: f32, one_minus_specular_strength: f32) -> f32 {
    if specular < DIELECTRIC_F0 {
        return 0.0;
    }
    let a = DIELECTRIC_F0;
    let b = diffuse * one_minus_specular_strength / (1.0 - DIELECTRIC_F0) + specular
        - 2.0 * DIELECTRIC_F0;
    let c = DIELECTRIC_F0 - specular;
    let d = (b * b - 4.0 * a * c).max(0.0);
    ((-b + d.sqrt()) / (2.0 * a)).clamp(0.0, 1.0)
}

/// Linear diffuse and specular colours and glossiness → (base colour, metallic, roughness).
pub fn convert(diffuse: Vec3, specular: Vec3, glossiness: f32) -> (Vec3, f32, f32) {
    let one_minus = 1.0 - specular.max_element();
    let metallic = solve_metallic(
        perceived_brightness(diffuse),
        perceived_brightness(specular),
        one_minus,
    );
    let from_diffuse = diffuse * (one_minus / (1.0 - DIELECTRIC_F0) / (1.0 - metallic).max(1e-4));
    let from_specular =
        (specular - Vec3::splat(DIELECTRIC_F0 * (1.0 - metallic))) / metallic.max(1e-4);
    let base = from_diffuse
        .lerp(from_specular, metallic * metallic)
        .clamp(Vec3::ZERO, Vec3::ONE);
    (base, metallic, (1.0 - glossiness).clamp(0.0, 1.0))
}

pub fn srgb_decode(c: u8) -> f32 {
    crate::image_io::srgb_to_linear(c as f32 / 255.0)
}

pub fn srgb_encode(v: f32) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dielectric_keeps_its_diffuse_colour() {
        let d = Vec3::new(0.5, 0.2, 0.1);
        let (base, m, r) = convert(d, Vec3::splat(0.04), 0.25);
        assert_eq!(m, 0.0);
        assert!((base - d).abs().max_element() < 1e-5, "{base:?}");
        assert!((r - 0.75).abs() < 1e-6);
    }

    #[test]
    fn black_diffuse_with_coloured_specular_is_a_metal() {
        let gold = Vec3::new(1.0, 0.77, 0.34);
        let (base, m, _) = convert(Vec3::ZERO, gold, 1.0);
        assert!(m > 0.95, "metallic {m}");
        assert!((base - gold).abs().max_element() < 0.05, "{base:?}");
    }

    #[test]
    fn srgb_round_trips() {
        for v in [0u8, 1, 10, 128, 200, 255] {
            assert_eq!(srgb_encode(srgb_decode(v)), v);
        }
    }
}
