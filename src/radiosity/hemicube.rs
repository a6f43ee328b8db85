//! The hemicube (Cohen & Greenberg 1985), as in the lecture: half a cube around the shooter's
//! centroid, its full top face and four half side faces divided into cells, each cell with a
//! precomputed *delta form factor* ΔF (the form factor from the centre to the cell). Every
//! patch is projected onto the five faces and scan-converted with a depth buffer, so each cell
//! ends up showing the nearest surface (the item buffer); F_ij is the sum of ΔF over the cells
//! that show patch j.
//!
//! The delta form factors are computed exactly with Lambert's formula over each cell's square
//! (for a small cell this is the textbook ΔF = ΔA / (π(x² + y² + 1)²) on the top face and
//! ΔF = z·ΔA / (π(y² + z² + 1)²) on a side face), so the cells of the whole hemicube sum to 1
//! to rounding: in a closed room every row sums to 1.
//!
//! Each face is a perspective view with the shooter at the eye. Polygons are clipped in the
//! face's view space against its near plane (before the perspective divide) and its four side
//! planes, then rasterised at cell centres. A patch seen from its back is an occluder only
//! (single-sided) or not drawn at all (double-sided: its twin faces the shooter). Specular
//! triangles are occluders.

use super::form_factors::FormFactors;
use super::patches::PatchSet;
use crate::geometry::clip_to_half_space;
use crate::geometry::lambert::point_to_polygon;
use crate::math::Frame;
use crate::scene::Scene;
use glam::{DVec3, Vec3};

/// Item-buffer value of a cell that shows nothing.
const EMPTY: u32 = u32::MAX;
/// Item-buffer value of a cell that shows an occluder which is not a patch.
const OCCLUDER: u32 = u32::MAX - 1;

/// The five faces: top (view along +z), then the sides along +x, −x, +y, −y. `to_face` takes
/// a shooter-local vector to the face's view coordinates (a, b, depth).
#[derive(Clone, Copy, Debug)]
enum Face {
    Top,
    PosX,
    NegX,
    PosY,
    NegY,
}

const FACES: [Face; 5] = [Face::Top, Face::PosX, Face::NegX, Face::PosY, Face::NegY];

impl Face {
    fn to_face(self, v: Vec3) -> Vec3 {
        match self {
            Face::Top => Vec3::new(v.x, v.y, v.z),
            Face::PosX => Vec3::new(v.y, v.z, v.x),
            Face::NegX => Vec3::new(v.y, v.z, -v.x),
            Face::PosY => Vec3::new(v.x, v.z, v.y),
            Face::NegY => Vec3::new(v.x, v.z, -v.y),
        }
    }

    /// Inverse of [`Face::to_face`] for a point on the face plane at depth 1.
    fn to_local(self, a: f64, b: f64) -> DVec3 {
        match self {
            Face::Top => DVec3::new(a, b, 1.0),
            Face::PosX => DVec3::new(1.0, a, b),
            Face::NegX => DVec3::new(-1.0, a, b),
            Face::PosY => DVec3::new(a, 1.0, b),
            Face::NegY => DVec3::new(a, -1.0, b),
        }
    }

    /// Lower bound of the face's b coordinate on the face plane: −1 for the top, 0 (the
    /// horizon) for the half side faces.
    fn b_min(self) -> f32 {
        match self {
            Face::Top => -1.0,
            _ => 0.0,
        }
    }
}

/// Hemicube geometry and its delta form factors.
#[derive(Clone, Debug)]
pub struct Hemicube {
    /// Cells along a full face edge (even).
    resolution: usize,
    /// ΔF per cell: the top face (N × N, row-major), then the four side faces (N × N/2 each).
    delta: Vec<f32>,
}

impl Hemicube {
    /// A hemicube of `resolution` × `resolution` cells on the top face.
    ///
    /// # Panics
    /// When `resolution` is odd or below 2.
    pub fn new(resolution: usize) -> Hemicube {
        assert!(
            resolution >= 2 && resolution.is_multiple_of(2),
            "hemicube resolution must be even and ≥ 2, got {resolution}"
        );
        let h = 2.0 / resolution as f64;
        let mut delta = Vec::with_capacity(3 * resolution * resolution);
        for face in FACES {
            let rows = Self::rows(face, resolution);
            for r in 0..rows {
                for c in 0..resolution {
                    let a0 = -1.0 + c as f64 * h;
                    let b0 = face.b_min() as f64 + r as f64 * h;
                    let square = [
                        face.to_local(a0, b0),
                        face.to_local(a0 + h, b0),
                        face.to_local(a0 + h, b0 + h),
                        face.to_local(a0, b0 + h),
                    ];
                    delta.push(point_to_polygon(DVec3::ZERO, DVec3::Z, &square) as f32);
                }
            }
        }
        Hemicube { resolution, delta }
    }

    fn rows(face: Face, resolution: usize) -> usize {
        match face {
            Face::Top => resolution,
            _ => resolution / 2,
        }
    }

    pub fn resolution(&self) -> usize {
        self.resolution
    }

    /// Number of cells over the five faces: 3N².
    pub fn cell_count(&self) -> usize {
        self.delta.len()
    }

    /// ΔF per cell: the top face (N × N, row-major), then the four side faces (N × N/2 each,
    /// rows upward from the base).
    pub fn delta(&self) -> &[f32] {
        &self.delta
    }

    /// Sum of all delta form factors (1 up to rounding).
    pub fn delta_sum(&self) -> f64 {
        self.delta.iter().map(|&d| d as f64).sum()
    }
}

/// Per-thread buffers of [`HemicubeFormFactors`].
pub struct HemicubeScratch {
    /// Nearest 1/depth per cell (0: nothing drawn).
    inv_depth: Vec<f32>,
    /// Patch index (or [`EMPTY`], [`OCCLUDER`]) per cell.
    item: Vec<u32>,
    /// Everything drawn this row.
    drawn: Vec<Drawn>,
}

/// A triangle to draw into the hemicube.
struct Drawn {
    /// Shooter-local corners.
    corners: [Vec3; 3],
    /// Each corner's [`outcodes`].
    codes: [u32; 3],
    /// Patch index or [`OCCLUDER`].
    id: u32,
    /// The faces (bit k: `FACES[k]`) it may cover.
    mask: u8,
}

/// Hemicube form factors over a patch set, with the scene's specular triangles as occluders.
pub struct HemicubeFormFactors<'a> {
    patches: &'a PatchSet,
    /// Corners of every scene triangle (patches' source triangles and occluders).
    triangles: Vec<[Vec3; 3]>,
    cube: Hemicube,
}

impl<'a> HemicubeFormFactors<'a> {
    pub fn new(scene: &Scene, patches: &'a PatchSet, resolution: usize) -> Self {
        HemicubeFormFactors {
            patches,
            triangles: scene.triangles.iter().map(|t| [t.v0, t.v1, t.v2]).collect(),
            cube: Hemicube::new(resolution),
        }
    }

    pub fn hemicube(&self) -> &Hemicube {
        &self.cube
    }

    /// Bytes shared by every row at `resolution` cells a side over `triangles` scene
    /// triangles: ΔF per cell and the triangles' corners.
    pub fn shared_bytes(resolution: usize, triangles: u64) -> u64 {
        (3 * resolution * resolution * std::mem::size_of::<f32>()) as u64
            + triangles * std::mem::size_of::<[Vec3; 3]>() as u64
    }

    /// Bytes of one worker thread's [`HemicubeScratch`] at `resolution` over `patches`
    /// patches: 1/depth and the item per cell, room for every patch drawn.
    pub fn scratch_bytes(resolution: usize, patches: u64) -> u64 {
        let cells = (3 * resolution * resolution) as u64;
        cells * (std::mem::size_of::<f32>() + std::mem::size_of::<u32>()) as u64
            + patches * std::mem::size_of::<Drawn>() as u64
    }
}

/// Bit k set when the view-space point v = (a, b, depth) of a face is outside clip plane k
/// of [`FaceTarget::plane`].
fn outcode(v: Vec3, near: f32, b_min: f32) -> u8 {
    (v.z < near) as u8
        | ((v.x > v.z) as u8) << 1
        | ((-v.x > v.z) as u8) << 2
        | ((v.y > v.z) as u8) << 3
        | ((v.y < b_min * v.z) as u8) << 4
}

/// The outcodes of shooter-local point `v` for all five faces: bits 5k..5k + 4 hold
/// [`outcode`] of `v` in the view coordinates of `FACES[k]`.
#[inline(always)]
fn outcodes(v: Vec3, near: f32) -> u32 {
    let mut codes = 0;
    for (k, face) in FACES.iter().enumerate() {
        codes |= (outcode(face.to_face(v), near, face.b_min()) as u32) << (5 * k);
    }
    codes
}

/// The shooter-local corners of world-space triangle `corners`, and their [`outcodes`].
#[inline(always)]
fn to_local(frame: &Frame, eye: Vec3, near: f32, corners: &[Vec3; 3]) -> ([Vec3; 3], [u32; 3]) {
    let l = [
        frame.to_local(corners[0] - eye),
        frame.to_local(corners[1] - eye),
        frame.to_local(corners[2] - eye),
    ];
    let codes = [
        outcodes(l[0], near),
        outcodes(l[1], near),
        outcodes(l[2], near),
    ];
    (l, codes)
}

/// The faces (bit k: `FACES[k]`) that the shooter-local triangle `l` with corner outcodes
/// `codes` may cover; 0 when it lies in or below the shooter's plane.
#[inline(always)]
fn face_mask(l: &[Vec3; 3], codes: &[u32; 3]) -> u8 {
    let extent = l[0].abs().max(l[1].abs()).max(l[2].abs()).max_element();
    if l[0].z.max(l[1].z).max(l[2].z) <= 1e-6 * extent {
        return 0;
    }
    let outside = codes[0] & codes[1] & codes[2];
    let mut mask = 0;
    for k in 0..FACES.len() {
        if (outside >> (5 * k)) & 0b11111 == 0 {
            mask |= 1 << k;
        }
    }
    mask
}

impl FormFactors for HemicubeFormFactors<'_> {
    type Scratch = HemicubeScratch;

    fn scratch(&self) -> HemicubeScratch {
        let cells = self.cube.cell_count();
        HemicubeScratch {
            inv_depth: vec![0.0; cells],
            item: vec![EMPTY; cells],
            drawn: Vec::with_capacity(self.patches.len()),
        }
    }

    fn row(&self, i: usize, scratch: &mut HemicubeScratch, row: &mut [f32]) {
        let shooter = &self.patches.patches[i];
        let frame = Frame::from_normal(shooter.normal);
        let eye = shooter.centroid;
        // Geometry closer than this along a face's axis is clipped (relative to the shooter).
        let near = 1e-3 * shooter.area.sqrt();

        // Everything in front of the shooter's plane, in shooter-local coordinates, culled
        // source triangle by source triangle (its patches lie inside it).
        scratch.drawn.clear();
        for (t, corners) in self.triangles.iter().enumerate() {
            let (l, codes) = to_local(&frame, eye, near, corners);
            let mask = face_mask(&l, &codes);
            if mask == 0 {
                continue;
            }
            let Some(tp) = self.patches.triangles[t] else {
                scratch.drawn.push(Drawn {
                    corners: l,
                    codes,
                    id: OCCLUDER,
                    mask,
                });
                continue;
            };
            for j in tp.first as usize..(tp.first + tp.count()) as usize {
                if j == i {
                    continue;
                }
                let p = &self.patches.patches[j];
                let id = if p.normal.dot(eye - p.centroid) > 0.0 {
                    j as u32
                } else if !p.has_twin {
                    OCCLUDER
                } else {
                    continue;
                };
                let (l, codes) = to_local(&frame, eye, near, &p.corners);
                let patch_mask = mask & face_mask(&l, &codes);
                if patch_mask != 0 {
                    scratch.drawn.push(Drawn {
                        corners: l,
                        codes,
                        id,
                        mask: patch_mask,
                    });
                }
            }
        }

        scratch.inv_depth.fill(0.0);
        scratch.item.fill(EMPTY);
        let n = self.cube.resolution;
        let mut offset = 0;
        for (k, face) in FACES.iter().enumerate() {
            let rows = Hemicube::rows(*face, n);
            let cells = n * rows;
            let mut target = FaceTarget {
                width: n,
                rows,
                cell: 2.0 / n as f32,
                b_min: face.b_min(),
                near,
                inv_depth: &mut scratch.inv_depth[offset..offset + cells],
                item: &mut scratch.item[offset..offset + cells],
            };
            for d in &scratch.drawn {
                if d.mask & (1 << k) != 0 {
                    let [a, b, c] = d.corners;
                    let codes = d.codes.map(|c| (c >> (5 * k)) as u8 & 0b11111);
                    let tri = [face.to_face(a), face.to_face(b), face.to_face(c)];
                    target.draw(tri, codes, d.id);
                }
            }
            offset += cells;
        }

        row.fill(0.0);
        for (&id, &df) in scratch.item.iter().zip(&self.cube.delta) {
            if let Some(f) = row.get_mut(id as usize) {
                *f += df;
            }
        }
    }
}

/// One hemicube face being drawn: its view volume and its depth and item buffers.
struct FaceTarget<'b> {
    width: usize,
    rows: usize,
    /// Cell edge on the face plane (2/N).
    cell: f32,
    b_min: f32,
    near: f32,
    inv_depth: &'b mut [f32],
    item: &'b mut [u32],
}

impl FaceTarget<'_> {
    /// Signed distance of view-space point v = (a, b, depth) to clip plane `k` of the face's
    /// view volume (near, a ≤ d, −a ≤ d, b ≤ d, b ≥ b_min·d): inside where ≥ 0.
    fn plane(&self, k: usize, v: Vec3) -> f32 {
        match k {
            0 => v.z - self.near,
            1 => v.z - v.x,
            2 => v.z + v.x,
            3 => v.z - v.y,
            _ => v.y - self.b_min * v.z,
        }
    }

    /// Clips the view-space triangle, whose corners have the [`outcode`]s `codes`, to the
    /// face's view volume and rasterises it.
    fn draw(&mut self, tri: [Vec3; 3], codes: [u8; 3], id: u32) {
        if codes[0] & codes[1] & codes[2] != 0 {
            return;
        }
        let any_out = codes[0] | codes[1] | codes[2];
        let mut poly = [Vec3::ZERO; 9];
        poly[..3].copy_from_slice(&tri);
        let mut count = 3;
        for k in 0..5 {
            if any_out & (1 << k) == 0 {
                continue;
            }
            let mut out = [Vec3::ZERO; 9];
            count = clip_to_half_space(&poly[..count], &mut out, |v| self.plane(k, v));
            poly = out;
            if count < 3 {
                return;
            }
        }
        // Perspective divide to cell coordinates; 1/depth is linear in screen space.
        let (cell, b_min) = (self.cell, self.b_min);
        let screen = |v: Vec3| {
            let w = 1.0 / v.z;
            Vec3::new((v.x * w + 1.0) / cell, (v.y * w - b_min) / cell, w)
        };
        let s0 = screen(poly[0]);
        let mut prev = screen(poly[1]);
        for &v in &poly[2..count] {
            let next = screen(v);
            self.raster(s0, prev, next, id);
            prev = next;
        }
    }

    /// Scan-converts a screen-space triangle (x, y in cells, z = 1/depth) at cell centres,
    /// keeping the nearest surface per cell.
    fn raster(&mut self, p0: Vec3, p1: Vec3, p2: Vec3, id: u32) {
        let area = (p1.x - p0.x) * (p2.y - p0.y) - (p1.y - p0.y) * (p2.x - p0.x);
        if area.abs() < 1e-12 {
            return;
        }
        let (p1, p2, area) = if area < 0.0 {
            (p2, p1, -area)
        } else {
            (p1, p2, area)
        };
        let min_x = p0.x.min(p1.x).min(p2.x);
        let max_x = p0.x.max(p1.x).max(p2.x);
        let min_y = p0.y.min(p1.y).min(p2.y);
        let max_y = p0.y.max(p1.y).max(p2.y);
        // The cells whose centres lie in the bounding box.
        if max_x < 0.5 || max_y < 0.5 {
            return;
        }
        let c0 = ceil_index(min_x - 0.5);
        let c1 = floor_index(max_x - 0.5).min(self.width - 1);
        let r0 = ceil_index(min_y - 0.5);
        let r1 = floor_index(max_y - 0.5).min(self.rows - 1);
        if c1 < c0 || r1 < r0 {
            return;
        }
        // Edge functions w_k(x, y) = a x + b y + c (opposite vertex k, ≥ 0 inside), and the
        // plane of 1/depth, Σ_k w_k z_k / area, in the same form.
        let edge = |p: Vec3, q: Vec3| Vec3::new(p.y - q.y, q.x - p.x, p.x * q.y - p.y * q.x);
        let e = [edge(p1, p2), edge(p2, p0), edge(p0, p1)];
        let depth = (e[0] * p0.z + e[1] * p1.z + e[2] * p2.z) * (1.0 / area);
        let bounds = e.map(Bound::of);
        for r in r0..=r1 {
            let y = r as f32 + 0.5;
            // The span of x where all three edge functions are ≥ 0.
            let (mut lo, mut hi) = (c0 as f32 + 0.5, c1 as f32 + 0.5);
            for bound in &bounds {
                match *bound {
                    Bound::Left { m, q } => lo = lo.max(m * y + q - SLACK),
                    Bound::Right { m, q } => hi = hi.min(m * y + q + SLACK),
                    Bound::Horizontal { b, c } => {
                        if b * y + c < 0.0 {
                            hi = f32::NEG_INFINITY;
                        }
                    }
                }
            }
            if lo > hi {
                continue;
            }
            let first = ceil_index(lo - 0.5).max(c0);
            let last = floor_index(hi - 0.5).min(c1);
            if first > last {
                continue;
            }
            let cells = r * self.width + first..=r * self.width + last;
            let mut d = depth.x * (first as f32 + 0.5) + depth.y * y + depth.z;
            for (z, item) in self.inv_depth[cells.clone()]
                .iter_mut()
                .zip(&mut self.item[cells])
            {
                if d > *z {
                    *z = d;
                    *item = id;
                }
                d += depth.x;
            }
        }
    }
}

/// Cell centres this close outside an edge (in cells) still count, so that edges shared by two
/// triangles never leave a crack; the depth test settles the overlap.
const SLACK: f32 = 1e-4;

/// How an edge function w(x, y) = a x + b y + c of a screen-space triangle (≥ 0 inside) bounds
/// each scan line y.
#[derive(Clone, Copy)]
enum Bound {
    /// a > 0: inside where x ≥ m y + q.
    Left { m: f32, q: f32 },
    /// a < 0: inside where x ≤ m y + q.
    Right { m: f32, q: f32 },
    /// a = 0: inside the whole scan line where b y + c ≥ 0, else nowhere.
    Horizontal { b: f32, c: f32 },
}

impl Bound {
    /// The bound of edge (a, b, c). The line x = m y + q comes out bit for bit the same for the
    /// edge (−a, −b, −c) that the neighbouring triangle has along a shared edge, so the two
    /// spans meet exactly (up to [`SLACK`]).
    fn of(e: Vec3) -> Bound {
        let (a, b, c) = (e.x, e.y, e.z);
        if a == 0.0 {
            return Bound::Horizontal { b, c };
        }
        let inv = 1.0 / a;
        let (m, q) = (-(b * inv), -(c * inv));
        if a > 0.0 {
            Bound::Left { m, q }
        } else {
            Bound::Right { m, q }
        }
    }
}

/// `x.ceil()` as an index: 0 for x ≤ 0 (exact for |x| < 2²⁴; no call into libm, which is
/// what `f32::ceil` compiles to without SSE4.1).
#[inline(always)]
fn ceil_index(x: f32) -> usize {
    let t = x as i32;
    (t + ((t as f32) < x) as i32).max(0) as usize
}

/// `x.floor()` as an index: 0 for x < 0.
#[inline(always)]
fn floor_index(x: f32) -> usize {
    (x as i32).max(0) as usize
}
