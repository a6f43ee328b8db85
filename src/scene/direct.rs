//! Direct light by explicit shadow rays: the irradiance arriving at a surface point straight
//! from the light sources. Punctual and directional lights are evaluated exactly (one shadow
//! ray each); emissive triangles are sampled in the solid angle they subtend, stratified over
//! all of them together in proportion to their power. Dielectrics block shadow rays: light
//! through glass arrives as caustics (photon maps, or the renderer's specular paths), never as
//! direct light.

use super::Scene;
use crate::geometry::SurfacePosition;
use crate::light::Light;
use crate::math::{sampling, Rgb, Rng};
use glam::{Vec2, Vec3};

/// Where the area lights are and how they are chosen.
#[derive(Clone, Debug)]
pub struct AreaLightSampler {
    /// Indices into [`Scene::lights`] of the area lights.
    pub lights: Vec<u32>,
    /// Distribution over `lights` proportional to emitted power.
    pub distribution: sampling::Distribution1D,
}

impl Scene {
    /// Irradiance in W/m² arriving directly from the lights at `at`, on the side of the
    /// geometric normal `ng`, with cosines taken against the shading normal `ns`. Area lights
    /// use `area_samples` stratified samples drawn from `rng`.
    pub fn direct_irradiance(
        &self,
        at: &SurfacePosition,
        ng: Vec3,
        ns: Vec3,
        area_samples: u32,
        rng: &mut Rng,
    ) -> Rgb {
        let sphere = self.bounding_sphere();
        let mut e = Rgb::BLACK;
        for light in self.lights.iter().filter(|l| l.is_delta()) {
            if let Some(s) = light.sample_incident(at.p, Vec2::ZERO, sphere, &self.textures) {
                e += self.shadowed(at, ng, ns, &s);
            }
        }
        if let Some(sampler) = &self.area_lights {
            if area_samples > 0 {
                let shift = rng.next_vec2();
                let jitter = rng.next_f32();
                let mut sum = Rgb::BLACK;
                for i in 0..area_samples {
                    let u_light = ((i as f32 + jitter) / area_samples as f32)
                        .min(sampling::ONE_MINUS_EPSILON);
                    let (k, _) = sampler.distribution.sample(u_light);
                    let pmf = sampler.distribution.pmf(k);
                    let light = &self.lights[sampler.lights[k] as usize];
                    let u = sampling::r2(i, shift);
                    if let Some(s) =
                        light.sample_incident_solid_angle(at.p, u, sphere, &self.textures)
                    {
                        sum += self.shadowed(at, ng, ns, &s) / pmf;
                    }
                }
                e += sum / area_samples as f32;
            }
        }
        e
    }

    /// One light sample's irradiance at `at` if its shadow ray is clear.
    fn shadowed(
        &self,
        at: &SurfacePosition,
        ng: Vec3,
        ns: Vec3,
        s: &crate::light::IncidentSample,
    ) -> Rgb {
        let cos = s.wi.dot(ns);
        if cos <= 0.0 || s.wi.dot(ng) <= 0.0 {
            return Rgb::BLACK;
        }
        let (ray, t_max) = at.spawn_segment(ng, s.position, s.position_error, s.light_normal);
        if self.unoccluded(&ray, t_max) {
            s.contribution * cos
        } else {
            Rgb::BLACK
        }
    }

    /// The sampler for area lights, `None` when the scene has none.
    pub(crate) fn build_area_sampler(
        lights: &[Light],
        sphere: crate::light::BoundingSphere,
    ) -> Option<AreaLightSampler> {
        let ids: Vec<u32> = (0..lights.len() as u32)
            .filter(|&i| !lights[i as usize].is_delta())
            .collect();
        let weights: Vec<f32> = ids
            .iter()
            .map(|&i| lights[i as usize].power(sphere).average())
            .collect();
        Some(AreaLightSampler {
            distribution: sampling::Distribution1D::new(&weights)?,
            lights: ids,
        })
    }
}
