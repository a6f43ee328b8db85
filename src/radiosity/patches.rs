//! Patches: the scene's diffuse surfaces cut into small flat triangles, each with one
//! radiosity.
//!
//! Every scene triangle whose material has a diffuse lobe (or that emits) is subdivided
//! regularly: its edges are cut into `n` equal parts, `n = ceil(longest edge / patch_size)`,
//! giving n² sub-triangles on the barycentric grid of vertices (i/n, j/n). A double-sided
//! triangle has a second set of patches for its back face (flipped normal), so light reaching
//! either face is transported; the light map reports the front face. Purely specular
//! triangles (mirror, glass) are not patches: they only occlude.

use crate::geometry::Triangle;
use crate::math::{sampling, Rgb};
use crate::scene::Scene;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Which face of its source triangle a patch is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Front,
    Back,
}

/// One flat triangular patch.
#[derive(Clone, Copy, Debug)]
pub struct Patch {
    /// World-space corners, counter-clockwise seen from the patch's face.
    pub corners: [Vec3; 3],
    /// Barycentrics (b1, b2) in the source triangle of the sub-triangle's corners, in the
    /// front face's order whichever the side.
    pub region: [Vec2; 3],
    /// Area in m².
    pub area: f32,
    /// Unit normal of the patch's face (the source triangle's normal, negated for the back).
    pub normal: Vec3,
    pub centroid: Vec3,
    /// Diffuse albedo of the material at the patch centre.
    pub albedo: Rgb,
    /// Emitted exitance πLe in W/m² leaving this face.
    pub emission: Rgb,
    /// Source triangle id.
    pub triangle: u32,
    pub side: Side,
    /// The other face of the same region is also a patch (double-sided material).
    pub has_twin: bool,
}

impl Patch {
    /// Source-triangle barycentrics (b1, b2) of the point that [`sampling::uniform_triangle`]
    /// maps `u` in [0,1)² to on this patch: uniform in area.
    pub fn sample(&self, u: Vec2) -> Vec2 {
        let (w1, w2) = sampling::uniform_triangle(u);
        let [r0, r1, r2] = self.region;
        r0 + (r1 - r0) * w1 + (r2 - r0) * w2
    }
}

/// How one source triangle was subdivided.
#[derive(Clone, Copy, Debug)]
pub struct TrianglePatches {
    /// Index of the first front patch; the n² front patches follow in [`sub_triangle`] order,
    /// then (double-sided) the n² back patches.
    pub first: u32,
    /// Edge subdivision count.
    pub n: u32,
    pub double_sided: bool,
}

impl TrianglePatches {
    pub fn count(&self) -> u32 {
        self.n * self.n * if self.double_sided { 2 } else { 1 }
    }
}

/// All patches of a scene.
#[derive(Clone, Debug)]
pub struct PatchSet {
    pub patches: Vec<Patch>,
    /// Per scene triangle: its patches, or `None` for specular triangles.
    pub triangles: Vec<Option<TrianglePatches>>,
    /// Scene triangles that are not patches (no diffuse lobe, not emissive).
    pub specular_triangles: Vec<u32>,
}

/// Grid coordinates (i, j) of the corners of sub-triangle `k` of an n×n subdivision: the
/// upward triangles of row j, then the downward ones, row by row. Corner (i, j) is at
/// barycentrics (i/n, j/n).
pub fn sub_triangle(k: u32, n: u32) -> [(u32, u32); 3] {
    // Row j (along b2) holds 2(n − j) − 1 sub-triangles: n − j upward, n − j − 1 downward.
    let mut j = 0;
    let mut k = k;
    while k >= 2 * (n - j) - 1 {
        k -= 2 * (n - j) - 1;
        j += 1;
    }
    if k < n - j {
        let i = k;
        [(i, j), (i + 1, j), (i, j + 1)]
    } else {
        let i = k - (n - j);
        [(i + 1, j), (i + 1, j + 1), (i, j + 1)]
    }
}

/// Grid vertices of an n-subdivided triangle before row j (row j holds n + 1 − j vertices).
pub fn grid_row_start(j: u32, n: u32) -> u32 {
    j * (n + 1) - j * j.saturating_sub(1) / 2
}

/// Index of sub-triangle containing grid cell (i, j), upward or downward.
pub fn sub_triangle_index(i: u32, j: u32, downward: bool, n: u32) -> u32 {
    // Rows before j: Σ_{r<j} (2(n − r) − 1) = j(2n − j).
    let row_start = j * (2 * n - j);
    if downward {
        row_start + (n - j) + i
    } else {
        row_start + i
    }
}

/// The parts `n` that each edge of scene triangle `id` is cut into (n² patches per side), or
/// `None` when the triangle is no patch: specular without emission, or degenerate.
fn subdivision(scene: &Scene, id: u32, patch_size: f32) -> Option<u32> {
    let tri = &scene.triangles[id as usize];
    let centre = scene.surface_at(id, 1.0 / 3.0, 1.0 / 3.0, 0.0);
    let material = scene.triangle_material(id);
    let surface = scene.surface_material(&centre);
    if (surface.diffuse_weight() <= 0.0 && !material.is_emissive()) || tri.area() <= 0.0 {
        return None;
    }
    let longest = [tri.v1 - tri.v0, tri.v2 - tri.v1, tri.v0 - tri.v2]
        .iter()
        .map(|e| e.length())
        .fold(0.0f32, f32::max);
    Some(((longest / patch_size).ceil() as u32).clamp(1, 1024))
}

impl PatchSet {
    /// Subdivides the diffuse and emissive triangles of `scene` into patches of about
    /// `patch_size` metres (edge length).
    ///
    /// # Panics
    /// When `patch_size` is not positive.
    pub fn build(scene: &Scene, patch_size: f32) -> PatchSet {
        assert!(patch_size > 0.0, "patch_size must be positive");
        let mut patches = Vec::new();
        let mut triangles = Vec::with_capacity(scene.triangles.len());
        let mut specular_triangles = Vec::new();
        for (id, tri) in scene.triangles.iter().enumerate() {
            let id = id as u32;
            let Some(n) = subdivision(scene, id, patch_size) else {
                specular_triangles.push(id);
                triangles.push(None);
                continue;
            };
            let material = scene.triangle_material(id);
            let sides: &[Side] = if material.double_sided {
                &[Side::Front, Side::Back]
            } else {
                &[Side::Front]
            };
            triangles.push(Some(TrianglePatches {
                first: patches.len() as u32,
                n,
                double_sided: material.double_sided,
            }));
            for &side in sides {
                for k in 0..n * n {
                    patches.push(make_patch(scene, id, tri, n, k, side));
                }
            }
        }
        PatchSet {
            patches,
            triangles,
            specular_triangles,
        }
    }

    /// How many patches [`PatchSet::build`] makes of `scene` at `patch_size` metres, without
    /// making them: for checking a patch size before the radiosity stage.
    ///
    /// # Panics
    /// When `patch_size` is not positive.
    pub fn count(scene: &Scene, patch_size: f32) -> u64 {
        assert!(patch_size > 0.0, "patch_size must be positive");
        (0..scene.triangles.len() as u32)
            .filter_map(|id| {
                let n = subdivision(scene, id, patch_size)? as u64;
                let sides = if scene.triangle_material(id).double_sided {
                    2
                } else {
                    1
                };
                Some(sides * n * n)
            })
            .sum()
    }

    /// Index of the front-face patch that contains barycentrics (b1, b2) of scene triangle
    /// `triangle`; `None` for triangles that are not patches.
    pub fn front_patch_at(&self, triangle: u32, b1: f32, b2: f32) -> Option<u32> {
        let tp = self.triangles.get(triangle as usize).copied().flatten()?;
        let n = tp.n;
        let (x, y) = (b1.clamp(0.0, 1.0) * n as f32, b2.clamp(0.0, 1.0) * n as f32);
        let i = (x.floor() as u32).min(n - 1);
        let j = (y.floor() as u32).min(n - 1 - i);
        let downward = (x - i as f32) + (y - j as f32) > 1.0 && i + j + 1 < n;
        Some(tp.first + sub_triangle_index(i, j, downward, n))
    }

    pub fn len(&self) -> usize {
        self.patches.len()
    }

    pub fn is_empty(&self) -> bool {
        self.patches.is_empty()
    }

    /// Total patch area in m².
    pub fn total_area(&self) -> f64 {
        self.patches.iter().map(|p| p.area as f64).sum()
    }
}

fn make_patch(scene: &Scene, id: u32, tri: &Triangle, n: u32, k: u32, side: Side) -> Patch {
    let grid = sub_triangle(k, n);
    let region = grid.map(|(i, j)| Vec2::new(i as f32 / n as f32, j as f32 / n as f32));
    let point = |b: Vec2| tri.surface_point(b.x, b.y).p;
    let [a, b, c] = region.map(point);
    let centre_b = (region[0] + region[1] + region[2]) / 3.0;
    let hit = scene.surface_at(id, centre_b.x, centre_b.y, 0.0);
    let albedo = scene.surface_material(&hit).diffuse_albedo();
    let material = scene.triangle_material(id);
    let emits = material.is_front_face(side == Side::Front);
    let emission = if emits && material.is_emissive() {
        material.emission_at(&scene.textures, hit.uv0) * PI
    } else {
        Rgb::BLACK
    };
    let (corners, normal) = match side {
        Side::Front => ([a, b, c], tri.normal()),
        Side::Back => ([a, c, b], -tri.normal()),
    };
    Patch {
        corners,
        region,
        area: 0.5 * (b - a).cross(c - a).length(),
        normal,
        centroid: (a + b + c) / 3.0,
        albedo,
        emission,
        triangle: id,
        side,
        has_twin: material.double_sided,
    }
}
