//! Direct light: the irradiance arriving at a surface point straight from the light sources.
//!
//! - **Punctual and directional lights** are evaluated exactly, one shadow ray each.
//! - **Emissive triangles** take the analytic route of Heitz, Hill & McGuire (2018, "Combining
//!   analytic direct illumination and stochastic shadows"). Each emitter's polygon is clipped to
//!   the receiver's hemisphere (above both its shading and its geometric plane), and Lambert's
//!   closed form gives the *unshadowed* irradiance E_u exactly ([`crate::geometry::lambert`]).
//!   Shadow rays then only estimate the visible fraction, through the ratio estimator
//!   E = E_u · Σ V·L·cos/p / Σ L̄·cos/p over the same samples. A fully lit or fully shadowed
//!   point therefore carries no noise at all; only penumbrae do. The estimator is consistent,
//!   not unbiased: in penumbrae it keeps a bias that shrinks with the rays per point and with
//!   the spread of the cosine over each sampled piece (one ray per point, as the renderer takes,
//!   moves the Cornell box's penumbrae by 5·10⁻⁴ of their light).
//! - **Samples go where the light comes from.** The clipped polygons are fanned into
//!   sub-triangles, each chosen with probability proportional to its own analytic irradiance
//!   (so among many emitters the ones that matter at this receiver get the rays, not the ones
//!   with the most power) and sampled uniformly in the solid angle it subtends. No sample falls
//!   below the horizon.
//! - **Penumbrae are sampled adaptively**: rounds of shadow rays are added until the ratio's
//!   standard error falls under a target, or a cap is reached.
//!
//! Dielectrics block shadow rays: light through glass arrives as caustics (photon maps, or the
//! renderer's specular paths), never as direct light.

use super::Scene;
use crate::geometry::lambert::{clip_polygon, relative_form_factor};
use crate::geometry::SurfacePosition;
use crate::light::{AreaLight, Light, MIN_SPHERICAL_SOLID_ANGLE};
use crate::math::{sampling, IncidentL1, Rgb, Rng};
use glam::{DVec3, Vec2, Vec3};
use std::f32::consts::PI;

/// How the light of area lights is estimated at one receiving point.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DirectSampling {
    /// Shadow rays per round over the area lights; 0 leaves area lights out.
    pub shadow_rays: u32,
    /// Most shadow rays at one point (in penumbra).
    pub max_shadow_rays: u32,
    /// Relative standard error of the visible fraction at which a penumbra point stops adding
    /// rounds, relative to max(fraction, [`PENUMBRA_FLOOR`]).
    pub target_error: f32,
}

impl DirectSampling {
    /// Punctual and directional lights only.
    pub const PUNCTUAL_ONLY: DirectSampling = DirectSampling {
        shadow_rays: 0,
        max_shadow_rays: 0,
        target_error: 1.0,
    };

    /// One shadow ray to the area lights, for estimates that average many calls (a pixel's
    /// samples, a final gather's rays): still exact where the point is fully lit or fully
    /// shadowed, a single visibility sample in penumbrae.
    pub const ONE_RAY: DirectSampling = DirectSampling {
        shadow_rays: 1,
        max_shadow_rays: 1,
        target_error: 1.0,
    };
}

/// Direct light at one receiving point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DirectLight {
    /// Irradiance in W/m².
    pub irradiance: Rgb,
    /// Shadow rays traced for it.
    pub shadow_rays: u32,
    /// The L0/L1 moments of the same light (`kiln bake --directional`), estimated from the
    /// same rays: exact for punctual and directional lights, the ratio estimator's for area
    /// lights.
    pub l1: IncidentL1,
}

/// Rounds of shadow rays every point takes before it may stop.
const MIN_ROUNDS: u32 = 2;

/// Visible fractions below this are held to the error target at this fraction instead, so
/// that deep penumbrae, whose light is small anyway, do not take every ray.
const PENUMBRA_FLOOR: f32 = 0.1;

/// One piece of a clipped emitter as seen from the receiver: a triangle above the horizon.
#[derive(Clone, Copy, Debug)]
struct Piece {
    /// Index into [`Scene::lights`].
    light: u32,
    /// World-space corners of the piece, on the emitter's plane.
    corners: [Vec3; 3],
    /// Unshadowed irradiance in W/m² from the piece, with the emitter's mean radiance.
    irradiance: Rgb,
}

/// Running sums of the ratio estimator: per colour channel for the estimate, in luminance
/// for its variance.
#[derive(Clone, Copy, Debug, Default)]
struct RatioSums {
    /// Σ V·L·cos/p (W/m² summed over samples).
    visible: Rgb,
    /// Σ L̄·cos/p.
    unshadowed: Rgb,
    /// Σu, Σv, Σu², Σuv, Σv² of the luminances u of the unshadowed and v of the visible terms.
    u: f64,
    v: f64,
    uu: f64,
    uv: f64,
    vv: f64,
    /// Σ of the visible terms' L0/L1 moments (V·L_Y/p with their directions).
    l1: IncidentL1,
}

impl Scene {
    /// The light arriving directly from the lights at `at`, on the side of the geometric
    /// normal `ng`, with cosines taken against the shading normal `ns` (pass both flipped for
    /// the back face). Area lights are estimated as `sampling` says: by the R3 sequence
    /// shifted by `shift` where given, else by a shift drawn from `rng`.
    pub fn direct_irradiance(
        &self,
        at: &SurfacePosition,
        ng: Vec3,
        ns: Vec3,
        sampling: &DirectSampling,
        shift: Option<[f32; 3]>,
        rng: &mut Rng,
    ) -> DirectLight {
        let sphere = self.bounding_sphere();
        let mut direct = DirectLight::default();
        for light in self.lights.iter().filter(|l| l.is_delta()) {
            if let Some(s) = light.sample_incident(at.p, sphere) {
                direct.add(self.shadowed(at, ng, ns, &s));
            }
        }
        if sampling.shadow_rays > 0 && !self.area_lights.is_empty() {
            direct.add(self.area_irradiance(at, ng, ns, sampling, shift, rng));
        }
        direct
    }

    /// The analytic, visibility-scaled irradiance from all area lights (see the module notes).
    fn area_irradiance(
        &self,
        at: &SurfacePosition,
        ng: Vec3,
        ns: Vec3,
        sampling: &DirectSampling,
        shift: Option<[f32; 3]>,
        rng: &mut Rng,
    ) -> DirectLight {
        let pieces = self.visible_pieces(at.p, ng, ns);
        let unshadowed: Rgb = pieces.iter().map(|p| p.irradiance).sum();
        let weights: Vec<f32> = pieces.iter().map(|p| p.irradiance.luminance()).collect();
        let Some(choice) = sampling::Distribution1D::new(&weights) else {
            return DirectLight::default();
        };
        let shift = shift.unwrap_or_else(|| rng.next_f32x3());
        let mut sums = RatioSums::default();
        let mut rays = 0;
        let mut traced = 0;
        let mut first_visibility = None;
        let mut mixed = false;
        while rays < sampling.max_shadow_rays.max(sampling.shadow_rays) {
            for _ in 0..sampling.shadow_rays {
                let u = sampling::r3(rays, shift);
                rays += 1;
                let (k, _) = choice.sample(u[0]);
                let piece = &pieces[k];
                let pmf = choice.pmf(k);
                let Some(term) = self.piece_sample(at, ng, ns, piece, pmf, Vec2::new(u[1], u[2]))
                else {
                    continue;
                };
                traced += 1;
                let visible = term.visible.is_some();
                mixed |= first_visibility.is_some_and(|v| v != visible);
                first_visibility.get_or_insert(visible);
                sums.add(&term);
            }
            // Two rounds before a point is called fully lit or fully shadowed, so that a
            // penumbra point is rarely mistaken for either (a point 20 % in shadow passes 16
            // clear rays with probability 3 %, 32 with 0.08 %).
            let rounds = rays / sampling.shadow_rays;
            if (!mixed && rounds >= MIN_ROUNDS)
                || (mixed && sums.relative_error() <= sampling.target_error)
            {
                break;
            }
        }
        // The moments through the same ratio: Σ V·L_Y/p × E_u / Σ L̄_Y·cos/p.
        let l1_scale = if sums.u > 0.0 {
            (unshadowed.luminance() as f64 / sums.u) as f32
        } else {
            0.0
        };
        DirectLight {
            irradiance: sums.ratio() * unshadowed,
            shadow_rays: traced,
            l1: sums.l1 * l1_scale,
        }
    }

    /// Every area light's polygon clipped to the receiver's hemisphere and fanned into
    /// triangles, each with its unshadowed irradiance at `p`.
    fn visible_pieces(&self, p: Vec3, ng: Vec3, ns: Vec3) -> Vec<Piece> {
        let mut pieces = Vec::new();
        let (pd, ngd, nsd) = (p.as_dvec3(), ng.as_dvec3(), ns.as_dvec3());
        let planes = [ngd, nsd];
        for &id in &self.area_lights {
            let Light::Area(a) = &self.lights[id as usize] else {
                continue;
            };
            if !faces(a, p) {
                continue;
            }
            let t = &a.triangle;
            let polygon = [t.v0, t.v1, t.v2].map(|v| v.as_dvec3());
            let Some(clipped) = clip_polygon(pd, &planes, &polygon) else {
                continue;
            };
            let v = clipped.vertices();
            let radiance = a.radiance * a.mean_texture;
            for i in 1..v.len() - 1 {
                let tri = [v[0], v[i], v[i + 1]];
                let form_factor = relative_form_factor(nsd, &tri);
                if form_factor > 0.0 {
                    pieces.push(Piece {
                        light: id,
                        corners: tri.map(|c: DVec3| (c + pd).as_vec3()),
                        irradiance: radiance * (PI * form_factor as f32),
                    });
                }
            }
        }
        pieces
    }

    /// One shadow-ray sample of `piece` (chosen with probability `pmf`): its unshadowed and,
    /// when the ray is clear, its visible term of the ratio estimator; `None` where the
    /// sample lies below the horizon and no ray is traced.
    fn piece_sample(
        &self,
        at: &SurfacePosition,
        ng: Vec3,
        ns: Vec3,
        piece: &Piece,
        pmf: f32,
        u: Vec2,
    ) -> Option<RatioTerm> {
        let Light::Area(a) = &self.lights[piece.light as usize] else {
            return None;
        };
        let (x, inverse_pdf) = sample_piece(piece.corners, at.p, u)?;
        let wi = (x - at.p).try_normalize()?;
        let cos = wi.dot(ns);
        if cos <= 0.0 || wi.dot(ng) <= 0.0 {
            return None;
        }
        let (b1, b2) = a.triangle.barycentrics(x);
        let target = a.triangle.surface_point(b1, b2);
        let weight = cos * inverse_pdf / pmf;
        let unshadowed = a.radiance * a.mean_texture * weight;
        let (ray, t_max) = at.spawn_segment(ng, target.p, target.error, a.normal);
        let visible = self
            .unoccluded(&ray, t_max)
            .then(|| a.radiance_at(&self.textures, b1, b2) * weight);
        Some(RatioTerm {
            unshadowed,
            visible,
            wi,
            cos,
        })
    }

    /// One light sample's irradiance at `at` if its shadow ray is clear (a shadow ray is
    /// traced unless the light is below the horizon).
    fn shadowed(
        &self,
        at: &SurfacePosition,
        ng: Vec3,
        ns: Vec3,
        s: &crate::light::IncidentSample,
    ) -> DirectLight {
        let cos = s.wi.dot(ns);
        if cos <= 0.0 || s.wi.dot(ng) <= 0.0 {
            return DirectLight::default();
        }
        let (ray, t_max) = at.spawn_segment(ng, s.position, Vec3::ZERO, Vec3::ZERO);
        let mut l1 = IncidentL1::ZERO;
        let irradiance = if self.unoccluded(&ray, t_max) {
            l1.add_radiance(s.wi, s.contribution.luminance());
            s.contribution * cos
        } else {
            Rgb::BLACK
        };
        DirectLight {
            irradiance,
            shadow_rays: 1,
            l1,
        }
    }
}

impl DirectLight {
    fn add(&mut self, other: DirectLight) {
        self.irradiance += other.irradiance;
        self.shadow_rays += other.shadow_rays;
        self.l1 += other.l1;
    }
}

/// Whether area light `a` emits towards `p` (its front face, or either when two-sided).
fn faces(a: &AreaLight, p: Vec3) -> bool {
    let side = (p - a.triangle.v0).dot(a.normal);
    side > 0.0 || (a.two_sided && side < 0.0)
}

/// A point on the triangle `corners` seen from `p`, uniform in the solid angle it subtends
/// (by area where that is too small for the spherical warp's precision), with the inverse of
/// its solid-angle pdf in sr.
fn sample_piece(corners: [Vec3; 3], p: Vec3, u: Vec2) -> Option<(Vec3, f32)> {
    if let Some(((b1, b2), solid_angle)) = sampling::spherical_triangle(corners, p, u) {
        if solid_angle >= MIN_SPHERICAL_SOLID_ANGLE {
            let [v0, v1, v2] = corners;
            return Some((v0 * (1.0 - b1 - b2) + v1 * b1 + v2 * b2, solid_angle));
        }
    }
    let (b1, b2) = sampling::uniform_triangle(u);
    let [v0, v1, v2] = corners;
    let x = v0 * (1.0 - b1 - b2) + v1 * b1 + v2 * b2;
    let cross = (v1 - v0).cross(v2 - v0);
    let d = x - p;
    let dist2 = d.length_squared();
    let cos_light = cross.normalize_or_zero().dot(d).abs() / dist2.sqrt();
    let area = 0.5 * cross.length();
    (dist2 > 0.0 && cos_light > 0.0).then(|| (x, area * cos_light / dist2))
}

/// One sample's terms of the ratio estimator.
struct RatioTerm {
    /// L̄·cos/p with the emitter's mean radiance, in W/m².
    unshadowed: Rgb,
    /// L·cos/p with the radiance at the sample, when its shadow ray is clear.
    visible: Option<Rgb>,
    /// The unit direction towards the sample, and its cosine (> 0) to the shading normal.
    wi: Vec3,
    cos: f32,
}

impl RatioSums {
    fn add(&mut self, term: &RatioTerm) {
        let (unshadowed, visible) = (term.unshadowed, term.visible.unwrap_or(Rgb::BLACK));
        self.l1
            .add_radiance(term.wi, visible.luminance() / term.cos);
        self.unshadowed += unshadowed;
        self.visible += visible;
        let (u, v) = (unshadowed.luminance() as f64, visible.luminance() as f64);
        self.u += u;
        self.v += v;
        self.uu += u * u;
        self.uv += u * v;
        self.vv += v * v;
    }

    /// The visible fraction per channel (0 where nothing was sampled).
    fn ratio(&self) -> Rgb {
        let r = |v: f32, u: f32| if u > 0.0 { v / u } else { 0.0 };
        Rgb::new(
            r(self.visible.r, self.unshadowed.r),
            r(self.visible.g, self.unshadowed.g),
            r(self.visible.b, self.unshadowed.b),
        )
    }

    /// The ratio's relative standard error in luminance (the delta method:
    /// Var R ≈ Σ (vᵢ − R uᵢ)² / (Σ uᵢ)²), relative to max(R, [`PENUMBRA_FLOOR`]).
    fn relative_error(&self) -> f32 {
        if self.u <= 0.0 {
            return 0.0;
        }
        let r = self.v / self.u;
        let residual = (self.vv - 2.0 * r * self.uv + r * r * self.uu).max(0.0);
        (residual.sqrt() / self.u / r.max(PENUMBRA_FLOOR as f64)) as f32
    }
}
