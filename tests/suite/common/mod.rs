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
