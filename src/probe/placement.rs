//! Where probes go: an adaptive grid over the scene, refined where geometry is, with the
//! candidates that lie inside solid objects removed.

use super::ProbeSettings;
use crate::geometry::Ray;
use crate::math::rng::Domain;
use crate::math::{sampling, Rng};
use crate::scene::Scene;
use glam::{UVec3, Vec3};
use rayon::prelude::*;

/// Cells of the base grid along the scene's longest axis.
const BASE_CELLS: f32 = 8.0;

/// Most halvings of the base cell: cells touching geometry end at 1/64 of the base cell at
/// the finest, or sooner when the next level would pass the probe cap.
const MAX_LEVELS: u32 = 6;

/// Validity rays per candidate: a `VALIDITY_SIDE`² stratified grid over the sphere.
const VALIDITY_SIDE: u32 = 8;

/// A candidate whose validity rays find the back face of single-sided geometry first more
/// often than this fraction is inside a solid object (or behind a wall, outside the part of
/// the scene meant to be seen) and is dropped.
pub const MAX_BACK_FACE_FRACTION: f32 = 0.25;

/// The probe positions of a scene and how they were chosen.
#[derive(Clone, Debug, Default)]
pub struct Placement {
    /// Probe positions (m), in a deterministic order: leaf cells level by level.
    pub positions: Vec<Vec3>,
    /// Cell centres before the validity test.
    pub candidates: usize,
    /// Candidates dropped as inside solid objects ([`MAX_BACK_FACE_FRACTION`]).
    pub inside_solids: usize,
    /// Refinement levels below the base grid.
    pub levels: u32,
}

/// A cell of the adaptive grid and the triangles that touch it.
struct Cell {
    min: Vec3,
    max: Vec3,
    triangles: Vec<u32>,
}

impl Cell {
    /// The eight octants, each with the triangles of this cell that touch it.
    fn split(&self, scene: &Scene) -> Vec<Cell> {
        let mid = (self.min + self.max) * 0.5;
        (0..8u32)
            .map(|k| {
                let pick = |bit: u32, lo: f32, m: f32, hi: f32| {
                    if k & bit == 0 {
                        (lo, m)
                    } else {
                        (m, hi)
                    }
                };
                let (x0, x1) = pick(1, self.min.x, mid.x, self.max.x);
                let (y0, y1) = pick(2, self.min.y, mid.y, self.max.y);
                let (z0, z1) = pick(4, self.min.z, mid.z, self.max.z);
                let (min, max) = (Vec3::new(x0, y0, z0), Vec3::new(x1, y1, z1));
                let triangles = self
                    .triangles
                    .iter()
                    .copied()
                    .filter(|&t| touches(scene, t, min, max))
                    .collect();
                Cell {
                    min,
                    max,
                    triangles,
                }
            })
            .collect()
    }

    fn centre(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
}

/// Places the probes of `scene` (module docs of [`crate::probe`]): at most
/// `settings.max_probes` candidates, each kept unless it lies inside a solid. The validity
/// rays of candidate i draw from stream i of [`Domain::ProbePlacement`] under `seed`.
pub fn place(scene: &Scene, settings: &ProbeSettings, seed: u64) -> Placement {
    let bounds = scene.bounds;
    if bounds.is_empty() {
        return Placement::default();
    }
    let cap = settings.max_probes.max(1) as usize;
    let longest = (bounds.max - bounds.min)
        .max_element()
        .max(f32::MIN_POSITIVE);
    // Every axis at least two base cells thick, so that a flat scene (a floor alone) gets a
    // layer of probes on each side of it rather than one in its plane.
    let grow =
        (Vec3::splat(2.0 * longest / BASE_CELLS) - (bounds.max - bounds.min)).max(Vec3::ZERO);
    let (min, max) = (bounds.min - grow * 0.5, bounds.max + grow * 0.5);
    let (dims, cell) = base_grid(max - min, longest / BASE_CELLS, cap);

    let mut current = base_cells(scene, min, dims, cell);
    let mut leaves: Vec<Cell> = Vec::new();
    let mut levels = 0;
    while levels < MAX_LEVELS {
        let touching = current.iter().filter(|c| !c.triangles.is_empty()).count();
        if touching == 0 || leaves.len() + current.len() + 7 * touching > cap {
            break;
        }
        let (split, kept): (Vec<Cell>, Vec<Cell>) =
            current.into_iter().partition(|c| !c.triangles.is_empty());
        leaves.extend(kept);
        current = split.par_iter().flat_map_iter(|c| c.split(scene)).collect();
        levels += 1;
    }
    leaves.extend(current);

    let candidates: Vec<Vec3> = leaves.iter().map(Cell::centre).collect();
    let inside: Vec<bool> = candidates
        .par_iter()
        .enumerate()
        .map(|(i, &p)| {
            inside_solid(
                scene,
                p,
                &mut Rng::new(seed, Domain::ProbePlacement, i as u64),
            )
        })
        .collect();
    let positions: Vec<Vec3> = candidates
        .iter()
        .zip(&inside)
        .filter(|(_, &inside)| !inside)
        .map(|(&p, _)| p)
        .collect();
    Placement {
        inside_solids: candidates.len() - positions.len(),
        candidates: candidates.len(),
        positions,
        levels,
    }
}

/// Cells per axis and the cell size of the base grid over a volume of size `extent` (m):
/// cells of about `target` (m), coarsened until there are at most `cap` of them.
fn base_grid(extent: Vec3, target: f32, cap: usize) -> (UVec3, Vec3) {
    let mut h = target;
    loop {
        let dims = (extent / h).round().max(Vec3::ONE).as_uvec3();
        if dims.x as usize * dims.y as usize * dims.z as usize <= cap {
            return (dims, extent / dims.as_vec3());
        }
        h *= 1.26;
    }
}

/// The base grid's cells from corner `min`, each with the triangles that touch it; a triangle
/// is tested only against the cells its bounding box reaches.
fn base_cells(scene: &Scene, min: Vec3, dims: UVec3, cell: Vec3) -> Vec<Cell> {
    let index = |c: UVec3| ((c.z * dims.y + c.y) * dims.x + c.x) as usize;
    let mut cells: Vec<Cell> = (0..dims.z)
        .flat_map(|z| (0..dims.y).flat_map(move |y| (0..dims.x).map(move |x| UVec3::new(x, y, z))))
        .map(|c| {
            let lo = min + c.as_vec3() * cell;
            Cell {
                min: lo,
                max: lo + cell,
                triangles: Vec::new(),
            }
        })
        .collect();
    let last = dims - UVec3::ONE;
    // The cell holding `p` (in cells from `min`, shifted by `margin`): a triangle on a cell
    // boundary reaches the cells on both sides, as `touches` has it.
    let to_cell = |p: Vec3, margin: f32| {
        ((p - min) / cell + margin)
            .floor()
            .max(Vec3::ZERO)
            .as_uvec3()
            .min(last)
    };
    for (id, t) in scene.triangles.iter().enumerate() {
        let lo = to_cell(t.v0.min(t.v1).min(t.v2), -1e-3);
        let hi = to_cell(t.v0.max(t.v1).max(t.v2), 1e-3);
        for z in lo.z..=hi.z {
            for y in lo.y..=hi.y {
                for x in lo.x..=hi.x {
                    let c = &mut cells[index(UVec3::new(x, y, z))];
                    if touches(scene, id as u32, c.min, c.max) {
                        c.triangles.push(id as u32);
                    }
                }
            }
        }
    }
    cells
}

/// Whether triangle `t` touches the cell `min`..`max` grown by a thousandth of its size, so
/// that geometry lying exactly on a cell's face, edge or corner (a wall on the grid's bounds)
/// counts as touching it whatever the rounding of the separating-axis test.
fn touches(scene: &Scene, t: u32, min: Vec3, max: Vec3) -> bool {
    let pad = (max - min) * 1e-3;
    scene.triangles[t as usize].overlaps_box(min - pad, max + pad)
}

/// Whether point `p` lies inside a solid: more than [`MAX_BACK_FACE_FRACTION`] of
/// `VALIDITY_SIDE`² stratified rays from it first meet the back face of a single-sided
/// surface. Inside a closed object every ray does; in open space or a room none does.
fn inside_solid(scene: &Scene, p: Vec3, rng: &mut Rng) -> bool {
    let n = VALIDITY_SIDE * VALIDITY_SIDE;
    let back = (0..n)
        .filter(|&k| {
            let d =
                sampling::uniform_sphere(sampling::stratified(k, VALIDITY_SIDE, rng.next_vec2()));
            scene
                .intersect(&Ray::new(p, d), f32::INFINITY)
                .is_some_and(|hit| scene.front_side(&hit, -d).is_none())
        })
        .count();
    back as f32 > MAX_BACK_FACE_FRACTION * n as f32
}
