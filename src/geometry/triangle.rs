//! Triangles: area, normal, sampling, interpolated surface points with error bounds, and the
//! ray/triangle test shared by the BVH leaves and brute-force checks.

use glam::Vec3;

use super::lanes::{Lane, V3};
use super::ray::Ray;
use super::surface::{gamma, SurfacePosition};

/// A triangle in world space (counter-clockwise v0, v1, v2 seen from the front).
#[derive(Clone, Copy, Debug)]
pub struct Triangle {
    pub v0: Vec3,
    pub v1: Vec3,
    pub v2: Vec3,
}

impl Triangle {
    /// Area in square scene units.
    pub fn area(&self) -> f32 {
        0.5 * (self.v1 - self.v0).cross(self.v2 - self.v0).length()
    }

    /// Unit geometric normal (e1 × e2 normalised); Vec3::ZERO if degenerate.
    pub fn normal(&self) -> Vec3 {
        if self.is_degenerate() {
            return Vec3::ZERO;
        }
        (self.v1 - self.v0).cross(self.v2 - self.v0).normalize()
    }

    /// True if no ray can hit it: a non-finite vertex, or an area lost in rounding (the
    /// angle between its edges below about 1e-6 radians, so its normal is noise).
    pub fn is_degenerate(&self) -> bool {
        !PreparedTriangle::new(self).is_hittable()
    }

    /// Point at barycentrics (b1, b2) (weights of v1 and v2) and its absolute floating-point
    /// error bound: pbrt's `gamma(7) * (|b0 v0| + |b1 v1| + |b2 v2|)`, per axis.
    pub fn surface_point(&self, b1: f32, b2: f32) -> SurfacePosition {
        let b0 = 1.0 - b1 - b2;
        let p = b0 * self.v0 + b1 * self.v1 + b2 * self.v2;
        let abs_sum = (b0 * self.v0).abs() + (b1 * self.v1).abs() + (b2 * self.v2).abs();
        SurfacePosition {
            p,
            error: gamma(7) * abs_sum,
        }
    }

    /// Barycentrics (b1, b2) — the weights of v1 and v2 — of the point of the triangle's plane
    /// nearest to `p`; (0, 0) for a degenerate triangle.
    pub fn barycentrics(&self, p: Vec3) -> (f32, f32) {
        let (e1, e2, d) = (self.v1 - self.v0, self.v2 - self.v0, p - self.v0);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (d1, d2) = (d.dot(e1), d.dot(e2));
        let det = d11 * d22 - d12 * d12;
        if det <= 0.0 {
            return (0.0, 0.0);
        }
        ((d22 * d1 - d12 * d2) / det, (d11 * d2 - d12 * d1) / det)
    }

    /// Whether the triangle and the closed axis-aligned box `min`..`max` share a point, by
    /// the separating-axis test (Akenine-Möller 2001): the box's three face normals, the
    /// triangle's normal and the nine cross products of box axes with triangle edges. Touching
    /// counts as overlapping.
    pub fn overlaps_box(&self, min: Vec3, max: Vec3) -> bool {
        let centre = (min + max) * 0.5;
        let half = (max - min) * 0.5;
        let v = [self.v0 - centre, self.v1 - centre, self.v2 - centre];
        let edges = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
        // The projections of the triangle onto `axis` all lie beyond the box's radius on it.
        let separated = |axis: Vec3| {
            let p = v.map(|c| c.dot(axis));
            let r = half.dot(axis.abs());
            p[0].min(p[1]).min(p[2]) > r || p[0].max(p[1]).max(p[2]) < -r
        };
        let box_axes = [Vec3::X, Vec3::Y, Vec3::Z];
        !(box_axes.into_iter().any(separated)
            || separated(edges[0].cross(edges[1]))
            || box_axes
                .into_iter()
                .any(|a| edges.into_iter().any(|e| separated(a.cross(e)))))
    }

    /// Whether the ray hits this triangle at 0 < t < `t_max`: the distance and the
    /// barycentrics (b1, b2). Both faces count. Degenerate triangles are never hit.
    ///
    /// The same arithmetic, in the same order, as the BVH's four-wide leaf test, so a brute
    /// force loop over this gives bit-identical distances.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<TriangleHit> {
        let pre = PreparedTriangle::new(self);
        if !pre.is_hittable() {
            return None;
        }
        let q = moller_trumbore(
            pre.v0,
            pre.e01,
            pre.e02,
            pre.n,
            V3::from(ray.origin),
            V3::from(ray.dir),
        );
        let accepted = q.abs_den > 0.0
            && q.u >= -(q.abs_den * EDGE_SLACK)
            && q.v >= -(q.abs_den * EDGE_SLACK)
            && q.u + q.v <= q.abs_den + q.abs_den * EDGE_SLACK
            && q.t_num > 0.0
            && q.t_num < q.abs_den * (t_max * T_MAX_WIDENING);
        if !accepted {
            return None;
        }
        let t = q.t_num / q.abs_den;
        (t > 0.0 && t < t_max).then(|| TriangleHit::new(t, q.u, q.v, q.abs_den))
    }
}

/// A ray/triangle intersection: distance and barycentrics of v1 and v2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// Distance along the ray (scene units, the ray's direction being unit).
    pub t: f32,
    /// Weight of v1, in [0, 1].
    pub b1: f32,
    /// Weight of v2, in [0, 1], with b1 + b2 <= 1.
    pub b2: f32,
}

impl TriangleHit {
    /// From the scaled barycentrics of the Möller–Trumbore test, clamped into the triangle
    /// (the edge slack lets them stray outside by a few ulps).
    #[inline]
    pub(crate) fn new(t: f32, u: f32, v: f32, abs_den: f32) -> TriangleHit {
        let b1 = (u / abs_den).max(0.0);
        let b2 = (v / abs_den).max(0.0);
        let sum = b1 + b2;
        let (b1, b2) = if sum > 1.0 {
            (b1 / sum, b2 / sum)
        } else {
            (b1, b2)
        };
        TriangleHit { t, b1, b2 }
    }
}

/// Relative slack on the edge tests, as a fraction of the triangle's extent in barycentric
/// space (2^-18, about 30 ulps of a barycentric near 1). It closes the cracks a
/// non-watertight test leaves between triangles that share an edge or vertex (rounding can put
/// a ray aimed at a shared edge outside both), at the price of triangles overlapping their
/// neighbours by 4·10⁻⁶ of their size. It was 2^-12 once: a 0.17 m block face then reached
/// 40 µm past its edges, so rays skimming a convex corner a few µm above the adjacent face hit
/// it, and light-map texels along every convex edge came out 20–65% dark.
pub(crate) const EDGE_SLACK: f32 = 1.0 / 262_144.0;

/// The division-free distance test `t_num < abs_den · t_max` runs against t_max widened by
/// this, so that it never rejects a hit whose divided distance is below t_max (the exact
/// test after the division decides); otherwise a closer hit a few ulps below the current
/// one, on a coplanar triangle, could be lost depending on the order of the tests.
pub(crate) const T_MAX_WIDENING: f32 = 1.0 + 4.0 * f32::EPSILON;

/// What the Möller–Trumbore test needs of a triangle, computed once at build time.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PreparedTriangle {
    /// First vertex.
    pub v0: V3<f32>,
    /// v0 - v1 (the negated first edge).
    pub e01: V3<f32>,
    /// v2 - v0.
    pub e02: V3<f32>,
    /// (v1 - v0) × (v2 - v0): the unnormalised geometric normal, zero when degenerate.
    pub n: V3<f32>,
}

impl PreparedTriangle {
    pub fn new(tri: &Triangle) -> PreparedTriangle {
        let v0 = V3::from(tri.v0);
        let v1 = V3::from(tri.v1);
        let v2 = V3::from(tri.v2);
        let e1 = v1.sub(v0);
        let e02 = v2.sub(v0);
        PreparedTriangle {
            v0,
            e01: v0.sub(v1),
            e02,
            n: e1.cross(e02),
        }
    }

    /// True if some ray can hit it: finite vertices and a normal longer than its rounding
    /// error, |n| > 8ε |e1| |e2| (ε = 2^-23).
    pub fn is_hittable(&self) -> bool {
        let finite = |v: V3<f32>| v.x.is_finite() && v.y.is_finite() && v.z.is_finite();
        let len2 = |v: V3<f32>| v.dot(v);
        let min_sin = 8.0 * f32::EPSILON;
        finite(self.v0)
            && finite(self.e01)
            && finite(self.e02)
            && finite(self.n)
            && len2(self.n) > min_sin * min_sin * len2(self.e01) * len2(self.e02)
    }
}

/// Sign of a lane: ±1 (taking the sign bit of zeros).
pub(crate) trait Signum: Lane {
    fn signum_lane(self) -> Self;
}

impl Signum for f32 {
    #[inline(always)]
    fn signum_lane(self) -> f32 {
        self.signum()
    }
}

impl Signum for glam::Vec4 {
    #[inline(always)]
    fn signum_lane(self) -> glam::Vec4 {
        self.signum()
    }
}

/// The Möller–Trumbore quantities, all multiplied by the sign of the determinant so the
/// tests need no division: the hit is inside when `u, v >= 0` and `u + v <= abs_den`, at
/// distance `t_num / abs_den`.
pub(crate) struct MtQuantities<T> {
    /// b1 · |det|.
    pub u: T,
    /// b2 · |det|.
    pub v: T,
    /// t · |det|.
    pub t_num: T,
    /// |det| = |n · dir|.
    pub abs_den: T,
}

/// Möller–Trumbore with a precomputed normal (the formulation Embree uses): one cross
/// product and four dot products per triangle.
#[inline(always)]
pub(crate) fn moller_trumbore<T: Signum>(
    v0: V3<T>,
    e01: V3<T>,
    e02: V3<T>,
    n: V3<T>,
    org: V3<T>,
    dir: V3<T>,
) -> MtQuantities<T> {
    let c = v0.sub(org);
    let r = c.cross(dir);
    let den = n.dot(dir);
    let s = den.signum_lane();
    MtQuantities {
        u: r.dot(e02) * s,
        v: r.dot(e01) * s,
        t_num: c.dot(n) * s,
        abs_den: den * s,
    }
}
