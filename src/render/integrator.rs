//! The radiance arriving along a ray: emission, shadow rays, reflected and transmitted rays,
//! and the indirect diffuse light of the [`IndirectMode`].

use super::{IndirectIrradiance, IndirectMode};
use crate::geometry::Ray;
use crate::material::{fresnel_dielectric, reflect, refract, Bsdf, BsdfSample, Lobe, Transport};
use crate::math::{Rgb, Rng};
use crate::scene::{DirectSampling, Scene, SurfaceHit};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// Hits at depths below this evaluate every lobe of a mixed material and trace both the
/// reflected and the transmitted ray of a dielectric; deeper hits choose one at random.
const SPLIT_DEPTH: u32 = 3;

/// Russian roulette starts on rays leaving hits at this depth or deeper.
const ROULETTE_DEPTH: u32 = 3;

/// Area-light sampling at each diffuse hit: one shadow ray, since a pixel averages many
/// paths (the estimate is exact wherever the hit is fully lit or fully shadowed).
const DIRECT: DirectSampling = DirectSampling::ONE_RAY;

/// How the ray being traced was generated, which decides whether the emission it finds is
/// counted.
#[derive(Clone, Copy, Debug)]
enum Arrival {
    /// A camera ray or a specular ray: emission counts (no shadow ray could reach it).
    Specular,
    /// A diffuse bounce: emission does not count, since the shadow rays of the hit it left
    /// hold all the light arriving there straight from the lights.
    Diffuse,
}

/// The state of a path at a hit.
#[derive(Clone, Copy, Debug)]
struct PathState {
    /// Scattering events before this hit (0 for the camera ray's hit).
    depth: u32,
    /// Product of the weights along the path so far.
    throughput: Rgb,
    /// Product of eta² over the path's refractions ([`BsdfSample::eta`]): throughput ×
    /// eta_scale is the throughput without radiance's 1/η² factors, what Russian roulette
    /// weighs (pbrt-v4's etaScale), so that a path inside glass is not cut for a factor that
    /// leaving the glass undoes.
    eta_scale: f32,
    arrival: Arrival,
    /// The pixel's stratified shift of the area-light samples, while the path has been
    /// specular so far (the hits of one pixel's paths are then close together); `None` after
    /// a diffuse bounce, where the shift comes from the path's random stream.
    light_shift: Option<[f32; 3]>,
}

/// What every ray of one estimate shares: the random stream it draws from, and the count of
/// rays traced.
struct PathContext<'r> {
    rng: &'r mut Rng,
    rays: &'r mut u64,
}

/// The light-transport estimator shared by every [`IndirectMode`].
pub struct Integrator<'a> {
    scene: &'a Scene,
    indirect: IndirectMode<'a>,
    max_depth: u32,
}

impl<'a> Integrator<'a> {
    /// An integrator for `scene` with indirect light from `indirect` and at most `max_depth`
    /// scattering events per path.
    pub fn new(scene: &'a Scene, indirect: IndirectMode<'a>, max_depth: u32) -> Integrator<'a> {
        Integrator {
            scene,
            indirect,
            max_depth,
        }
    }

    /// Radiance in W/(m²·sr) arriving at `ray.origin` from direction −`ray.dir` (`ray.dir`
    /// unit), one sample of the estimator drawn from `rng` and from `light_shift`, the shift
    /// in [0,1)³ of the area-light samples at the hits reached by specular paths (stratified
    /// over a pixel's samples by the caller). Adds the rays it traces to `rays`.
    pub fn radiance(&self, ray: &Ray, light_shift: [f32; 3], rng: &mut Rng, rays: &mut u64) -> Rgb {
        let camera = PathState {
            depth: 0,
            throughput: Rgb::WHITE,
            eta_scale: 1.0,
            arrival: Arrival::Specular,
            light_shift: Some(light_shift),
        };
        self.trace(ray, camera, &mut PathContext { rng, rays })
    }

    /// Radiance along `ray`, which arrives as `path` says.
    fn trace(&self, ray: &Ray, path: PathState, ctx: &mut PathContext) -> Rgb {
        *ctx.rays += 1;
        let Some(hit) = self.scene.intersect(ray, f32::INFINITY) else {
            return Rgb::BLACK;
        };
        let wo = -ray.dir;
        let mut l = match path.arrival {
            Arrival::Specular => self.scene.emitted_radiance(&hit, wo),
            Arrival::Diffuse => Rgb::BLACK,
        };
        if path.depth >= self.max_depth {
            return l;
        }
        let material = self.scene.surface_material(&hit);
        if path.depth < SPLIT_DEPTH {
            // Every lobe with its weight; each lobe's BSDF is the material's choice at the
            // middle of the lobe's interval of [0,1).
            let mut start = 0.0;
            for weight in material.lobe_weights() {
                if weight > 0.0 {
                    let bsdf = material.choose_bsdf(start + 0.5 * weight);
                    l += self.scatter(&hit, wo, &bsdf, weight, &path, ctx);
                }
                start += weight;
            }
        } else {
            let bsdf = material.choose_bsdf(ctx.rng.next_f32());
            l += self.scatter(&hit, wo, &bsdf, 1.0, &path, ctx);
        }
        l
    }

    /// Light scattered towards `wo` by one lobe `bsdf` of the material at `hit`, taken with
    /// `weight` (the lobe's weight when lobes are split, 1 when it was chosen at random).
    fn scatter(
        &self,
        hit: &SurfaceHit,
        wo: Vec3,
        bsdf: &Bsdf,
        weight: f32,
        path: &PathState,
        ctx: &mut PathContext,
    ) -> Rgb {
        let ns = hit.shading_normal;
        let split = path.depth < SPLIT_DEPTH;
        match *bsdf {
            Bsdf::Diffuse { albedo } => self.diffuse(hit, wo, albedo * weight, path, ctx),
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
                    let reflected = BsdfSample {
                        wi: reflect(wo, n_o),
                        weight: Rgb::splat(f * weight),
                        lobe: Lobe::SpecularReflection,
                        eta: 1.0,
                    };
                    l += self.follow(hit, &reflected, path, ctx);
                }
                if let Some(wi) = refract(wo, n_o, eta) {
                    let transmitted = BsdfSample {
                        wi,
                        weight: tint * ((1.0 - f) * weight / (eta * eta)),
                        lobe: Lobe::SpecularTransmission,
                        eta,
                    };
                    l += self.follow(hit, &transmitted, path, ctx);
                }
                l
            }
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } => {
                let u_lobe = if split { 0.0 } else { ctx.rng.next_f32() };
                match bsdf.sample(ns, wo, Vec2::ZERO, u_lobe, Transport::Radiance) {
                    Some(s) => {
                        let weighted = BsdfSample {
                            weight: s.weight * weight,
                            ..s
                        };
                        self.follow(hit, &weighted, path, ctx)
                    }
                    None => Rgb::BLACK,
                }
            }
        }
    }

    /// Light a Lambertian lobe of reflectance `albedo` reflects towards `wo`: the direct light
    /// by shadow rays, and the indirect light as the mode says.
    fn diffuse(
        &self,
        hit: &SurfaceHit,
        wo: Vec3,
        albedo: Rgb,
        path: &PathState,
        ctx: &mut PathContext,
    ) -> Rgb {
        if albedo.is_black() {
            return Rgb::BLACK;
        }
        let stored = match self.indirect {
            IndirectMode::Lightmap(map) | IndirectMode::Gather(map) => {
                self.stored_irradiance(map, hit, wo, ctx.rng)
            }
            IndirectMode::Path | IndirectMode::None => None,
        };
        // The face that `wo` leaves from receives the light.
        let side = hit.facing(wo);
        let (ng, ns) = (side.geometric_normal, side.shading_normal);
        let direct =
            self.scene
                .direct_irradiance(&hit.position, ng, ns, &DIRECT, path.light_shift, ctx.rng);
        *ctx.rays += direct.shadow_rays as u64;
        let mut l = albedo * FRAC_1_PI * (direct.irradiance + stored.unwrap_or(Rgb::BLACK));
        // Trace the indirect light where nothing stored provides it (except in None mode).
        if stored.is_none() && !matches!(self.indirect, IndirectMode::None) {
            let bsdf = Bsdf::Diffuse { albedo };
            let ns = hit.shading_normal;
            let u = ctx.rng.next_vec2();
            if let Some(s) = bsdf.sample(ns, wo, u, 0.0, Transport::Radiance) {
                if s.wi.dot(ng) > 0.0 {
                    l += self.follow(hit, &s, path, ctx);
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
        map.indirect_irradiance(&self.scene.front_side(hit, wo)?, rng)
    }

    /// `sample.weight` × the radiance arriving at `hit` from `sample.wi`, along a diffuse
    /// bounce or a specular ray as `sample.lobe` says. From hits at depth `ROULETTE_DEPTH` on,
    /// the ray survives Russian roulette with probability equal to the path's throughput
    /// without its 1/η² factors (the largest channel of throughput × eta_scale, at most 1).
    fn follow(
        &self,
        hit: &SurfaceHit,
        sample: &BsdfSample,
        path: &PathState,
        ctx: &mut PathContext,
    ) -> Rgb {
        let mut factor = sample.weight;
        let mut throughput = path.throughput * factor;
        if throughput.is_black() {
            return Rgb::BLACK;
        }
        let eta_scale = path.eta_scale * sample.eta * sample.eta;
        if path.depth >= ROULETTE_DEPTH {
            let survive = (throughput * eta_scale).max_component();
            if survive < 1.0 {
                if ctx.rng.next_f32() >= survive {
                    return Rgb::BLACK;
                }
                throughput = throughput / survive;
                factor = factor / survive;
            }
        }
        let arrival = match sample.lobe {
            Lobe::Diffuse => Arrival::Diffuse,
            Lobe::SpecularReflection | Lobe::SpecularTransmission => Arrival::Specular,
        };
        let ray = hit.position.spawn_ray(hit.geometric_normal, sample.wi);
        let next = PathState {
            depth: path.depth + 1,
            throughput,
            eta_scale,
            arrival,
            light_shift: match arrival {
                Arrival::Specular => path.light_shift,
                Arrival::Diffuse => None,
            },
        };
        factor * self.trace(&ray, next, ctx)
    }
}
