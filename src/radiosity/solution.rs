//! The solved irradiance and its smooth interpolation for the light map.
//!
//! Patch values are constant per patch; the light map wants a smooth field. Each vertex of the
//! patch grid gets the area-weighted mean of the front-face patches around it — including the
//! patches of neighbouring triangles in the same plane (same position and normal), so the field
//! is continuous across the edges of a subdivided quad — and a point is interpolated
//! barycentrically between the three vertices of its sub-triangle.

use super::patches::{grid_row_start, PatchSet, Side};
use super::RadiosityStats;
use crate::math::Rgb;
use crate::scene::Scene;
use glam::{IVec3, Vec3};
use std::collections::HashMap;

/// Irradiance in W/m² arriving at a surface's front face, split by path length.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Irradiance {
    /// Arriving straight from a light source (emitters' first shot, punctual shadow rays).
    pub direct: Rgb,
    /// Arriving after one or more diffuse bounces.
    pub indirect: Rgb,
}

impl Irradiance {
    pub fn total(&self) -> Rgb {
        self.direct + self.indirect
    }

    fn scaled(self, w: f32) -> Irradiance {
        Irradiance {
            direct: self.direct * w,
            indirect: self.indirect * w,
        }
    }

    fn add(self, o: Irradiance) -> Irradiance {
        Irradiance {
            direct: self.direct + o.direct,
            indirect: self.indirect + o.indirect,
        }
    }
}

/// A radiosity solution: per-patch irradiance, smooth per-vertex irradiance, statistics.
pub struct RadiositySolution {
    pub patches: PatchSet,
    /// Per patch, irradiance at its face (W/m²).
    pub patch_irradiance: Vec<Irradiance>,
    pub stats: RadiosityStats,
    /// Per scene triangle with patches: index of its first grid vertex in `grid_vertex`.
    grid_start: Vec<u32>,
    /// Per triangle grid vertex (row j holds n + 1 − j vertices): index into `vertices`.
    grid_vertex: Vec<u32>,
    /// Smoothed irradiance at each distinct front-face vertex.
    vertices: Vec<Irradiance>,
}

impl RadiositySolution {
    pub(super) fn new(
        scene: &Scene,
        patches: PatchSet,
        patch_irradiance: Vec<Irradiance>,
        stats: RadiosityStats,
    ) -> RadiositySolution {
        // Vertices are merged when their positions agree to this (and their normals agree).
        let quantum = 1e-5 * scene.bounding_sphere().radius.max(1e-6);
        let key = |p: Vec3| (p / quantum).round().as_ivec3();
        let mut buckets: HashMap<IVec3, Vec<(Vec3, u32)>> = HashMap::new();
        let mut sums: Vec<(Irradiance, f32)> = Vec::new();
        let mut grid_start = vec![u32::MAX; patches.triangles.len()];
        let mut grid_vertex = Vec::new();
        for (t, tp) in patches.triangles.iter().enumerate() {
            let Some(tp) = tp else { continue };
            let (tri, n) = (&scene.triangles[t], tp.n);
            let normal = tri.normal();
            grid_start[t] = grid_vertex.len() as u32;
            for j in 0..=n {
                for i in 0..=(n - j) {
                    let p = tri
                        .surface_point(i as f32 / n as f32, j as f32 / n as f32)
                        .p;
                    let bucket = buckets.entry(key(p)).or_default();
                    let id = match bucket.iter().find(|(m, _)| m.dot(normal) > 0.999) {
                        Some(&(_, id)) => id,
                        None => {
                            let id = sums.len() as u32;
                            sums.push((Irradiance::default(), 0.0));
                            bucket.push((normal, id));
                            id
                        }
                    };
                    grid_vertex.push(id);
                }
            }
            for k in 0..n * n {
                let patch_id = (tp.first + k) as usize;
                let patch = &patches.patches[patch_id];
                debug_assert!(patch.side == Side::Front);
                let value = patch_irradiance[patch_id].scaled(patch.area);
                for corner in super::patches::sub_triangle(k, n) {
                    let v = grid_vertex
                        [(grid_start[t] + grid_row_start(corner.1, n) + corner.0) as usize];
                    let s = &mut sums[v as usize];
                    s.0 = s.0.add(value);
                    s.1 += patch.area;
                }
            }
        }
        let vertices = sums
            .into_iter()
            .map(|(s, a)| if a > 0.0 { s.scaled(1.0 / a) } else { s })
            .collect();
        RadiositySolution {
            patches,
            patch_irradiance,
            stats,
            grid_start,
            grid_vertex,
            vertices,
        }
    }

    /// Smoothly interpolated irradiance (W/m²) at the front face of triangle `triangle` at
    /// barycentrics (b1, b2); `None` for triangles that are not patches (specular).
    pub fn irradiance_at(&self, triangle: u32, b1: f32, b2: f32) -> Option<Irradiance> {
        let tp = self
            .patches
            .triangles
            .get(triangle as usize)
            .copied()
            .flatten()?;
        let n = tp.n;
        let nf = n as f32;
        let (x, y) = (b1.clamp(0.0, 1.0) * nf, b2.clamp(0.0, 1.0) * nf);
        let i = (x.floor() as u32).min(n - 1);
        let j = (y.floor() as u32).min(n - 1 - i);
        let (fu, fv) = (x - i as f32, y - j as f32);
        let corners_weights = if fu + fv > 1.0 && i + j + 1 < n {
            [
                ((i + 1, j), 1.0 - fv),
                ((i, j + 1), 1.0 - fu),
                ((i + 1, j + 1), fu + fv - 1.0),
            ]
        } else {
            let (fu, fv) = (fu.clamp(0.0, 1.0), fv.clamp(0.0, 1.0));
            let s = (fu + fv).max(1.0);
            let (fu, fv) = (fu / s, fv / s);
            [((i, j), 1.0 - fu - fv), ((i + 1, j), fu), ((i, j + 1), fv)]
        };
        let start = self.grid_start[triangle as usize];
        let mut out = Irradiance::default();
        for ((ci, cj), w) in corners_weights {
            let v = self.grid_vertex[(start + grid_row_start(cj, n) + ci) as usize];
            out = out.add(self.vertices[v as usize].scaled(w));
        }
        Some(out)
    }

    /// The irradiance of the front-face patch containing (b1, b2) of `triangle`, unsmoothed;
    /// `None` for triangles that are not patches.
    pub fn patch_irradiance_at(&self, triangle: u32, b1: f32, b2: f32) -> Option<Irradiance> {
        let k = self.patches.front_patch_at(triangle, b1, b2)?;
        Some(self.patch_irradiance[k as usize])
    }
}
