//! Small numeric building blocks shared by every stage: linear RGB quantities, orthonormal
//! frames, the deterministic random streams and the sampling warps (each with its pdf).

pub mod digest;
mod frame;
mod rgb;
pub mod rng;
pub mod sampling;

pub use digest::Digest;
pub use frame::Frame;
pub use rgb::Rgb;
pub use rng::Rng;
