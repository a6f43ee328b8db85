//! Shared by the geometry tests, the ray benchmark and the Embree comparison
//! (`examples/peer_rays.rs`): scene generators (Cornell box, a furnished interior, a large
//! terrain), camera and bounce rays, drawn with the fixtures' SplitMix64, and the timed
//! tracing loop.
#![allow(dead_code)] // each test or bench target uses its own part of this module

use glam::Vec3;
use kiln::geometry::{Bvh, Ray, Triangle};
use kiln_fixtures::SplitMix64;
use rayon::prelude::*;

/// Which BVH query a timed pass makes.
#[derive(Clone, Copy, Debug)]
pub enum Query {
    Closest,
    Occluded,
}

impl Query {
    pub fn name(self) -> &'static str {
        match self {
            Query::Closest => "closest",
            Query::Occluded => "occluded",
        }
    }
}

/// Traces all `rays` on `pool`, one BVH query per ray (0 < t < ∞), in chunks of 4096 rays;
/// returns the number of hits, so the work cannot be optimised away.
pub fn trace(pool: &rayon::ThreadPool, bvh: &Bvh, rays: &[Ray], query: Query) -> usize {
    pool.install(|| {
        rays.par_chunks(4096)
            .map(|chunk| {
                chunk
                    .iter()
                    .filter(|r| match query {
                        Query::Closest => bvh.closest_hit(r, f32::INFINITY).is_some(),
                        Query::Occluded => bvh.occluded(r, f32::INFINITY),
                    })
                    .count()
            })
            .sum()
    })
}

/// Two triangles of the quad a, b, c, d (corners in order); front is counter-clockwise.
pub fn quad(out: &mut Vec<Triangle>, a: Vec3, b: Vec3, c: Vec3, d: Vec3) {
    out.push(Triangle {
        v0: a,
        v1: b,
        v2: c,
    });
    out.push(Triangle {
        v0: a,
        v1: c,
        v2: d,
    });
}

/// An axis-aligned box as 12 triangles facing outwards.
pub fn cuboid(out: &mut Vec<Triangle>, lo: Vec3, hi: Vec3) {
    let p = |x: bool, y: bool, z: bool| {
        Vec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    let (f, t) = (false, true);
    quad(out, p(f, f, f), p(f, t, f), p(t, t, f), p(t, f, f)); // -z
    quad(out, p(f, f, t), p(t, f, t), p(t, t, t), p(f, t, t)); // +z
    quad(out, p(f, f, f), p(f, f, t), p(f, t, t), p(f, t, f)); // -x
    quad(out, p(t, f, f), p(t, t, f), p(t, t, t), p(t, f, t)); // +x
    quad(out, p(f, f, f), p(t, f, f), p(t, f, t), p(f, f, t)); // -y
    quad(out, p(f, t, f), p(f, t, t), p(t, t, t), p(t, t, f)); // +y
}

/// A `cols` × `rows` grid of quads over the parallelogram at `origin` spanned by `u`, `v`.
pub fn grid(out: &mut Vec<Triangle>, origin: Vec3, u: Vec3, v: Vec3, cols: usize, rows: usize) {
    let at =
        |i: usize, j: usize| origin + u * (i as f32 / cols as f32) + v * (j as f32 / rows as f32);
    for j in 0..rows {
        for i in 0..cols {
            quad(out, at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
        }
    }
}

/// A UV sphere with `stacks` × `slices` quads, facing outwards.
pub fn sphere(out: &mut Vec<Triangle>, centre: Vec3, radius: f32, stacks: usize, slices: usize) {
    let at = |i: usize, j: usize| {
        let theta = std::f32::consts::PI * i as f32 / stacks as f32;
        let phi = std::f32::consts::TAU * j as f32 / slices as f32;
        centre
            + radius
                * Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                )
    };
    for i in 0..stacks {
        for j in 0..slices {
            quad(out, at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
        }
    }
}

/// The measured Cornell box ([`kiln_fixtures::cornell`]) in metres, the light dropped 0.5 mm
/// below the ceiling: 36 triangles facing into the box.
pub fn cornell_box() -> Vec<Triangle> {
    use kiln_fixtures::cornell::{
        quad_m, BACK_WALL, CEILING, FLOOR, LEFT_WALL, LIGHT, RIGHT_WALL, SHORT_BLOCK, TALL_BLOCK,
    };
    let room = [FLOOR, LIGHT, CEILING, BACK_WALL, RIGHT_WALL, LEFT_WALL];
    let mut out = Vec::new();
    for q in room.iter().chain(&SHORT_BLOCK).chain(&TALL_BLOCK) {
        let [a, b, c, d] = quad_m(q);
        quad(&mut out, a, b, c, d);
    }
    out
}

/// Camera of the Cornell box: position and view direction (metres), vertical field of view.
pub fn cornell_camera() -> (Vec3, Vec3, f32) {
    use kiln_fixtures::cornell::{camera_yfov, mm, CAMERA_MM};
    (mm(CAMERA_MM), Vec3::Z, camera_yfov())
}

/// A furnished room of about 57k triangles (20 × 4 × 20 units): subdivided walls, floor and
/// ceiling facing inwards, 300 boxes (tables, shelves, crates) and 26 tessellated spheres.
pub fn interior(seed: u64) -> Vec<Triangle> {
    let mut rng = SplitMix64::new(seed);
    let mut out = Vec::new();
    let (w, h) = (20.0, 4.0);
    let n = 32;
    // Room shell, normals inwards.
    grid(&mut out, Vec3::ZERO, Vec3::Z * w, Vec3::X * w, n, n); // floor
    grid(&mut out, Vec3::Y * h, Vec3::X * w, Vec3::Z * w, n, n); // ceiling
    grid(&mut out, Vec3::ZERO, Vec3::X * w, Vec3::Y * h, n, n); // z = 0
    grid(&mut out, Vec3::Z * w, Vec3::Y * h, Vec3::X * w, n, n); // z = w
    grid(&mut out, Vec3::ZERO, Vec3::Y * h, Vec3::Z * w, n, n); // x = 0
    grid(&mut out, Vec3::X * w, Vec3::Z * w, Vec3::Y * h, n, n); // x = w
    for _ in 0..300 {
        let size = Vec3::new(
            rng.range(0.2, 2.0),
            rng.range(0.1, 2.5),
            rng.range(0.2, 2.0),
        );
        let lo = rng.in_box(Vec3::new(0.1, 0.0, 0.1), Vec3::new(w - 2.1, 1.0, w - 2.1));
        let lo = Vec3::new(lo.x, if rng.next_f32() < 0.7 { 0.0 } else { lo.y }, lo.z);
        cuboid(&mut out, lo, lo + size);
    }
    for _ in 0..26 {
        let r = rng.range(0.2, 0.8);
        let c = rng.in_box(Vec3::new(1.0, r, 1.0), Vec3::new(w - 1.0, h - r, w - 1.0));
        sphere(&mut out, c, r, 24, 32);
    }
    out
}

/// A point and view direction inside [`interior`] looking across the room.
pub const INTERIOR_CAMERA: (Vec3, Vec3, f32) =
    (Vec3::new(1.0, 1.7, 1.0), Vec3::new(0.7, -0.1, 0.7), 1.2);

/// About a million triangles: a 600 × 600 displaced terrain (720k triangles) with 20 000
/// boxes standing on it (240k).
pub fn terrain(seed: u64) -> Vec<Triangle> {
    let mut rng = SplitMix64::new(seed);
    let n = 600;
    let size = 1000.0;
    let height = |x: f32, z: f32| {
        20.0 * (x * 0.013).sin() * (z * 0.011).cos()
            + 6.0 * (x * 0.051 + 1.0).sin() * (z * 0.047 + 2.0).sin()
            + 1.5 * (x * 0.23).cos() * (z * 0.19).sin()
    };
    let at = |i: usize, j: usize| {
        let (x, z) = (i as f32 * size / n as f32, j as f32 * size / n as f32);
        Vec3::new(x, height(x, z), z)
    };
    let mut out = Vec::with_capacity(2 * n * n + 12 * 20_000);
    for j in 0..n {
        for i in 0..n {
            quad(
                &mut out,
                at(i, j),
                at(i, j + 1),
                at(i + 1, j + 1),
                at(i + 1, j),
            );
        }
    }
    for _ in 0..20_000 {
        let (x, z) = (rng.range(0.0, size - 10.0), rng.range(0.0, size - 10.0));
        let s = Vec3::new(
            rng.range(1.0, 10.0),
            rng.range(2.0, 30.0),
            rng.range(1.0, 10.0),
        );
        let lo = Vec3::new(x, height(x, z) - 2.0, z);
        cuboid(&mut out, lo, lo + s);
    }
    out
}

/// Camera above [`terrain`], looking across it.
pub const TERRAIN_CAMERA: (Vec3, Vec3, f32) = (
    Vec3::new(100.0, 80.0, 100.0),
    Vec3::new(0.7, -0.25, 0.7),
    1.0,
);

/// `width` × `height` pinhole camera rays (row by row) from `eye` along `forward`, with
/// vertical field of view `fov` radians.
pub fn camera_rays(camera: (Vec3, Vec3, f32), width: usize, height: usize) -> Vec<Ray> {
    let (eye, forward, fov) = camera;
    let f = forward.normalize();
    let right = f.cross(Vec3::Y).normalize();
    let up = right.cross(f);
    let half = (fov * 0.5).tan();
    let aspect = width as f32 / height as f32;
    let mut rays = Vec::with_capacity(width * height);
    for j in 0..height {
        for i in 0..width {
            let sx = (2.0 * (i as f32 + 0.5) / width as f32 - 1.0) * half * aspect;
            let sy = (1.0 - 2.0 * (j as f32 + 0.5) / height as f32) * half;
            rays.push(Ray::new(eye, (f + right * sx + up * sy).normalize()));
        }
    }
    rays
}

/// `count` cosine-distributed rays leaving uniformly chosen points of random triangles
/// on their front side (the scene generators face their surfaces into the open), spawned
/// with the surface's error bound.
pub fn bounce_rays(triangles: &[Triangle], count: usize, seed: u64) -> Vec<Ray> {
    let mut rng = SplitMix64::new(seed);
    let mut rays = Vec::with_capacity(count);
    while rays.len() < count {
        let tri = &triangles[rng.below(triangles.len())];
        let n = tri.normal();
        if n == Vec3::ZERO {
            continue;
        }
        let (b1, b2) = kiln::math::sampling::uniform_triangle(rng.next_vec2());
        let w = rng.cosine_about(n);
        rays.push(tri.surface_point(b1, b2).spawn_ray(n, w));
    }
    rays
}
