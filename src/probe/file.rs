//! `probes.json`: the baked probes as the viewer (and any engine) reads them. README.md
//! ("Light probes") documents the layout.

use super::bake::ProbeBake;
use super::sh::SH_COEFFICIENTS;
use serde::Serialize;

/// The whole file.
#[derive(Clone, Debug, Serialize)]
pub struct ProbeFile {
    /// Always "kiln-probes".
    pub format: &'static str,
    pub version: u32,
    /// What the coefficients are, in words.
    pub coefficients: &'static str,
    /// Sphere rays each probe traced.
    pub rays_per_probe: u32,
    pub probes: Vec<ProbeRecord>,
}

/// One probe.
#[derive(Clone, Debug, Serialize)]
pub struct ProbeRecord {
    /// Position in metres, glTF world coordinates.
    pub position: [f32; 3],
    /// Radiance SH coefficients c_i (W/(m²·sr), linear RGB), in three.js `SphericalHarmonics3`
    /// order: Y00, Y1−1, Y10, Y11, Y2−2, Y2−1, Y20, Y21, Y22.
    pub sh: [[f32; 3]; SH_COEFFICIENTS],
}

impl ProbeFile {
    pub fn new(bake: &ProbeBake) -> ProbeFile {
        ProbeFile {
            format: "kiln-probes",
            version: 1,
            coefficients: "radiance L2 SH c_i = ∫ L(ω) Y_i(ω) dω in W/(m²·sr), linear RGB, real \
                           orthonormal basis without Condon-Shortley phase, three.js \
                           SphericalHarmonics3 order; irradiance E(n) = Σ Â_l c_i Y_i(n) with \
                           Â = π, 2π/3, π/4",
            rays_per_probe: bake.rays_per_probe,
            probes: bake
                .probes
                .iter()
                .map(|p| ProbeRecord {
                    position: p.position.to_array(),
                    sh: p.radiance.coefficients.map(|c| c.to_array()),
                })
                .collect(),
        }
    }
}
