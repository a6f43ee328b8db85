//! Directional light maps (`kiln bake --directional`): beside each texel's irradiance E, the
//! direction the light comes from, so that a normal-mapped surface can be lit per pixel.
//!
//! **What is estimated.** Wherever the bake estimates irradiance it also sums the L0/L1
//! moments of the same light in luminance ([`IncidentL1`]: ∫ L_Y dω and ∫ L_Y ω dω, from the
//! same shadow rays, gather rays and photons): direct light, caustics and the final gather
//! (through the irradiance cache, whose records carry the moments). A texel keeps the mean of
//! its two half-bakes' moments, each the weighted sum over its samples.
//!
//! **What is stored** ([`TexelDirection`]), MonoSH style (one L1 vector for all three
//! channels, as Bakery's MonoSH and Unreal's HQ light maps; the colour comes from L0):
//! - L1 = u = 2·∫L_Y ω dω / ∫L_Y dω, dimensionless, world space, |u| ≤ 2: the luminance L1
//!   irradiance is proportional to 1 + u·n (Â₀ = π, Â₁ = 2π/3; see [`IncidentL1`]);
//! - L0 = E / (1 + u·n₀) in W/m² per channel, n₀ the texel's own (interpolated vertex)
//!   normal, so that E(n) = L0 · (1 + u·n) gives back the map's E exactly at n = n₀.
//!
//! The engine's formula, for a unit world-space shading normal n (after normal mapping):
//! E(n) = L0 · max(0, 1 + L1·n) per channel, and a diffuse surface of albedo ρ sends out
//! ρ·E(n)/π, as with the plain map.
//!
//! **Why rebalanced.** The L1 expansion of a single direction d (E₀ at normal incidence) is
//! E₀ (1/4 + d·n/2): at the surface's own normal it is 3/4 of the light of a sun overhead and
//! 1/4·E₀ for a sun at the horizon that brings nothing. Scaling it by E(n₀)/E_L1(n₀), as
//! Unity's directional maps (their `w` rebalancing) and Unreal's Lightmass (`SHCorrection`)
//! do, keeps an unperturbed surface exactly as the plain map lights it and leaves the
//! expansion's error to the normal's tilt: for one direction, E(n) = E₀ cos₀ (1 + 2 d·n) /
//! (1 + 2 cos₀) with cos₀ = d·n₀. Light from a uniform hemisphere is reproduced exactly
//! (u = n₀, L0 = E/2).
//!
//! **Why one vector.** Four RGB images (L0 and three RGB L1 planes) would keep the colour of
//! light from each side (a normal turned towards a red wall getting redder); MonoSH keeps
//! half the data and the direction of the light's luminance, which is what normal-mapped
//! detail shows. Radiosity carries no directions: its maps are not directional.

use crate::math::{IncidentL1, Rgb};
use glam::Vec3;

/// A texel's directional light: E(n) = L0 · max(0, 1 + `l1`·n) with L0 = E / `at_normal`
/// (see the module notes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelDirection {
    /// The L1 vector u, dimensionless, world space, |u| ≤ 2.
    pub l1: Vec3,
    /// 1 + u·n₀ at the texel's own normal n₀: the texel's irradiance over L0.
    pub at_normal: f32,
}

/// Smallest 1 + u·n₀ kept: light from the front hemisphere of n₀ gives at least 1; a texel
/// whose samples' normals differ so much that most of its light comes from behind their
/// mean stores no direction instead of a huge L0.
const MIN_AT_NORMAL: f32 = 0.5;

impl TexelDirection {
    /// No direction: E(n) = E for every normal (uncovered texels, radiosity).
    pub const NONE: TexelDirection = TexelDirection {
        l1: Vec3::ZERO,
        at_normal: 1.0,
    };

    /// The direction of the light with moments `moments` at a texel of unit normal `normal`.
    pub fn new(moments: IncidentL1, normal: Vec3) -> TexelDirection {
        let l1 = moments.direction();
        let at_normal = 1.0 + l1.dot(normal);
        if l1.is_finite() && at_normal >= MIN_AT_NORMAL {
            TexelDirection { l1, at_normal }
        } else {
            TexelDirection::NONE
        }
    }

    /// L0 in W/m² of a texel of irradiance `e` (W/m²).
    pub fn l0(&self, e: Rgb) -> Rgb {
        e / self.at_normal
    }

    /// The irradiance in W/m² on a surface of unit normal `n` at a texel of irradiance `e`:
    /// L0 · max(0, 1 + u·n), the formula an engine evaluates.
    pub fn irradiance(&self, e: Rgb, n: Vec3) -> Rgb {
        self.l0(e) * (1.0 + self.l1.dot(n)).max(0.0)
    }
}
