//! A 64-bit content digest: equal inputs give equal digests on every machine, and a change of
//! any bit almost surely changes it. Not cryptographic: it tells a file kiln wrote for other
//! inputs from one for these, not a forgery from the real thing.

use super::rng::mix64;

/// Words added one at a time through SplitMix64's finaliser.
#[derive(Clone, Copy, Debug, Default)]
pub struct Digest(u64);

impl Digest {
    pub fn new() -> Digest {
        Digest(0)
    }

    pub fn word(&mut self, word: u64) -> &mut Digest {
        self.0 = mix64(self.0 ^ word);
        self
    }

    /// An `f32` by its bits (so -0.0 and 0.0 differ, and every NaN is itself).
    pub fn f32(&mut self, x: f32) -> &mut Digest {
        self.word(u64::from(x.to_bits()))
    }

    /// Bytes, eight at a time, then their length.
    pub fn bytes(&mut self, bytes: &[u8]) -> &mut Digest {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            self.word(u64::from_le_bytes(c.try_into().expect("8 bytes")));
        }
        let mut last = [0u8; 8];
        last[..chunks.remainder().len()].copy_from_slice(chunks.remainder());
        self.word(u64::from_le_bytes(last));
        self.word(bytes.len() as u64)
    }

    pub fn finish(&self) -> u64 {
        self.0
    }
}
