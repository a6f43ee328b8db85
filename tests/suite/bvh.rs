//! BVH queries against brute force, and rays spawned from surfaces against their own
//! triangles, on random soups, closed boxes and contact geometry at several scales.

use crate::geometry_support::{bounce_rays, cuboid, interior, quad};
use glam::{Vec2, Vec3};
use kiln::geometry::{Bvh, Hit, Ray, Triangle};
use kiln_fixtures::SplitMix64;
use proptest::prelude::*;

/// Closest hit by testing every triangle: the oracle for the BVH.
fn brute_closest(tris: &[Triangle], ray: &Ray, t_max: f32) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    for (i, tri) in tris.iter().enumerate() {
        let limit = best.map_or(t_max, |h| h.t);
        if let Some(h) = tri.intersect(ray, limit) {
            best = Some(Hit {
                t: h.t,
                triangle: i as u32,
                b1: h.b1,
                b2: h.b2,
            });
        }
    }
    best
}

/// Asserts the BVH agrees with brute force on `ray`: same distance bit for bit, and the
/// same triangle unless another one is hit at exactly that distance.
fn check_against_brute(bvh: &Bvh, tris: &[Triangle], ray: &Ray, t_max: f32) {
    let expected = brute_closest(tris, ray, t_max);
    let got = bvh.closest_hit(ray, t_max);
    match (expected, got) {
        (None, None) => {}
        (Some(e), Some(g)) => {
            assert_eq!(e.t, g.t, "distance differs for {ray:?}: {e:?} vs {g:?}");
            let g_own = tris[g.triangle as usize].intersect(ray, f32::INFINITY);
            assert_eq!(
                g_own.map(|h| h.t),
                Some(g.t),
                "reported triangle is not hit there"
            );
            assert_eq!(g_own.map(|h| (h.b1, h.b2)), Some((g.b1, g.b2)));
        }
        _ => panic!("closest hit differs for {ray:?} t_max {t_max}: {expected:?} vs {got:?}"),
    }
    assert_eq!(
        bvh.occluded(ray, t_max),
        expected.is_some(),
        "occlusion differs for {ray:?}"
    );
}

/// A soup of `count` random triangles of size about `size` in a cube of side `extent`
/// centred at `centre`, with degenerate ones mixed in: repeated vertices, exactly collinear
/// vertices, and zero-area slivers.
fn soup(rng: &mut SplitMix64, count: usize, extent: f32, size: f32, centre: Vec3) -> Vec<Triangle> {
    let half = Vec3::splat(extent * 0.5);
    (0..count)
        .map(|_| {
            let v0 = centre + rng.in_box(-half, half);
            let d1 = rng.unit_vector() * size * rng.range(0.1, 1.0);
            let d2 = rng.unit_vector() * size * rng.range(0.1, 1.0);
            match rng.below(10) {
                0 => Triangle {
                    v0,
                    v1: v0,
                    v2: v0 + d2,
                },
                1 => Triangle {
                    v0,
                    v1: v0 + d1,
                    v2: v0 + d1 * 2.0,
                },
                2 => Triangle { v0, v1: v0, v2: v0 },
                _ => Triangle {
                    v0,
                    v1: v0 + d1,
                    v2: v0 + d2,
                },
            }
        })
        .collect()
}

/// True unless a sliver: the sine of the angle between its edges at v0 is at least 1e-3.
/// On slivers Möller–Trumbore's barycentrics and the rounded normal's direction are too
/// noisy for the checks below (the hit itself is still found, as brute force shows).
fn well_shaped(tri: &Triangle) -> bool {
    let (e1, e2) = (tri.v1 - tri.v0, tri.v2 - tri.v0);
    e1.cross(e2).length() >= 1e-3 * e1.length() * e2.length()
}

/// A random ray from somewhere in or around the soup, and a t_max (sometimes infinite).
fn random_query(rng: &mut SplitMix64, extent: f32, centre: Vec3) -> (Ray, f32) {
    let half = Vec3::splat(extent * 0.75);
    let ray = Ray::new(centre + rng.in_box(-half, half), rng.unit_vector());
    let t_max = if rng.next_f32() < 0.5 {
        f32::INFINITY
    } else {
        rng.range(0.0, extent)
    };
    (ray, t_max)
}

#[test]
fn empty_bvh_never_hits() {
    let bvh = Bvh::build(&[]);
    assert_eq!(bvh.triangle_count(), 0);
    assert!(bvh.bounds().is_empty());
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    assert_eq!(bvh.closest_hit(&ray, f32::INFINITY), None);
    assert!(!bvh.occluded(&ray, f32::INFINITY));
}

#[test]
fn single_triangle_hit_has_distance_and_barycentrics() {
    let tri = Triangle {
        v0: Vec3::new(0.0, 0.0, 0.0),
        v1: Vec3::new(1.0, 0.0, 0.0),
        v2: Vec3::new(0.0, 1.0, 0.0),
    };
    let bvh = Bvh::build(&[tri]);
    assert_eq!(bvh.triangle_count(), 1);
    let from_front = Ray::new(Vec3::new(0.25, 0.5, 2.0), -Vec3::Z);
    let hit = bvh.closest_hit(&from_front, f32::INFINITY).unwrap();
    assert_eq!(hit.triangle, 0);
    assert!(
        (hit.t - 2.0).abs() < 1e-6 && (hit.b1 - 0.25).abs() < 1e-6 && (hit.b2 - 0.5).abs() < 1e-6
    );
    let from_back = Ray::new(Vec3::new(0.25, 0.5, -2.0), Vec3::Z);
    assert!(
        bvh.closest_hit(&from_back, f32::INFINITY).is_some(),
        "back faces are hit"
    );
    assert_eq!(
        bvh.closest_hit(&from_front, 2.0),
        None,
        "t_max is exclusive"
    );
    assert!(bvh.occluded(&from_front, 2.1));
    let beside = Ray::new(Vec3::new(0.75, 0.5, 2.0), -Vec3::Z);
    assert_eq!(bvh.closest_hit(&beside, f32::INFINITY), None);
}

#[test]
fn random_soups_match_brute_force() {
    for (seed, &count) in [0usize, 1, 2, 3, 7, 40, 300, 3000].iter().enumerate() {
        for scale in [1e-3f32, 1.0, 1e3] {
            let mut rng = SplitMix64::new(seed as u64 * 31 + 7);
            let extent = 10.0 * scale;
            let centre = Vec3::new(3.0, -2.0, 1.0) * scale;
            let size = extent / (count.max(1) as f32).cbrt();
            let tris = soup(&mut rng, count, extent, size, centre);
            let bvh = Bvh::build(&tris);
            assert_eq!(bvh.triangle_count(), count);
            for _ in 0..2000 {
                let (ray, t_max) = random_query(&mut rng, extent, centre);
                check_against_brute(&bvh, &tris, &ray, t_max);
            }
        }
    }
}

/// Rays leaving the surfaces of a furnished room (axis-aligned, with boxes standing on the
/// floor and coplanar faces) agree with brute force; this caught hits in the edge slack
/// falling outside unpadded triangle boxes.
#[test]
fn interior_bounce_rays_match_brute_force() {
    let tris = interior(1);
    let bvh = Bvh::build(&tris);
    for ray in bounce_rays(&tris, 1500, 3) {
        check_against_brute(&bvh, &tris, &ray, f32::INFINITY);
    }
}

#[test]
fn hits_lie_on_the_ray_and_the_triangle() {
    let mut rng = SplitMix64::new(5);
    let tris = soup(&mut rng, 500, 10.0, 2.0, Vec3::ZERO);
    let bvh = Bvh::build(&tris);
    let mut hits = 0;
    for _ in 0..5000 {
        let (ray, t_max) = random_query(&mut rng, 10.0, Vec3::ZERO);
        if let Some(h) = bvh.closest_hit(&ray, t_max) {
            if !well_shaped(&tris[h.triangle as usize]) {
                continue;
            }
            hits += 1;
            let on_triangle = tris[h.triangle as usize].surface_point(h.b1, h.b2).p;
            // Within the edge slack (2^-12 of the triangle, whose edges are up to 2 long) of
            // the ray, as barycentrics outside the triangle are clamped onto it.
            let off = (on_triangle - ray.at(h.t)).length();
            assert!(off < 1e-3, "{h:?} {off} off the ray");
            assert!(h.b1 >= 0.0 && h.b2 >= 0.0 && h.b1 + h.b2 <= 1.0);
        }
    }
    assert!(hits > 300, "only {hits} hits: the test scene is too sparse");
}

#[test]
fn degenerate_triangles_are_never_hit() {
    let degenerate = [
        Triangle {
            v0: Vec3::ZERO,
            v1: Vec3::ZERO,
            v2: Vec3::ZERO,
        },
        Triangle {
            v0: Vec3::ZERO,
            v1: Vec3::ONE,
            v2: Vec3::ONE * 2.0,
        },
        Triangle {
            v0: Vec3::X,
            v1: Vec3::X,
            v2: Vec3::Y,
        },
        Triangle {
            v0: Vec3::splat(f32::NAN),
            v1: Vec3::X,
            v2: Vec3::Y,
        },
    ];
    let bvh = Bvh::build(&degenerate);
    assert_eq!(bvh.triangle_count(), 4);
    let mut rng = SplitMix64::new(11);
    for _ in 0..2000 {
        let target = rng.in_box(Vec3::splat(-0.1), Vec3::splat(2.1));
        let origin = target + rng.unit_vector() * 3.0;
        let ray = Ray::new(origin, (target - origin).normalize());
        assert_eq!(bvh.closest_hit(&ray, f32::INFINITY), None);
    }
}

#[test]
fn many_coincident_triangles_build_and_hit() {
    let tri = Triangle {
        v0: Vec3::ZERO,
        v1: Vec3::X,
        v2: Vec3::Y,
    };
    // obvhs's PLOC merges identical boxes a few pairs per pass (every candidate ties), so its
    // build time grows as n²: 20 000 copies took 35 s, 5 000 take about 2 s.
    let tris = vec![tri; 5_000];
    let bvh = Bvh::build(&tris);
    let hit = bvh
        .closest_hit(&Ray::new(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z), f32::INFINITY)
        .unwrap();
    assert_eq!(hit.t, 1.0);
}

/// Rays leaving random points of random triangles (both sides, cosine and grazing
/// directions) must never hit the triangle they leave.
fn assert_no_self_hits(scale: f32, offset: Vec3, seed: u64) {
    let mut rng = SplitMix64::new(seed);
    let extent = 10.0 * scale;
    let tris = soup(&mut rng, 2000, extent, extent * 0.2, offset);
    let bvh = Bvh::build(&tris);
    let mut tested = 0;
    for (i, tri) in tris.iter().enumerate() {
        let n = tri.normal();
        if n == Vec3::ZERO || !well_shaped(tri) {
            continue;
        }
        for _ in 0..20 {
            let (b1, b2) = kiln::math::sampling::uniform_triangle(rng.next_vec2());
            let side = if rng.next_f32() < 0.5 { n } else { -n };
            let w = if rng.next_f32() < 0.2 {
                // Grazing: almost in the plane.
                let (t, _) = side.any_orthonormal_pair();
                (t + side * 1e-4).normalize()
            } else {
                rng.cosine_about(side)
            };
            let ray = tri.surface_point(b1, b2).spawn_ray(n, w);
            if let Some(h) = bvh.closest_hit(&ray, f32::INFINITY) {
                assert_ne!(h.triangle as usize, i, "self-hit at t {} from {ray:?}", h.t);
            }
            assert!(tri.intersect(&ray, f32::INFINITY).is_none());
            tested += 1;
        }
    }
    assert!(tested > 20_000);
}

#[test]
fn spawned_rays_never_rehit_their_triangle() {
    assert_no_self_hits(1.0, Vec3::ZERO, 1);
    assert_no_self_hits(1e-3, Vec3::ZERO, 2);
    assert_no_self_hits(1e3, Vec3::ZERO, 3);
    assert_no_self_hits(1.0, Vec3::new(1e4, -3e3, 5e2), 4);
    assert_no_self_hits(1e-3, Vec3::new(2.0, 1.0, -7.0), 5);
}

/// Two triangles facing each other, and the segment between random points of them.
#[test]
fn shadow_segments_between_surfaces_are_clear() {
    for scale in [1e-3f32, 1.0, 1e3] {
        let mut rng = SplitMix64::new(9);
        let a = Triangle {
            v0: Vec3::new(0.0, 0.0, 0.0) * scale,
            v1: Vec3::new(1.0, 0.0, 0.0) * scale,
            v2: Vec3::new(0.0, 0.0, 1.0) * scale,
        };
        let b = Triangle {
            v0: Vec3::new(0.0, 1.0, 0.0) * scale,
            v1: Vec3::new(1.0, 1.0, 0.0) * scale,
            v2: Vec3::new(0.0, 1.3, 1.0) * scale,
        };
        let bvh = Bvh::build(&[a, b]);
        for _ in 0..20_000 {
            let (a1, a2) = kiln::math::sampling::uniform_triangle(rng.next_vec2());
            let (c1, c2) = kiln::math::sampling::uniform_triangle(rng.next_vec2());
            let pa = a.surface_point(a1, a2);
            let pb = b.surface_point(c1, c2);
            let (ray, t_max) = pa.spawn_segment(a.normal(), pb.p, pb.error, b.normal());
            assert!(
                !bvh.occluded(&ray, t_max),
                "segment occluded at scale {scale}"
            );
            // To a point light with no error and no surface.
            let light = Vec3::new(0.3, 0.5, 0.3) * scale;
            let (ray, t_max) = pa.spawn_segment(a.normal(), light, Vec3::ZERO, Vec3::ZERO);
            assert!(!bvh.occluded(&ray, t_max));
            assert!((ray.at(t_max) - light).length() < 1e-5 * scale);
        }
    }
}

/// A closed unit box (inward or outward faces alike) scaled by `scale`.
fn closed_box(scale: f32) -> Vec<Triangle> {
    let mut tris = Vec::new();
    cuboid(&mut tris, Vec3::ZERO, Vec3::splat(scale));
    tris
}

/// Rays from inside a closed box aimed exactly at its corners, edges and the diagonals of
/// its faces (where two triangles share an edge) must hit it: no leaks through cracks.
#[test]
fn rays_at_corners_and_edges_of_a_closed_box_hit() {
    for scale in [1e-3f32, 1.0, 1e3] {
        let tris = closed_box(scale);
        let bvh = Bvh::build(&tris);
        let mut rng = SplitMix64::new(21);
        let mut targets = Vec::new();
        for i in 0..8 {
            targets.push(Vec3::new(
                (i & 1) as f32,
                ((i >> 1) & 1) as f32,
                (i >> 2) as f32,
            ));
        }
        for _ in 0..2000 {
            let s = rng.next_f32();
            let (a, b) = (rng.below(2) as f32, rng.below(2) as f32);
            targets
                .push([Vec3::new(s, a, b), Vec3::new(a, s, b), Vec3::new(a, b, s)][rng.below(3)]);
            // Face diagonals: where the quads are split.
            targets.push(Vec3::new(s, s, a));
            targets.push(Vec3::new(a, s, s));
            targets.push(Vec3::new(s, a, s));
        }
        for target in targets {
            for _ in 0..4 {
                let origin = rng.in_box(Vec3::splat(0.01), Vec3::splat(0.99)) * scale;
                let target = target * scale;
                let ray = Ray::new(origin, (target - origin).normalize());
                let hit = bvh.closest_hit(&ray, f32::INFINITY);
                assert!(hit.is_some(), "leak at scale {scale} towards {target}");
                let expected = (target - origin).length();
                assert!((hit.unwrap().t - expected).abs() < 1e-4 * scale);
            }
        }
    }
}

/// A floor and a wall meeting at a right angle: rays from the floor very close to the wall
/// must hit the wall, however small the gap, at every scene scale.
#[test]
fn rays_from_right_angle_junctions_hit_the_adjacent_wall() {
    for scale in [1e-3f32, 1.0, 1e3] {
        let mut tris = Vec::new();
        let s = scale;
        // Floor y = 0 over x, z in [0, 1]; wall x = 1 over y, z in [0, 1].
        quad(
            &mut tris,
            Vec3::ZERO,
            Vec3::new(0.0, 0.0, s),
            Vec3::new(s, 0.0, s),
            Vec3::new(s, 0.0, 0.0),
        );
        quad(
            &mut tris,
            Vec3::new(s, 0.0, 0.0),
            Vec3::new(s, 0.0, s),
            Vec3::new(s, s, s),
            Vec3::new(s, s, 0.0),
        );
        let bvh = Bvh::build(&tris);
        let floor = tris[0];
        let mut rng = SplitMix64::new(33);
        for gap in [1e-2f32, 1e-4, 1e-6] {
            for _ in 0..500 {
                // A floor point `gap` (relative to the scene) from the wall.
                let z = rng.range(0.1, 0.9) * s;
                let target = Vec3::new(s * (1.0 - gap), 0.0, z);
                let (b1, b2) = barycentrics_of(&floor, target);
                let p = floor.surface_point(b1, b2);
                let up = rng.range(0.0, 1.0);
                let w = Vec3::new(1.0, up, rng.range(-0.5, 0.5)).normalize();
                let ray = p.spawn_ray(Vec3::Y, w);
                let hit = bvh
                    .closest_hit(&ray, f32::INFINITY)
                    .unwrap_or_else(|| panic!("missed the wall at gap {gap} scale {scale}"));
                assert!(hit.triangle >= 2, "hit the floor it left: {hit:?}");
                assert!(hit.t < 3.0 * gap * s, "hit at {} for gap {gap}", hit.t);
                assert!(bvh.occluded(&ray, f32::INFINITY));
            }
        }
        // A ray grazing the corner: leaving the floor almost parallel to it, towards the
        // crease, must stop at the wall rather than slip under it.
        for _ in 0..500 {
            let z = rng.range(0.1, 0.9) * s;
            let (b1, b2) = barycentrics_of(&floor, Vec3::new(s * 0.5, 0.0, z));
            let ray = floor
                .surface_point(b1, b2)
                .spawn_ray(Vec3::Y, Vec3::new(1.0, 1e-7, 0.0).normalize());
            let hit = bvh
                .closest_hit(&ray, f32::INFINITY)
                .expect("grazing ray leaked");
            assert!(hit.triangle >= 2);
        }
    }
}

/// Barycentrics (b1, b2) of point `p` in the plane of `tri`.
fn barycentrics_of(tri: &Triangle, p: Vec3) -> (f32, f32) {
    let (e1, e2, d) = (tri.v1 - tri.v0, tri.v2 - tri.v0, p - tri.v0);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d1, d2) = (d.dot(e1), d.dot(e2));
    let det = d11 * d22 - d12 * d12;
    ((d22 * d1 - d12 * d2) / det, (d11 * d2 - d12 * d1) / det)
}

#[test]
fn bounds_cover_hittable_triangles() {
    let tris = closed_box(2.0);
    let b = Bvh::build(&tris).bounds();
    assert_eq!((b.min, b.max), (Vec3::ZERO, Vec3::splat(2.0)));
}

#[test]
fn uniform_samples_stay_in_the_triangle() {
    let mut rng = SplitMix64::new(3);
    for _ in 0..10_000 {
        let (b1, b2) = kiln::math::sampling::uniform_triangle(rng.next_vec2());
        assert!(b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0);
    }
    let (b1, b2) = kiln::math::sampling::uniform_triangle(Vec2::new(0.999_999, 0.0));
    assert!(b1 + b2 <= 1.0);
}

fn arb_vec3(scale: f32) -> impl Strategy<Value = Vec3> {
    (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0).prop_map(move |(x, y, z)| Vec3::new(x, y, z) * scale)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// A handful of triangles at any scale: BVH and brute force agree.
    #[test]
    fn small_scenes_match_brute_force(
        scale in prop::sample::select(vec![1e-4f32, 1e-2, 1.0, 1e2, 1e4]),
        verts in prop::collection::vec(arb_vec3(1.0), 3..30),
        origin in arb_vec3(1.5),
        dir in arb_vec3(1.0).prop_filter("non-zero", |d| d.length() > 1e-3),
    ) {
        let tris: Vec<Triangle> = verts
            .chunks_exact(3)
            .map(|c| Triangle { v0: c[0] * scale, v1: c[1] * scale, v2: c[2] * scale })
            .collect();
        let bvh = Bvh::build(&tris);
        check_against_brute(&bvh, &tris, &Ray::new(origin * scale, dir.normalize()), f32::INFINITY);
    }

    /// A ray spawned from any point of any triangle, in any direction, misses that triangle.
    #[test]
    fn spawned_ray_misses_own_triangle(
        scale in prop::sample::select(vec![1e-4f32, 1e-2, 1.0, 1e2, 1e4]),
        offset in arb_vec3(100.0),
        v in prop::collection::vec(arb_vec3(1.0), 3),
        u in (0.0f32..1.0, 0.0f32..1.0),
        w in arb_vec3(1.0).prop_filter("non-zero", |d| d.length() > 1e-3),
    ) {
        let tri = Triangle { v0: (v[0] + offset) * scale, v1: (v[1] + offset) * scale, v2: (v[2] + offset) * scale };
        let n = tri.normal();
        prop_assume!(n != Vec3::ZERO && well_shaped(&tri));
        let (b1, b2) = kiln::math::sampling::uniform_triangle(Vec2::new(u.0, u.1));
        let ray = tri.surface_point(b1, b2).spawn_ray(n, w.normalize());
        prop_assert!(tri.intersect(&ray, f32::INFINITY).is_none());
        prop_assert!(Bvh::build(&[tri]).closest_hit(&ray, f32::INFINITY).is_none());
    }
}
