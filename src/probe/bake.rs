//! A probe's light: the radiance arriving at its position from every direction, projected
//! onto L2 spherical harmonics.

use super::sh::ShRadiance;
use super::ProbeSettings;
use crate::geometry::Ray;
use crate::light::{BoundingSphere, Light};
use crate::lightmap::lookup::LightmapLookup;
use crate::material::Transport;
use crate::math::rng::Domain;
use crate::math::{sampling, Rgb, Rng};
use crate::scene::Scene;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::{FRAC_1_PI, PI};

/// Mirror and glass bounces a probe ray follows before it stops.
const MAX_SPECULAR_DEPTH: u32 = 8;

/// One baked probe.
#[derive(Clone, Copy, Debug)]
pub struct Probe {
    /// Position in metres.
    pub position: Vec3,
    /// The incident radiance at `position`, W/(m²·sr), in L2 SH.
    pub radiance: ShRadiance,
}

/// Every probe of a scene and the work they took.
#[derive(Clone, Debug, Default)]
pub struct ProbeBake {
    pub probes: Vec<Probe>,
    /// Sphere rays per probe (the setting rounded up to a square number).
    pub rays_per_probe: u32,
    /// Rays traced in all: sphere rays, mirror and glass continuations, shadow rays to the
    /// punctual lights.
    pub rays: u64,
}

/// The light transport of the probes: the scene and its baked total irradiance.
struct ProbeLight<'a> {
    scene: &'a Scene,
    /// Total irradiance E (W/m², direct and indirect) of every light-mapped surface.
    lightmap: &'a LightmapLookup,
    sphere: BoundingSphere,
    /// The point, spot and directional lights, which no ray can hit.
    delta_lights: Vec<&'a Light>,
}

/// Bakes a probe at each of `positions` from the scene's light maps (`lightmap`: total
/// irradiance of the bake, as the renderer reads it). Probe i draws from stream i of
/// [`Domain::Probe`] under `seed`, so the result does not depend on the thread count.
/// `progress` is called with the number of probes finished.
pub fn bake_probes(
    scene: &Scene,
    lightmap: &LightmapLookup,
    positions: &[Vec3],
    settings: &ProbeSettings,
    seed: u64,
    progress: &(impl Fn(u64) + Sync),
) -> ProbeBake {
    let light = ProbeLight {
        scene,
        lightmap,
        sphere: scene.bounding_sphere(),
        delta_lights: scene.lights.iter().filter(|l| l.is_delta()).collect(),
    };
    let side = (settings.rays.max(1) as f32).sqrt().ceil() as u32;
    let baked: Vec<(Probe, u64)> = positions
        .par_iter()
        .enumerate()
        .map(|(i, &p)| {
            let mut rng = Rng::new(seed, Domain::Probe, i as u64);
            let mut rays = 0;
            let radiance = light.probe(p, side, &mut rng, &mut rays);
            progress(1);
            (
                Probe {
                    position: p,
                    radiance,
                },
                rays,
            )
        })
        .collect();
    ProbeBake {
        rays: baked.iter().map(|(_, r)| r).sum(),
        probes: baked.into_iter().map(|(p, _)| p).collect(),
        rays_per_probe: side * side,
    }
}

impl ProbeLight<'_> {
    /// The radiance SH at `p`: `side`² stratified uniform sphere rays, each weighted 4π/side²
    /// (L·Y/pdf), plus every delta light projected exactly where its shadow ray is clear.
    fn probe(&self, p: Vec3, side: u32, rng: &mut Rng, rays: &mut u64) -> ShRadiance {
        let n = side * side;
        let mut sum = ShRadiance::default();
        for k in 0..n {
            let d = sampling::uniform_sphere(sampling::stratified(k, side, rng.next_vec2()));
            let l = self.radiance(&Ray::new(p, d), 0, rng, rays);
            sum.add(d, l);
        }
        let mut sh = sum.scaled(4.0 * PI / n as f32);
        for light in &self.delta_lights {
            let Some(s) = light.sample_incident(p, self.sphere) else {
                continue;
            };
            *rays += 1;
            let to_light = s.position - p;
            let t_max = to_light.length() * (1.0 - 1e-4);
            if self.scene.unoccluded(&Ray::new(p, s.wi), t_max) {
                sh.add(s.wi, s.contribution);
            }
        }
        sh
    }

    /// Radiance (W/(m²·sr)) arriving along `ray` from the first surface it meets: emission,
    /// albedo·E/π of the diffuse part with E from the light map (front faces, and back faces
    /// of double-sided materials, as the renderer reads it), and the mirror and glass parts
    /// by following one sampled ray each, to `MAX_SPECULAR_DEPTH`.
    fn radiance(&self, ray: &Ray, depth: u32, rng: &mut Rng, rays: &mut u64) -> Rgb {
        *rays += 1;
        let scene = self.scene;
        let Some(hit) = scene.intersect(ray, f32::INFINITY) else {
            return Rgb::BLACK;
        };
        let wo = -ray.dir;
        let mut l = scene.emitted_radiance(&hit, wo);
        if scene.front_side(&hit, wo).is_none() {
            return l;
        }
        let material = scene.surface_material(&hit);
        if let Some(e) = self.lightmap.irradiance(hit.triangle, hit.b1, hit.b2) {
            l += material.diffuse_albedo() * e * FRAC_1_PI;
        }
        if depth >= MAX_SPECULAR_DEPTH {
            return l;
        }
        // The mirror and glass lobes, each with its weight; a lobe's BSDF is the material's
        // choice at the middle of the lobe's interval of [0,1).
        let [diffuse, mirror, glass] = material.lobe_weights();
        for (start, weight) in [(diffuse, mirror), (diffuse + mirror, glass)] {
            if weight <= 0.0 {
                continue;
            }
            let bsdf = material.choose_bsdf(start + 0.5 * weight);
            let ns = hit.shading_normal;
            if let Some(s) = bsdf.sample(ns, wo, Vec2::ZERO, rng.next_f32(), Transport::Radiance) {
                let next = hit.position.spawn_ray(hit.geometric_normal, s.wi);
                l += s.weight * weight * self.radiance(&next, depth + 1, rng, rays);
            }
        }
        l
    }
}
