//! The light arriving at a surface point, reduced to its first two spherical-harmonic bands
//! (L0 and L1) in luminance: what a directional light map keeps per texel.

use glam::Vec3;
use std::ops::{Add, AddAssign, Mul};

/// The Rec. 709 luminance L_Y(ω) of the radiance arriving at a point, projected onto the SH
/// bands l = 0 and l = 1 and kept as two moments, both in W/m²:
/// - `scalar` = ∫ L_Y(ω) dω (the "scalar irradiance");
/// - `vector` = ∫ L_Y(ω) ω dω (Arvo's irradiance vector).
///
/// They are the L0 and L1 coefficients up to constants: c₀₀ = scalar / (2√π) and
/// (c₁₁, c₁₋₁, c₁₀) = √(3/(4π)) · vector (x, y, z) over the orthonormal real basis of
/// `probe::sh`. With the clamped cosine's band factors Â₀ = π and Â₁ = 2π/3 (Ramamoorthi &
/// Hanrahan 2001) they give the irradiance on a surface of unit normal n as
/// E(n) ≈ scalar/4 + vector·n/2 ([`IncidentL1::irradiance`]). For a single direction d of
/// irradiance E₀ that is E₀ (1/4 + d·n/2), against the exact E₀ max(0, d·n): off by
/// E₀ (1/4 + c/2 − max(0, c)) at c = d·n, at most E₀/4 (at c = 1, 0 and −1).
///
/// |vector| ≤ scalar for any light, since the radiance is never negative.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IncidentL1 {
    /// ∫ L_Y dω in W/m².
    pub scalar: f32,
    /// ∫ L_Y ω dω in W/m² (world space).
    pub vector: Vec3,
}

/// The smallest cosine [`IncidentL1::add_irradiance`] divides by: light arriving within 1.8°
/// of the horizon is undercounted in `scalar` and `vector` (cosine-weighted samples, which
/// carry 1/cos, fall there with probability 1/1024), so that no single grazing sample
/// outweighs the rest.
pub const MIN_COSINE: f32 = 1.0 / 32.0;

impl IncidentL1 {
    pub const ZERO: IncidentL1 = IncidentL1 {
        scalar: 0.0,
        vector: Vec3::ZERO,
    };

    /// Adds light from unit direction `wi` whose ∫ L_Y dω share is `weight` (W/m²): one Monte
    /// Carlo sample of luminance radiance L_Y taken with weight L_Y/pdf, or a delta light
    /// whose luminance irradiance on a surface facing it is `weight`.
    pub fn add_radiance(&mut self, wi: Vec3, weight: f32) {
        self.scalar += weight;
        self.vector += wi * weight;
    }

    /// Adds light from unit direction `wi` that brings luminance irradiance `irradiance`
    /// (W/m², cosine included) to a surface whose normal makes cosine `cos` with `wi`: its
    /// ∫ L_Y dω share is irradiance / cos, the cosine held at [`MIN_COSINE`] or above.
    pub fn add_irradiance(&mut self, wi: Vec3, irradiance: f32, cos: f32) {
        self.add_radiance(wi, irradiance / cos.max(MIN_COSINE));
    }

    /// The L1 approximation of the luminance irradiance (W/m²) on a surface of unit normal
    /// `n`: scalar/4 + vector·n/2 (see the type's notes for its error).
    pub fn irradiance(&self, n: Vec3) -> f32 {
        0.25 * self.scalar + 0.5 * self.vector.dot(n)
    }

    /// The dimensionless L1 vector u = 2·vector/scalar, with which the L1 irradiance is
    /// proportional to 1 + u·n (|u| ≤ 2: 2 for light from one direction, 1 for a uniform
    /// hemisphere, 0 for light from all around); zero when no light arrives.
    pub fn direction(&self) -> Vec3 {
        if self.scalar > 0.0 {
            self.vector * (2.0 / self.scalar)
        } else {
            Vec3::ZERO
        }
    }
}

impl Add for IncidentL1 {
    type Output = IncidentL1;
    fn add(self, o: IncidentL1) -> IncidentL1 {
        IncidentL1 {
            scalar: self.scalar + o.scalar,
            vector: self.vector + o.vector,
        }
    }
}

impl AddAssign for IncidentL1 {
    fn add_assign(&mut self, o: IncidentL1) {
        *self = *self + o;
    }
}

impl Mul<f32> for IncidentL1 {
    type Output = IncidentL1;
    fn mul(self, k: f32) -> IncidentL1 {
        IncidentL1 {
            scalar: self.scalar * k,
            vector: self.vector * k,
        }
    }
}
