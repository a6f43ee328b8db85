//! The irradiance estimators that fill light maps, one per method. They live here, where the
//! stages are wired, so that `lightmap` does not know whether photons or radiosity fill it.

use crate::geometry::SurfacePosition;
use crate::lightmap::bake::{Incident, IrradianceEstimator, SmoothIndirect};
use crate::lightmap::TexelSample;
use crate::math::{IncidentL1, Rgb, Rng};
use crate::photon::PhotonMaps;
use crate::radiosity::{Irradiance, RadiositySolution};
use crate::scene::{DirectSampling, Scene};
use glam::Vec3;

/// A texel sample as a ray origin: its position with a conservative floating-point error
/// bound (the sample was interpolated from its triangle's corners, or moved off nearby
/// geometry, so the bound is relative to the position's magnitude).
pub fn sample_position(s: &TexelSample) -> SurfacePosition {
    SurfacePosition {
        p: s.position,
        error: Vec3::splat(s.position.abs().max_element() * 32.0 * f32::EPSILON),
    }
}

/// How the photon method estimates the indirect light at a texel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PhotonIndirect {
    /// Final gathering over the global map, through the irradiance cache.
    Gather,
    /// The global map's density estimate at the texel itself (fast preview).
    Photons,
}

/// Photon mapping: direct light by shadow rays, caustics from the caustic map, the rest by
/// final gathering (or the raw density estimate for previews).
pub struct PhotonEstimator<'a> {
    pub scene: &'a Scene,
    pub maps: &'a PhotonMaps,
    /// How direct light from area lights is sampled at each texel sample.
    pub direct: DirectSampling,
    /// Final-gather rays per irradiance-cache record.
    pub gather_rays: u32,
    pub indirect: PhotonIndirect,
    /// Estimate the light's L0/L1 moments too (`--directional`).
    pub directional: bool,
}

impl IrradianceEstimator for PhotonEstimator<'_> {
    fn direct(&self, s: &TexelSample, rng: &mut Rng) -> Incident {
        let d = self.scene.direct_irradiance(
            &sample_position(s),
            s.geometric_normal,
            s.normal,
            &self.direct,
            None,
            rng,
        );
        self.incident(d.irradiance, d.l1)
    }

    fn sharp_indirect(&self, s: &TexelSample, _rng: &mut Rng) -> Incident {
        match self.indirect {
            PhotonIndirect::Gather if !self.maps.caustic.is_empty() => self.density_estimate(
                || self.maps.caustic_irradiance(s.position, s.geometric_normal),
                || {
                    self.maps
                        .caustic_irradiance_l1(s.position, s.geometric_normal)
                },
            ),
            _ => Incident::default(),
        }
    }

    fn smooth_indirect(&self, s: &TexelSample, rng: &mut Rng) -> SmoothIndirect {
        match self.indirect {
            PhotonIndirect::Gather => {
                let g = self.maps.gather_indirect(
                    self.scene,
                    &sample_position(s),
                    s.geometric_normal,
                    s.normal,
                    self.gather_rays,
                    rng,
                );
                SmoothIndirect {
                    light: self.incident(g.irradiance, g.l1),
                    validity: g.harmonic_mean_distance,
                }
            }
            PhotonIndirect::Photons => {
                let light = self.density_estimate(
                    || self.maps.indirect_estimate(s.position, s.geometric_normal),
                    || {
                        self.maps
                            .indirect_estimate_l1(s.position, s.geometric_normal)
                    },
                );
                SmoothIndirect {
                    light,
                    validity: f32::INFINITY,
                }
            }
        }
    }

    fn cache_smooth(&self) -> bool {
        self.indirect == PhotonIndirect::Gather
    }

    fn directional(&self) -> bool {
        self.directional
    }
}

impl PhotonEstimator<'_> {
    /// `irradiance` with its moments `l1` when the bake is directional, else with none.
    fn incident(&self, irradiance: Rgb, l1: IncidentL1) -> Incident {
        Incident {
            irradiance,
            l1: if self.directional {
                l1
            } else {
                IncidentL1::ZERO
            },
        }
    }

    /// A photon density estimate: `plain` (irradiance, W/m²), or `with_l1` (the same with its
    /// moments, a slower sum) when the bake is directional.
    fn density_estimate(
        &self,
        plain: impl FnOnce() -> Rgb,
        with_l1: impl FnOnce() -> (Rgb, IncidentL1),
    ) -> Incident {
        if self.directional {
            let (irradiance, l1) = with_l1();
            Incident { irradiance, l1 }
        } else {
            Incident {
                irradiance: plain(),
                l1: IncidentL1::ZERO,
            }
        }
    }
}

/// Radiosity: the solution interpolated at each texel sample.
pub struct RadiosityEstimator<'a> {
    pub scene: &'a Scene,
    pub solution: &'a RadiositySolution,
}

impl RadiosityEstimator<'_> {
    /// The interpolated solution at a texel sample (zero on surfaces outside radiosity's
    /// model: mirrors and glass have no patches).
    fn at(&self, s: &TexelSample) -> Irradiance {
        let (b1, b2) = self.scene.triangles[s.triangle as usize].barycentrics(s.position);
        self.solution
            .irradiance_at(s.triangle, b1, b2)
            .unwrap_or_default()
    }
}

impl IrradianceEstimator for RadiosityEstimator<'_> {
    fn direct(&self, s: &TexelSample, _rng: &mut Rng) -> Incident {
        Incident {
            irradiance: self.at(s).direct,
            l1: IncidentL1::ZERO,
        }
    }

    fn sharp_indirect(&self, _s: &TexelSample, _rng: &mut Rng) -> Incident {
        Incident::default()
    }

    fn smooth_indirect(&self, s: &TexelSample, _rng: &mut Rng) -> SmoothIndirect {
        SmoothIndirect {
            light: Incident {
                irradiance: self.at(s).indirect,
                l1: IncidentL1::ZERO,
            },
            validity: f32::INFINITY,
        }
    }

    fn cache_smooth(&self) -> bool {
        false
    }

    /// Radiosity's solution holds irradiance per patch, not where it came from.
    fn directional(&self) -> bool {
        false
    }
}
