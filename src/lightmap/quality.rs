//! How good a baked light map is as an engine shows it: measured from the bake itself, with
//! no reference, for report.json and the terminal.
//!
//! - **Noise**: every texel is baked as two independent half-bakes A and B (their own random
//!   streams, half the rays each) and stored as their mean, so |A − B| / (A + B) is an
//!   unbiased sample of the stored texel's relative error (its standard deviation is
//!   σ(A − B)/2 for the mean of two). Reported as its median and 95th percentile over the
//!   covered texels, in total light.
//! - **Chart edges**: a texel on a chart's border row is compared with the straight-line
//!   extrapolation 2·v₂ − v₃ of the two texels inward from it. Averaged per chart side (the
//!   border texels of one chart whose inward neighbour lies the same way), a row that departs
//!   by more than [`EDGE_SIGMAS`] times its own noise is counted: a dark or bright seam
//!   rather than a gradient.
//! - **Seams**: where one 3D edge lies in two charts (or two places of one chart) and the
//!   surface is smooth across it, both sides are looked up bilinearly, as an engine would, at
//!   points along the edge; the relative difference is averaged by edge length.
//! - **Leak candidates**: texels with a sample that was moved out of, or dropped inside,
//!   geometry behind it (see [`super::texels`]).

use super::bake::Lightmap;
use super::lookup::{LightmapLookup, TriangleUv};
use crate::math::Rgb;
use glam::Vec3;
use std::collections::HashMap;

/// A chart side departs from its neighbours when its mean departure exceeds this many
/// standard errors of that mean (from the split-bake noise).
pub const EDGE_SIGMAS: f64 = 4.0;

/// Two triangles' normals must agree at least this well (cos 30°) for the edge between them
/// to be a seam the surface is smooth across.
const SEAM_MIN_COS: f32 = 0.866;

/// Points looked up along each seam edge.
const SEAM_POINTS: usize = 4;

/// The map-quality figures of one bake.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MapQuality {
    /// Median over covered texels of the relative noise of total irradiance.
    pub noise_median: f64,
    /// 95th percentile of the same.
    pub noise_p95: f64,
    /// Chart sides (border rows) examined, and those departing from their neighbours by more
    /// than [`EDGE_SIGMAS`] standard errors.
    pub edge_rows: usize,
    pub edge_rows_departing: usize,
    /// Largest |relative departure| of a chart side's mean from its extrapolation.
    pub edge_worst_departure: f64,
    /// Seam edges measured, their length in metres and the length-weighted mean relative
    /// difference of total irradiance across them.
    pub seam_edges: usize,
    pub seam_length: f64,
    pub seam_discontinuity: f64,
    /// Texels with a sample moved out of or dropped inside geometry.
    pub leak_candidates: usize,
}

/// One triangle as the seam measurement sees it.
#[derive(Clone, Copy, Debug)]
pub struct SeamTriangle {
    /// World positions of the corners in metres.
    pub corners: [Vec3; 3],
    /// Where it lies in the atlas.
    pub uv: TriangleUv,
}

/// Measures `map` (see the module notes). `triangles[id]` is scene triangle `id` where it is
/// light-mapped; `padding` is the atlas gutter the engine-side lookup is dilated by.
pub fn measure(
    map: &Lightmap,
    triangles: &[Option<SeamTriangle>],
    padding: u32,
    leak_candidates: usize,
) -> MapQuality {
    let total: Vec<f64> = (0..map.covered.len())
        .map(|i| map.texel(i, super::bake::Component::Total).luminance() as f64)
        .collect();
    let mut noise: Vec<f64> = (0..map.covered.len())
        .filter(|&i| map.covered[i])
        .map(|i| map.noise[i] as f64)
        .collect();
    noise.sort_by(f64::total_cmp);
    let percentile = |q: f64| -> f64 {
        if noise.is_empty() {
            return 0.0;
        }
        noise[((noise.len() - 1) as f64 * q).round() as usize]
    };
    let edges = edge_rows(map, &total);
    let seams = seams(map, triangles, padding);
    MapQuality {
        noise_median: percentile(0.5),
        noise_p95: percentile(0.95),
        edge_rows: edges.rows,
        edge_rows_departing: edges.departing,
        edge_worst_departure: edges.worst,
        seam_edges: seams.edges,
        seam_length: seams.length,
        seam_discontinuity: if seams.length > 0.0 {
            seams.weighted / seams.length
        } else {
            0.0
        },
        leak_candidates,
    }
}

struct EdgeRows {
    rows: usize,
    departing: usize,
    worst: f64,
}

/// Per chart side: the mean relative departure of its border texels from the extrapolation
/// of the two texels inward, against the split-bake noise of that mean.
fn edge_rows(map: &Lightmap, total: &[f64]) -> EdgeRows {
    let (w, h) = (map.width as i64, map.height as i64);
    let charts = charts(map);
    let covered = |page: i64, x: i64, y: i64| {
        x >= 0 && y >= 0 && x < w && y < h && map.covered[((page * h + y) * w + x) as usize]
    };
    // (chart, direction) -> (Σ departure, Σ noise², count)
    let mut sides: HashMap<(u32, u8), (f64, f64, usize)> = HashMap::new();
    for i in 0..map.covered.len() {
        if !map.covered[i] {
            continue;
        }
        let (page, x, y) = ((i as i64) / (w * h), (i as i64) % w, (i as i64 / w) % h);
        for (d, (dx, dy)) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)]
            .into_iter()
            .enumerate()
        {
            // A border texel on this side: nothing outward, two covered texels inward.
            if covered(page, x - dx, y - dy)
                || !covered(page, x + dx, y + dy)
                || !covered(page, x + 2 * dx, y + 2 * dy)
            {
                continue;
            }
            let at = |k: i64| ((page * h + y + k * dy) * w + x + k * dx) as usize;
            let predicted = 2.0 * total[at(1)] - total[at(2)];
            let scale = total[at(1)].max(total[at(2)]);
            if scale <= 0.0 {
                continue;
            }
            let departure = (total[i] - predicted) / scale;
            // The extrapolation's noise: v₁ + 2v₂ + v₃ in quadrature, relative.
            let n = |k: i64| map.noise[at(k)] as f64 * total[at(k)] / scale;
            let var = n(0).powi(2) + 4.0 * n(1).powi(2) + n(2).powi(2);
            let side = sides.entry((charts[i], d as u8)).or_default();
            side.0 += departure;
            side.1 += var;
            side.2 += 1;
        }
    }
    let mut out = EdgeRows {
        rows: 0,
        departing: 0,
        worst: 0.0,
    };
    for (sum, var, count) in sides.values() {
        // Sides of fewer than 4 texels are corners, not rows.
        if *count < 4 {
            continue;
        }
        let mean = sum / *count as f64;
        let sigma = var.sqrt() / *count as f64;
        out.rows += 1;
        out.worst = out.worst.max(mean.abs());
        if mean.abs() > EDGE_SIGMAS * sigma {
            out.departing += 1;
        }
    }
    out
}

/// A chart id per texel: the 4-connected components of covered texels of each page (charts
/// are kept apart by the atlas padding). Uncovered texels get `u32::MAX`.
fn charts(map: &Lightmap) -> Vec<u32> {
    let (w, h) = (map.width as usize, map.height as usize);
    let mut id = vec![u32::MAX; map.covered.len()];
    let mut next = 0;
    let mut stack = Vec::new();
    for start in 0..map.covered.len() {
        if !map.covered[start] || id[start] != u32::MAX {
            continue;
        }
        id[start] = next;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (page, x, y) = (i / (w * h), i % w, (i / w) % h);
            let mut visit = |xx: usize, yy: usize| {
                let j = (page * h + yy) * w + xx;
                if map.covered[j] && id[j] == u32::MAX {
                    id[j] = next;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(x - 1, y);
            }
            if x + 1 < w {
                visit(x + 1, y);
            }
            if y > 0 {
                visit(x, y - 1);
            }
            if y + 1 < h {
                visit(x, y + 1);
            }
        }
        next += 1;
    }
    id
}

/// A 3D edge: its two corners' exact positions as bit patterns, in a canonical order.
type EdgeKey = ([u32; 3], [u32; 3]);

/// A triangle's edge: the triangle id and which of its three edges.
#[derive(Clone, Copy, Debug)]
struct TriangleEdge {
    triangle: u32,
    edge: usize,
}

struct Seams {
    edges: usize,
    length: f64,
    weighted: f64,
}

/// Finds the 3D edges shared by two light-mapped triangles whose UVs differ along it and
/// whose normals agree, and compares the map's bilinear lookups on both sides.
fn seams(map: &Lightmap, triangles: &[Option<SeamTriangle>], padding: u32) -> Seams {
    let mut out = Seams {
        edges: 0,
        length: 0.0,
        weighted: 0.0,
    };
    let key = |a: Vec3, b: Vec3| -> EdgeKey {
        let (a, b) = (
            a.to_array().map(f32::to_bits),
            b.to_array().map(f32::to_bits),
        );
        if a <= b {
            (a, b)
        } else {
            (b, a)
        }
    };
    let mut by_edge: HashMap<EdgeKey, Vec<TriangleEdge>> = HashMap::new();
    for (id, t) in triangles.iter().enumerate() {
        if let Some(t) = t {
            for e in 0..3 {
                let (a, b) = (t.corners[e], t.corners[(e + 1) % 3]);
                by_edge.entry(key(a, b)).or_default().push(TriangleEdge {
                    triangle: id as u32,
                    edge: e,
                });
            }
        }
    }
    let normal = |t: &SeamTriangle| {
        let [a, b, c] = t.corners;
        (b - a).cross(c - a).normalize_or_zero()
    };
    // The lookups are built only once a seam is found: a map without seams (every chart one
    // flat face) skips the whole atlas's dilated copy.
    let lookup = std::cell::OnceCell::new();
    let build_lookup = || {
        let uvs: Vec<Option<TriangleUv>> = triangles.iter().map(|t| t.map(|t| t.uv)).collect();
        LightmapLookup::new(
            map.width,
            map.height,
            map.rgba(super::bake::Component::Total, padding),
            uvs,
        )
    };
    for sharing in by_edge.values() {
        let [TriangleEdge {
            triangle: ta,
            edge: ea,
        }, TriangleEdge {
            triangle: tb,
            edge: eb,
        }] = sharing[..]
        else {
            continue;
        };
        let (a, b) = (
            triangles[ta as usize].expect("indexed"),
            triangles[tb as usize].expect("indexed"),
        );
        if normal(&a).dot(normal(&b)) < SEAM_MIN_COS {
            continue;
        }
        // The same edge in each triangle's UVs, from the same 3D corner.
        let (pa0, pa1) = (a.corners[ea], a.corners[(ea + 1) % 3]);
        let (ua0, ua1) = (a.uv.uv[ea], a.uv.uv[(ea + 1) % 3]);
        let (ub0, ub1) = if b.corners[eb] == pa0 {
            (b.uv.uv[eb], b.uv.uv[(eb + 1) % 3])
        } else {
            (b.uv.uv[(eb + 1) % 3], b.uv.uv[eb])
        };
        let texel = glam::Vec2::new(1.0 / map.width as f32, 1.0 / map.height as f32);
        let apart = |p: glam::Vec2, q: glam::Vec2| ((p - q) / texel).abs().max_element() > 0.5;
        if a.uv.page == b.uv.page && !apart(ua0, ub0) && !apart(ua1, ub1) {
            continue;
        }
        let lookup = lookup.get_or_init(build_lookup);
        let length = (pa1 - pa0).length() as f64;
        let mut diff = 0.0;
        for k in 0..SEAM_POINTS {
            let s = (k as f32 + 0.5) / SEAM_POINTS as f32;
            let p = pa0 + (pa1 - pa0) * s;
            let side = |id: u32, t: &SeamTriangle| -> Option<Rgb> {
                let [v0, v1, v2] = t.corners;
                let (b1, b2) = crate::geometry::Triangle { v0, v1, v2 }.barycentrics(p);
                lookup.irradiance(id, b1, b2)
            };
            let (Some(x), Some(y)) = (side(ta, &a), side(tb, &b)) else {
                continue;
            };
            let (x, y) = (x.luminance() as f64, y.luminance() as f64);
            if x + y > 0.0 {
                diff += (x - y).abs() / ((x + y) / 2.0) / SEAM_POINTS as f64;
            }
        }
        out.edges += 1;
        out.length += length;
        out.weighted += diff * length;
    }
    out
}
