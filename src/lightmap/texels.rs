//! Texel rasterisation: every atlas texel a chart touches becomes a few
//! world-space sample points on the surface under it.
//!
//! 1. **Fragments.** Each triangle of each instance is rasterised
//!    conservatively in its page: every texel the triangle covers with
//!    positive area (centre inside or not) gets a fragment.
//! 2. **Samples.** A texel lying inside one triangle gets one sample at its
//!    centre. Any other touched texel is supersampled on a `k × k` grid of
//!    sub-cells: each sub-cell the chart covers gives one sample at the
//!    centroid of the largest triangle piece in it (so every sample lies on a
//!    triangle), weighted by the sub-cell's covered area.
//! 3. **Push-out** (after Bakery and Unity's light-map bakers). From each
//!    sample, short rays along the tangent plane, about a texel's world
//!    footprint long, look for geometry seen from behind: a sample that lies
//!    under a floor or inside a block moves just past that back face to its
//!    front side. A sample whose normal-offset point still sees a back face
//!    right in front of it lies inside closed geometry and is dropped; a texel
//!    left with no sample counts as uncovered, so dilation fills it rather
//!    than bleeding shadow across the junction.
//!
//! Work runs in parallel with rayon; fragments are sorted by texel, instance
//! and triangle before samples are made, so the output never depends on the
//! thread count.

use glam::{DVec2, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::atlas::Atlas;

/// The first surface a [`RayProbeFn`] ray hits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayProbe {
    /// Distance along the (unit) ray direction to the hit, in metres.
    pub t: f32,
    /// Unit geometric normal of the hit triangle on its front side (the side
    /// its counter-clockwise winding faces).
    pub normal: Vec3,
}

/// Closest-hit query `(origin, unit direction, t_max) -> hit`, over the whole
/// scene, used to move samples out of nearby geometry.
pub type RayProbeFn<'a> = dyn Fn(Vec3, Vec3, f32) -> Option<RayProbe> + Sync + 'a;

/// World-space geometry of one drawn instance of an atlas mesh.
#[derive(Clone, Copy, Debug)]
pub struct InstanceGeometry<'a> {
    /// Index into [`Atlas::meshes`].
    pub mesh: usize,
    /// Index into that mesh's [`instances`](super::atlas::AtlasMesh::instances).
    pub instance: usize,
    /// World-space positions in metres, indexed like the mesh's *input*
    /// vertices (the atlas mesh's `xref` is applied here).
    pub positions: &'a [Vec3],
    /// World-space unit shading normals, indexed like `positions`.
    pub normals: &'a [Vec3],
    /// Global triangle id of each triangle, reported back in
    /// [`TexelSample::triangle`].
    pub triangle_ids: &'a [u32],
}

/// One surface point a texel's value is estimated at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelSample {
    /// World-space position in metres, on the triangle unless it was pushed
    /// out of geometry behind it.
    pub position: Vec3,
    /// Interpolated unit shading normal.
    pub normal: Vec3,
    /// Unit normal of the triangle's plane, on the side of the shading normal.
    pub geometric_normal: Vec3,
    /// Global id of the triangle the sample lies on.
    pub triangle: u32,
    /// Share of the texel's covered area this sample stands for; the weights
    /// of one texel sum to 1.
    pub weight: f32,
}

/// The sample points of every texel of every page.
///
/// Texels are numbered page-major, then row-major from the top row:
/// `index = (page × height + y) × width + x`.
#[derive(Clone, Debug, PartialEq)]
pub struct TexelLayout {
    /// Page width in texels.
    pub width: u32,
    /// Page height in texels.
    pub height: u32,
    /// Number of pages.
    pub pages: u32,
    /// Texel `i`'s samples are `samples[offsets[i]..offsets[i + 1]]`; an empty
    /// range means uncovered. `width × height × pages + 1` entries.
    pub offsets: Vec<u32>,
    /// All samples, texel by texel.
    pub samples: Vec<TexelSample>,
    /// Approximate world-space side of each texel in metres (square root of
    /// the surface area one texel covers), 0 for uncovered texels.
    pub footprints: Vec<f32>,
    /// Texels with a sample that push-out moved past a back face or dropped
    /// inside geometry: where light could leak, the map-quality report's leak
    /// candidates.
    pub leak_candidates: usize,
}

impl TexelLayout {
    /// Bytes a layout of `texels` atlas texels and `samples` samples holds: an offset and a
    /// footprint per texel, the samples.
    pub fn bytes_for(texels: u64, samples: u64) -> u64 {
        texels * (std::mem::size_of::<u32>() + std::mem::size_of::<f32>()) as u64
            + samples * std::mem::size_of::<TexelSample>() as u64
    }

    /// Number of texels over all pages.
    pub fn texel_count(&self) -> usize {
        self.footprints.len()
    }

    /// Index of texel `(x, y)` of `page`.
    ///
    /// # Panics
    /// In debug builds, if the texel is outside the layout.
    pub fn index(&self, page: u32, x: u32, y: u32) -> usize {
        debug_assert!(page < self.pages && x < self.width && y < self.height);
        ((page as usize * self.height as usize + y as usize) * self.width as usize) + x as usize
    }

    /// The samples of texel `texel` (empty if uncovered).
    pub fn texel_samples(&self, texel: usize) -> &[TexelSample] {
        &self.samples[self.offsets[texel] as usize..self.offsets[texel + 1] as usize]
    }

    /// Whether texel `texel` has samples.
    pub fn is_covered(&self, texel: usize) -> bool {
        self.offsets[texel] != self.offsets[texel + 1]
    }

    /// Number of texels with samples.
    pub fn covered_count(&self) -> usize {
        self.offsets.windows(2).filter(|w| w[0] != w[1]).count()
    }
}

/// Pieces smaller than this (in texels²) do not count as coverage: triangles
/// only touching a texel's edge or corner leave it alone.
const MIN_COVERAGE: f64 = 1e-6;
/// A triangle that reaches less than this far (in texels) into a texel only grazes it and
/// gives it no fragment. A chart whose side is a whole number of texels otherwise covers the
/// next texel row with a sliver a few ulps wide, whose samples then lie on the chart's edge
/// itself; where that edge meets another surface (a floor meeting a wall), a point on it sees
/// the wall edge-on, missing its half of the hemisphere (direct light 10–36 % low in a furnace
/// box), and the irradiance cache spreads the gathers made there to the texels around.
const GRAZE: f64 = 1e-4;
/// Tangent rays reach this many texel footprints: a texel and half of its
/// neighbours, the region bilinear filtering mixes.
const TANGENT_REACH: f32 = 1.5;
/// A back face closer than this many footprints along the normal marks a
/// sample as inside geometry.
const INSIDE_REACH: f32 = 2.0;
/// Ray origins are lifted off the surface by this many footprints, so rays
/// along the tangent plane do not hit their own triangle, nor skim the edge of
/// an adjacent face at a convex corner.
const ORIGIN_LIFT: f32 = 1e-2;
/// A pushed sample ends this many footprints in front of the back face it
/// passed.
const PUSH_LIFT: f32 = 0.05;
/// Push-out rounds (a sample in a corner may sit behind two surfaces).
const PUSH_ROUNDS: usize = 3;
/// Fragments handed to one parallel task.
const TRIANGLES_PER_TASK: usize = 1024;
/// Texels handed to one parallel task.
const TEXELS_PER_TASK: usize = 512;

/// One triangle of one instance touching one texel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Fragment {
    /// Global texel index (see [`TexelLayout`]).
    texel: u64,
    /// Index into the `instances` slice.
    instance: u32,
    /// Triangle index within its mesh.
    triangle: u32,
}

/// One texel's result: how many samples it kept, its footprint, and whether
/// push-out moved or dropped one of its samples.
struct TexelRecord {
    texel: u64,
    count: u32,
    footprint: f32,
    pushed: bool,
}

/// A triangle with its atlas position (in texels of its page) and world
/// geometry.
struct Corners {
    uv: [DVec2; 3],
    position: [Vec3; 3],
    normal: [Vec3; 3],
    id: u32,
}

/// A convex piece of a triangle clipped to a rectangle, in texels.
#[derive(Clone, Copy)]
struct Piece {
    area: f64,
    centroid: DVec2,
}

/// Bytes [`rasterize`] holds per covered texel while it works, beside the layout it returns:
/// the texel's fragment (about one per covered texel), its run of fragments and its record.
pub const RASTER_BYTES_PER_COVERED: usize = std::mem::size_of::<Fragment>()
    + std::mem::size_of::<std::ops::Range<usize>>()
    + std::mem::size_of::<TexelRecord>();

/// Bytes [`rasterize`] holds per sample while it works: each task's copy, merged into the
/// layout's.
pub const RASTER_BYTES_PER_SAMPLE: usize = std::mem::size_of::<TexelSample>();

/// The part of [`rasterize`]'s progress reached once the fragments are sorted.
const FRAGMENTS_SHARE: f32 = 0.25;

/// Rasterises every instance's charts into texel samples.
///
/// Texels lying inside one triangle get one sample at their centre; texels on
/// chart or triangle edges get up to `samples_per_texel` samples (rounded up
/// to a square grid), each inside a triangle and weighted by the area it
/// stands for. Samples behind or inside nearby geometry are moved out or
/// dropped using `probe` (see the module notes). Each `(mesh, instance)` pair
/// should appear at most once. `progress` gets the fraction done (0 to 1).
///
/// # Panics
/// If an instance names a mesh or instance the atlas lacks, its positions or
/// normals are shorter than the mesh's input vertices, or its `triangle_ids`
/// has fewer entries than the mesh has triangles.
pub fn rasterize(
    atlas: &Atlas,
    instances: &[InstanceGeometry],
    samples_per_texel: u32,
    probe: &RayProbeFn,
    progress: &(dyn Fn(f32) + Sync),
) -> TexelLayout {
    let grid = (samples_per_texel.max(1) as f64).sqrt().ceil() as u32;
    let raster = Raster {
        atlas,
        instances,
        grid,
    };
    for (i, g) in instances.iter().enumerate() {
        raster.check(i, g);
    }
    let mut fragments = raster.fragments();
    fragments.par_sort_unstable();
    // Fragments and their sort take about a quarter of the time, the texels the rest.
    progress(FRAGMENTS_SHARE);

    // Runs of fragments on one texel.
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=fragments.len() {
        if i == fragments.len() || fragments[i].texel != fragments[start].texel {
            runs.push(start..i);
            start = i;
        }
    }
    let done = AtomicUsize::new(0);
    let tasks: Vec<(Vec<TexelRecord>, Vec<TexelSample>)> = runs
        .par_chunks(TEXELS_PER_TASK)
        .map(|chunk| {
            let finished = done.fetch_add(chunk.len(), Ordering::Relaxed) + chunk.len();
            progress(
                FRAGMENTS_SHARE + (1.0 - FRAGMENTS_SHARE) * finished as f32 / runs.len() as f32,
            );
            let mut texels = Vec::with_capacity(chunk.len());
            let mut samples = Vec::new();
            let mut scratch = Vec::new();
            for run in chunk {
                let first = samples.len();
                let footprint = raster.texel(&fragments[run.clone()], &mut scratch, &mut samples);
                let pushed = push_out(&mut samples, first, footprint, probe);
                let count = (samples.len() - first) as u32;
                texels.push(TexelRecord {
                    texel: fragments[run.start].texel,
                    count,
                    footprint,
                    pushed,
                });
            }
            (texels, samples)
        })
        .collect();

    let texel_count = atlas.width as usize * atlas.height as usize * atlas.pages as usize;
    let mut counts = vec![0u32; texel_count];
    let mut footprints = vec![0.0f32; texel_count];
    let mut leak_candidates = 0;
    let mut samples = Vec::with_capacity(tasks.iter().map(|t| t.1.len()).sum());
    for (texels, task_samples) in tasks {
        for t in texels {
            leak_candidates += t.pushed as usize;
            counts[t.texel as usize] = t.count;
            if t.count > 0 {
                footprints[t.texel as usize] = t.footprint;
            }
        }
        samples.extend(task_samples);
    }
    let mut offsets = Vec::with_capacity(texel_count + 1);
    let mut next = 0u32;
    offsets.push(0);
    for c in counts {
        next += c;
        offsets.push(next);
    }
    TexelLayout {
        width: atlas.width,
        height: atlas.height,
        pages: atlas.pages,
        offsets,
        samples,
        footprints,
        leak_candidates,
    }
}

/// Inputs shared by the rasterisation steps.
struct Raster<'a> {
    atlas: &'a Atlas,
    instances: &'a [InstanceGeometry<'a>],
    /// Sub-cells per side of a supersampled texel.
    grid: u32,
}

impl Raster<'_> {
    fn check(&self, i: usize, g: &InstanceGeometry) {
        let mesh = self
            .atlas
            .meshes
            .get(g.mesh)
            .unwrap_or_else(|| panic!("instance geometry {i}: atlas has no mesh {}", g.mesh));
        assert!(
            g.instance < mesh.instances.len(),
            "instance geometry {i}: mesh {} has no instance {}",
            g.mesh,
            g.instance
        );
        let vertices = mesh.xref.iter().map(|&x| x as usize + 1).max().unwrap_or(0);
        assert!(
            g.positions.len() >= vertices && g.normals.len() >= vertices,
            "instance geometry {i}: mesh {} needs {vertices} positions and normals",
            g.mesh
        );
        assert!(
            g.triangle_ids.len() >= mesh.indices.len() / 3,
            "instance geometry {i}: mesh {} needs {} triangle ids",
            g.mesh,
            mesh.indices.len() / 3
        );
    }

    /// Atlas position (in texels of its page) of triangle `t` of instance
    /// geometry `i`.
    fn uv(&self, i: u32, t: u32) -> [DVec2; 3] {
        let g = &self.instances[i as usize];
        let mesh = &self.atlas.meshes[g.mesh];
        let uvs = &mesh.instances[g.instance].uv;
        let size = DVec2::new(self.atlas.width as f64, self.atlas.height as f64);
        [0, 1, 2].map(|c| uvs[mesh.indices[3 * t as usize + c] as usize].as_dvec2() * size)
    }

    /// Triangle `t` of instance geometry `i`.
    fn corners(&self, i: u32, t: u32) -> Corners {
        let g = &self.instances[i as usize];
        let mesh = &self.atlas.meshes[g.mesh];
        let input = |c: usize| mesh.xref[mesh.indices[3 * t as usize + c] as usize] as usize;
        Corners {
            uv: self.uv(i, t),
            position: [0, 1, 2].map(|c| g.positions[input(c)]),
            normal: [0, 1, 2].map(|c| g.normals[input(c)]),
            id: g.triangle_ids[t as usize],
        }
    }

    /// Every (texel, triangle) pair with positive coverage, unsorted.
    fn fragments(&self) -> Vec<Fragment> {
        let tasks: Vec<(u32, std::ops::Range<u32>)> = self
            .instances
            .iter()
            .enumerate()
            .flat_map(|(i, g)| {
                let n = self.atlas.meshes[g.mesh].indices.len() / 3;
                (0..n)
                    .step_by(TRIANGLES_PER_TASK)
                    .map(move |s| (i as u32, s as u32..(s + TRIANGLES_PER_TASK).min(n) as u32))
            })
            .collect();
        tasks
            .par_iter()
            .flat_map_iter(|(i, range)| {
                let mut out = Vec::new();
                for t in range.clone() {
                    self.triangle_fragments(*i, t, &mut out);
                }
                out
            })
            .collect()
    }

    fn triangle_fragments(&self, i: u32, t: u32, out: &mut Vec<Fragment>) {
        let g = &self.instances[i as usize];
        let page = self.atlas.meshes[g.mesh].instances[g.instance].page as u64;
        let uv = self.uv(i, t);
        let area = signed_area(&uv).abs();
        if area.is_nan() || area <= MIN_COVERAGE {
            return;
        }
        let (w, h) = (self.atlas.width, self.atlas.height);
        let lo = uv[0].min(uv[1]).min(uv[2]);
        let hi = uv[0].max(uv[1]).max(uv[2]);
        let span = |lo: f64, hi: f64, n: u32| {
            let a = lo.floor().clamp(0.0, (n - 1) as f64) as u32;
            let b = (hi.ceil() as i64 - 1).clamp(a as i64, (n - 1) as i64) as u32;
            a..=b
        };
        for y in span(lo.y, hi.y, h) {
            for x in span(lo.x, hi.x, w) {
                let cell = DVec2::new(x as f64, y as f64);
                if coverage(&uv, cell, cell + 1.0).area > MIN_COVERAGE
                    && coverage(&uv, cell + GRAZE, cell + (1.0 - GRAZE)).area > 0.0
                {
                    out.push(Fragment {
                        texel: (page * h as u64 + y as u64) * w as u64 + x as u64,
                        instance: i,
                        triangle: t,
                    });
                }
            }
        }
    }

    /// Appends the samples of the texel `fragments` cover (weights normalised)
    /// and returns its footprint in metres.
    fn texel(
        &self,
        fragments: &[Fragment],
        scratch: &mut Vec<Corners>,
        samples: &mut Vec<TexelSample>,
    ) -> f32 {
        let w = self.atlas.width as u64;
        let texel = fragments[0].texel % (w * self.atlas.height as u64);
        let cell = DVec2::new((texel % w) as f64, (texel / w) as f64);
        scratch.clear();
        scratch.extend(
            fragments
                .iter()
                .map(|f| self.corners(f.instance, f.triangle)),
        );
        let first = samples.len();

        let corners_inside = |c: &Corners| {
            [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
                .iter()
                .all(|&(dx, dy)| inside(&c.uv, cell + DVec2::new(dx, dy)))
        };
        // Footprint: the world length of one texel side on each sample's
        // triangle, averaged by weight.
        let mut footprint = 0.0;
        if scratch.len() == 1 && corners_inside(&scratch[0]) {
            samples.push(sample(&scratch[0], cell + 0.5, 1.0));
            footprint = texel_side(&scratch[0]);
        } else {
            let k = self.grid;
            let step = 1.0 / k as f64;
            for j in 0..k {
                for i in 0..k {
                    let lo = cell + DVec2::new(i as f64, j as f64) * step;
                    let mut total = 0.0;
                    let mut best: Option<(usize, Piece)> = None;
                    for (n, c) in scratch.iter().enumerate() {
                        let piece = coverage(&c.uv, lo, lo + step);
                        total += piece.area;
                        if best.is_none_or(|(_, b)| piece.area > b.area) {
                            best = Some((n, piece));
                        }
                    }
                    if let Some((n, piece)) = best.filter(|_| total > MIN_COVERAGE * step * step) {
                        let weight = total as f32;
                        samples.push(sample(&scratch[n], piece.centroid, weight));
                        footprint += weight * texel_side(&scratch[n]);
                    }
                }
            }
        }
        let total = normalise(&mut samples[first..]);
        if total > 0.0 {
            footprint / total
        } else {
            0.0
        }
    }
}

/// Scales the samples' weights to sum to 1; returns their previous sum.
fn normalise(samples: &mut [TexelSample]) -> f32 {
    let total: f32 = samples.iter().map(|s| s.weight).sum();
    if total > 0.0 {
        for s in samples.iter_mut() {
            s.weight /= total;
        }
    }
    total
}

/// World length of one texel side on triangle `c`: the square root of the
/// world area one texel of it covers.
fn texel_side(c: &Corners) -> f32 {
    let [a, b, d] = c.position;
    let world = 0.5 * (b - a).cross(d - a).length() as f64;
    (world / signed_area(&c.uv).abs()).sqrt() as f32
}

/// The surface point of triangle `c` at atlas point `uv` (in texels).
fn sample(c: &Corners, uv: DVec2, weight: f32) -> TexelSample {
    let b = barycentric(&c.uv, uv);
    let [p0, p1, p2] = c.position;
    let [n0, n1, n2] = c.normal;
    let position = p0 * b[0] + p1 * b[1] + p2 * b[2];
    let winding = (p1 - p0).cross(p2 - p0).normalize_or_zero();
    let normal = (n0 * b[0] + n1 * b[1] + n2 * b[2]).normalize_or(winding);
    let geometric_normal = if winding == Vec3::ZERO {
        normal
    } else if winding.dot(normal) < 0.0 {
        -winding
    } else {
        winding
    };
    TexelSample {
        position,
        normal,
        geometric_normal,
        triangle: c.id,
        weight,
    }
}

/// Barycentric coordinates of `p` in triangle `t`, clamped to the triangle.
fn barycentric(t: &[DVec2; 3], p: DVec2) -> [f32; 3] {
    let (e1, e2, d) = (t[1] - t[0], t[2] - t[0], p - t[0]);
    let det = e1.perp_dot(e2);
    let s = (d.perp_dot(e2) / det).clamp(0.0, 1.0);
    let r = (e1.perp_dot(d) / det).clamp(0.0, 1.0);
    let (s, r) = if s + r > 1.0 {
        (s / (s + r), r / (s + r))
    } else {
        (s, r)
    };
    [(1.0 - s - r) as f32, s as f32, r as f32]
}

fn signed_area(t: &[DVec2; 3]) -> f64 {
    0.5 * (t[1] - t[0]).perp_dot(t[2] - t[0])
}

/// Whether `p` lies in triangle `t` (boundary included), either winding.
fn inside(t: &[DVec2; 3], p: DVec2) -> bool {
    let e = [0, 1, 2].map(|i| (t[(i + 1) % 3] - t[i]).perp_dot(p - t[i]));
    e.iter().all(|&x| x >= 0.0) || e.iter().all(|&x| x <= 0.0)
}

/// The part of triangle `t` inside the rectangle `[lo, hi]`: the whole
/// rectangle when its corners all lie in the triangle, else clipped.
fn coverage(t: &[DVec2; 3], lo: DVec2, hi: DVec2) -> Piece {
    let (t_lo, t_hi) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
    if t_hi.x <= lo.x || t_hi.y <= lo.y || t_lo.x >= hi.x || t_lo.y >= hi.y {
        return Piece {
            area: 0.0,
            centroid: lo,
        };
    }
    let corners = [lo, DVec2::new(hi.x, lo.y), DVec2::new(lo.x, hi.y), hi];
    if corners.iter().all(|&p| inside(t, p)) {
        let size = hi - lo;
        return Piece {
            area: size.x * size.y,
            centroid: (lo + hi) * 0.5,
        };
    }
    clip(t, lo, hi)
}

/// Triangle `t` clipped to the rectangle `[lo, hi]` (Sutherland–Hodgman).
fn clip(t: &[DVec2; 3], lo: DVec2, hi: DVec2) -> Piece {
    let mut a = [DVec2::ZERO; 8];
    let mut b = [DVec2::ZERO; 8];
    a[..3].copy_from_slice(t);
    let mut n = 3;
    // Each plane keeps the side where `sign * (p[axis] - bound) >= 0`.
    for (axis, bound, sign) in [
        (0, lo.x, 1.0),
        (0, hi.x, -1.0),
        (1, lo.y, 1.0),
        (1, hi.y, -1.0),
    ] {
        let dist = |p: DVec2| sign * (p[axis] - bound);
        let mut m = 0;
        for i in 0..n {
            let (p, q) = (a[i], a[(i + 1) % n]);
            let (dp, dq) = (dist(p), dist(q));
            if dp >= 0.0 {
                b[m] = p;
                m += 1;
            }
            if (dp >= 0.0) != (dq >= 0.0) {
                b[m] = p + (q - p) * (dp / (dp - dq));
                m += 1;
            }
        }
        std::mem::swap(&mut a, &mut b);
        n = m;
        if n < 3 {
            return Piece {
                area: 0.0,
                centroid: DVec2::ZERO,
            };
        }
    }
    // Shoelace area and centroid, relative to the first vertex for precision.
    let o = a[0];
    let (mut area2, mut c) = (0.0, DVec2::ZERO);
    for i in 1..n - 1 {
        let (p, q) = (a[i] - o, a[i + 1] - o);
        let cross = p.perp_dot(q);
        area2 += cross;
        c += (p + q) * cross;
    }
    if area2 == 0.0 {
        return Piece {
            area: 0.0,
            centroid: o,
        };
    }
    Piece {
        area: 0.5 * area2.abs(),
        centroid: o + c / (3.0 * area2),
    }
}

/// Moves the samples from `first` on out of geometry behind them, drops those
/// still inside geometry and renormalises the weights of the rest; true when
/// any sample was moved or dropped.
fn push_out(
    samples: &mut Vec<TexelSample>,
    first: usize,
    footprint: f32,
    probe: &RayProbeFn,
) -> bool {
    let mut kept = first;
    let mut changed = false;
    for i in first..samples.len() {
        let mut s = samples[i];
        match pushed(s.position, s.geometric_normal, footprint, probe) {
            Some(p) => {
                changed |= p != s.position;
                s.position = p;
                samples[kept] = s;
                kept += 1;
            }
            None => changed = true,
        }
    }
    samples.truncate(kept);
    normalise(&mut samples[first..]);
    changed
}

/// Where a sample at `p` with geometric normal `n` ends up: moved past any
/// back face the tangent-plane rays hit, or `None` if its normal-offset point
/// lies inside geometry.
fn pushed(mut p: Vec3, n: Vec3, footprint: f32, probe: &RayProbeFn) -> Option<Vec3> {
    // Eight directions 45° apart in the tangent plane, as (cos, sin).
    const H: f32 = std::f32::consts::FRAC_1_SQRT_2;
    const DIRECTIONS: [(f32, f32); 8] = [
        (1.0, 0.0),
        (H, H),
        (0.0, 1.0),
        (-H, H),
        (-1.0, 0.0),
        (-H, -H),
        (0.0, -1.0),
        (H, -H),
    ];
    let (t1, t2) = n.any_orthonormal_pair();
    let lift = ORIGIN_LIFT * footprint;
    for _ in 0..PUSH_ROUNDS {
        let origin = p + n * lift;
        let mut nearest: Option<(Vec3, RayProbe)> = None;
        for (c, s) in DIRECTIONS {
            let dir = t1 * c + t2 * s;
            if let Some(hit) = probe(origin, dir, TANGENT_REACH * footprint) {
                if dir.dot(hit.normal) > 0.0 && nearest.is_none_or(|(_, b)| hit.t < b.t) {
                    nearest = Some((dir, hit));
                }
            }
        }
        match nearest {
            Some((dir, hit)) => p = origin + dir * hit.t + hit.normal * (PUSH_LIFT * footprint),
            None => break,
        }
    }
    match probe(p + n * lift, n, INSIDE_REACH * footprint) {
        Some(hit) if hit.normal.dot(n) > 0.0 => None,
        _ => Some(p),
    }
}
