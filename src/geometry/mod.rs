//! TEMPORARY brute-force stand-in with the agreed API; replaced by the geometry branch.
use glam::{Vec2, Vec3};

#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
}
impl Ray {
    pub fn new(origin: Vec3, dir: Vec3) -> Ray {
        Ray { origin, dir }
    }
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}
#[derive(Clone, Copy, Debug)]
pub struct Triangle {
    pub v0: Vec3,
    pub v1: Vec3,
    pub v2: Vec3,
}
impl Triangle {
    pub fn area(&self) -> f32 {
        0.5 * (self.v1 - self.v0).cross(self.v2 - self.v0).length()
    }
    pub fn normal(&self) -> Vec3 {
        (self.v1 - self.v0)
            .cross(self.v2 - self.v0)
            .normalize_or_zero()
    }
    pub fn surface_point(&self, b1: f32, b2: f32) -> SurfacePosition {
        let b0 = 1.0 - b1 - b2;
        let p = self.v0 * b0 + self.v1 * b1 + self.v2 * b2;
        let e = (self.v0 * b0).abs() + (self.v1 * b1).abs() + (self.v2 * b2).abs();
        SurfacePosition {
            p,
            error: e * 7.0 * f32::EPSILON,
        }
    }
    pub fn sample_uniform(u: Vec2) -> (f32, f32) {
        crate::math::sampling::uniform_triangle(u)
    }
}
#[derive(Clone, Copy, Debug)]
pub struct SurfacePosition {
    pub p: Vec3,
    pub error: Vec3,
}
impl SurfacePosition {
    pub fn spawn_origin(&self, n: Vec3, w: Vec3) -> Vec3 {
        let d = n.abs().dot(self.error) + 1e-6;
        let off = if w.dot(n) < 0.0 { -n * d } else { n * d };
        self.p + off
    }
    pub fn spawn_ray(&self, n: Vec3, w: Vec3) -> Ray {
        Ray::new(self.spawn_origin(n, w), w)
    }
    pub fn spawn_segment(
        &self,
        n: Vec3,
        target: Vec3,
        target_error: Vec3,
        target_n: Vec3,
    ) -> (Ray, f32) {
        let o = self.spawn_origin(n, target - self.p);
        let t = SurfacePosition {
            p: target,
            error: target_error,
        }
        .spawn_origin(target_n, o - target);
        let d = t - o;
        let len = d.length();
        (Ray::new(o, d / len), len * (1.0 - 1e-4))
    }
}
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub triangle: u32,
    pub b1: f32,
    pub b2: f32,
}
pub struct Bvh {
    tris: Vec<Triangle>,
}
impl Bvh {
    pub fn build(triangles: &[Triangle]) -> Bvh {
        Bvh {
            tris: triangles.to_vec(),
        }
    }
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }
    pub fn closest_hit(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut tm = t_max;
        for (i, t) in self.tris.iter().enumerate() {
            let e1 = t.v1 - t.v0;
            let e2 = t.v2 - t.v0;
            let p = ray.dir.cross(e2);
            let det = e1.dot(p);
            if det.abs() < 1e-20 {
                continue;
            }
            let inv = 1.0 / det;
            let s = ray.origin - t.v0;
            let b1 = s.dot(p) * inv;
            if !(0.0..=1.0).contains(&b1) {
                continue;
            }
            let q = s.cross(e1);
            let b2 = ray.dir.dot(q) * inv;
            if b2 < 0.0 || b1 + b2 > 1.0 {
                continue;
            }
            let tt = e2.dot(q) * inv;
            if tt > 0.0 && tt < tm {
                tm = tt;
                best = Some(Hit {
                    t: tt,
                    triangle: i as u32,
                    b1,
                    b2,
                });
            }
        }
        best
    }
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        self.closest_hit(ray, t_max).is_some()
    }
    pub fn memory_bytes(&self) -> usize {
        self.tris.len() * 36
    }
}
