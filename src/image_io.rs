//! Image files: linear float EXR and tonemapped sRGB PNG, written atomically
//! (temporary file in the same directory, then rename) so a failed render
//! never leaves a partial file.
use exr::prelude::WritableImage as _;
use std::path::{Path, PathBuf};

/// What can go wrong reading or writing an image.
#[derive(Debug, thiserror::Error)]
pub enum ImageIoError {
    /// The file name's extension is neither `.exr` nor `.png`.
    #[error(
        "{path}: unsupported output format (use .exr for linear HDR or .png for tonemapped sRGB)"
    )]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
    },
    /// The file could not be written (nothing is left at its path).
    #[error("{path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why not.
        reason: String,
    },
    /// The file could not be read or decoded.
    #[error("{path}: cannot read image: {reason}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why not.
        reason: String,
    },
    /// Pixels that do not make the image's size.
    #[error("image has {got} pixels, expected {width}x{height}")]
    Size {
        /// Pixels given.
        got: usize,
        /// The width.
        width: u32,
        /// The height.
        height: u32,
    },
}

/// A linear RGB float image, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Linear RGB, row-major from the top row.
    pub pixels: Vec<[f32; 3]>,
}

impl RgbImage {
    /// An image of `pixels`, which must number `width` × `height`.
    ///
    /// ```
    /// use vk_denoise::image_io::RgbImage;
    ///
    /// let image = RgbImage::new(2, 1, vec![[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).unwrap();
    /// assert_eq!(image.get(1, 0), [0.0, 0.0, 1.0]);
    /// assert_eq!(image.mean(), [0.5, 0.0, 0.5]);
    /// assert!(RgbImage::new(2, 2, vec![[0.0; 3]]).is_err());
    /// ```
    pub fn new(width: u32, height: u32, pixels: Vec<[f32; 3]>) -> Result<Self, ImageIoError> {
        if pixels.len() != width as usize * height as usize {
            return Err(ImageIoError::Size {
                got: pixels.len(),
                width,
                height,
            });
        }
        Ok(Self {
            width,
            height,
            pixels,
        })
    }

    /// The pixel at column `x`, row `y` (from the top).
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[(y * self.width + x) as usize]
    }

    /// The mean of each channel.
    pub fn mean(&self) -> [f64; 3] {
        let mut s = [0f64; 3];
        for p in &self.pixels {
            for c in 0..3 {
                s[c] += p[c] as f64;
            }
        }
        let n = self.pixels.len().max(1) as f64;
        [s[0] / n, s[1] / n, s[2] / n]
    }
}

/// The sRGB EOTF: an encoded value in [0, 1] to linear.
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB OETF of a linear value clamped to [0, 1].
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = format!(".{name}.{}.tmp", std::process::id());
    path.with_file_name(tmp)
}

fn commit(tmp: &Path, path: &Path) -> Result<(), ImageIoError> {
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        ImageIoError::Write {
            path: path.to_path_buf(),
            reason: format!("cannot move into place: {e}"),
        }
    })
}

/// Writes EXR (linear float32 RGB) or PNG (exposure, clamp, sRGB) by extension.
pub fn write_image(path: &Path, image: &RgbImage, exposure_stops: f32) -> Result<(), ImageIoError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("exr") => write_exr(path, image),
        Some("png") => write_png(path, image, exposure_stops),
        _ => Err(ImageIoError::UnsupportedFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// Writes through a temporary file in the same directory, then renames.
fn write_atomically(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), ImageIoError> {
    let tmp = temp_path(path);
    if let Err(reason) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(ImageIoError::Write {
            path: path.to_path_buf(),
            reason,
        });
    }
    commit(&tmp, path)
}

/// Writes `image` as linear RGB half-float OpenEXR, atomically (a temporary
/// file renamed into place, so a failure leaves no partial file).
pub fn write_exr(path: &Path, image: &RgbImage) -> Result<(), ImageIoError> {
    let w = image.width as usize;
    let channels =
        exr::prelude::SpecificChannels::rgb(|exr::math::Vec2(x, y): exr::math::Vec2<usize>| {
            let p = image.pixels[y * w + x];
            (p[0], p[1], p[2])
        });
    write_atomically(path, |tmp| {
        exr::prelude::Image::from_encoded_channels(
            (w, image.height as usize),
            EXR_ENCODING,
            channels,
        )
        .write()
        .to_file(tmp)
        .map_err(|e| e.to_string())
    })
}

/// How every EXR is written: the exr crate's default (RLE in 64² tiles), with
/// the tiles in increasing order. Its default order is "unspecified", which
/// writes the tiles as the parallel compressor finishes them, so two runs of
/// the same command wrote the same pixels in files whose bytes differed;
/// golden-image pipelines and content-addressed caches compare files.
const EXR_ENCODING: exr::prelude::Encoding = exr::prelude::Encoding {
    line_order: exr::prelude::LineOrder::Increasing,
    ..exr::prelude::Encoding::FAST_LOSSLESS
};

/// Writes four float channels (an AOV such as radiance + hit distance) as EXR.
pub fn write_exr_rgba(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[[f32; 4]],
) -> Result<(), ImageIoError> {
    if pixels.len() != width as usize * height as usize {
        return Err(ImageIoError::Size {
            got: pixels.len(),
            width,
            height,
        });
    }
    let w = width as usize;
    let channels =
        exr::prelude::SpecificChannels::rgba(|exr::math::Vec2(x, y): exr::math::Vec2<usize>| {
            let p = pixels[y * w + x];
            (p[0], p[1], p[2], p[3])
        });
    write_atomically(path, |tmp| {
        exr::prelude::Image::from_encoded_channels((w, height as usize), EXR_ENCODING, channels)
            .write()
            .to_file(tmp)
            .map_err(|e| e.to_string())
    })
}

/// Writes `image` as 8-bit sRGB PNG after `exposure_stops` of exposure and
/// a clip, atomically.
pub fn write_png(path: &Path, image: &RgbImage, exposure_stops: f32) -> Result<(), ImageIoError> {
    let scale = 2f32.powf(exposure_stops);
    let mut bytes = Vec::with_capacity(image.pixels.len() * 3);
    for p in &image.pixels {
        for c in p {
            bytes.push((linear_to_srgb(c * scale) * 255.0 + 0.5) as u8);
        }
    }
    write_png_srgb8(path, image.width, image.height, &bytes)
}

/// Writes display-ready 8-bit sRGB RGB texels (3 bytes each, row-major) as PNG.
pub fn write_png_srgb8(
    path: &Path,
    width: u32,
    height: u32,
    bytes: &[u8],
) -> Result<(), ImageIoError> {
    if bytes.len() != width as usize * height as usize * 3 {
        return Err(ImageIoError::Size {
            got: bytes.len() / 3,
            width,
            height,
        });
    }
    write_atomically(path, |tmp| {
        image::save_buffer_with_format(
            tmp,
            bytes,
            width,
            height,
            image::ExtendedColorType::Rgb8,
            image::ImageFormat::Png,
        )
        .map_err(|e| e.to_string())
    })
}

/// Reads an OpenEXR image's RGB channels as linear RGB.
pub fn read_exr(path: &Path) -> Result<RgbImage, ImageIoError> {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0f32; 3]; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * *w + pos.x()] = [r, g, b],
    )
    .map_err(|e| ImageIoError::Read {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let size = image.layer_data.size;
    let (_, pixels) = image.layer_data.channel_data.pixels;
    RgbImage::new(size.width() as u32, size.height() as u32, pixels)
}
