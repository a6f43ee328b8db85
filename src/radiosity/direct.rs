//! Direct light from the punctual and directional lights, which have no patches to shoot
//! from: shadow rays ([`Scene::direct_irradiance`]) at stratified points of each patch,
//! averaged over the patch. Emissive surfaces are not sampled here: they are patches and
//! deliver their light by their first shot (see the module documentation).

use super::patches::{PatchSet, Side};
use crate::math::rng::Domain;
use crate::math::{sampling, Rgb, Rng};
use crate::scene::Scene;
use rayon::prelude::*;

/// Mean irradiance in W/m² arriving at each patch's face straight from the punctual and
/// directional lights, from `samples` points per patch (stream `2i + 1` of domain Patch).
pub fn punctual_irradiance(scene: &Scene, patches: &PatchSet, samples: u32, seed: u64) -> Vec<Rgb> {
    if samples == 0 || !scene.lights.iter().any(|l| l.is_delta()) {
        return vec![Rgb::BLACK; patches.len()];
    }
    patches
        .patches
        .par_iter()
        .enumerate()
        .map(|(i, patch)| {
            let mut rng = Rng::new(seed, Domain::Patch, 2 * i as u64 + 1);
            let shift = rng.next_vec2();
            let mut sum = Rgb::BLACK;
            for k in 0..samples {
                let b = patch.sample(sampling::r2(k, shift));
                let hit = scene.surface_at(patch.triangle, b.x, b.y, 0.0);
                let (ng, ns) = match patch.side {
                    Side::Front => (hit.geometric_normal, hit.shading_normal),
                    Side::Back => (-hit.geometric_normal, -hit.shading_normal),
                };
                sum += scene
                    .direct_irradiance(
                        &hit.position,
                        ng,
                        ns,
                        &crate::scene::DirectSampling::PUNCTUAL_ONLY,
                        None,
                        &mut rng,
                    )
                    .irradiance;
            }
            sum / samples as f32
        })
        .collect()
}
