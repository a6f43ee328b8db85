//! Real L2 spherical harmonics: the nine basis functions, a radiance field projected onto them,
//! and the irradiance that projection gives at any normal (Ramamoorthi & Hanrahan 2001).

use crate::math::Rgb;
use glam::Vec3;
use std::f32::consts::PI;

/// Coefficients of an L2 expansion: bands l = 0, 1, 2 with 1 + 3 + 5 functions.
pub const SH_COEFFICIENTS: usize = 9;

/// The band l of each coefficient, in [`sh_basis`] order.
const BAND: [usize; SH_COEFFICIENTS] = [0, 1, 1, 1, 2, 2, 2, 2, 2];

/// Â_l, the clamped cosine max(0, cos θ) projected onto band l and divided by
/// √(4π/(2l+1)): a radiance coefficient times Â_l is the irradiance coefficient of the same
/// (l, m). Â0 = π, Â1 = 2π/3, Â2 = π/4.
pub const CLAMPED_COSINE_BANDS: [f32; 3] = [PI, 2.0 * PI / 3.0, PI / 4.0];

/// The nine real SH basis functions Y_lm at unit direction `d`, orthonormal over the sphere
/// (∫ Y_i Y_j dω = δ_ij), without the Condon–Shortley phase, in the order (and with the signs)
/// of three.js's `SphericalHarmonics3`: Y00; Y1−1 ∝ y, Y10 ∝ z, Y11 ∝ x; Y2−2 ∝ xy,
/// Y2−1 ∝ yz, Y20 ∝ 3z² − 1, Y21 ∝ xz, Y22 ∝ x² − y².
pub fn sh_basis(d: Vec3) -> [f32; SH_COEFFICIENTS] {
    let Vec3 { x, y, z } = d;
    [
        0.282_095,
        0.488_603 * y,
        0.488_603 * z,
        0.488_603 * x,
        1.092_548 * x * y,
        1.092_548 * y * z,
        0.315_392 * (3.0 * z * z - 1.0),
        1.092_548 * x * z,
        0.546_274 * (x * x - y * y),
    ]
}

/// A radiance field L(ω) (W/(m²·sr), linear RGB) projected onto [`sh_basis`]:
/// c_i = ∫ L(ω) Y_i(ω) dω, in W/(m²·sr) since the basis is dimensionless.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShRadiance {
    pub coefficients: [Rgb; SH_COEFFICIENTS],
}

impl ShRadiance {
    /// Adds `weight` × Y_i(`d`) to every coefficient: one Monte Carlo sample of radiance L
    /// from unit direction `d` taken with weight L/pdf, or a delta light from `d` whose
    /// irradiance on a surface facing it is `weight` (W/m²), projected exactly.
    pub fn add(&mut self, d: Vec3, weight: Rgb) {
        for (c, y) in self.coefficients.iter_mut().zip(sh_basis(d)) {
            *c += weight * y;
        }
    }

    /// Every coefficient times `k`.
    pub fn scaled(&self, k: f32) -> ShRadiance {
        ShRadiance {
            coefficients: self.coefficients.map(|c| c * k),
        }
    }

    /// Irradiance E(n) (W/m²) on a surface with unit normal `n` under this radiance, in the
    /// L2 approximation: Σ_i Â_l(i) c_i Y_i(n) (the clamped cosine's higher bands, which the
    /// expansion drops, are what it misses).
    pub fn irradiance(&self, n: Vec3) -> Rgb {
        let mut e = Rgb::BLACK;
        for ((c, y), band) in self.coefficients.iter().zip(sh_basis(n)).zip(BAND) {
            e += *c * (CLAMPED_COSINE_BANDS[band] * y);
        }
        e
    }
}
