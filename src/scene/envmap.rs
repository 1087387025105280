//! Equirectangular HDR environment map and its importance-sampling table.
//!
//! Orientation (the same as Mitsuba's, so references compare directly):
//! +Y is up; the image centre (u = 0.5) looks along +Z, u = 0.25 along +X,
//! u = 0.75 along -X, the left/right edge along -Z; row 0 is the zenith.
//! Direction of (u, v): φ = 2π(u − 0.5), θ = πv,
//! d = (−sin θ sin φ, cos θ, sin θ cos φ).
use super::alias::AliasTable;
use super::{SceneError, SceneResult};
use std::path::Path;

/// The largest environment map accepted, in texels (16384 × 8192: 2 GiB as
/// RGBA f32), so a hostile header cannot make the loader allocate more.
pub const MAX_ENV_TEXELS: usize = 16384 * 8192;

/// An equirectangular environment map (linear RGB radiance).
#[derive(Clone, Debug)]
pub struct EnvMap {
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// Linear RGB radiance, row-major from the top row, RGBA with A = 1.
    pub texels: Vec<[f32; 4]>,
}

pub fn luminance(c: [f32; 4]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// The unit direction of map coordinates (u, v) (the orientation above, as
/// the shaders read the map).
pub(crate) fn direction_of_uv(u: f64, v: f64) -> [f64; 3] {
    let (phi, theta) = (
        2.0 * std::f64::consts::PI * (u - 0.5),
        std::f64::consts::PI * v,
    );
    [
        -theta.sin() * phi.sin(),
        theta.cos(),
        theta.sin() * phi.cos(),
    ]
}

impl EnvMap {
    /// A uniform environment (used by the white-furnace test). The grid is
    /// finer than 1×1 so that sampling follows sin θ.
    pub fn constant(rgb: [f32; 3]) -> Self {
        let (width, height) = (64, 32);
        Self {
            width,
            height,
            texels: vec![[rgb[0], rgb[1], rgb[2], 1.0]; (width * height) as usize],
        }
    }

    /// A procedural sky: a horizon-to-zenith gradient, a darker ground and a
    /// soft sun of bounded brightness at (`sun_dir`), so tests get a lit,
    /// directional environment whose variance a short run can average.
    pub fn sky(sun_dir: [f32; 3], sun_radiance: f32) -> Self {
        let (width, height) = (128u32, 64u32);
        let l = (sun_dir[0] * sun_dir[0] + sun_dir[1] * sun_dir[1] + sun_dir[2] * sun_dir[2])
            .sqrt()
            .max(1e-6);
        let sun = sun_dir.map(|c| c / l);
        let mut texels = Vec::with_capacity((width * height) as usize);
        for y in 0..height {
            for x in 0..width {
                let (u, v) = (
                    (x as f32 + 0.5) / width as f32,
                    (y as f32 + 0.5) / height as f32,
                );
                let (phi, theta) = (
                    2.0 * std::f32::consts::PI * (u - 0.5),
                    std::f32::consts::PI * v,
                );
                let d = [
                    -theta.sin() * phi.sin(),
                    theta.cos(),
                    theta.sin() * phi.cos(),
                ];
                let up = d[1];
                let mut c = if up >= 0.0 {
                    let t = up.powf(0.5);
                    [0.9 - 0.6 * t, 1.0 - 0.5 * t, 1.1 - 0.2 * t]
                } else {
                    [0.25, 0.22, 0.2]
                };
                let cos_sun = d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2];
                // A sun about 10 degrees wide with a smooth falloff.
                let s = ((cos_sun - 0.985) / 0.015).clamp(0.0, 1.0);
                let glow = s * s * sun_radiance;
                c = [c[0] + glow, c[1] + 0.95 * glow, c[2] + 0.85 * glow];
                texels.push([c[0], c[1], c[2], 1.0]);
            }
        }
        Self {
            width,
            height,
            texels,
        }
    }

    /// Box-filters the map down by an integer factor (energy-preserving), e.g.
    /// to remove tiny very bright texels whose variance a short test cannot average out.
    pub fn downsample(&self, factor: u32) -> Self {
        let f = factor.max(1);
        let (w, h) = ((self.width / f).max(1), (self.height / f).max(1));
        let mut texels = Vec::with_capacity((w * h) as usize);
        for y in 0..h {
            for x in 0..w {
                let mut s = [0f64; 3];
                let mut n = 0f64;
                for sy in y * f..((y + 1) * f).min(self.height) {
                    for sx in x * f..((x + 1) * f).min(self.width) {
                        let t = self.texels[(sy * self.width + sx) as usize];
                        for c in 0..3 {
                            s[c] += t[c] as f64;
                        }
                        n += 1.0;
                    }
                }
                texels.push([(s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32, 1.0]);
            }
        }
        Self {
            width: w,
            height: h,
            texels,
        }
    }

    /// Loads a Radiance .hdr or OpenEXR .exr environment map.
    pub fn load(path: &Path) -> SceneResult<Self> {
        let bytes = std::fs::read(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }

    /// Decodes an environment map already in memory; `path` names it in
    /// errors and its extension (.hdr or .exr) gives the format. Maps over
    /// 16384 × 8192 texels are refused before their texels are allocated.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> SceneResult<Self> {
        let err = |reason: String| SceneError::EnvMap {
            path: path.to_path_buf(),
            reason,
        };
        let too_large = |w: usize, h: usize| {
            err(format!(
                "{w}x{h} texels is over the limit of {MAX_ENV_TEXELS} (16384x8192)"
            ))
        };
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        let map = match ext.as_str() {
            "exr" => {
                use exr::prelude::*;
                // The header first: the decoder sizes its buffers from the data
                // window and the tile size, which a hostile file sets at will.
                let meta =
                    exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
                        .map_err(|e| err(format!("cannot decode EXR: {e}")))?;
                for header in &meta.headers {
                    let (w, h) = (header.layer_size.x(), header.layer_size.y());
                    if w.saturating_mul(h) > MAX_ENV_TEXELS {
                        return Err(too_large(w, h));
                    }
                    if let exr::meta::BlockDescription::Tiles(tiles) = &header.blocks {
                        let (tw, th) = (tiles.tile_size.x(), tiles.tile_size.y());
                        // Real files use 32² to 256²; 4096² bounds the decoder's buffer.
                        if tw.saturating_mul(th) > 4096 * 4096 {
                            return Err(err(format!(
                                "EXR tiles of {tw}x{th} texels are over the limit of 4096x4096"
                            )));
                        }
                    }
                    if header.chunk_count > MAX_ENV_TEXELS {
                        return Err(err(format!("EXR claims {} chunks", header.chunk_count)));
                    }
                }
                let image = read()
                    .no_deep_data()
                    .largest_resolution_level()
                    .rgba_channels(
                        |resolution, _| {
                            let (w, h) = (resolution.width(), resolution.height());
                            // An over-large header gets no storage; it is refused below.
                            let n = w.checked_mul(h).filter(|n| *n <= MAX_ENV_TEXELS);
                            (w, h, vec![[0f32; 4]; n.unwrap_or(0)])
                        },
                        |(width, _, texels), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                            if let Some(t) = texels.get_mut(pos.y() * *width + pos.x()) {
                                *t = [r, g, b, 1.0];
                            }
                        },
                    )
                    .first_valid_layer()
                    .all_attributes()
                    .from_buffered(std::io::Cursor::new(bytes))
                    .map_err(|e| err(format!("cannot decode EXR: {e}")))?;
                let (w, h, texels) = image.layer_data.channel_data.pixels;
                if texels.len() != w * h {
                    return Err(too_large(w, h));
                }
                Self {
                    width: w as u32,
                    height: h as u32,
                    texels,
                }
            }
            "hdr" => {
                let reader = image::ImageReader::with_format(
                    std::io::Cursor::new(bytes),
                    image::ImageFormat::Hdr,
                );
                let (w, h) = reader
                    .into_dimensions()
                    .map_err(|e| err(format!("cannot decode Radiance HDR: {e}")))?;
                if (w as usize).saturating_mul(h as usize) > MAX_ENV_TEXELS {
                    return Err(too_large(w as usize, h as usize));
                }
                let img = image::ImageReader::with_format(
                    std::io::Cursor::new(bytes),
                    image::ImageFormat::Hdr,
                )
                .decode()
                .map_err(|e| err(format!("cannot decode Radiance HDR: {e}")))?
                .into_rgb32f();
                Self {
                    width: img.width(),
                    height: img.height(),
                    texels: img.pixels().map(|p| [p[0], p[1], p[2], 1.0]).collect(),
                }
            }
            other => {
                return Err(err(format!(
                    "unsupported format '.{other}' (use .hdr or .exr)"
                )))
            }
        };
        map.validate().map_err(err)?;
        Ok(map)
    }

    fn validate(&self) -> Result<(), String> {
        if self.width == 0 || self.height == 0 {
            return Err("image is empty".into());
        }
        let bad = self
            .texels
            .iter()
            .filter(|t| !t[..3].iter().all(|c| c.is_finite() && *c >= 0.0))
            .count();
        if bad > 0 {
            return Err(format!("{bad} texel(s) are NaN, infinite or negative"));
        }
        Ok(())
    }

    /// Alias table over texels, weighted by luminance × sin θ (the Jacobian of
    /// the lat-long mapping), so that sampling follows radiance per solid angle.
    pub fn importance(&self) -> AliasTable {
        let (w, h) = (self.width as usize, self.height as usize);
        let lum: Vec<f64> = self
            .texels
            .iter()
            .map(|t| luminance(*t).max(0.0) as f64)
            .collect();
        let mut weights = Vec::with_capacity(w * h);
        for y in 0..h {
            let sin_theta = (std::f64::consts::PI * (y as f64 + 0.5) / h as f64).sin();
            for x in 0..w {
                // The lookup interpolates bilinearly, so a bright texel's light
                // reaches into its neighbours: each texel is weighted by the
                // brightest of its 3x3 neighbourhood, or a small sun's spill
                // would be found only by BSDF samples, a heavy-tailed estimate
                // (the default sky's white floor, 32², 256 spp: +2.8 % without,
                // +0.2 % with; 1024 spp, two samplers: +0.5 / +2.3 % without).
                let mut l = 0f64;
                for dy in [-1i64, 0, 1] {
                    let yy = (y as i64 + dy).clamp(0, h as i64 - 1) as usize;
                    for dx in [-1i64, 0, 1] {
                        let xx = (x as i64 + dx).rem_euclid(w as i64) as usize;
                        l = l.max(lum[yy * w + xx]);
                    }
                }
                // A small floor keeps every texel reachable, so the estimator stays
                // unbiased even where luminance is 0 but chroma is not.
                weights.push((l + 1e-6) * sin_theta);
            }
        }
        AliasTable::new(&weights)
    }
}
