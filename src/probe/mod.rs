//! Light probes for dynamic objects: a grid of points in the scene's free space, each holding
//! the radiance arriving there from every direction as L2 spherical harmonics (9 RGB
//! coefficients), from which a renderer lights a moving object's diffuse surface at any normal.
//!
//! # Data flow
//!
//! The probes are baked after the light maps, from the same light transport:
//!
//! 1. **Placement** ([`place`]). A base grid of cubic-ish cells, 8 along the scene's longest
//!    axis (every axis grown to at least two cells, so a floor alone gets probes above it), is
//!    refined as an octree: every cell that a triangle touches (separating-axis test,
//!    [`crate::geometry::Triangle::overlaps_box`]) splits into eight, level by level, up to 6
//!    levels or until the next level would pass [`ProbeSettings::max_probes`]. Each leaf cell's
//!    centre is a candidate, so probes are dense near geometry and sparse in empty space, and
//!    the cap bounds their number in any scene. A candidate is dropped when more than
//!    [`MAX_BACK_FACE_FRACTION`] of 64 stratified rays from it meet the back face of a
//!    single-sided surface first: inside a closed solid every ray does, in a room none does,
//!    and below a single-sided floor about half do (a place no one looks from).
//! 2. **Transport** ([`bake_probes`]). Each probe traces a stratified grid of uniform sphere
//!    rays ([`ProbeSettings::rays`]). A ray that meets a surface brings back its outgoing
//!    radiance: the emission of an emitter's emitting side (so area lights are seen by the
//!    rays that hit them), plus albedo·E/π of its diffuse part with E the bake's total light
//!    map ([`crate::lightmap::lookup::LightmapLookup`], exactly as the renderer reads it), plus its mirror and glass
//!    parts by following one ray sampled from each lobe (at most 8 bounces). Light maps made
//!    by photon mapping or by radiosity serve alike, and probes and maps agree. A ray that
//!    escapes brings nothing (kiln has no sky). Point, spot and directional lights are deltas
//!    no ray can hit: each is projected exactly, as its irradiance E_l (W/m² facing it) times
//!    Y_i(ω_l), when one shadow ray to it is clear. Glass blocks shadow rays, as it does in the
//!    renderer.
//! 3. **Projection** ([`sh`]). The rays estimate c_i = ∫ L(ω) Y_i(ω) dω by Σ L·Y_i·4π/N. The
//!    irradiance at normal n is E(n) = Σ_i Â_l c_i Y_i(n), with the clamped cosine's bands
//!    Â0 = π, Â1 = 2π/3, Â2 = π/4 (Ramamoorthi & Hanrahan 2001); a diffuse surface of albedo ρ
//!    then leaves ρ·E(n)/π, like a light-mapped one.
//!
//! Every probe draws from its own counter-based random stream, so a bake is bit-identical
//! whatever the thread count. The pipeline writes the result as `probes.json`
//! ([`ProbeFile`], layout in README.md), which the viewer feeds to a three.js `LightProbe`.

mod bake;
mod file;
mod placement;
pub mod sh;

pub use bake::{bake_probes, Probe, ProbeBake};
pub use file::{ProbeFile, ProbeRecord};
pub use placement::{place, Placement, MAX_BACK_FACE_FRACTION};
pub use sh::ShRadiance;

/// How many probes, and how much work each.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct ProbeSettings {
    /// Most probe candidates placed (before those inside solids are dropped).
    pub max_probes: u32,
    /// Sphere rays per probe, rounded up to a square number for the stratified grid.
    pub rays: u32,
}
