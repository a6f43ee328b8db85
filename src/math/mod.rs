//! Small numeric building blocks shared by every stage: linear RGB quantities, orthonormal
//! frames, the deterministic random streams, the sampling warps (each with its pdf) and the L0/L1
//! moments of incident light.

pub mod digest;
mod frame;
mod incident;
mod rgb;
pub mod rng;
pub mod sampling;

pub use digest::Digest;
pub use frame::Frame;
pub use incident::IncidentL1;
pub use rgb::Rgb;
pub use rng::Rng;
