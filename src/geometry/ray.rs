//! Rays.

use glam::Vec3;

/// A ray: origin and unit direction, in scene units.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Where the ray starts (scene units).
    pub origin: Vec3,
    /// Unit direction of travel; `t` along the ray is then a distance in scene units.
    pub dir: Vec3,
}

impl Ray {
    /// A ray from `origin` along `dir`, which the caller has normalised.
    pub fn new(origin: Vec3, dir: Vec3) -> Ray {
        debug_assert!(
            (dir.length_squared() - 1.0).abs() < 1e-3,
            "ray direction {dir} is not unit length"
        );
        Ray { origin, dir }
    }

    /// The point at distance `t` along the ray.
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}
