//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod chi2;

/// The seed a Monte Carlo test runs with: `default`, or `KILN_TEST_SEED` when set, so that
/// the seed replicates a test's bounds come from can be measured again
/// (`KILN_TEST_SEED=3 cargo test --release -- cross_check --nocapture`).
pub fn test_seed(default: u64) -> u64 {
    match std::env::var("KILN_TEST_SEED") {
        Ok(seed) => seed.parse().expect("KILN_TEST_SEED is a whole number"),
        Err(_) => default,
    }
}

/// `n` unit directions spread evenly over the sphere (a Fibonacci lattice).
pub fn sphere_directions(n: usize) -> Vec<glam::Vec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            glam::Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32)
        })
        .collect()
}
