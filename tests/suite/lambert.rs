//! Lambert's polygon form factor against closed forms.

use glam::DVec3;
use kiln::geometry::lambert::point_to_polygon;
use std::f64::consts::PI;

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
