//! The radiance arriving along a ray: emission, shadow rays, reflected and transmitted rays,
//! and the indirect diffuse light of the [`IndirectMode`].

use super::{IndirectIrradiance, IndirectMode};
use crate::geometry::Ray;
use crate::light::{BoundingSphere, IncidentSample, Light};
use crate::material::{fresnel_dielectric, reflect, refract, Bsdf, Transport};
use crate::math::{Rgb, Rng};
use crate::scene::{Scene, SurfaceHit};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// Hits at depths below this evaluate every lobe of a mixed material and trace both the
/// reflected and the transmitted ray of a dielectric; deeper hits choose one at random.
const SPLIT_DEPTH: u32 = 3;

/// Russian roulette starts on rays leaving hits at this depth or deeper.
const ROULETTE_DEPTH: u32 = 3;

/// How the ray being traced was generated, which decides how much of the emission it finds
/// is counted.
#[derive(Clone, Copy, Debug)]
enum Arrival {
    /// A camera ray or a specular ray: emission counts in full (no shadow ray could reach it).
    Specular,
    /// A sampled diffuse bounce with this solid-angle pdf: the emission it finds is
    /// MIS-weighted against the shadow ray that sampled the same light.
    Diffuse { pdf: f32 },
}

/// The state of a path at a hit.
#[derive(Clone, Copy, Debug)]
struct PathState {
    /// Scattering events before this hit (0 for the camera ray's hit).
    depth: u32,
    /// Product of the weights along the path so far, for Russian roulette.
    throughput: Rgb,
    arrival: Arrival,
    /// The pixel's stratified sample for choosing a point on an area light, while the path
    /// has been specular so far (the hits of one pixel's paths are then close together);
    /// `None` after a diffuse bounce, where the samples come from the path's random stream.
    light_u: Option<Vec2>,
}

/// The light-transport estimator shared by every [`IndirectMode`].
pub struct Integrator<'a> {
    scene: &'a Scene,
    indirect: IndirectMode<'a>,
    max_depth: u32,
    sphere: BoundingSphere,
    /// The punctual and directional lights: every diffuse hit sends a shadow ray to each.
    delta_lights: Vec<&'a Light>,
    /// For each triangle, the area-measure pdf (1/m²) with which next-event estimation picks a
    /// point on it: pmf of its light over its area, 0 for triangles that do not emit.
    light_area_pdf: Vec<f32>,
}

impl<'a> Integrator<'a> {
    /// An integrator for `scene` with indirect light from `indirect` and at most `max_depth`
    /// scattering events per path.
    pub fn new(scene: &'a Scene, indirect: IndirectMode<'a>, max_depth: u32) -> Integrator<'a> {
        let mut light_area_pdf = vec![0.0; scene.triangles.len()];
        if let Some(sampler) = &scene.area_lights {
            for (k, &id) in sampler.lights.iter().enumerate() {
                if let Light::Area(a) = &scene.lights[id as usize] {
                    light_area_pdf[a.triangle_id as usize] = sampler.distribution.pmf(k) / a.area;
                }
            }
        }
        Integrator {
            scene,
            indirect,
            max_depth,
            sphere: scene.bounding_sphere(),
            delta_lights: scene.lights.iter().filter(|l| l.is_delta()).collect(),
            light_area_pdf,
        }
    }

    /// Radiance in W/(m²·sr) arriving at `ray.origin` from direction −`ray.dir` (`ray.dir`
    /// unit), one sample of the estimator drawn from `rng` and from `light_u`, a uniform
    /// sample in [0,1)² for the area-light shadow rays of the hits reached by specular paths
    /// (stratified over a pixel's samples by the caller). Adds the rays it traces to `rays`.
    pub fn radiance(&self, ray: &Ray, light_u: Vec2, rng: &mut Rng, rays: &mut u64) -> Rgb {
        let camera = PathState {
            depth: 0,
            throughput: Rgb::WHITE,
            arrival: Arrival::Specular,
            light_u: Some(light_u),
        };
        self.trace(ray, camera, rng, rays)
    }

    /// Radiance along `ray`, which arrives as `path` says.
    fn trace(&self, ray: &Ray, path: PathState, rng: &mut Rng, rays: &mut u64) -> Rgb {
        *rays += 1;
        let Some(hit) = self.scene.intersect(ray, f32::INFINITY) else {
            return Rgb::BLACK;
        };
        let wo = -ray.dir;
        let mut l = self.emission(&hit, wo, path.arrival);
        if path.depth >= self.max_depth {
            return l;
        }
        let material = self.scene.surface_material(&hit);
        let split = path.depth < SPLIT_DEPTH;
        if split {
            // Every lobe with its weight; each lobe's BSDF is the material's choice at the
            // middle of the lobe's interval of [0,1).
            let mut start = 0.0;
            for weight in material.lobe_weights() {
                if weight > 0.0 {
                    let bsdf = material.choose_bsdf(start + 0.5 * weight);
                    l += self.scatter(&hit, wo, &bsdf, weight, split, &path, rng, rays);
                }
                start += weight;
            }
        } else {
            let bsdf = material.choose_bsdf(rng.next_f32());
            l += self.scatter(&hit, wo, &bsdf, 1.0, split, &path, rng, rays);
        }
        l
    }

    /// Emitted radiance leaving `hit` towards `wo`, weighted for how the ray arrived.
    fn emission(&self, hit: &SurfaceHit, wo: Vec3, arrival: Arrival) -> Rgb {
        let le = self.scene.emitted_radiance(hit, wo);
        match arrival {
            _ if le.is_black() => le,
            Arrival::Specular => le,
            Arrival::Diffuse { pdf } => {
                // The pdf with which a shadow ray from the previous hit picks this point, in
                // solid angle there.
                let cos_light = wo.dot(hit.geometric_normal).abs();
                let light_pdf =
                    self.light_area_pdf[hit.triangle as usize] * hit.t * hit.t / cos_light;
                le * power_heuristic(pdf, light_pdf)
            }
        }
    }

    /// Light scattered towards `wo` by one lobe `bsdf` of the material at `hit`, taken with
    /// `weight` (the lobe's weight when lobes are split, 1 when it was chosen at random).
    #[allow(clippy::too_many_arguments)]
    fn scatter(
        &self,
        hit: &SurfaceHit,
        wo: Vec3,
        bsdf: &Bsdf,
        weight: f32,
        split: bool,
        path: &PathState,
        rng: &mut Rng,
        rays: &mut u64,
    ) -> Rgb {
        let ns = hit.shading_normal;
        match *bsdf {
            Bsdf::Diffuse { albedo } => self.diffuse(hit, wo, albedo * weight, path, rng, rays),
            Bsdf::Dielectric { ior, tint } if split => {
                // Both the reflected and the transmitted ray, weighted by Fresnel.
                let cos_o = ns.dot(wo);
                let (n_o, eta) = if cos_o > 0.0 {
                    (ns, ior)
                } else {
                    (-ns, 1.0 / ior)
                };
                let f = fresnel_dielectric(cos_o.abs(), eta);
                let mut l = Rgb::BLACK;
                if f > 0.0 {
                    let reflected = Rgb::splat(f * weight);
                    l += self.follow(hit, reflect(wo, n_o), reflected, path, rng, rays);
                }
                if let Some(wi) = refract(wo, n_o, eta) {
                    let transmitted = tint * ((1.0 - f) * weight / (eta * eta));
                    l += self.follow(hit, wi, transmitted, path, rng, rays);
                }
                l
            }
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } => {
                let u_lobe = if split { 0.0 } else { rng.next_f32() };
                match bsdf.sample(ns, wo, Vec2::ZERO, u_lobe, Transport::Radiance) {
                    Some(s) => self.follow(hit, s.wi, s.weight * weight, path, rng, rays),
                    None => Rgb::BLACK,
                }
            }
        }
    }

    /// Light a Lambertian lobe of reflectance `albedo` reflects towards `wo`: shadow rays for
    /// the direct light, and the indirect light as the mode says.
    fn diffuse(
        &self,
        hit: &SurfaceHit,
        wo: Vec3,
        albedo: Rgb,
        path: &PathState,
        rng: &mut Rng,
        rays: &mut u64,
    ) -> Rgb {
        let bsdf = Bsdf::Diffuse { albedo };
        let stored = match self.indirect {
            IndirectMode::Lightmap(map) | IndirectMode::Gather(map) => {
                self.stored_irradiance(map, hit, wo, rng)
            }
            IndirectMode::Path | IndirectMode::None => None,
        };
        // Trace the indirect light where nothing stored provides it (except in None mode).
        let bounce = stored.is_none() && !matches!(self.indirect, IndirectMode::None);
        let mut l = self.direct_light(hit, wo, &bsdf, bounce, path.light_u, rng, rays);
        if let Some(e) = stored {
            l += albedo * FRAC_1_PI * e;
        }
        if bounce {
            let ns = hit.shading_normal;
            if let Some(s) = bsdf.sample(ns, wo, rng.next_vec2(), 0.0, Transport::Radiance) {
                if s.wi.dot(hit.geometric_normal) * wo.dot(hit.geometric_normal) > 0.0 {
                    let next = Arrival::Diffuse {
                        pdf: bsdf.pdf(ns, wo, s.wi),
                    };
                    l += self.follow_as(hit, s.wi, s.weight, path, next, rng, rays);
                }
            }
        }
        l
    }

    /// The stored indirect irradiance on the side of `hit` that `wo` leaves from: at front
    /// faces, and at back faces of double-sided materials (asked with flipped normals).
    fn stored_irradiance(
        &self,
        map: &dyn IndirectIrradiance,
        hit: &SurfaceHit,
        wo: Vec3,
        rng: &mut Rng,
    ) -> Option<Rgb> {
        if wo.dot(hit.geometric_normal) > 0.0 {
            return map.indirect_irradiance(hit, rng);
        }
        if !self.scene.materials[hit.material as usize].double_sided {
            return None;
        }
        let back = SurfaceHit {
            geometric_normal: -hit.geometric_normal,
            shading_normal: -hit.shading_normal,
            ..*hit
        };
        map.indirect_irradiance(&back, rng)
    }

    /// Direct light reflected by `bsdf` towards `wo`, by shadow rays: one to every punctual
    /// light, and one to a point on an area light chosen in proportion to power, by
    /// `light_u` where given, else by `rng`. With `mis` the area-light sample is weighted by
    /// the power heuristic against sampling `bsdf`.
    #[allow(clippy::too_many_arguments)]
    fn direct_light(
        &self,
        hit: &SurfaceHit,
        wo: Vec3,
        bsdf: &Bsdf,
        mis: bool,
        light_u: Option<Vec2>,
        rng: &mut Rng,
        rays: &mut u64,
    ) -> Rgb {
        let scene = self.scene;
        let p = hit.position.p;
        let mut l = Rgb::BLACK;
        for light in &self.delta_lights {
            if let Some(s) = light.sample_incident(p, Vec2::ZERO, self.sphere, &scene.textures) {
                l += self.shadow_ray(hit, wo, bsdf, &s, rays);
            }
        }
        if let Some(sampler) = &scene.area_lights {
            // One uniform picks the light and, remapped, the point's first coordinate.
            let u = light_u.unwrap_or_else(|| rng.next_vec2());
            let (k, u_x) = sampler.distribution.sample(u.x);
            let pmf = sampler.distribution.pmf(k);
            let light = &scene.lights[sampler.lights[k] as usize];
            let u = Vec2::new(u_x, u.y);
            if let Some(s) = light.sample_incident(p, u, self.sphere, &scene.textures) {
                let weight = if mis {
                    let bsdf_pdf = bsdf.pdf(hit.shading_normal, wo, s.wi);
                    power_heuristic(pmf * s.pdf, bsdf_pdf)
                } else {
                    1.0
                };
                l += self.shadow_ray(hit, wo, bsdf, &s, rays) * (weight / pmf);
            }
        }
        l
    }

    /// f·L·cos/pdf of one light sample if its shadow ray is clear, black otherwise.
    fn shadow_ray(
        &self,
        hit: &SurfaceHit,
        wo: Vec3,
        bsdf: &Bsdf,
        s: &IncidentSample,
        rays: &mut u64,
    ) -> Rgb {
        let ng = hit.geometric_normal;
        if s.wi.dot(ng) * wo.dot(ng) <= 0.0 {
            return Rgb::BLACK;
        }
        let f = bsdf.eval(hit.shading_normal, wo, s.wi);
        if f.is_black() {
            return Rgb::BLACK;
        }
        *rays += 1;
        let (ray, t_max) =
            hit.position
                .spawn_segment(ng, s.position, s.position_error, s.light_normal);
        if self.scene.unoccluded(&ray, t_max) {
            f * s.contribution * s.wi.dot(hit.shading_normal).abs()
        } else {
            Rgb::BLACK
        }
    }

    /// `factor` × the radiance arriving at `hit` from `wi` along a specular ray.
    fn follow(
        &self,
        hit: &SurfaceHit,
        wi: Vec3,
        factor: Rgb,
        path: &PathState,
        rng: &mut Rng,
        rays: &mut u64,
    ) -> Rgb {
        self.follow_as(hit, wi, factor, path, Arrival::Specular, rng, rays)
    }

    /// `factor` × the radiance arriving at `hit` from `wi` along a ray of kind `arrival`. From
    /// hits at depth `ROULETTE_DEPTH` on, the ray survives Russian roulette with probability
    /// equal to the path's throughput (its largest channel, at most 1).
    #[allow(clippy::too_many_arguments)]
    fn follow_as(
        &self,
        hit: &SurfaceHit,
        wi: Vec3,
        mut factor: Rgb,
        path: &PathState,
        arrival: Arrival,
        rng: &mut Rng,
        rays: &mut u64,
    ) -> Rgb {
        let mut throughput = path.throughput * factor;
        if throughput.is_black() {
            return Rgb::BLACK;
        }
        if path.depth >= ROULETTE_DEPTH {
            let survive = throughput.max_component();
            if survive < 1.0 {
                if rng.next_f32() >= survive {
                    return Rgb::BLACK;
                }
                throughput = throughput / survive;
                factor = factor / survive;
            }
        }
        let ray = hit.position.spawn_ray(hit.geometric_normal, wi);
        let next = PathState {
            depth: path.depth + 1,
            throughput,
            arrival,
            light_u: match arrival {
                Arrival::Specular => path.light_u,
                Arrival::Diffuse { .. } => None,
            },
        };
        factor * self.trace(&ray, next, rng, rays)
    }
}

/// The power heuristic (β = 2) weight of a sample drawn with pdf `a` against a second strategy
/// with pdf `b`.
fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 == 0.0 {
        return 0.0;
    }
    a2 / (a2 + b2)
}
