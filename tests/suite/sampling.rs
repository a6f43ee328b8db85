//! Every sampling warp is χ²-tested against its claimed pdf, the discrete distribution
//! against its weights, and the sample permutation for being one.

use crate::common::chi2::Chi2;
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
