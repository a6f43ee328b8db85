//! Deterministic, counter-based random streams.
//!
//! Every unit of work (a photon, a texel, a pixel sample) opens its own stream from
//! `(seed, domain, index)`, so the numbers it draws do not depend on which thread runs it or
//! in which order: a bake is bit-identical whatever the thread count.

use glam::Vec2;

/// Which stage a stream belongs to, so that photon 7 and texel 7 draw unrelated numbers. The
/// numbers go into every stream's key: a domain keeps its number for good.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Domain {
    Photon = 1,
    Texel = 2,
    Pixel = 3,
    Light = 4,
    Patch = 5,
    /// A candidate light probe's validity rays, keyed by candidate.
    ProbePlacement = 7,
    /// A light probe's transport rays, keyed by probe.
    Probe = 8,
}

/// A PCG-style generator (64-bit LCG state, xorshift-multiply output) opened at a counter.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
}

/// SplitMix64's finaliser: a bijective hash of 64 bits.
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    /// The stream for work item `index` of `domain` under the bake's `seed`.
    pub fn new(seed: u64, domain: Domain, index: u64) -> Rng {
        let key = mix64(seed ^ mix64((domain as u64) << 56 ^ index));
        Rng {
            state: mix64(key.wrapping_add(0x9e37_79b9_7f4a_7c15)),
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self
            .state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        mix64(self.state)
    }

    /// Uniform in [0, 1), 24 bits of mantissa.
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    /// Two uniforms in [0, 1).
    pub fn next_vec2(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }

    /// Three uniforms in [0, 1), drawn in order (a shift of [`super::sampling::r3`]).
    pub fn next_f32x3(&mut self) -> [f32; 3] {
        [self.next_f32(), self.next_f32(), self.next_f32()]
    }
}
