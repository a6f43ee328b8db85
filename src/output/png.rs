//! 8-bit sRGB PNGs: tone-mapped previews of HDR light maps, and plain encodes of display-ready
//! images.
//!
//! The preview tone map, per channel, for linear irradiance E:
//! 1. exposure: x = exposure · E (exposure in m²/W: it maps irradiance to display-linear units,
//!    1.0 = diffuse white);
//! 2. filmic curve: y = ACES fitted by Narkowicz (2015), `x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14)`,
//!    clamped to [0, 1] (it reaches 1 at x ≈ 7.24, the "white point");
//! 3. the sRGB OETF (IEC 61966-2-1), then rounding to 8 bits.

use std::path::Path;

use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};

use super::{OutputError, RgbaImage};

/// Side of one checker square, in texels, drawn where a preview's texel is uncovered.
const CHECKER_TEXELS: u32 = 8;
/// The checker's two greys, sRGB-encoded 8-bit.
const CHECKER_GREYS: [u8; 2] = [64, 96];
/// Display-linear value that [`auto_exposure`] maps the log-average luminance to (middle grey).
const MIDDLE_GREY: f32 = 0.18;

/// The ACES filmic curve fitted by Krzysztof Narkowicz (2015), for a display-linear input
/// `x >= 0`; the result is display-linear in [0, 1]. Negative and NaN inputs give 0.
///
/// Strictly increasing on [0, 7.24], where it reaches 1; `aces_filmic(0) == 0`.
pub fn aces_filmic(x: f32) -> f32 {
    const A: f32 = 2.51;
    const B: f32 = 0.03;
    const C: f32 = 2.43;
    const D: f32 = 0.59;
    const E: f32 = 0.14;
    if x.is_nan() || x <= 0.0 {
        return 0.0;
    }
    if x.is_infinite() {
        return 1.0;
    }
    ((x * (A * x + B)) / (x * (C * x + D) + E)).clamp(0.0, 1.0)
}

/// The sRGB opto-electronic transfer function (IEC 61966-2-1): display-linear `linear` in
/// [0, 1] (clamped; NaN gives 0) to the encoded value in [0, 1].
pub fn srgb_oetf(linear: f32) -> f32 {
    if linear.is_nan() || linear <= 0.0 {
        return 0.0;
    }
    let l = linear.min(1.0);
    if l <= 0.003_130_8 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// Quantises an encoded value in [0, 1] (clamped) to 8 bits, rounding to nearest.
pub(super) fn quantise_u8(encoded: f32) -> u8 {
    (encoded.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}

/// The preview tone map of one linear-RGB irradiance (W/m²): exposure, [`aces_filmic`] per
/// channel, [`srgb_oetf`], 8 bits.
pub fn tone_map_srgb8(rgb: [f32; 3], exposure: f32) -> [u8; 3] {
    rgb.map(|c| quantise_u8(srgb_oetf(aces_filmic(exposure * c))))
}

/// Rec. 709 luminance of linear RGB.
pub(super) fn luminance([r, g, b]: [f32; 3]) -> f32 {
    crate::math::Rgb::new(r, g, b).luminance()
}

/// An exposure (m²/W) that maps the log-average luminance of the covered texels (alpha > 0,
/// luminance > 0) to middle grey 0.18, the usual automatic exposure (Reinhard et al. 2002).
/// Gives 1 when no covered texel has positive luminance.
pub fn auto_exposure(image: &RgbaImage) -> f32 {
    let (sum_ln, count) = image
        .pixels
        .iter()
        .filter(|p| p[3] > 0.0)
        .map(|p| luminance([p[0], p[1], p[2]]))
        .filter(|y| y.is_finite() && *y > 0.0)
        .fold((0.0_f64, 0_usize), |(s, n), y| {
            (s + f64::from(y).ln(), n + 1)
        });
    if count == 0 {
        return 1.0;
    }
    let log_average = (sum_ln / count as f64).exp() as f32;
    MIDDLE_GREY / log_average
}

/// Writes a tone-mapped 8-bit sRGB RGB preview of an HDR image (see the module doc for the
/// curve). Texels with alpha > 0 are tone-mapped from their RGB; uncovered texels (alpha ≤ 0)
/// show a grey checker of 8-texel squares, so gutters and unused atlas space stand out.
pub fn write_png_preview(path: &Path, image: &RgbaImage, exposure: f32) -> Result<(), OutputError> {
    image.check_size()?;
    let mut rgb8 = Vec::with_capacity(image.pixels.len() * 3);
    for (i, p) in image.pixels.iter().enumerate() {
        if p[3] > 0.0 {
            rgb8.extend_from_slice(&tone_map_srgb8([p[0], p[1], p[2]], exposure));
        } else {
            let x = i as u32 % image.width.max(1);
            let y = i as u32 / image.width.max(1);
            let grey = CHECKER_GREYS[((x / CHECKER_TEXELS + y / CHECKER_TEXELS) % 2) as usize];
            rgb8.extend_from_slice(&[grey; 3]);
        }
    }
    write_file(
        path,
        &encode_png(
            image.width,
            image.height,
            ExtendedColorType::Rgb8,
            &rgb8,
            path,
        )?,
    )
}

/// Writes an image whose RGB is already display-linear in [0, 1] (for example a false-colour
/// difference image) as an 8-bit RGBA PNG: RGB clamped to [0, 1] and sRGB-encoded
/// ([`srgb_oetf`]), alpha clamped and stored linearly, no tone mapping.
pub fn encode_png_srgb8(path: &Path, image: &RgbaImage) -> Result<(), OutputError> {
    image.check_size()?;
    let rgba8: Vec<u8> = image
        .pixels
        .iter()
        .flat_map(|p| {
            [
                quantise_u8(srgb_oetf(p[0])),
                quantise_u8(srgb_oetf(p[1])),
                quantise_u8(srgb_oetf(p[2])),
                quantise_u8(p[3]),
            ]
        })
        .collect();
    write_file(
        path,
        &encode_png(
            image.width,
            image.height,
            ExtendedColorType::Rgba8,
            &rgba8,
            path,
        )?,
    )
}

/// Encodes 8-bit samples as PNG bytes in memory; `context` names the file in errors.
pub(super) fn encode_png(
    width: u32,
    height: u32,
    colour: ExtendedColorType,
    samples: &[u8],
    context: &Path,
) -> Result<Vec<u8>, OutputError> {
    let mut bytes = Vec::new();
    PngEncoder::new(&mut bytes)
        .write_image(samples, width, height, colour)
        .map_err(|source| OutputError::Png {
            path: context.to_owned(),
            source,
        })?;
    Ok(bytes)
}

/// `std::fs::write` with the path in the error.
pub(super) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    std::fs::write(path, bytes).map_err(|source| OutputError::Io {
        path: path.to_owned(),
        source,
    })
}
