//! Ray-cast form factors: the unoccluded point-to-polygon kernel in closed form (Lambert's
//! formula) at stratified points x_k on the shooter, times a visibility estimated by one
//! shadow ray from x_k to a stratified point y_k on the receiver:
//!
//! F_ij ≈ (1/S) Σ_k F(dA(x_k) → A_j) · V(x_k, y_k).
//!
//! The kernel is exact, so unoccluded form factors carry only the point-sampling error over
//! the shooter (small for S ≥ 16); occlusion is estimated by the BVH. Every row draws its
//! points from its own counter-based stream, so rows do not depend on thread scheduling.

use super::form_factors::FormFactors;
use super::patches::{Patch, PatchSet};
use crate::geometry::lambert::point_to_polygon;
use crate::geometry::SurfacePosition;
use crate::math::rng::Domain;
use crate::math::{sampling, Rng};
use crate::scene::Scene;
use glam::Vec2;

/// Ray-cast form factors with `samples` point pairs per patch pair.
pub struct RayCastFormFactors<'a> {
    scene: &'a Scene,
    patches: &'a PatchSet,
    samples: u32,
    seed: u64,
}

impl<'a> RayCastFormFactors<'a> {
    /// # Panics
    /// When `samples` is 0.
    pub fn new(scene: &'a Scene, patches: &'a PatchSet, samples: u32, seed: u64) -> Self {
        assert!(
            samples > 0,
            "ray-cast form factors need at least one sample"
        );
        RayCastFormFactors {
            scene,
            patches,
            samples,
            seed,
        }
    }

    /// Sample point `k` of patch `j`: its position (with rounding-error bound), on the side of
    /// the patch's face.
    fn point(&self, j: usize, k: u32, shift: Vec2) -> SurfacePosition {
        let p: &Patch = &self.patches.patches[j];
        let b = p.sample(sampling::r2(k, shift));
        self.scene.triangles[p.triangle as usize].surface_point(b.x, b.y)
    }

    fn shift(&self, j: usize) -> Vec2 {
        Rng::new(self.seed, Domain::Patch, 2 * j as u64).next_vec2()
    }
}

impl FormFactors for RayCastFormFactors<'_> {
    type Scratch = Vec<SurfacePosition>;

    fn scratch(&self) -> Vec<SurfacePosition> {
        Vec::with_capacity(self.samples as usize)
    }

    fn row(&self, i: usize, points: &mut Vec<SurfacePosition>, row: &mut [f32]) {
        let shooter = &self.patches.patches[i];
        let shift_i = self.shift(i);
        points.clear();
        points.extend((0..self.samples).map(|k| self.point(i, k, shift_i)));
        let n_i = shooter.normal;
        for (j, receiver) in self.patches.patches.iter().enumerate() {
            row[j] = 0.0;
            if j == i || !facing_any(shooter, receiver) {
                continue;
            }
            let polygon = receiver.corners.map(|c| c.as_dvec3());
            let shift_j = self.shift(j);
            let mut sum = 0.0f64;
            for (k, x) in points.iter().enumerate() {
                if receiver.normal.dot(x.p - receiver.centroid) <= 0.0 {
                    continue;
                }
                let f = point_to_polygon(x.p.as_dvec3(), n_i.as_dvec3(), &polygon);
                if f <= 0.0 {
                    continue;
                }
                let y = self.point(j, k as u32, shift_j);
                let (ray, t_max) = x.spawn_segment(n_i, y.p, y.error, receiver.normal);
                if self.scene.unoccluded(&ray, t_max) {
                    sum += f;
                }
            }
            row[j] = (sum / self.samples as f64) as f32;
        }
    }
}

/// True when some point of `shooter` lies in front of `receiver`'s face (for a triangle: some
/// corner does).
pub fn facing_any(shooter: &Patch, receiver: &Patch) -> bool {
    shooter
        .corners
        .iter()
        .any(|&c| receiver.normal.dot(c - receiver.centroid) > 0.0)
}
