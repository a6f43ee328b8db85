//! Precomputed irradiance (Christensen 1999) and final gathering.
//!
//! A texel's irradiance is split by the path the light took to it, so that every path is
//! counted exactly once:
//!
//! - L D (straight from a light): shadow rays, outside this module;
//! - L S+ D (through or off specular surfaces only): the caustic map at the texel;
//! - L (S|D)* D (S|D)* D (at least one diffuse bounce before the texel): final gathering.
//!   Cosine rays leave the texel, pass specular surfaces (each lobe chosen stochastically)
//!   and stop at the first diffuse surface y, whose outgoing radiance albedo(y)·E(y)/π is
//!   looked up from the precomputed irradiance. E(y) is *all* light arriving at y (direct,
//!   caustic and indirect photons of the global map): for the texel each of those paths has
//!   bounced diffusely at y. A gather ray never adds emitted radiance it sees, not even after
//!   specular bounces: L D and L S+ D paths belong to the first two terms.

use super::map::{EstimateSettings, PhotonMap, PhotonPaths};
use super::storage::{OctUnit, PackedRgb};
use super::PhotonMaps;
use crate::geometry::{Ray, SurfacePosition};
use crate::material::{Lobe, Transport};
use crate::math::{sampling, Frame, IncidentL1, Rgb, Rng};
use crate::scene::{DirectSampling, Scene};
use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::f32::consts::{FRAC_1_PI, PI};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Irradiance estimated once at a subset of the global photons, so that a final-gather lookup
/// is a nearest-neighbour query instead of a k-NN estimate.
///
/// The points are split by facing, into one k-d tree per dominant axis of the normal (±x,
/// ±y, ±z), so points of a surface facing elsewhere (the street beside a wall, the other side
/// of a thin slab) never stand nearest to a query and a single nearest-neighbour search per
/// facing suffices.
pub struct PrecomputedIrradiance {
    facings: [Facing; 6],
    /// Largest distance (m) at which a lookup accepts a point.
    max_radius: f32,
    /// Smallest cosine between a point's normal and the query normal.
    min_normal_cos: f32,
}

/// The precomputed points whose normal's dominant axis is one of the six.
#[derive(Default)]
struct Facing {
    /// Normal and irradiance (W/m²) at each point; the tree's items index it.
    points: Vec<PrecomputedPoint>,
    tree: Option<ImmutableKdTree<f32, 3>>,
}

/// Index 0–5 of the dominant axis of `n` with its sign: +x, −x, +y, −y, +z, −z.
fn facing_of(n: Vec3) -> usize {
    let a = n.abs();
    let axis = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    2 * axis + usize::from(n[axis] < 0.0)
}

/// The unit axis of facing `f` ([`facing_of`]).
fn facing_axis(f: usize) -> Vec3 {
    let mut v = Vec3::ZERO;
    v[f / 2] = if f.is_multiple_of(2) { 1.0 } else { -1.0 };
    v
}

/// One point of [`PrecomputedIrradiance`].
#[derive(Clone, Copy, Debug)]
struct PrecomputedPoint {
    normal: OctUnit,
    /// All light arriving, in W/m².
    all: PackedRgb,
    /// The light that is not straight from a source (L (S|D)+ D), in W/m².
    indirect: PackedRgb,
}

/// What a lookup of [`PrecomputedIrradiance`] returns.
#[derive(Clone, Copy, Debug)]
pub struct Irradiances {
    /// All light arriving, in W/m².
    pub all: Rgb,
    /// The light that is not straight from a source, in W/m².
    pub indirect: Rgb,
}

/// Gather rays shorter than this fraction of the estimate's max radius (0.5: two mean k-NN
/// radii at the default four, [`EstimateSettings::adaptive`]) take the light straight from
/// the sources at their hit by a shadow ray instead of from photons (Jensen's "short rays"):
/// there the k-NN estimate blurs the lit floor in front of a block into its contact shadow,
/// and a block's lowest texel rows, which see that floor at grazing range, came out bright.
const SHORT_RAY_FRACTION: f32 = 0.5;

impl PrecomputedIrradiance {
    /// Bytes held per precomputed point: its site, its values, its position in a facing's
    /// k-d tree and the tree's item.
    pub const BYTES_PER_POINT: usize = std::mem::size_of::<&super::Photon>()
        + std::mem::size_of::<PrecomputedPoint>()
        + std::mem::size_of::<[f32; 3]>()
        + std::mem::size_of::<u32>();

    /// Estimates the total irradiance (all paths) at every `every`-th photon of `global`, in
    /// parallel, corrected near concave edges of `scene` by [`surface_coverage`] where the
    /// estimate met photons of another surface; `progress` gets the fraction done (0 to 1) as
    /// chunks of sites finish.
    pub fn compute(
        scene: &Scene,
        global: &PhotonMap,
        every: usize,
        settings: &EstimateSettings,
        progress: &(dyn Fn(f32) + Sync),
    ) -> Self {
        const CHUNK: usize = 4096;
        let sites: Vec<_> = global.photons().iter().step_by(every.max(1)).collect();
        let done = AtomicUsize::new(0);
        let points: Vec<PrecomputedPoint> = sites
            .par_chunks(CHUNK)
            .enumerate()
            .flat_map_iter(|(c, chunk)| {
                let finished = done.fetch_add(chunk.len(), Ordering::Relaxed) + chunk.len();
                progress(finished as f32 / sites.len() as f32);
                chunk
                    .iter()
                    .enumerate()
                    .map(move |(i, ph)| (c * CHUNK + i, ph))
            })
            .map(|(i, ph)| {
                let estimate = global.estimate(
                    ph.position(),
                    ph.normal(),
                    [PhotonPaths::All, PhotonPaths::Indirect],
                    settings,
                );
                let coverage = match estimate.other_surfaces {
                    0 => 1.0,
                    _ => surface_coverage(
                        scene,
                        ph.position(),
                        ph.normal(),
                        estimate.radius,
                        settings,
                        i,
                    ),
                };
                let [all, indirect] = estimate.irradiance.map(|e| e / coverage);
                PrecomputedPoint {
                    normal: OctUnit::pack(ph.normal()),
                    all: PackedRgb::pack(all),
                    indirect: PackedRgb::pack(indirect),
                }
            })
            .collect();
        let mut positions: [Vec<[f32; 3]>; 6] = Default::default();
        let mut facings: [Facing; 6] = Default::default();
        for (ph, point) in sites.iter().zip(points) {
            let f = facing_of(ph.normal());
            positions[f].push(ph.point());
            facings[f].points.push(point);
        }
        for (facing, positions) in facings.iter_mut().zip(&positions) {
            facing.tree = (!positions.is_empty()).then(|| {
                ImmutableKdTree::new_from_slice_parallel(positions)
                    .expect("point count fits the k-d tree's u32 items")
            });
        }
        PrecomputedIrradiance {
            facings,
            max_radius: settings.max_radius,
            min_normal_cos: settings.min_normal_cos,
        }
    }

    /// Number of points with a precomputed irradiance.
    pub fn len(&self) -> usize {
        self.facings.iter().map(|f| f.points.len()).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Irradiances of the nearest point to `p` whose normal matches `n`, among the nearest
    /// of each facing a matching normal can have; black when none lies within the max
    /// radius. The max radius holds about 16 × k photons at the map's mean density
    /// ([`EstimateSettings::adaptive`]), so a surface with no precomputed point (one in
    /// `every` photons) inside it receives well under 1% of the mean irradiance.
    pub fn lookup(&self, p: Vec3, n: Vec3) -> Irradiances {
        // A normal m within the cosine limit of n is at most |m − n| = √(2(1 − cos)) from
        // it, and its dominant axis e has m·e ≥ 1/√3: so only facings with n·e above the
        // difference can hold a match.
        let reach = 1.0 / 3f32.sqrt() - (2.0 * (1.0 - self.min_normal_cos)).max(0.0).sqrt();
        let own = facing_of(n);
        let mut best: Option<(f32, &PrecomputedPoint)> = None;
        for (f, facing) in self.facings.iter().enumerate() {
            let Some(tree) = &facing.tree else {
                continue;
            };
            if f != own && n.dot(facing_axis(f)) < reach {
                continue;
            }
            let nearest = tree
                .query(&p.to_array())
                .nearest_one::<SquaredEuclidean<f32>>()
                .execute();
            let point = &facing.points[nearest.item as usize];
            if best.is_none_or(|(d, _)| nearest.distance < d)
                && point.normal.unpack().dot(n) >= self.min_normal_cos
            {
                best = Some((nearest.distance, point));
            }
        }
        match best {
            Some((d, point)) if d <= self.max_radius * self.max_radius => Irradiances {
                all: point.all.unpack(),
                indirect: point.indirect.unpack(),
            },
            _ => Irradiances {
                all: Rgb::BLACK,
                indirect: Rgb::BLACK,
            },
        }
    }
}

/// Tangent directions probed per estimate by [`surface_coverage`].
const COVERAGE_RAYS: usize = 16;

/// The fraction of a density estimate's kernel weight (radius `radius` m, at `p` on a surface
/// of normal `n`) that lies on the surface.
///
/// The estimate skips photons whose normal is off the query's, so where another surface cuts
/// its disc (a wall standing on the floor) the disc's area beyond the cut holds no photon it
/// counts, and the irradiance reads low: by half on a concave edge, by three quarters in a
/// corner. [`COVERAGE_RAYS`] rays in the tangent plane, just above the surface, find how far
/// the surface reaches in each direction (the distance to a surface facing elsewhere; a hit on
/// one within the estimate's normal cosine continues the surface), and the kernel's weight is
/// integrated over that star-shaped region (`Kernel::disc_fraction` per direction). The
/// directions are rotated by a golden-ratio step per `site`, so the quadrature's error
/// averages out over neighbouring estimates. At least a quarter (a corner's share) is kept,
/// so a stray hit cannot blow an estimate up.
///
/// A free edge (a table's rim) or a convex edge is not found: the rays leave the surface into
/// the air. Only concave edges, where light meets another surface, are corrected.
fn surface_coverage(
    scene: &Scene,
    p: Vec3,
    n: Vec3,
    radius: f32,
    settings: &EstimateSettings,
    site: usize,
) -> f32 {
    if radius <= 0.0 {
        return 1.0;
    }
    let frame = Frame::from_normal(n);
    let origin = p + n * (1e-3 * radius);
    let rotation = (site as f32 * 0.618_034).fract();
    let mut sum = 0.0;
    for j in 0..COVERAGE_RAYS {
        let theta = 2.0 * PI * (j as f32 + rotation) / COVERAGE_RAYS as f32;
        let dir = frame.to_world(Vec3::new(theta.cos(), theta.sin(), 0.0));
        let t = match scene.intersect(&Ray::new(origin, dir), radius) {
            Some(hit) if hit.geometric_normal.dot(n) < settings.min_normal_cos => hit.t,
            _ => radius,
        };
        sum += settings.kernel.disc_fraction(t / radius);
    }
    (sum / COVERAGE_RAYS as f32).max(0.25)
}

/// A final-gather estimate.
#[derive(Clone, Copy, Debug)]
pub struct Gathered {
    /// Indirect irradiance in W/m².
    pub irradiance: Rgb,
    /// Harmonic mean of the distances (m) to the surfaces the gather rays hit first: the
    /// scale over which the estimate may be interpolated (Ward's irradiance cache).
    pub harmonic_mean_distance: f32,
    /// The L0/L1 moments of the same light (`kiln bake --directional`): each ray's radiance
    /// over its pdf cos/π, along the ray.
    pub l1: IncidentL1,
}

impl PhotonMaps {
    /// Precomputes the irradiance at every `every`-th global photon (Christensen uses every
    /// 4th) with the global estimate settings, for [`PhotonMaps::gather_indirect`];
    /// `progress` gets the fraction done.
    pub fn precompute_irradiance(
        &mut self,
        scene: &Scene,
        every: usize,
        progress: &(dyn Fn(f32) + Sync),
    ) {
        self.irradiance = Some(PrecomputedIrradiance::compute(
            scene,
            &self.global,
            every,
            &self.global_estimate,
            progress,
        ));
    }

    /// Total and indirect irradiance arriving at a diffuse point `p` on the side of `n`: the
    /// precomputed values when there are some, else k-NN estimates from the global map.
    fn irradiance_at(&self, p: Vec3, n: Vec3) -> Irradiances {
        match &self.irradiance {
            Some(pre) => pre.lookup(p, n),
            None => {
                let [all, indirect] = self.global.irradiances(
                    p,
                    n,
                    [PhotonPaths::All, PhotonPaths::Indirect],
                    &self.global_estimate,
                );
                Irradiances { all, indirect }
            }
        }
    }

    /// Indirect irradiance E_ind in W/m² at the front face of a surface point `at` (geometric
    /// normal `ng`, shading normal `ns`, both unit and on the same side) by final gathering
    /// with `rays` cosine-distributed rays: E_ind = π · mean of the radiance the rays bring
    /// back, which is the light that bounced diffusely at least once before reaching `at`
    /// (see the module documentation for what is left to shadow rays and the caustic map).
    /// Uses the precomputed irradiance when [`PhotonMaps::precompute_irradiance`] has run.
    pub fn gather_indirect(
        &self,
        scene: &Scene,
        at: &SurfacePosition,
        ng: Vec3,
        ns: Vec3,
        rays: u32,
        rng: &mut Rng,
    ) -> Gathered {
        let frame = Frame::from_normal(ns);
        let shift = rng.next_vec2();
        let mut sum = Rgb::BLACK;
        let mut l1 = IncidentL1::ZERO;
        let mut inverse_distances = 0.0f32;
        for i in 0..rays {
            let local = sampling::cosine_hemisphere(sampling::r2(i, shift));
            let wi = frame.to_world(local);
            if wi.dot(ng) <= 0.0 {
                continue;
            }
            let (radiance, distance) = self.gather_radiance(scene, at.spawn_ray(ng, wi), rng);
            sum += radiance;
            l1.add_irradiance(wi, radiance.luminance(), local.z);
            inverse_distances += 1.0 / distance.max(1e-6);
        }
        let per_ray = PI / rays.max(1) as f32;
        Gathered {
            irradiance: sum * per_ray,
            l1: l1 * per_ray,
            harmonic_mean_distance: if inverse_distances > 0.0 {
                rays as f32 / inverse_distances
            } else {
                f32::INFINITY
            },
        }
    }

    /// Radiance (W/(m²·sr)) arriving along `ray` from the first diffuse surface it reaches,
    /// through specular surfaces, and the distance to the first surface it hit (infinite when
    /// it left the scene).
    fn gather_radiance(&self, scene: &Scene, mut ray: Ray, rng: &mut Rng) -> (Rgb, f32) {
        let mut throughput = Rgb::WHITE;
        let mut radiance = Rgb::BLACK;
        let mut first_distance = f32::INFINITY;
        for _ in 0..self.max_depth {
            let Some(hit) = scene.intersect(&ray, f32::INFINITY) else {
                break;
            };
            first_distance = first_distance.min(hit.t);
            let wo = -ray.dir;
            let ng = hit.geometric_normal;
            let surface = scene.surface_material(&hit);
            let diffuse = surface.diffuse_weight();
            let albedo = surface.diffuse_albedo();
            // A surface that reflects nothing diffusely needs no irradiance lookup.
            let reflects = diffuse > 0.0 && albedo.max_component() > 0.0;
            let front = match reflects {
                true => scene.front_side(&hit, wo),
                false => None,
            };
            if let Some(front) = front {
                let (n_side, ns_side) = (front.geometric_normal, front.shading_normal);
                let photons = self.irradiance_at(hit.position.p, n_side);
                let e = if hit.t < SHORT_RAY_FRACTION * self.global_estimate.max_radius {
                    photons.indirect
                        + scene
                            .direct_irradiance(
                                &hit.position,
                                n_side,
                                ns_side,
                                &DirectSampling::ONE_RAY,
                                None,
                                rng,
                            )
                            .irradiance
                } else {
                    photons.all
                };
                radiance += throughput * albedo * e * FRAC_1_PI;
            }
            // The specular lobes, chosen in proportion to their weights, carry the rest.
            let specular = 1.0 - diffuse;
            if specular <= 0.0 {
                break;
            }
            let u = (diffuse + rng.next_f32() * specular).min(sampling::ONE_MINUS_EPSILON);
            let bsdf = surface.choose_bsdf(u);
            let sample = bsdf.sample(
                hit.shading_normal,
                wo,
                rng.next_vec2(),
                rng.next_f32(),
                Transport::Radiance,
            );
            let Some(sample) = sample.filter(|s| {
                let same_side = s.wi.dot(ng) * wo.dot(ng) > 0.0;
                same_side == (s.lobe != Lobe::SpecularTransmission)
            }) else {
                break;
            };
            throughput *= sample.weight * specular;
            ray = Ray::new(hit.position.spawn_origin(ng, sample.wi), sample.wi);
        }
        (radiance, first_distance)
    }

    /// Caustic irradiance (L S+ D) in W/m² at `p` on the side of `n`, from the caustic map.
    pub fn caustic_irradiance(&self, p: Vec3, n: Vec3) -> Rgb {
        self.caustic
            .irradiance(p, n, PhotonPaths::All, &self.caustic_estimate)
    }

    /// [`PhotonMaps::caustic_irradiance`] with its L0/L1 moments.
    pub fn caustic_irradiance_l1(&self, p: Vec3, n: Vec3) -> (Rgb, IncidentL1) {
        self.caustic
            .irradiance_l1(p, n, PhotonPaths::All, &self.caustic_estimate)
    }

    /// Indirect irradiance (W/m²) at `p` on the side of `n` straight from the density
    /// estimates, without gathering (`--indirect photons`, a fast preview): the global map's
    /// photons with a diffuse bounce plus the caustic map.
    pub fn indirect_estimate(&self, p: Vec3, n: Vec3) -> Rgb {
        self.global
            .irradiance(p, n, PhotonPaths::DiffuseIndirect, &self.global_estimate)
            + self.caustic_irradiance(p, n)
    }

    /// [`PhotonMaps::indirect_estimate`] with its L0/L1 moments.
    pub fn indirect_estimate_l1(&self, p: Vec3, n: Vec3) -> (Rgb, IncidentL1) {
        let (global, global_l1) =
            self.global
                .irradiance_l1(p, n, PhotonPaths::DiffuseIndirect, &self.global_estimate);
        let (caustic, caustic_l1) = self.caustic_irradiance_l1(p, n);
        (global + caustic, global_l1 + caustic_l1)
    }
}
