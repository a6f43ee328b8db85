//! Points on surfaces with floating-point error bounds, and rays spawned from them that
//! cannot re-hit the surface they leave (pbrt-v4's `OffsetRayOrigin` and `SpawnRayTo`).

use glam::Vec3;

use super::ray::Ray;

/// pbrt's γ(n) = nε / (1 − nε), ε = 2^-24 (half an ulp of 1): a bound on the relative error
/// of n chained single-precision operations.
pub const fn gamma(n: i32) -> f32 {
    let ne = n as f32 * (f32::EPSILON * 0.5);
    ne / (1.0 - ne)
}

/// Fraction of a shadow segment's length kept at its far end: the target's plane may be met
/// a few ulps before the offset end point after normalising the direction and dividing in
/// the triangle test (each a few ulps of the length); 16 ε covers them.
const SEGMENT_KEEP: f32 = 1.0 - 16.0 * f32::EPSILON;

/// A world-space point with a conservative per-axis absolute error bound (metres or scene units).
#[derive(Clone, Copy, Debug)]
pub struct SurfacePosition {
    /// The computed point.
    pub p: Vec3,
    /// Per-axis bound on |p − exact point| (scene units).
    pub error: Vec3,
}

impl SurfacePosition {
    /// Ray origin offset off the surface (geometric normal n, either side) towards direction w,
    /// pbrt's OffsetRayOrigin: by dot(|n|, error) along ±n, then rounded outward.
    pub fn spawn_origin(&self, n: Vec3, w: Vec3) -> Vec3 {
        offset_ray_origin(self.p, self.error, n, w)
    }

    /// A ray leaving the surface in unit direction w.
    pub fn spawn_ray(&self, n: Vec3, w: Vec3) -> Ray {
        Ray::new(self.spawn_origin(n, w), w)
    }

    /// A shadow-ray segment from this surface point towards `target` (another SurfacePosition
    /// with its own normal, or a light position with zero error and normal): returns the ray
    /// and the t_max to test occlusion up to, both ends offset so neither surface occludes
    /// itself.
    ///
    /// When the two offset ends coincide the direction is arbitrary and t_max is 0.
    pub fn spawn_segment(
        &self,
        n: Vec3,
        target: Vec3,
        target_error: Vec3,
        target_n: Vec3,
    ) -> (Ray, f32) {
        let from = self.spawn_origin(n, target - self.p);
        let to = offset_ray_origin(target, target_error, target_n, from - target);
        let d = to - from;
        let length = d.length();
        let dir = if length > 0.0 { d / length } else { n };
        let dir = if dir.length_squared() > 0.0 {
            dir
        } else {
            Vec3::Z
        };
        (Ray::new(from, dir), length * SEGMENT_KEEP)
    }
}

/// pbrt-v4's OffsetRayOrigin for a point `p` with per-axis error `error` on a surface of
/// normal `n`: moves by `dot(|n|, error)` along the side of `n` that `w` points to, then one
/// ulp further away on every axis moved.
fn offset_ray_origin(p: Vec3, error: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let d = n.abs().dot(error);
    let offset = if w.dot(n) < 0.0 { -d * n } else { d * n };
    let po = p + offset;
    let round_away = |po: f32, off: f32| {
        if off > 0.0 {
            po.next_up()
        } else if off < 0.0 {
            po.next_down()
        } else {
            po
        }
    };
    Vec3::new(
        round_away(po.x, offset.x),
        round_away(po.y, offset.y),
        round_away(po.z, offset.z),
    )
}
