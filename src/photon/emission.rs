//! The low-discrepancy sequence photon emission draws from: one point per photon.

use crate::math::rng::mix64;
use crate::math::sampling;

/// Dimensions of the emission sequence: light choice, position (2), direction (2).
pub const EMISSION_DIMS: usize = 5;

/// The Halton sequence in bases 2, 3, 5, 7, 11, rotated by a seed-dependent shift (mod 1):
/// point `i` gives photon `i` its light choice, position and direction, so every light's
/// photons are spread evenly over its surface and directions.
///
/// Halton rather than a Kronecker (R₅) sequence: the position pair must be even in two
/// dimensions on its own, at the scale of a photon-map estimate. The R₅ sequence's projection
/// onto its second and third dimensions puts 400 000 photons on lines about 1/200 of the light's
/// extent apart with empty bands between, so a 50-photon caustic estimate under a glass slab
/// lit by a directional light swung between 0.1 and 2.5 times the true irradiance. Halton's
/// pairs (3, 5) and (7, 11) have no such bands.
pub struct EmissionSequence {
    shift: [f64; EMISSION_DIMS],
}

/// The first five primes: one radical-inverse base per dimension.
const BASES: [u64; EMISSION_DIMS] = [2, 3, 5, 7, 11];

impl EmissionSequence {
    /// The sequence rotated by `seed`'s shift.
    pub fn new(seed: u64) -> EmissionSequence {
        let key = mix64(seed ^ 0x0005_eed0_f5e9);
        let shift = std::array::from_fn(|j| {
            (mix64(key.wrapping_add(j as u64 + 1)) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
        });
        EmissionSequence { shift }
    }

    /// Point `i` in [0,1)⁵.
    pub fn point(&self, i: u64) -> [f32; EMISSION_DIMS] {
        std::array::from_fn(|j| {
            let x = sampling::fract64(sampling::radical_inverse(BASES[j], i) + self.shift[j]);
            (x as f32).min(sampling::ONE_MINUS_EPSILON)
        })
    }
}
