//! Photon mapping (Jensen 1996, with Christensen's 1999 precomputed irradiance): the indirect
//! light of a light map.
//!
//! Data flow:
//!
//! 1. **Emission** ([`trace_photons`]): `photons` photons leave the lights, each light chosen in
//!    proportion to its power; photon i takes point i of a 5-D low-discrepancy sequence for
//!    its light, position and direction, and opens its own random stream for everything after,
//!    so the maps are bit-identical whatever the thread count. Each carries flux
//!    power / (N · pmf(light)) in W, so the emitted flux sums to the scene's power.
//! 2. **Tracing**: at each hit the material's lobe is chosen by its weight. Wherever the
//!    surface has a diffuse part and the photon arrives at a front face (either face when
//!    double-sided), the arriving flux is stored in the global map; photons that got there
//!    through specular surfaces only (L S+ D) also go into the caustic map. Diffuse bounces
//!    end by Russian roulette (survival = the albedo's largest channel), specular ones
//!    continue; [`TraceStats`] keeps the exact energy balance.
//! 3. **Maps** ([`PhotonMap`]): 32-byte [`Photon`]s and a kiddo immutable k-d tree over their
//!    positions, built once in parallel.
//! 4. **Estimates**: [`PhotonMap::irradiance`] is the k-NN kernel estimate of the irradiance
//!    E (W/m²) at a surface point, over chosen paths ([`PhotonPaths`]).
//! 5. **Precomputed irradiance** ([`PhotonMaps::precompute_irradiance`]) at every 4th global
//!    photon, near concave edges over only the part of the estimate's disc that lies on the
//!    photon's own surface (found by rays in its tangent plane), then **final gathering** ([`PhotonMaps::gather_indirect`]) of the indirect
//!    irradiance at a texel; or the fast preview [`PhotonMaps::indirect_estimate`].
//!
//! Defaults for the Cornell box (the bake target is ≤ 10 s on two cores for a 512² atlas):
//! 500 000 photons; global estimates k = 100, Epanechnikov kernel; caustic estimates k = 50,
//! cone kernel; max radius adaptive ([`EstimateSettings::adaptive`]); normal cosine ≥ 0.9.

mod emission;
mod gather;
mod map;
mod storage;
mod trace;

pub use emission::{EmissionSequence, EMISSION_DIMS};
pub use gather::{Gathered, PrecomputedIrradiance};
pub use map::{EstimateSettings, Kernel, PhotonMap, PhotonPaths};
pub use storage::{OctUnit, PackedRgb, Photon, CAUSTIC, DIRECT};
pub use trace::{trace_photons, PhotonSettings};

/// Photons in a global-map estimate (default).
pub const GLOBAL_K: usize = 100;
/// Photons in a caustic-map estimate (default).
pub const CAUSTIC_K: usize = 50;

/// The result of photon tracing: both maps, their estimate settings and the statistics.
pub struct PhotonMaps {
    /// Every photon stored at a diffuse surface (direct, caustic and indirect).
    pub global: PhotonMap,
    /// The L S+ D photons only.
    pub caustic: PhotonMap,
    pub stats: TraceStats,
    /// How global-map estimates are made: k = [`GLOBAL_K`], Epanechnikov, adaptive radius.
    pub global_estimate: EstimateSettings,
    /// How caustic-map estimates are made: k = [`CAUSTIC_K`], cone filter, max radius the one
    /// that holds [`GLOBAL_K`] photons at the global map's mean density.
    pub caustic_estimate: EstimateSettings,
    /// Bounces a gather ray follows through specular surfaces.
    pub max_depth: u32,
    irradiance: Option<PrecomputedIrradiance>,
}

impl PhotonMaps {
    /// Maps with the default estimate settings for photons stored over `surface_area` m² of
    /// receiving surface.
    fn new(global: PhotonMap, caustic: PhotonMap, surface_area: f32, max_depth: u32) -> Self {
        let global_estimate =
            EstimateSettings::adaptive(&global, surface_area, GLOBAL_K, Kernel::Epanechnikov);
        let caustic_estimate = EstimateSettings {
            k: CAUSTIC_K,
            max_radius: global_estimate.max_radius / 4.0,
            kernel: Kernel::Cone,
            min_normal_cos: global_estimate.min_normal_cos,
        };
        PhotonMaps {
            global,
            caustic,
            stats: TraceStats::default(),
            global_estimate,
            caustic_estimate,
            max_depth,
            irradiance: None,
        }
    }

    /// The precomputed irradiance, once [`PhotonMaps::precompute_irradiance`] has run.
    pub fn precomputed(&self) -> Option<&PrecomputedIrradiance> {
        self.irradiance.as_ref()
    }
}

/// What photon tracing did. Powers are in W per RGB channel, summed in f64:
/// `emitted_power = absorbed + escaped + dropped` up to f64 rounding.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TraceStats {
    /// Photons emitted.
    pub emitted: u64,
    pub stored_global: u64,
    pub stored_caustic: u64,
    /// Rays traced (path segments, hits and misses).
    pub rays: u64,
    /// Photon–surface interactions (rays that hit).
    pub bounces: u64,
    /// Flux that left the lights.
    pub emitted_power: [f64; 3],
    /// Flux absorbed by surfaces (Russian roulette included: a survivor's flux is scaled so
    /// that the expected absorbed flux is right; the accounting is exact per photon).
    pub absorbed: [f64; 3],
    /// Flux that left the scene.
    pub escaped: [f64; 3],
    /// Flux of photons stopped at the maximum depth.
    pub dropped: [f64; 3],
    /// Wall-clock time of tracing and building the maps.
    pub seconds: f64,
}

impl TraceStats {
    /// Adds the counts and powers of `o` (not the time).
    fn add(&mut self, o: &TraceStats) {
        self.emitted += o.emitted;
        self.stored_global += o.stored_global;
        self.stored_caustic += o.stored_caustic;
        self.rays += o.rays;
        self.bounces += o.bounces;
        for c in 0..3 {
            self.emitted_power[c] += o.emitted_power[c];
            self.absorbed[c] += o.absorbed[c];
            self.escaped[c] += o.escaped[c];
            self.dropped[c] += o.dropped[c];
        }
    }

    /// emitted − (absorbed + escaped + dropped) per channel, W: zero up to f64 rounding.
    pub fn energy_imbalance(&self) -> [f64; 3] {
        std::array::from_fn(|c| {
            self.emitted_power[c] - (self.absorbed[c] + self.escaped[c] + self.dropped[c])
        })
    }
}
