//! Every sampling warp is χ²-tested against its claimed pdf, the discrete distribution
//! against its weights, and the sample permutation for being one.

use crate::common::chi2::{chi2_survival, Chi2};
use glam::{Vec2, Vec3};
use kiln::math::rng::{Domain, Rng};
use kiln::math::sampling::{self, Distribution1D};
use kiln::math::Frame;
use kiln_fixtures::SplitMix64;
use std::f64::consts::PI;

const BINS: Chi2 = Chi2 {
    theta_bins: 10,
    phi_bins: 20,
};
const N: usize = 200_000;

fn uniforms(seed: u64) -> impl FnMut() -> Vec2 {
    let mut rng = SplitMix64::new(seed);
    move || rng.next_vec2()
}

#[test]
fn cosine_hemisphere_matches_its_pdf() {
    let mut u = uniforms(1);
    // The density cos θ / π per steradian.
    let p = BINS.p_value(N, |_| Some(sampling::cosine_hemisphere(u())), &|d| {
        d.z.max(0.0) as f64 / std::f64::consts::PI
    });
    assert!(p > 0.01, "p = {p}");
}

#[test]
fn uniform_sphere_matches_its_pdf() {
    let mut u = uniforms(2);
    let p = BINS.p_value(N, |_| Some(sampling::uniform_sphere(u())), &|_| {
        sampling::UNIFORM_SPHERE_PDF as f64
    });
    assert!(p > 0.01, "p = {p}");
}

#[test]
fn uniform_cone_matches_its_pdf() {
    let cos_max = 0.6f32;
    let mut u = uniforms(3);
    let p = BINS.p_value(N, |_| Some(sampling::uniform_cone(u(), cos_max)), &|d| {
        if d.z >= cos_max {
            sampling::uniform_cone_pdf(cos_max) as f64
        } else {
            0.0
        }
    });
    assert!(p > 0.01, "p = {p}");
}

#[test]
fn a_wrong_pdf_is_rejected() {
    // The harness itself must be able to fail: cosine samples against a uniform pdf.
    let mut u = uniforms(4);
    let p = BINS.p_value(N, |_| Some(sampling::cosine_hemisphere(u())), &|d| {
        if d.z > 0.0 {
            1.0 / (2.0 * PI)
        } else {
            0.0
        }
    });
    assert!(p < 1e-6, "p = {p}");
}

#[test]
fn frames_are_orthonormal_and_round_trip() {
    let mut u = uniforms(5);
    for _ in 0..10_000 {
        let n = sampling::uniform_sphere(u());
        let f = Frame::from_normal(n);
        assert!(f.s.dot(f.t).abs() < 1e-5 && f.s.dot(f.n).abs() < 1e-5);
        assert!((f.s.cross(f.t) - f.n).length() < 1e-4, "right-handed");
        let v = Vec3::new(0.3, -0.5, 0.8);
        assert!((f.to_local(f.to_world(v)) - v).length() < 1e-5);
    }
}

#[test]
fn triangle_and_disc_warps_are_uniform_in_area() {
    // Means of a uniform triangle sample are the centroid (1/3, 1/3); disc: radius² uniform.
    let mut u = uniforms(6);
    let n = 400_000;
    let (mut s1, mut s2, mut r2_hist) = (0.0f64, 0.0f64, [0usize; 4]);
    for _ in 0..n {
        let (b1, b2) = sampling::uniform_triangle(u());
        assert!(b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0 + 1e-6);
        s1 += b1 as f64;
        s2 += b2 as f64;
        let d = sampling::concentric_disk(u());
        r2_hist[((d.length_squared() * 4.0) as usize).min(3)] += 1;
    }
    // Standard error of a barycentric mean: sqrt(Var/n) with Var = 1/18.
    let se = (1.0 / 18.0 / n as f64).sqrt();
    assert!((s1 / n as f64 - 1.0 / 3.0).abs() < 5.0 * se);
    assert!((s2 / n as f64 - 1.0 / 3.0).abs() < 5.0 * se);
    let se_bin = (0.25 * 0.75 / n as f64).sqrt() * n as f64;
    for c in r2_hist {
        assert!(
            (c as f64 - n as f64 / 4.0).abs() < 5.0 * se_bin,
            "{r2_hist:?}"
        );
    }
}

#[test]
fn distribution_samples_in_proportion_to_weights() {
    let w = [1.0, 0.0, 3.0, 6.0];
    let d = Distribution1D::new(&w).unwrap();
    assert_eq!(d.pmf(1), 0.0);
    assert!((d.pmf(3) - 0.6).abs() < 1e-6);
    let mut counts = [0usize; 4];
    let n = 100_000;
    for i in 0..n {
        let (k, rem) = d.sample((i as f32 + 0.5) / n as f32);
        assert!((0.0..1.0).contains(&rem));
        counts[k] += 1;
    }
    for (k, c) in counts.iter().enumerate() {
        assert!(
            (*c as f64 / n as f64 - w[k] as f64 / 10.0).abs() < 1e-3,
            "{counts:?}"
        );
    }
    assert!(Distribution1D::new(&[0.0, 0.0]).is_none());
}

#[test]
fn streams_do_not_depend_on_order() {
    let a: Vec<f32> = (0..8)
        .map(|i| Rng::new(7, Domain::Photon, i).next_f32())
        .collect();
    let b: Vec<f32> = (0..8)
        .rev()
        .map(|i| Rng::new(7, Domain::Photon, i).next_f32())
        .collect();
    assert!(a.iter().eq(b.iter().rev()));
    assert_ne!(
        Rng::new(7, Domain::Photon, 3).next_u64(),
        Rng::new(7, Domain::Texel, 3).next_u64()
    );
}

#[test]
fn permute_is_a_permutation_that_depends_on_the_seed() {
    for n in [1u32, 2, 3, 16, 17, 100, 1000] {
        let mut orders = Vec::new();
        for seed in [0u32, 1, 0xdead_beef] {
            let order: Vec<u32> = (0..n).map(|i| sampling::permute(i, n, seed)).collect();
            let mut sorted = order.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..n).collect::<Vec<_>>(), "n {n} seed {seed}");
            orders.push(order);
        }
        if n >= 16 {
            assert!(orders[0] != orders[1] && orders[1] != orders[2], "n {n}");
        }
    }
}

#[test]
fn radical_inverse_mirrors_digits() {
    use kiln::math::sampling::radical_inverse;
    assert_eq!(radical_inverse(2, 0b1011), 0.8125);
    assert!((radical_inverse(3, 5) - 7.0 / 9.0).abs() < 1e-15);
}

/// Solid angle (sr) of the triangle `v` seen from `p` (Van Oosterom & Strackee 1983):
/// tan(Ω/2) = |a·(b×c)| / (abc + (a·b)c + (a·c)b + (b·c)a), with a, b, c the corners from `p`.
fn triangle_solid_angle(v: [glam::DVec3; 3], p: glam::DVec3) -> f64 {
    let [a, b, c] = v.map(|x| x - p);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let numerator = a.dot(b.cross(c)).abs();
    let denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * numerator.atan2(denominator)
}

/// Projected solid angle ∫ n·ω dω (sr) of the triangle `v` seen from `p`, all of it above the
/// plane of the unit `n` (Lambert's polygon formula): ½ |Σ_edges γ_i n·û_i|, γ_i the angle an
/// edge subtends and û_i the unit normal of the plane through it and `p`.
fn triangle_projected_solid_angle(v: [glam::DVec3; 3], p: glam::DVec3, n: glam::DVec3) -> f64 {
    let r = v.map(|x| (x - p).normalize());
    let sum: f64 = (0..3)
        .map(|i| {
            let (a, b) = (r[i], r[(i + 1) % 3]);
            a.angle_between(b) * n.dot(a.cross(b).normalize())
        })
        .sum();
    0.5 * sum.abs()
}

/// The spherical-triangle warp (Arvo) against closed forms, for a triangle seen head-on, one
/// close by that fills most of the hemisphere, a sliver and one seen obliquely: its Ω against
/// Van Oosterom–Strackee's; the cosine-weighted integral Ω·mean(n·ω) of 200 000 samples against
/// Lambert's projected solid angle, to 4σ of the samples' spread (plus f32 rounding); and a χ²
/// test of uniformity in solid angle over the triangle cut into 8² similar sub-triangles,
/// each expected to draw its own Ω over the whole Ω.
#[test]
fn spherical_triangle_warp_is_uniform_in_solid_angle() {
    // (corners, viewpoint, a receiver's normal with every corner above its plane).
    let cases = [
        (
            [
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::new(0.0, 1.0, 1.0),
            ],
            Vec3::ZERO,
            Vec3::new(0.4, 0.1, 1.0),
        ),
        (
            [
                Vec3::new(-2.0, -1.0, 0.2),
                Vec3::new(2.0, -1.0, 0.3),
                Vec3::new(0.0, 2.0, 0.2),
            ],
            Vec3::new(0.1, 0.0, 0.0),
            Vec3::new(0.0, 0.05, 1.0),
        ),
        (
            [
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::new(1.0, 0.03, 1.1),
            ],
            Vec3::ZERO,
            Vec3::new(-0.3, 0.0, 1.0),
        ),
        (
            [
                Vec3::new(1.0, 0.0, 0.2),
                Vec3::new(1.2, 1.0, 0.3),
                Vec3::new(0.9, 0.1, 1.2),
            ],
            Vec3::new(0.0, 0.1, 0.0),
            Vec3::new(1.0, 0.2, 0.5),
        ),
    ];
    let (n, m) = (200_000usize, 8usize);
    for (case, (v, p, normal)) in cases.into_iter().enumerate() {
        let (vd, pd) = (v.map(|x| x.as_dvec3()), p.as_dvec3());
        let normal = normal.as_dvec3().normalize();
        assert!(
            vd.iter().all(|&x| (x - pd).dot(normal) > 0.0),
            "case {case}"
        );
        let omega = triangle_solid_angle(vd, pd);
        let projected = triangle_projected_solid_angle(vd, pd, normal);
        // The sub-triangles: (i, j) counts along v1 and v2 in steps of 1/m, lower ones with
        // corners (i, j), (i+1, j), (i, j+1), upper ones (i+1, j), (i+1, j+1), (i, j+1).
        let corner = |b1: f64, b2: f64| vd[0] + (vd[1] - vd[0]) * b1 + (vd[2] - vd[0]) * b2;
        let bin = |i: usize, j: usize, upper: usize| (j * m + i) * 2 + upper;
        let mut expected = vec![0.0f64; 2 * m * m];
        for j in 0..m {
            for i in 0..m - j {
                let g = |a: usize, b: usize| corner(a as f64 / m as f64, b as f64 / m as f64);
                expected[bin(i, j, 0)] =
                    triangle_solid_angle([g(i, j), g(i + 1, j), g(i, j + 1)], pd) / omega;
                if i + j + 2 <= m {
                    expected[bin(i, j, 1)] =
                        triangle_solid_angle([g(i + 1, j), g(i + 1, j + 1), g(i, j + 1)], pd)
                            / omega;
                }
            }
        }
        assert!(
            (expected.iter().sum::<f64>() - 1.0).abs() < 1e-9,
            "case {case}"
        );

        let mut rng = SplitMix64::new((9 << 32) | case as u64);
        let mut observed = vec![0.0f64; 2 * m * m];
        let (mut sum, mut square) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let ((b1, b2), solid_angle) = sampling::spherical_triangle(v, p, rng.next_vec2())
                .unwrap_or_else(|| panic!("case {case}: no sample"));
            assert!(
                (solid_angle as f64 - omega).abs() < 1e-5 * omega,
                "case {case}: Ω {solid_angle} vs {omega}"
            );
            let (b1, b2) = (b1 as f64, b2 as f64);
            assert!(
                b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0 + 1e-6,
                "case {case}"
            );
            let w = (corner(b1, b2) - pd).normalize();
            let f = solid_angle as f64 * w.dot(normal);
            sum += f;
            square += f * f;
            let (x, y) = (b1 * m as f64, b2 * m as f64);
            let j = (y as usize).min(m - 1);
            let i = (x as usize).min(m - 1 - j);
            let upper = i + j + 2 <= m && (x - i as f64) + (y - j as f64) > 1.0;
            observed[bin(i, j, upper as usize)] += 1.0;
        }
        let mean = sum / n as f64;
        let sigma = ((square / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
        assert!(
            (mean - projected).abs() < 4.0 * sigma + 1e-6 * projected,
            "case {case}: ∫ cos dω = {mean} ± {sigma} vs {projected}"
        );
        let (chi2, dof) = observed
            .iter()
            .zip(&expected)
            .filter(|(_, e)| **e > 0.0)
            .fold((0.0, 0usize), |(c, k), (o, e)| {
                (c + (o - e * n as f64).powi(2) / (e * n as f64), k + 1)
            });
        let p_value = chi2_survival(chi2, (dof - 1) as f64);
        println!(
            "spherical triangle {case}: Ω {omega:.5} sr, ∫ cos dω {mean:.6} ± {sigma:.1e} vs \
             {projected:.6}, χ² {chi2:.1} over {dof} bins, p {p_value:.3}"
        );
        assert!(p_value > 1e-3, "case {case}: p = {p_value}");
    }
}
