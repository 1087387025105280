//! The default environment: a clear sky with a sun, from Preetham, Shirley
//! and Smits, "A Practical Analytic Model for Daylight" (SIGGRAPH 1999),
//! built as an equirectangular [`EnvMap`] so the renderer's env-map
//! importance sampling serves it like any HDRI.
//!
//! - Sky: Perez et al.'s luminance distribution for Y, x and y with the
//!   paper's turbidity-linear coefficients (its appendix A.2), its zenith
//!   luminance and zenith chromaticity fits; Yxy → XYZ → linear sRGB.
//! - Sun: a disc of the sun's angular diameter (0.533°) whose radiance is the
//!   extraterrestrial sun's attenuated along the air mass (Kasten and Young
//!   1989) by Rayleigh scattering and the paper's turbidity-dependent aerosol
//!   (Ångström α = 1.3, β = 0.04608 T − 0.04586; its appendix A.3), at one
//!   wavelength per channel (R 610 nm, G 550 nm, B 465 nm). Ozone and water
//!   absorption and limb darkening are left out.
//! - Ground (below the horizon): a Lambertian ground of `ground_albedo` lit by
//!   the sky and the sun.
//!
//! Units: photometric luminance scaled by [`SKY_UNITS_PER_NIT`], so that 1.0
//! is 19 661 cd/m², the luminance that saturates a camera at EV100 = 14
//! (1.2 · 2^14), one stop over "sunny 16" (EV100 15): the exposure at which a
//! default render of a model looks as bright as under a typical HDRI
//! (DamagedHelmet's pixels, 64², 4 frames: mean sRGB luminance 0.27 under this sky at
//! exposure 0, 0.22 under royal_esplanade; at EV100 15 it was 0.155).
use super::envmap::{direction_of_uv, EnvMap};
use glam::Vec3;
use std::f64::consts::PI;

/// Renderer radiance per cd/m² of the sky's luminance (1 / 19 661).
pub const SKY_UNITS_PER_NIT: f64 = 1.0 / (1.2 * 16384.0);

/// The sun's angular radius, radians (0.533° across).
pub const SUN_ANGULAR_RADIUS: f64 = 0.533 / 2.0 * PI / 180.0;

/// The extraterrestrial sun's illuminance at normal incidence, lux (the
/// solar constant, 1361 W/m², at about 94 lm/W).
pub const SOLAR_ILLUMINANCE: f64 = 128_000.0;

/// A clear sky with a sun ([`Sky::env_map`] builds it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sky {
    /// The sun's elevation above the horizon, degrees (0..=90).
    pub sun_elevation: f32,
    /// The sun's azimuth, degrees from +Z towards +X (0: behind a camera on
    /// +Z looking at the origin, so a model facing +Z, as glTF's do, is lit
    /// from the front).
    pub sun_azimuth: f32,
    /// Atmospheric turbidity (Preetham's T; 2 very clear, 3 clear, 6 hazy;
    /// the model holds for 1.7..=10).
    pub turbidity: f32,
    /// Albedo of the ground below the horizon (0..=1).
    pub ground_albedo: f32,
}

impl Default for Sky {
    /// A clear mid-morning sky: the sun 45° up, 30° round from the front.
    fn default() -> Self {
        Self {
            sun_elevation: 45.0,
            sun_azimuth: 30.0,
            turbidity: 2.5,
            ground_albedo: 0.25,
        }
    }
}

/// The parameters of a [`Sky`] that the model cannot use.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SkyError {
    /// The sun's elevation is outside 0..=90 degrees.
    #[error("the sun's elevation must be between 0 and 90 degrees, not {0}")]
    Elevation(f32),
    /// The azimuth is not a finite number.
    #[error("the sun's azimuth must be a finite number of degrees, not {0}")]
    Azimuth(f32),
    /// The turbidity is outside the model's range.
    #[error("the turbidity must be between 1.7 and 10 (Preetham's model holds there), not {0}")]
    Turbidity(f32),
    /// The ground albedo is outside 0..=1.
    #[error("the ground albedo must be between 0 and 1, not {0}")]
    GroundAlbedo(f32),
}

/// Perez et al.'s distribution: (1 + A e^(B / cos θ)) (1 + C e^(D γ) + E cos² γ).
fn perez(c: [f64; 5], cos_theta: f64, gamma: f64) -> f64 {
    let cos_gamma = gamma.cos();
    (1.0 + c[0] * (c[1] / cos_theta.max(0.01)).exp())
        * (1.0 + c[2] * (c[3] * gamma).exp() + c[4] * cos_gamma * cos_gamma)
}

/// The sky model for one sun position and turbidity, in the paper's terms.
struct Preetham {
    sun: [f64; 3],
    theta_sun: f64,
    coef: [[f64; 5]; 3],
    zenith: [f64; 3], // Y (cd/m²), x, y
}

impl Preetham {
    fn new(sun: [f64; 3], t: f64) -> Self {
        let theta_sun = sun[1].clamp(-1.0, 1.0).acos();
        // Appendix A.2: the Perez coefficients, linear in turbidity.
        let coef = [
            [
                0.1787 * t - 1.4630,
                -0.3554 * t + 0.4275,
                -0.0227 * t + 5.3251,
                0.1206 * t - 2.5771,
                -0.0670 * t + 0.3703,
            ],
            [
                -0.0193 * t - 0.2592,
                -0.0665 * t + 0.0008,
                -0.0004 * t + 0.2125,
                -0.0641 * t - 0.8989,
                -0.0033 * t + 0.0452,
            ],
            [
                -0.0167 * t - 0.2608,
                -0.0950 * t + 0.0092,
                -0.0079 * t + 0.2102,
                -0.0441 * t - 1.6537,
                -0.0109 * t + 0.0529,
            ],
        ];
        // Zenith luminance (kcd/m²) and chromaticity.
        let chi = (4.0 / 9.0 - t / 120.0) * (PI - 2.0 * theta_sun);
        let yz = ((4.0453 * t - 4.9710) * chi.tan() - 0.2155 * t + 2.4192).max(0.0) * 1000.0;
        let th = [theta_sun.powi(3), theta_sun.powi(2), theta_sun, 1.0];
        let poly = |m: [[f64; 4]; 3]| {
            let row = |r: [f64; 4]| r.iter().zip(th).map(|(a, b)| a * b).sum::<f64>();
            t * t * row(m[0]) + t * row(m[1]) + row(m[2])
        };
        let xz = poly([
            [0.00166, -0.00375, 0.00209, 0.0],
            [-0.02903, 0.06377, -0.03202, 0.00394],
            [0.11693, -0.21196, 0.06052, 0.25886],
        ]);
        let yz_chroma = poly([
            [0.00275, -0.00610, 0.00317, 0.0],
            [-0.04214, 0.08970, -0.04153, 0.00516],
            [0.15346, -0.26756, 0.06670, 0.26688],
        ]);
        Self {
            sun,
            theta_sun,
            coef,
            zenith: [yz, xz, yz_chroma],
        }
    }

    /// Linear sRGB radiance of the sky (no sun) along `d` (d.y ≥ 0), in renderer units.
    fn sky_rgb(&self, d: [f64; 3]) -> [f64; 3] {
        let cos_theta = d[1].max(0.0);
        let cos_gamma =
            (d[0] * self.sun[0] + d[1] * self.sun[1] + d[2] * self.sun[2]).clamp(-1.0, 1.0);
        let gamma = cos_gamma.acos();
        let mut yxy = [0.0; 3];
        for (k, out) in yxy.iter_mut().enumerate() {
            let f = perez(self.coef[k], cos_theta, gamma);
            let f0 = perez(self.coef[k], self.theta_sun.cos(), self.theta_sun);
            *out = self.zenith[k] * f / f0;
        }
        let [lum, x, y] = yxy;
        xyy_to_linear_srgb(x, y, lum * SKY_UNITS_PER_NIT)
    }
}

/// CIE xyY → linear sRGB (Rec. 709 primaries, D65).
fn xyy_to_linear_srgb(x: f64, y: f64, lum: f64) -> [f64; 3] {
    let y = y.max(1e-6);
    let (cx, cy, cz) = (x * lum / y, lum, (1.0 - x - y) * lum / y);
    [
        (3.2406 * cx - 1.5372 * cy - 0.4986 * cz).max(0.0),
        (-0.9689 * cx + 1.8758 * cy + 0.0415 * cz).max(0.0),
        (0.0557 * cx - 0.2040 * cy + 1.0570 * cz).max(0.0),
    ]
}

/// Relative air mass at zenith angle `z` (radians), Kasten and Young 1989.
fn air_mass(z: f64) -> f64 {
    let deg = z.to_degrees().min(90.0);
    1.0 / (z.cos().max(0.0) + 0.50572 * (96.07995 - deg).powf(-1.6364))
}

/// Transmittance of the atmosphere at wavelength `lambda` (µm) along air mass `m`.
fn transmittance(lambda: f64, m: f64, turbidity: f64) -> f64 {
    let rayleigh = 0.008735 * lambda.powf(-4.08);
    let beta = (0.04608 * turbidity - 0.04586).max(0.0);
    let aerosol = beta * lambda.powf(-1.3);
    (-m * (rayleigh + aerosol)).exp()
}

impl Sky {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), SkyError> {
        if !(0.0..=90.0).contains(&self.sun_elevation) {
            return Err(SkyError::Elevation(self.sun_elevation));
        }
        if !self.sun_azimuth.is_finite() {
            return Err(SkyError::Azimuth(self.sun_azimuth));
        }
        if !(1.7..=10.0).contains(&self.turbidity) {
            return Err(SkyError::Turbidity(self.turbidity));
        }
        if !(0.0..=1.0).contains(&self.ground_albedo) {
            return Err(SkyError::GroundAlbedo(self.ground_albedo));
        }
        Ok(())
    }

    /// The unit direction towards the sun.
    pub fn sun_direction(&self) -> Vec3 {
        let (e, a) = (
            (self.sun_elevation as f64).to_radians(),
            (self.sun_azimuth as f64).to_radians(),
        );
        Vec3::new(
            (a.sin() * e.cos()) as f32,
            e.sin() as f32,
            (a.cos() * e.cos()) as f32,
        )
    }

    fn model(&self) -> Preetham {
        let s = self.sun_direction();
        Preetham::new([s.x as f64, s.y as f64, s.z as f64], self.turbidity as f64)
    }

    /// Linear sRGB radiance of the sky alone (no sun, no ground) along the
    /// unit direction `d` above the horizon: the analytic model itself.
    pub fn sky_radiance(&self, d: Vec3) -> [f64; 3] {
        if d.y < 0.0 {
            return [0.0; 3];
        }
        self.model().sky_rgb([d.x as f64, d.y as f64, d.z as f64])
    }

    /// Linear sRGB radiance of the sun's disc (renderer units).
    pub fn sun_radiance(&self) -> [f64; 3] {
        let z = (90.0 - self.sun_elevation as f64).to_radians();
        let m = air_mass(z);
        let t = self.turbidity as f64;
        let omega = 2.0 * PI * (1.0 - SUN_ANGULAR_RADIUS.cos());
        let l = SOLAR_ILLUMINANCE / omega * SKY_UNITS_PER_NIT;
        [0.610, 0.550, 0.465].map(|lambda| l * transmittance(lambda, m, t))
    }

    /// Illuminance on a horizontal surface from the sun and the sky, in
    /// renderer units (irradiance-like: a white Lambertian floor's radiance
    /// is this over π), integrated numerically from the analytic model.
    pub fn horizontal_irradiance(&self) -> [f64; 3] {
        let model = self.model();
        let (nt, np) = (512, 1024);
        let mut e = [0.0; 3];
        for i in 0..nt {
            let theta = (i as f64 + 0.5) / nt as f64 * PI / 2.0;
            for j in 0..np {
                let phi = (j as f64 + 0.5) / np as f64 * 2.0 * PI;
                let d = [
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                ];
                let l = model.sky_rgb(d);
                let w = theta.cos() * theta.sin() * (PI / 2.0 / nt as f64) * (2.0 * PI / np as f64);
                for c in 0..3 {
                    e[c] += l[c] * w;
                }
            }
        }
        let omega = 2.0 * PI * (1.0 - SUN_ANGULAR_RADIUS.cos());
        let sun = self.sun_radiance();
        let cos_sun = (self.sun_elevation as f64).to_radians().sin();
        for c in 0..3 {
            e[c] += sun[c] * omega * cos_sun;
        }
        e
    }

    /// The map width the CLI and the viewer build the default sky at: it
    /// resolves the sun's disc over about three texels.
    pub const MAP_WIDTH: u32 = 2048;

    /// The sky as an equirectangular map of `width` × `width / 2` texels
    /// ([`Self::MAP_WIDTH`] resolves the sun's disc over about three texels). Each texel holds
    /// the mean radiance over its solid angle: the sun's disc is supersampled,
    /// so the map carries exactly the sun's power wherever its disc falls.
    pub fn env_map(&self, width: u32) -> Result<EnvMap, SkyError> {
        self.validate()?;
        let width = width.max(16);
        let height = width / 2;
        let model = self.model();
        let sun = self.sun_direction();
        let sun = [sun.x as f64, sun.y as f64, sun.z as f64];
        let sun_rgb = self.sun_radiance();
        let cos_sun_radius = SUN_ANGULAR_RADIUS.cos();
        // A texel is at most this far across (at the equator), radians.
        let texel_angle = 2.0 * PI / width as f64 * std::f64::consts::SQRT_2;
        let ground = {
            let e = self.horizontal_irradiance();
            e.map(|c| c * self.ground_albedo as f64 / PI)
        };
        let mut texels = Vec::with_capacity((width * height) as usize);
        for y in 0..height {
            for x in 0..width {
                let (u, v) = (
                    (x as f64 + 0.5) / width as f64,
                    (y as f64 + 0.5) / height as f64,
                );
                let d = direction_of_uv(u, v);
                let mut c = if d[1] >= 0.0 {
                    model.sky_rgb(d)
                } else {
                    ground
                };
                let cos_to_sun = d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2];
                if cos_to_sun.clamp(-1.0, 1.0).acos() < SUN_ANGULAR_RADIUS + texel_angle {
                    // The sun's share of the texel, by 16×16 subsamples weighted by
                    // their solid angle (sin θ).
                    let (mut covered, mut total) = (0.0, 0.0);
                    for sy in 0..16 {
                        for sx in 0..16 {
                            let su = (x as f64 + (sx as f64 + 0.5) / 16.0) / width as f64;
                            let sv = (y as f64 + (sy as f64 + 0.5) / 16.0) / height as f64;
                            let sd = direction_of_uv(su, sv);
                            let w = (PI * sv).sin();
                            total += w;
                            if sd[0] * sun[0] + sd[1] * sun[1] + sd[2] * sun[2] >= cos_sun_radius {
                                covered += w;
                            }
                        }
                    }
                    let f = covered / total.max(1e-12);
                    for k in 0..3 {
                        c[k] += f * sun_rgb[k];
                    }
                }
                texels.push([c[0] as f32, c[1] as f32, c[2] as f32, 1.0]);
            }
        }
        Ok(EnvMap {
            width,
            height,
            texels,
        })
    }

    /// One line naming it, for the render's report.
    pub fn describe(&self) -> String {
        format!(
            "the default sky (Preetham: sun {:.0}° up at azimuth {:.0}°, turbidity {}, ground albedo {})",
            self.sun_elevation, self.sun_azimuth, self.turbidity, self.ground_albedo
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_zenith_is_blue_and_the_sun_dominates_the_irradiance() {
        let sky = Sky::default();
        let z = sky.sky_radiance(Vec3::Y);
        assert!(z[2] > z[0], "zenith {z:?} is not bluish");
        let e = sky.horizontal_irradiance();
        let omega = 2.0 * PI * (1.0 - SUN_ANGULAR_RADIUS.cos());
        let sun = sky.sun_radiance()[1] * omega * (45f64).to_radians().sin();
        // A clear sky: the sun gives most of the daylight (roughly 75-90 %).
        let share = sun / e[1];
        assert!((0.6..0.95).contains(&share), "sun share {share}");
    }

    #[test]
    fn the_map_carries_the_models_power() {
        let sky = Sky::default();
        let map = sky.env_map(1024).unwrap();
        // Horizontal irradiance from the map's texels (upper half only).
        let (w, h) = (map.width as f64, map.height as f64);
        let mut e = 0.0;
        for y in 0..map.height / 2 {
            for x in 0..map.width {
                let v = (y as f64 + 0.5) / h;
                let theta = PI * v;
                let d_omega = (2.0 * PI / w) * (PI / h) * theta.sin();
                let t = map.texels[(y * map.width + x) as usize];
                e += t[1] as f64 * theta.cos() * d_omega;
            }
        }
        let expected = sky.horizontal_irradiance()[1];
        assert!(
            (e / expected - 1.0).abs() < 0.01,
            "map {e} vs model {expected}"
        );
    }

    #[test]
    fn out_of_range_parameters_are_errors() {
        let bad = Sky {
            turbidity: 0.5,
            ..Sky::default()
        };
        assert!(matches!(bad.env_map(64), Err(SkyError::Turbidity(_))));
        let bad = Sky {
            sun_elevation: 95.0,
            ..Sky::default()
        };
        assert!(bad.validate().is_err());
    }
}
