//! Difference images between two light maps (or renders) of the same layout, shown in false
//! colour, with summary statistics.
//!
//! The per-texel difference is the *symmetric relative luminance difference*
//! d = (Y_a − Y_b) / ((Y_a + Y_b) / 2), with Y the Rec. 709 luminance of linear RGB. It lies in
//! [−2, 2], is ≈ (Y_a − Y_b) / Y_b for small differences (a 10 % brighter `a` gives d = 0.0952),
//! and stays finite where one image is black and the other is not (a light leak gives d = 2).
//!
//! A texel is *masked* (left out of the statistics, transparent in the image) where either
//! image's alpha is ≤ 0, or where both luminances are at most [`ZERO_FRACTION`] times the
//! larger image peak (both ≈ black: the ratio is noise).

use super::png::luminance;
use super::{OutputError, RgbaImage};

/// |d| at which the false-colour scale saturates: d = −0.5 is pure blue, 0 white, +0.5 pure red.
pub const FALSE_COLOUR_FULL_SCALE: f32 = 0.5;
/// Luminances at most this fraction of the peak (the largest covered luminance of either
/// image) count as zero.
pub const ZERO_FRACTION: f32 = 1e-4;

/// Summary of the symmetric relative luminance differences d over the unmasked texels.
/// All statistics are 0 when no texel is compared.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DifferenceStats {
    /// Mean of d (signed: > 0 where `a` is brighter on average).
    pub mean: f64,
    /// Root mean square of d.
    pub rms: f64,
    /// Largest |d|.
    pub max_abs: f64,
    /// Texels compared.
    pub compared_texels: usize,
    /// Texels masked out (uncovered in either image, or black in both).
    pub masked_texels: usize,
}

/// A false-colour difference image and its statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct RelativeDifference {
    /// Display-linear false colour per texel (see [`false_colour`]), alpha 1 where compared and
    /// 0 where masked; write it with [`super::encode_png_srgb8`].
    pub image: RgbaImage,
    /// Statistics over the compared texels.
    pub stats: DifferenceStats,
}

/// The symmetric relative difference (y_a − y_b) / ((y_a + y_b) / 2) of two non-negative
/// luminances, in [−2, 2]; 0 when both are 0.
pub fn symmetric_relative_difference(y_a: f32, y_b: f32) -> f32 {
    let mean = 0.5 * (y_a + y_b);
    if mean > 0.0 {
        (y_a - y_b) / mean
    } else {
        0.0
    }
}

/// The false-colour scale: display-linear RGB for a difference `d`, interpolated linearly from
/// blue (0, 0, 1) at d = −[`FALSE_COLOUR_FULL_SCALE`] through white at 0 to red (1, 0, 0) at
/// +[`FALSE_COLOUR_FULL_SCALE`], saturating beyond.
pub fn false_colour(d: f32) -> [f32; 3] {
    let t = (d / FALSE_COLOUR_FULL_SCALE).clamp(-1.0, 1.0);
    if t >= 0.0 {
        [1.0, 1.0 - t, 1.0 - t]
    } else {
        [1.0 + t, 1.0 + t, 1.0]
    }
}

/// Compares `a` against `b` texel by texel (see the module doc for d and the mask) and returns
/// the false-colour image of d with its statistics.
///
/// Fails with [`OutputError::SizeMismatch`] when the images differ in size.
pub fn false_colour_relative_difference(
    a: &RgbaImage,
    b: &RgbaImage,
) -> Result<RelativeDifference, OutputError> {
    a.check_size()?;
    b.check_size()?;
    if (a.width, a.height) != (b.width, b.height) {
        return Err(OutputError::SizeMismatch {
            a: (a.width, a.height),
            b: (b.width, b.height),
        });
    }
    let covered_luminance = |p: &[f32; 4]| luminance([p[0], p[1], p[2]]).max(0.0);
    let peak = a
        .pixels
        .iter()
        .chain(&b.pixels)
        .filter(|p| p[3] > 0.0)
        .map(covered_luminance)
        .filter(|y| y.is_finite())
        .fold(0.0_f32, f32::max);
    let zero = ZERO_FRACTION * peak;

    let mut image = RgbaImage::new(a.width, a.height);
    let (mut sum, mut sum_sq, mut max_abs, mut compared) = (0.0_f64, 0.0_f64, 0.0_f64, 0_usize);
    for ((pa, pb), out) in a.pixels.iter().zip(&b.pixels).zip(&mut image.pixels) {
        let (y_a, y_b) = (covered_luminance(pa), covered_luminance(pb));
        let masked = pa[3] <= 0.0 || pb[3] <= 0.0 || (y_a <= zero && y_b <= zero);
        if masked {
            *out = [0.5, 0.5, 0.5, 0.0];
            continue;
        }
        let d = symmetric_relative_difference(y_a, y_b);
        let [r, g, b] = false_colour(d);
        *out = [r, g, b, 1.0];
        let d = f64::from(d);
        sum += d;
        sum_sq += d * d;
        max_abs = max_abs.max(d.abs());
        compared += 1;
    }
    let n = compared.max(1) as f64;
    Ok(RelativeDifference {
        image,
        stats: DifferenceStats {
            mean: sum / n,
            rms: (sum_sq / n).sqrt(),
            max_abs,
            compared_texels: compared,
            masked_texels: a.pixels.len() - compared,
        },
    })
}
