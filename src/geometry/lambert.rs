//! Lambert's closed form for the form factor from a differential area to a polygon: the
//! unoccluded kernel of both radiosity form-factor methods (the hemicube's delta form factors
//! and the ray-cast estimator), and the exact unoccluded irradiance from an emitting polygon
//! that direct lighting scales by a stochastic visibility ratio.

use super::clip::clip_to_half_space;
use glam::DVec3;
use std::f64::consts::PI;

/// Most vertices a polygon may have after clipping (a triangle clipped by two planes has at
/// most five).
pub const MAX_CLIPPED: usize = 9;

/// Form factor from a differential area at `p` with unit normal `n` to the planar polygon
/// `polygon` (either winding), ignoring occlusion: F = 1/(2π) |Σ_k θ_k n·Γ̂_k|, where θ_k is
/// the angle the edge k subtends at `p` and Γ̂_k the unit normal of the plane through `p` and
/// that edge. The part of the polygon below the plane of `n` is clipped away first.
///
/// # Panics
/// As [`clip_polygon`].
pub fn point_to_polygon(p: DVec3, n: DVec3, polygon: &[DVec3]) -> f64 {
    clip_polygon(p, &[n], polygon).map_or(0.0, |c| relative_form_factor(n, c.vertices()))
}

/// A polygon relative to a receiving point, clipped to the half-spaces above some planes
/// through that point.
#[derive(Clone, Copy, Debug)]
pub struct ClippedPolygon {
    /// Vertices relative to the receiving point, in the input's winding; `count` are used.
    pub vertices: [DVec3; MAX_CLIPPED],
    pub count: usize,
}

impl ClippedPolygon {
    /// The used vertices.
    pub fn vertices(&self) -> &[DVec3] {
        &self.vertices[..self.count]
    }
}

/// `polygon` relative to `p`, clipped to the half-spaces `(x − p)·c ≥ 0` of every normal `c`
/// in `clip` (Sutherland–Hodgman: at most one more vertex per plane). `None` when less than a
/// triangle is left.
///
/// # Panics
/// In debug builds, if the clipped polygon could exceed its fixed capacity (a triangle may be
/// clipped by up to six planes, a quad by five).
pub fn clip_polygon(p: DVec3, clip: &[DVec3], polygon: &[DVec3]) -> Option<ClippedPolygon> {
    let mut a = [DVec3::ZERO; MAX_CLIPPED];
    let mut count = polygon.len();
    debug_assert!(
        count + clip.len() <= MAX_CLIPPED,
        "polygon too large to clip"
    );
    for (k, v) in polygon.iter().enumerate() {
        a[k] = *v - p;
    }
    for c in clip {
        // A plane that no vertex lies below leaves the polygon as it is (the common case: an
        // emitter wholly above the receiver's horizon).
        if !a[..count].iter().all(|v| v.dot(*c) >= 0.0) {
            let mut b = [DVec3::ZERO; MAX_CLIPPED];
            count = clip_to_half_space(&a[..count], &mut b, |v| v.dot(*c));
            a = b;
        }
        if count < 3 {
            return None;
        }
    }
    Some(ClippedPolygon { vertices: a, count })
}

/// Lambert's sum for a polygon given relative to the receiving point and lying above the
/// plane of `n`: (1/π)∫ n·ω dω over the directions ω towards it.
pub fn relative_form_factor(n: DVec3, vertices: &[DVec3]) -> f64 {
    let mut sum = 0.0;
    for k in 0..vertices.len() {
        let (u, v) = (vertices[k], vertices[(k + 1) % vertices.len()]);
        let cross = u.cross(v);
        let len = cross.length();
        if len == 0.0 {
            continue;
        }
        // θ from atan2 stays accurate for nearly parallel and nearly opposite vectors.
        let theta = len.atan2(u.dot(v));
        sum += theta * cross.dot(n) / len;
    }
    (sum / (2.0 * PI)).abs()
}
