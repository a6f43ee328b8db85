//! Photon emission and tracing: photons leave the lights in proportion to power, bounce
//! through the scene and are stored wherever they arrive at a diffuse surface.

use super::emission::EmissionSequence;
use super::storage::{Photon, CAUSTIC, DIRECT};
use super::{PhotonMap, PhotonMaps, TraceStats};
use crate::geometry::Ray;
use crate::material::{Lobe, Material, Transport};
use crate::math::rng::Domain;
use crate::math::{sampling, Rgb, Rng};
use crate::scene::Scene;
use glam::Vec2;
use rayon::prelude::*;
use std::time::Instant;

/// How many photons to shoot and how.
#[derive(Clone, Debug)]
pub struct PhotonSettings {
    /// Photons emitted from all lights together (`--photons`).
    pub photons: u64,
    /// Seed of every random stream; the same seed gives bit-identical maps whatever the
    /// thread count.
    pub seed: u64,
    /// Scattering events after which a photon is dropped (a safety net against endless
    /// specular paths; diffuse bounces end by Russian roulette long before).
    pub max_depth: u32,
}

impl Default for PhotonSettings {
    /// 500 000 photons, seed 0, max depth 32: about 1.2 M stored photons in a Cornell box,
    /// traced in well under a second on two cores with the real BVH.
    fn default() -> Self {
        PhotonSettings {
            photons: 500_000,
            seed: 0,
            max_depth: 32,
        }
    }
}

/// Photons traced per work item: large enough to amortise scheduling, small enough to balance.
const CHUNK: u64 = 4096;

/// Traces `settings.photons` photons through `scene` and builds the global and caustic maps.
/// `progress` is called, from any thread, with the number of photons each finished batch held.
pub fn trace_photons(
    scene: &Scene,
    settings: &PhotonSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> PhotonMaps {
    let start = Instant::now();
    let sphere = scene.bounding_sphere();
    let weights: Vec<f32> = scene
        .lights
        .iter()
        .map(|l| l.power(sphere).average())
        .collect();
    let n = settings.photons;
    let area = receiving_area(scene);
    let Some(lights) = sampling::Distribution1D::new(&weights).filter(|_| n > 0) else {
        let empty = || PhotonMap::build(Vec::new());
        let mut maps = PhotonMaps::new(empty(), empty(), area, settings.max_depth);
        maps.stats.seconds = start.elapsed().as_secs_f64();
        return maps;
    };
    let sequence = EmissionSequence::new(settings.seed);
    let tracer = Tracer {
        scene,
        lights: &lights,
        sequence: &sequence,
        sphere,
        photons: n,
        seed: settings.seed,
        max_depth: settings.max_depth,
    };
    let chunks: Vec<Chunk> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let range = c * CHUNK..((c + 1) * CHUNK).min(n);
            let len = range.end - range.start;
            let chunk = tracer.trace_range(range);
            progress(len);
            chunk
        })
        .collect();
    // Merge in chunk order so that the photon arrays and the f64 sums do not depend on the
    // thread count.
    let mut stats = TraceStats::default();
    let (mut global, mut caustic) = (Vec::new(), Vec::new());
    global.reserve(chunks.iter().map(|c| c.global.len()).sum());
    caustic.reserve(chunks.iter().map(|c| c.caustic.len()).sum());
    for c in chunks {
        stats.add(&c.stats);
        global.extend_from_slice(&c.global);
        caustic.extend_from_slice(&c.caustic);
    }
    stats.emitted = n;
    stats.stored_global = global.len() as u64;
    stats.stored_caustic = caustic.len() as u64;
    let (global, caustic) = (PhotonMap::build(global), PhotonMap::build(caustic));
    let mut maps = PhotonMaps::new(global, caustic, area, settings.max_depth);
    maps.stats = stats;
    maps.stats.seconds = start.elapsed().as_secs_f64();
    maps
}

/// Area in m² of the surfaces that store photons: triangles whose material (untextured) has
/// a diffuse part, counted twice when double-sided.
fn receiving_area(scene: &Scene) -> f32 {
    let sides: Vec<f64> = scene
        .materials
        .iter()
        .map(|m| {
            let untextured = Material {
                base_color_texture: None,
                metallic_roughness_texture: None,
                transmission_texture: None,
                ..m.clone()
            };
            match untextured.at(&[], Vec2::ZERO).diffuse_weight() > 0.0 {
                false => 0.0,
                true if m.double_sided => 2.0,
                true => 1.0,
            }
        })
        .collect();
    let area: f64 = scene
        .triangles
        .iter()
        .zip(&scene.triangle_instance)
        .map(|(tri, &inst)| {
            let prim = scene.instances[inst as usize].primitive;
            tri.area() as f64 * sides[scene.primitives[prim as usize].material as usize]
        })
        .sum();
    area as f32
}

/// What one batch of photons produced.
struct Chunk {
    global: Vec<Photon>,
    caustic: Vec<Photon>,
    stats: TraceStats,
}

struct Tracer<'a> {
    scene: &'a Scene,
    lights: &'a sampling::Distribution1D,
    sequence: &'a EmissionSequence,
    sphere: crate::light::BoundingSphere,
    photons: u64,
    seed: u64,
    max_depth: u32,
}

/// Adds `from − to` (per channel, in f64) to `sum`: the flux lost at one interaction.
fn add_loss(sum: &mut [f64; 3], from: Rgb, to: Rgb) {
    for (s, (a, b)) in sum
        .iter_mut()
        .zip(from.to_array().into_iter().zip(to.to_array()))
    {
        *s += a as f64 - b as f64;
    }
}

fn add_flux(sum: &mut [f64; 3], flux: Rgb) {
    add_loss(sum, flux, Rgb::BLACK);
}

impl Tracer<'_> {
    fn trace_range(&self, range: std::ops::Range<u64>) -> Chunk {
        let mut chunk = Chunk {
            global: Vec::with_capacity((range.end - range.start) as usize * 2),
            caustic: Vec::new(),
            stats: TraceStats::default(),
        };
        for i in range {
            self.trace_one(i, &mut chunk);
        }
        chunk
    }

    /// Emits photon `i` (stratum `i` of the emission sequence) and follows it until it is
    /// absorbed, escapes or reaches the maximum depth.
    fn trace_one(&self, i: u64, out: &mut Chunk) {
        let scene = self.scene;
        let stats = &mut out.stats;
        let u = self.sequence.point(i);
        let (light_id, _) = self.lights.sample(u[0]);
        let pmf = self.lights.pmf(light_id);
        let emission = scene.lights[light_id].sample_emission(
            Vec2::new(u[1], u[2]),
            Vec2::new(u[3], u[4]),
            self.sphere,
            &scene.textures,
        );
        let mut flux = emission.flux * (1.0 / (self.photons as f64 * pmf as f64)) as f32;
        add_flux(&mut stats.emitted_power, flux);
        let mut rng = Rng::new(self.seed, Domain::Photon, i);
        let mut ray = emission.ray;
        // Scattering events so far, and whether all of them were specular.
        let mut depth = 0u32;
        let mut specular_only = true;
        loop {
            stats.rays += 1;
            let Some(hit) = scene.intersect(&ray, f32::INFINITY) else {
                add_flux(&mut stats.escaped, flux);
                return;
            };
            stats.bounces += 1;
            let wo = -ray.dir;
            let ng = hit.geometric_normal;
            let surface = scene.surface_material(&hit);
            // Store the arriving flux on the diffuse part of the surface, front faces only
            // (either face of a double-sided material).
            let front = match surface.diffuse_weight() > 0.0 {
                true => scene.front_side(&hit, wo),
                false => None,
            };
            if let Some(front) = front {
                let flags = if depth == 0 {
                    DIRECT
                } else if specular_only {
                    CAUSTIC
                } else {
                    0
                };
                let n_side = front.geometric_normal;
                let photon = Photon::new(hit.position.p, flux, wo, n_side, depth, flags);
                out.global.push(photon);
                if flags == CAUSTIC {
                    out.caustic.push(photon);
                }
            }
            let bsdf = surface.choose_bsdf(rng.next_f32());
            // Diffuse: Russian roulette with survival probability = the albedo's largest channel.
            let survival = match bsdf {
                crate::material::Bsdf::Diffuse { albedo } => {
                    let p = albedo.max_component().min(1.0);
                    if rng.next_f32() >= p {
                        add_flux(&mut stats.absorbed, flux);
                        return;
                    }
                    p
                }
                _ => 1.0,
            };
            let sample = bsdf.sample(
                hit.shading_normal,
                wo,
                rng.next_vec2(),
                rng.next_f32(),
                Transport::Flux,
            );
            // A direction on the wrong side of the geometric surface (shading normals) is lost.
            let Some(sample) = sample.filter(|s| {
                let same_side = s.wi.dot(ng) * wo.dot(ng) > 0.0;
                same_side == (s.lobe != Lobe::SpecularTransmission)
            }) else {
                add_flux(&mut stats.absorbed, flux);
                return;
            };
            let scattered = flux * sample.weight / survival;
            add_loss(&mut stats.absorbed, flux, scattered);
            flux = scattered;
            depth += 1;
            specular_only &= bsdf.is_specular();
            if depth >= self.max_depth {
                add_flux(&mut stats.dropped, flux);
                return;
            }
            ray = Ray::new(hit.position.spawn_origin(ng, sample.wi), sample.wi);
        }
    }
}
