//! A photon map: the stored photons and a k-d tree over their positions, with kernel density
//! estimates of irradiance.

use super::storage::{Photon, CAUSTIC, DIRECT};
use crate::math::{IncidentL1, Rgb};
use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::cell::Cell;
use std::f32::consts::PI;
use std::num::NonZeroUsize;

/// The 2-D kernel that weights photons by their distance d from the query point, out to the
/// radius r of the estimate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// Epanechnikov, w = 1 − d²/r², integral πr²/2. The lowest-variance of the two: the
    /// relative variance of a k-NN estimate from Poisson photons is (4/3)/(k − 2).
    Epanechnikov,
    /// Jensen's cone filter with k = 1, w = 1 − d/r, integral πr²/3. Sharper (caustic edges),
    /// relative variance (3/2)/(k − 2).
    Cone,
}

impl Kernel {
    /// Weight of a photon at squared distance `d2` in an estimate of squared radius `r2`.
    fn weight(self, d2: f32, r2: f32) -> f32 {
        match self {
            Kernel::Epanechnikov => (1.0 - d2 / r2).max(0.0),
            Kernel::Cone => (1.0 - (d2 / r2).sqrt()).max(0.0),
        }
    }

    /// ∫ w dA over the disc of radius r, divided by πr².
    fn normalisation(self) -> f32 {
        match self {
            Kernel::Epanechnikov => 0.5,
            Kernel::Cone => 1.0 / 3.0,
        }
    }

    /// The fraction of ∫ w dA over the disc of radius r that lies within radius x·r
    /// (0 ≤ x ≤ 1) of its centre.
    pub fn disc_fraction(self, x: f32) -> f32 {
        let x2 = x * x;
        match self {
            Kernel::Epanechnikov => 2.0 * x2 - x2 * x2,
            Kernel::Cone => 3.0 * x2 - 2.0 * x2 * x,
        }
    }

    /// E[w²]/E[w]² for photons uniform in the disc: the factor c in the relative variance
    /// c/(q(k − 2)) of a k-NN estimate from Poisson-distributed photons of which a fraction q
    /// pass the filters. Tests derive their tolerances from it.
    pub fn variance_factor(self) -> f64 {
        match self {
            Kernel::Epanechnikov => 4.0 / 3.0,
            Kernel::Cone => 1.5,
        }
    }
}

/// Which photon paths an estimate counts (Heckbert's notation, L light, S specular, D diffuse;
/// the last D is the query surface).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhotonPaths {
    /// L (S|D)* D: all light arriving at the surface.
    All,
    /// L D: straight from a light.
    Direct,
    /// Everything but L D: L (S|D)+ D.
    Indirect,
    /// Paths with at least one diffuse bounce before the surface, L (S|D)* D (S|D)* D: the
    /// indirect light less the caustics (which the caustic map estimates more sharply).
    DiffuseIndirect,
}

impl PhotonPaths {
    fn accepts(self, flags: u8) -> bool {
        match self {
            PhotonPaths::All => true,
            PhotonPaths::Direct => flags & DIRECT != 0,
            PhotonPaths::Indirect => flags & DIRECT == 0,
            PhotonPaths::DiffuseIndirect => flags & (DIRECT | CAUSTIC) == 0,
        }
    }
}

/// How an irradiance estimate gathers photons.
#[derive(Clone, Copy, Debug)]
pub struct EstimateSettings {
    /// Photons in the k-nearest-neighbour estimate.
    pub k: usize,
    /// Largest estimate radius in metres: where fewer than `k` photons lie within it, the
    /// estimate is a fixed-radius one over this disc.
    pub max_radius: f32,
    pub kernel: Kernel,
    /// Photons whose stored surface normal makes a cosine below this with the query normal
    /// belong to another surface (a corner, the other side of a thin wall) and are skipped.
    pub min_normal_cos: f32,
}

impl EstimateSettings {
    /// `k` photons with `kernel`, the max radius adapted to `map`: four times the radius that
    /// holds `k` photons at the map's mean density over `surface_area` (m²), so regions down
    /// to 1/16 of the mean density still get a k-NN estimate and darker ones a fixed-radius
    /// one. Normal cosine threshold 0.9.
    pub fn adaptive(map: &PhotonMap, surface_area: f32, k: usize, kernel: Kernel) -> Self {
        let photons = map.len().max(1) as f32;
        let mean_radius = (k as f32 * surface_area / (PI * photons)).sqrt();
        EstimateSettings {
            k,
            max_radius: 4.0 * mean_radius,
            kernel,
            min_normal_cos: 0.9,
        }
    }
}

/// A kernel density estimate of irradiance for `N` path sets.
#[derive(Clone, Copy, Debug)]
pub struct DensityEstimate<const N: usize> {
    /// Irradiance in W/m², per path set, over the whole disc of the estimate.
    pub irradiance: [Rgb; N],
    /// The disc's radius in metres (0 when no photon was found).
    pub radius: f32,
    /// Photons within the disc that lie on another surface (their normal is off the
    /// query's), and were skipped: where there are none, no other surface cuts the disc.
    pub other_surfaces: u32,
}

/// Where a k-NN estimate gathered its photons.
#[derive(Clone, Copy, Debug)]
struct Footprint {
    /// ∫ w dA over the disc (m²): what the kernel-weighted flux sum is divided by.
    area: f32,
    /// The disc's radius in metres.
    radius: f32,
    /// Photons in the disc skipped as lying on another surface.
    other_surfaces: u32,
}

/// A photon found by a radius search: its squared distance (m²) and index.
#[derive(Clone, Copy, Debug)]
struct Neighbour {
    distance: f32,
    item: u32,
}

/// Stored photons with a k-d tree over their positions.
pub struct PhotonMap {
    /// In Morton (Z-curve) order of their positions, so that the photons of one estimate lie
    /// close in memory and the estimates at consecutive photons touch the same cache lines;
    /// the tree's items index it.
    photons: Vec<Photon>,
    tree: Option<ImmutableKdTree<f32, 3>>,
}

/// Bits per axis of the Morton code that orders a map's photons.
const MORTON_BITS: u32 = 21;

/// The Morton code of `p` in the box `lo`..`lo + 1/scale` (per-axis scale to [0, 2^21)):
/// the axes' bits interleaved, x lowest.
fn morton(p: Vec3, lo: Vec3, scale: Vec3) -> u64 {
    let spread = |v: f32| {
        let mut x = (v.max(0.0) as u64).min((1 << MORTON_BITS) - 1);
        x = (x | x << 32) & 0x001f_0000_0000_ffff;
        x = (x | x << 16) & 0x001f_0000_ff00_00ff;
        x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
        x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
        (x | x << 2) & 0x1249_2492_4924_9249
    };
    let q = (p - lo) * scale;
    spread(q.x) | spread(q.y) << 1 | spread(q.z) << 2
}

impl PhotonMap {
    /// Sorts `photons` into Morton order (stable, so equal codes keep the order given) and
    /// builds the k-d tree, in parallel on the current rayon pool.
    pub fn build(mut photons: Vec<Photon>) -> PhotonMap {
        let (lo, hi) = photons.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p.position()), hi.max(p.position())),
        );
        let cells = (1u32 << MORTON_BITS) as f32;
        let scale = Vec3::splat(cells) / (hi - lo).max(Vec3::splat(f32::MIN_POSITIVE));
        photons.par_sort_by_cached_key(|p| morton(p.position(), lo, scale));
        let tree = if photons.is_empty() {
            None
        } else {
            let points: Vec<[f32; 3]> = photons.iter().map(Photon::point).collect();
            Some(
                ImmutableKdTree::new_from_slice_parallel(&points)
                    .expect("photon count fits the k-d tree's u32 items"),
            )
        };
        PhotonMap { photons, tree }
    }

    /// Number of stored photons.
    pub fn len(&self) -> usize {
        self.photons.len()
    }

    pub fn is_empty(&self) -> bool {
        self.photons.is_empty()
    }

    /// The photons, in emission order.
    pub fn photons(&self) -> &[Photon] {
        &self.photons
    }

    /// Bytes a built map holds per photon: the photon plus the k-d tree's point and item.
    pub const BYTES_PER_PHOTON: usize = std::mem::size_of::<Photon>() + 16;

    /// Bytes tracing and building a map hold per stored photon at their peak: the traced
    /// chunks' photons and their merged copy, and the Morton sort's key and index (the
    /// Cornell box measures 84 bytes a photon).
    pub const BUILD_BYTES_PER_PHOTON: usize =
        2 * std::mem::size_of::<Photon>() + std::mem::size_of::<(u64, usize)>();

    /// Bytes held: the photons plus the k-d tree (its points and items, 16 bytes a photon).
    pub fn memory_bytes(&self) -> usize {
        self.photons.len() * Self::BYTES_PER_PHOTON
    }

    /// Irradiance in W/m² arriving at point `p` on the side of the unit normal `n`, estimated
    /// from the `settings.k` nearest photons of the chosen `paths` (within the max radius)
    /// that lie on a surface facing `n` and arrived from in front of it:
    /// E = Σ Φ·w(d) / (∫w dA), the kernel's radius being the distance to the k-th nearest
    /// photon (which gets weight 0: this makes the estimate unbiased for uniform density).
    pub fn irradiance(
        &self,
        p: Vec3,
        n: Vec3,
        paths: PhotonPaths,
        settings: &EstimateSettings,
    ) -> Rgb {
        self.irradiances(p, n, [paths], settings)[0]
    }

    /// [`PhotonMap::irradiance`] for several path sets at once, from one neighbour search.
    pub fn irradiances<const N: usize>(
        &self,
        p: Vec3,
        n: Vec3,
        paths: [PhotonPaths; N],
        settings: &EstimateSettings,
    ) -> [Rgb; N] {
        self.estimate(p, n, paths, settings).irradiance
    }

    /// [`PhotonMap::irradiances`] with the radius of the estimate.
    pub fn estimate<const N: usize>(
        &self,
        p: Vec3,
        n: Vec3,
        paths: [PhotonPaths; N],
        settings: &EstimateSettings,
    ) -> DensityEstimate<N> {
        let mut sums = [Rgb::BLACK; N];
        let Some(footprint) = self.visit_estimate(p, n, settings, |photon, flux| {
            for (sum, paths) in sums.iter_mut().zip(paths) {
                if paths.accepts(photon.flags()) {
                    *sum += flux;
                }
            }
        }) else {
            return DensityEstimate {
                irradiance: sums,
                radius: 0.0,
                other_surfaces: 0,
            };
        };
        DensityEstimate {
            irradiance: sums.map(|sum| sum / footprint.area),
            radius: footprint.radius,
            other_surfaces: footprint.other_surfaces,
        }
    }

    /// [`PhotonMap::irradiance`] with the L0/L1 moments of the same photons
    /// (`kiln bake --directional`): each photon's share of the irradiance over its cosine to
    /// `n`, along its incident direction.
    pub fn irradiance_l1(
        &self,
        p: Vec3,
        n: Vec3,
        paths: PhotonPaths,
        settings: &EstimateSettings,
    ) -> (Rgb, IncidentL1) {
        let (mut sum, mut l1) = (Rgb::BLACK, IncidentL1::ZERO);
        let Some(footprint) = self.visit_estimate(p, n, settings, |photon, flux| {
            if paths.accepts(photon.flags()) {
                sum += flux;
                let wi = photon.incident();
                l1.add_irradiance(wi, flux.luminance(), wi.dot(n));
            }
        }) else {
            return (Rgb::BLACK, IncidentL1::ZERO);
        };
        (sum / footprint.area, l1 * (1.0 / footprint.area))
    }

    /// The photons of a k-NN estimate at `p` on the side of `n`: `visit` is given each photon
    /// that counts and its kernel-weighted flux (W); returns the estimate's footprint, `None`
    /// when the estimate is empty.
    fn visit_estimate(
        &self,
        p: Vec3,
        n: Vec3,
        settings: &EstimateSettings,
        visit: impl FnMut(&Photon, Rgb),
    ) -> Option<Footprint> {
        // The candidates go to a buffer kept per thread, so that a query allocates nothing
        // once the thread's buffer has grown to its largest search (taken out while in use,
        // so a nested query would get a fresh one rather than a borrow error).
        thread_local! {
            static FOUND: Cell<Vec<Neighbour>> = const { Cell::new(Vec::new()) };
        }
        let mut found = FOUND.take();
        let footprint = self.visit_estimate_in(&mut found, p, n, settings, visit);
        FOUND.set(found);
        footprint
    }

    /// [`PhotonMap::visit_estimate`] with the candidates collected in `found`.
    fn visit_estimate_in(
        &self,
        found: &mut Vec<Neighbour>,
        p: Vec3,
        n: Vec3,
        settings: &EstimateSettings,
        mut visit: impl FnMut(&Photon, Rgb),
    ) -> Option<Footprint> {
        let tree = self.tree.as_ref()?;
        let k = NonZeroUsize::new(settings.k)?.get();
        let max_r2 = settings.max_radius * settings.max_radius;
        // The k nearest within the max radius, by radius searches that collect every photon
        // in a disc (unsorted; far cheaper per photon than a k-NN search, which keeps its
        // candidates sorted): first the radius that holds k photons at the map's mean
        // density (a quarter of the max radius, see `EstimateSettings::adaptive`), doubled
        // until k photons lie inside or the max radius is reached, then the k nearest of
        // those selected.
        let mut r2 = max_r2 / 16.0;
        loop {
            found.clear();
            tree.query(&p.to_array())
                .within::<SquaredEuclidean<f32>>(r2)
                .unsorted()
                .visit(|f| {
                    found.push(Neighbour {
                        distance: f.distance,
                        item: f.item,
                    })
                });
            if found.len() >= k || r2 >= max_r2 {
                break;
            }
            r2 = (r2 * 4.0).min(max_r2);
        }
        let r2 = if found.len() >= k {
            found.select_nth_unstable_by(k - 1, |a, b| a.distance.total_cmp(&b.distance));
            found.truncate(k);
            found[k - 1].distance
        } else {
            max_r2
        };
        if r2.is_nan() || r2 <= 0.0 {
            return None;
        }
        let mut other_surfaces = 0;
        for f in found.iter() {
            let photon = &self.photons[f.item as usize];
            if photon.normal().dot(n) < settings.min_normal_cos {
                other_surfaces += 1;
                continue;
            }
            if photon.incident().dot(n) <= 0.0 {
                continue;
            }
            visit(
                photon,
                photon.flux() * settings.kernel.weight(f.distance, r2),
            );
        }
        Some(Footprint {
            area: settings.kernel.normalisation() * PI * r2,
            radius: r2.sqrt(),
            other_surfaces,
        })
    }
}
