//! Lambert's closed form for the form factor from a differential area to a polygon, the
//! unoccluded kernel of both form-factor methods (the hemicube's delta form factors and the
//! ray-cast estimator).

use glam::DVec3;
use std::f64::consts::PI;

/// Form factor from a differential area at `p` with unit normal `n` to the planar polygon
/// `polygon` (either winding), ignoring occlusion: F = 1/(2π) |Σ_k θ_k n·Γ̂_k|, where θ_k is
/// the angle the edge k subtends at `p` and Γ̂_k the unit normal of the plane through `p` and
/// that edge. The part of the polygon below the plane of `n` is clipped away first.
pub fn point_to_polygon(p: DVec3, n: DVec3, polygon: &[DVec3]) -> f64 {
    // Relative vertices, clipped to the half-space above the tangent plane (Sutherland-
    // Hodgman against one plane: at most one more vertex than the input).
    let mut clipped = [DVec3::ZERO; 8];
    let mut count = 0;
    let m = polygon.len();
    debug_assert!(m <= 7, "point_to_polygon takes at most 7 vertices");
    for k in 0..m {
        let a = polygon[k] - p;
        let b = polygon[(k + 1) % m] - p;
        let (da, db) = (a.dot(n), b.dot(n));
        if da >= 0.0 {
            clipped[count] = a;
            count += 1;
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            clipped[count] = a + (b - a) * t;
            count += 1;
        }
    }
    if count < 3 {
        return 0.0;
    }
    let mut sum = 0.0;
    for k in 0..count {
        let a = clipped[k];
        let b = clipped[(k + 1) % count];
        let (la, lb) = (a.length(), b.length());
        if la == 0.0 || lb == 0.0 {
            continue;
        }
        let cross = a.cross(b);
        let len = cross.length();
        if len == 0.0 {
            continue;
        }
        // θ from atan2 stays accurate for nearly parallel and nearly opposite vectors.
        let theta = len.atan2(a.dot(b));
        sum += theta * cross.dot(n) / len;
    }
    (sum / (2.0 * PI)).abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_like_polygon_matches_closed_form() {
        // Differential area to a coaxial disc of radius R at height h: R²/(R² + h²).
        let (r, h) = (0.7, 1.3);
        let k = 720;
        let poly: Vec<DVec3> = (0..k)
            .map(|i| {
                let a = 2.0 * PI * i as f64 / k as f64;
                DVec3::new(r * a.cos(), r * a.sin(), h)
            })
            .collect();
        // Use triangles of the fan so the polygon size limit holds.
        let mut f = 0.0;
        for i in 0..k {
            f += point_to_polygon(
                DVec3::ZERO,
                DVec3::Z,
                &[DVec3::new(0.0, 0.0, h), poly[i], poly[(i + 1) % k]],
            );
        }
        let exact = r * r / (r * r + h * h);
        assert!((f - exact).abs() < 1e-4 * exact, "{f} vs {exact}");
    }

    #[test]
    fn whole_hemisphere_is_one() {
        // A huge square far above covers (almost) the whole hemisphere.
        let s = 1e4;
        let sq = [
            DVec3::new(-s, -s, 1.0),
            DVec3::new(s, -s, 1.0),
            DVec3::new(s, s, 1.0),
            DVec3::new(-s, s, 1.0),
        ];
        let f = point_to_polygon(DVec3::ZERO, DVec3::Z, &sq);
        assert!((f - 1.0).abs() < 1e-3, "{f}");
    }
}
