//! Photon mapping against closed forms.
//!
//! Tolerances come from the variance of the k-NN estimate. For Poisson-distributed photons of
//! equal flux, a kernel estimate whose radius is the distance to the k-th nearest photon is
//! unbiased and has relative variance c/(q(k − 2)), where c = E[w²]/E[w]² of the kernel
//! (4/3 Epanechnikov, 3/2 cone) and q the fraction of photons the estimate keeps (paths,
//! normals): [`poisson_sigma`]. Checks are at 4σ, for single points and for means over points
//! whose photon neighbourhoods do not overlap (σ/√m).
//!
//! Photons straight from a light are an image of the low-discrepancy emission sequence, and
//! their errors are far below the Poisson figure (0.3 % against 3.7 % at k = 1000): a bound
//! from that figure would let a 10 % bias pass. Where a test checks such photons, its σ is
//! the spread measured over seed replicates (the figures, and how they were measured, are in
//! the test), and its bound allows for the estimator's deterministic bias.

use crate::common::test_seed;
use glam::Vec3;
use kiln::material::fresnel_dielectric;
use kiln::math::rng::Domain;
use kiln::math::{Rgb, Rng};
use kiln::photon::{
    trace_photons, EstimateSettings, Kernel, Photon, PhotonMap, PhotonMaps, PhotonPaths,
    PhotonSettings, DIRECT,
};
use kiln::scene::Scene;
use kiln_fixtures::{
    cornell_box, Cuboid, Facing, LightDesc, MaterialDesc, Parallelogram, SceneBuilder, SplitMix64,
};
use std::f32::consts::PI;

fn trace(scene: &Scene, photons: u64, seed: u64) -> PhotonMaps {
    let settings = PhotonSettings {
        photons,
        seed,
        ..PhotonSettings::default()
    };
    trace_photons(scene, &settings, &|_| {})
}

/// Relative standard deviation of a k-NN estimate from Poisson photons (module docs).
fn poisson_sigma(kernel: Kernel, k: usize, q: f64) -> f64 {
    (kernel.variance_factor() / (q * (k as f64 - 2.0))).sqrt()
}

fn settings(k: usize, max_radius: f32, kernel: Kernel) -> EstimateSettings {
    EstimateSettings {
        k,
        max_radius,
        kernel,
        min_normal_cos: 0.9,
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The mean of independent per-point relative errors, each of standard deviation `sigma`,
/// lies within 4σ/√n of 0.
fn assert_mean_within_4_sigma(errors: &[f64], sigma: f64) {
    let m = mean(errors);
    assert!(
        m.abs() < 4.0 * sigma / (errors.len() as f64).sqrt(),
        "mean {m}"
    );
}

/// Relative error of the grey estimate `e` against `expected`, all channels.
fn rel_err(e: Rgb, expected: f64) -> f64 {
    e.to_array()
        .iter()
        .map(|&c| (c as f64 - expected) / expected)
        .fold(0.0, |m: f64, x| if x.abs() > m.abs() { x } else { m })
}

/// A large black floor (albedo 0) at y = 0.
fn black_floor(b: &mut SceneBuilder, half: f32) {
    let black = b.material(MaterialDesc::diffuse(Rgb::BLACK));
    b.parallelogram(
        Parallelogram::square_facing_up(Vec3::ZERO, 2.0 * half),
        black,
    );
}

/// The 1 m Cornell box with a mirror block and a glass block, for energy and determinism.
fn specular_cornell() -> Scene {
    let mut b = cornell_box(1.0, Rgb::splat(10.0));
    let mirror = b.material(MaterialDesc::mirror(Rgb::splat(0.9)));
    let glass = b.material(MaterialDesc::glass(1.5));
    b.cuboid(
        &Cuboid::new(Vec3::new(0.1, 0.0, 0.1), Vec3::new(0.3, 0.2, 0.3)),
        Facing::Outward,
        mirror,
    );
    b.cuboid(
        &Cuboid::new(Vec3::new(0.5, 0.7, 0.6), Vec3::new(0.7, 0.8, 0.8)),
        Facing::Outward,
        glass,
    );
    b.light(LightDesc::Point {
        position: Vec3::new(0.3, 0.8, 0.7),
        intensity: Rgb::splat(0.5),
    });
    b.load("specular-cornell").unwrap()
}

#[test]
fn photon_is_at_most_32_bytes() {
    assert!(std::mem::size_of::<Photon>() <= 32);
}

#[test]
fn energy_balance_and_emitted_power() {
    let scene = specular_cornell();
    let n = 100_000;
    let maps = trace(&scene, n, 3);
    let s = &maps.stats;
    let sphere = scene.bounding_sphere();
    let powers: Vec<Rgb> = scene.lights.iter().map(|l| l.power(sphere)).collect();
    let total: f64 = powers.iter().map(|p| p.r as f64).sum();
    // Stratified light choice: light l gets N·pmf(l) ± 1 photons of flux P_l/(N·pmf(l)), so
    // the emitted total is off by at most Σ_l P_l/(N·pmf(l)) = Σ_l ΣP/N, plus f32 rounding.
    let tol = powers.len() as f64 * total / n as f64 + 1e-5 * total;
    for c in 0..3 {
        assert!(
            (s.emitted_power[c] - total).abs() <= tol,
            "emitted {} vs {total}",
            s.emitted_power[c]
        );
        let imbalance = s.energy_imbalance()[c];
        assert!(imbalance.abs() <= 1e-9 * total, "imbalance {imbalance} W");
    }
    assert_eq!(s.emitted, n);
    assert!(s.stored_caustic > 0, "{s:?}");
    assert!(s.absorbed[0] > 0.0 && s.escaped[0] > 0.0);
    assert_eq!(s.stored_global, maps.global.len() as u64);
    assert_eq!(s.stored_caustic, maps.caustic.len() as u64);
    println!(
        "emitted {:.6} W of {total:.6} W, absorbed {:.6}, escaped {:.6}, dropped {:.3e}, \
         imbalance {:.3e}",
        s.emitted_power[0],
        s.absorbed[0],
        s.escaped[0],
        s.dropped[0],
        s.energy_imbalance()[0]
    );
}

#[test]
fn tracing_is_bit_identical_across_thread_counts() {
    let scene = specular_cornell();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| trace(&scene, 30_000, 11))
    };
    let (a, b) = (run(1), run(2));
    assert!(a.global.photons() == b.global.photons());
    assert!(a.caustic.photons() == b.caustic.photons());
    let (mut sa, mut sb) = (a.stats.clone(), b.stats.clone());
    sa.seconds = 0.0;
    sb.seconds = 0.0;
    assert_eq!(sa, sb);
    assert!(!a.global.is_empty() && !a.caustic.is_empty());
}

/// Relative bias of an Epanechnikov estimate of radius² `r2` at (x, z) of the irradiance field
/// `e`, to second order: E″ averaged over the kernel, ∇²E·⟨ρ²⟩/4 with ⟨ρ²⟩ = r²/3 for the
/// weight 1 − ρ²/r², i.e. ∇²E·r²/12 (the Laplacian by central differences).
fn epanechnikov_curvature_bias(e: &dyn Fn(f64, f64) -> f64, x: f64, z: f64, r2: f64) -> f64 {
    let d = 1e-3;
    let laplacian =
        (e(x + d, z) + e(x - d, z) + e(x, z + d) + e(x, z - d) - 4.0 * e(x, z)) / (d * d);
    laplacian * r2 / 12.0 / e(x, z)
}

/// Standard deviation of [`point_light_over_black_floor`]'s relative error at one point,
/// measured over seeds 1–8 (1 M photons each, k = 1000): the per-point standard deviations
/// were 0.12 % (under the light), 0.29 %, 0.28 %, 0.29 % and 0.39 %, pooled 0.29 %.
const POINT_LIGHT_SIGMA: f64 = 0.0029;
/// The same for the mean over the five points: 0.15 % over seeds 1–8.
const POINT_LIGHT_SIGMA_MEAN: f64 = 0.0015;
/// What the replicates' mean error keeps beyond the curvature bias: −0.35 % under the light
/// (±0.04 %, against −0.20 % predicted), within ±0.13 % (±0.1 %, one standard error) at the
/// other points.
const POINT_LIGHT_RESIDUAL_BIAS: f64 = 0.0015;

/// A point light of intensity I at height h over a black floor: E = I·h/d³.
///
/// The estimate's deterministic bias is the kernel's curvature bias
/// ([`epanechnikov_curvature_bias`], from −0.20 % under the light to +0.33 % at x = 1.6, where
/// the radius is 17 cm), plus [`POINT_LIGHT_RESIDUAL_BIAS`]; its noise is the measured
/// [`POINT_LIGHT_SIGMA`] (the Poisson figure, 3.65 %, is 12 times too wide for these
/// quasi-random photons). Each point must be within 4σ + the residual bias (1.3 %) of the
/// curvature-corrected closed form, the mean over the points within 4σ_mean + the residual
/// bias (0.75 %).
#[test]
fn point_light_over_black_floor() {
    let (intensity, h) = (10.0f32, 1.0f32);
    let mut b = SceneBuilder::new();
    black_floor(&mut b, 10.0);
    b.light(LightDesc::Point {
        position: Vec3::new(0.0, h, 0.0),
        intensity: Rgb::splat(intensity),
    });
    let scene = b.load("point-over-floor").unwrap();
    let photons = 1_000_000;
    let maps = trace(&scene, photons, 5);
    assert!(maps.caustic.is_empty());
    let k = 1000;
    let est = settings(k, 0.5, Kernel::Epanechnikov);
    let closed_form = |x: f64, z: f64| {
        let (i, h) = (intensity as f64, h as f64);
        i * h / (x * x + z * z + h * h).powf(1.5)
    };
    // Every photon carries 4πI/N; k of them lie within the radius.
    let flux = 4.0 * std::f64::consts::PI * intensity as f64 / photons as f64;
    let bound = 4.0 * POINT_LIGHT_SIGMA + POINT_LIGHT_RESIDUAL_BIAS;
    let mut errors = Vec::new();
    for x in [0.0f32, 0.4, 0.8, 1.2, 1.6] {
        let p = Vec3::new(x, 0.0, 0.3 * x);
        let expected = closed_form(p.x as f64, p.z as f64);
        let r2 = k as f64 * flux / (std::f64::consts::PI * expected);
        let bias = epanechnikov_curvature_bias(&closed_form, p.x as f64, p.z as f64, r2);
        let all = maps.global.irradiance(p, Vec3::Y, PhotonPaths::All, &est);
        let direct = maps
            .global
            .irradiance(p, Vec3::Y, PhotonPaths::Direct, &est);
        let indirect = maps
            .global
            .irradiance(p, Vec3::Y, PhotonPaths::Indirect, &est);
        // Every photon on a black floor is direct.
        assert_eq!(all, direct);
        assert_eq!(indirect, Rgb::BLACK);
        let err = rel_err(all, expected) - bias;
        println!(
            "point light: x {x}: E {:.5} expected {expected:.5}, curvature bias {bias:+.4}, \
             error less bias {err:+.4}",
            all.r
        );
        assert!(err.abs() < bound, "x {x}: {err} > {bound}");
        errors.push(err);
    }
    let m = mean(&errors);
    let mean_bound = 4.0 * POINT_LIGHT_SIGMA_MEAN + POINT_LIGHT_RESIDUAL_BIAS;
    assert!(m.abs() < mean_bound, "mean {m} > {mean_bound}");
    // The photons: all flagged direct, none bounced.
    assert!(maps
        .global
        .photons()
        .iter()
        .all(|p| p.flags() == DIRECT && p.bounces() == 0));
}

/// Form factor from a differential area to the parallel rectangle [0, X]×[0, Y] (in units of
/// the distance c, signed extents) with the area element below the corner (Howell B-3):
/// F = 1/(2π)·[X/√(1+X²)·atan(Y/√(1+X²)) + Y/√(1+Y²)·atan(X/√(1+Y²))]. Odd in X and in Y,
/// so inclusion–exclusion over the four corners gives any rectangle.
fn corner_form_factor(x: f64, y: f64) -> f64 {
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * std::f64::consts::PI)
}

/// Irradiance from a Lambertian rectangle [x0,x1]×[z0,z1] of radiance L at height h onto a
/// parallel receiver at the origin: E = π·L·F.
fn rectangle_irradiance(radiance: f64, h: f64, x0: f64, x1: f64, z0: f64, z1: f64) -> f64 {
    let g = |x: f64, z: f64| corner_form_factor(x / h, z / h);
    let f = g(x1, z1) - g(x0, z1) - g(x1, z0) + g(x0, z0);
    std::f64::consts::PI * radiance * f
}

#[test]
fn rectangle_form_factor_closed_form() {
    // An infinite plane subtends the whole hemisphere: F = 1.
    let big = 1e7;
    assert!(
        (rectangle_irradiance(1.0, 1.0, -big, big, -big, big) / std::f64::consts::PI - 1.0).abs()
            < 1e-6
    );
    // A unit square at distance 1, centred: 4·F(0.5, 0.5) = 0.23954.
    let f = rectangle_irradiance(1.0, 1.0, -0.5, 0.5, -0.5, 0.5) / std::f64::consts::PI;
    assert!((f - 0.239_54).abs() < 1e-4, "{f}");
}

/// A 1×1 emitter of radiance L at height h facing a black floor.
#[test]
fn square_emitter_over_black_floor() {
    let (radiance, h) = (2.0f32, 1.0f32);
    let mut b = SceneBuilder::new();
    black_floor(&mut b, 10.0);
    let emitter = b.material(MaterialDesc::diffuse(Rgb::BLACK).emitting(Rgb::splat(radiance)));
    b.parallelogram(
        Parallelogram::square_facing_up(Vec3::new(0.0, h, 0.0), 1.0).flipped(),
        emitter,
    );
    let scene = b.load("square-emitter").unwrap();
    let maps = trace(&scene, 1_000_000, 9);
    let k = 2000;
    let est = settings(k, 0.5, Kernel::Epanechnikov);
    let sigma = poisson_sigma(Kernel::Epanechnikov, k, 1.0);
    let mut errors = Vec::new();
    for (x, z) in [
        (0.0, 0.0),
        (0.3, 0.0),
        (0.5, 0.5),
        (0.7, 0.2),
        (1.0, 0.0),
        (0.2, 0.9),
    ] {
        let expected = rectangle_irradiance(
            radiance as f64,
            h as f64,
            -0.5 - x,
            0.5 - x,
            -0.5 - z,
            0.5 - z,
        );
        let p = Vec3::new(x as f32, 0.0, z as f32);
        let e = maps
            .global
            .irradiance(p, Vec3::Y, PhotonPaths::Direct, &est);
        let err = rel_err(e, expected);
        println!(
            "square emitter: ({x}, {z}): E {:.5} expected {expected:.5}, error {err:+.4}",
            e.r
        );
        assert!(
            err.abs() < 4.0 * sigma,
            "({x}, {z}): {err} > 4σ = {}",
            4.0 * sigma
        );
        errors.push(err);
    }
    assert_mean_within_4_sigma(&errors, sigma);
}

/// A closed cube whose six faces have albedo ρ = 0.5 and emit Le = 1 inward: the irradiance at
/// every interior surface point is πLe/(1 − ρ) = 2π, of which π direct and π indirect.
#[test]
fn furnace_box() {
    let mut b = SceneBuilder::new();
    let wall = b.material(MaterialDesc::diffuse(Rgb::splat(0.5)).emitting(Rgb::WHITE));
    b.cuboid(&Cuboid::new(Vec3::ZERO, Vec3::ONE), Facing::Inward, wall);
    let scene = b.load("furnace").unwrap();
    let seed = test_seed(1);
    let mut maps = trace(&scene, 300_000, seed);
    let s = &maps.stats;
    assert!(
        s.escaped[0].abs() < 1e-9 * s.emitted_power[0],
        "closed box leaks: {s:?}"
    );

    // Nine points on each face, 0.25 m apart; the estimate radius (~0.06 m at k = 1000) keeps
    // their neighbourhoods disjoint.
    let mut points = Vec::new();
    for axis in 0..3 {
        for side in [0.0f32, 1.0] {
            for (u, v) in [0.25f32, 0.5, 0.75]
                .iter()
                .flat_map(|&u| [0.25f32, 0.5, 0.75].map(|v| (u, v)))
            {
                let mut p = Vec3::ZERO;
                p[axis] = side;
                p[(axis + 1) % 3] = u;
                p[(axis + 2) % 3] = v;
                let mut n = Vec3::ZERO;
                n[axis] = if side == 0.0 { 1.0 } else { -1.0 };
                points.push((p, n));
            }
        }
    }
    let k = 1000;
    let est = settings(k, 0.3, Kernel::Epanechnikov);
    let m = points.len() as f64;
    // Half of the stored photons are direct, half indirect.
    for (paths, expected, q) in [
        (PhotonPaths::All, 2.0 * PI, 1.0),
        (PhotonPaths::Direct, PI, 0.5),
        (PhotonPaths::Indirect, PI, 0.5),
        (PhotonPaths::DiffuseIndirect, PI, 0.5),
    ] {
        let errors: Vec<f64> = points
            .iter()
            .map(|&(p, n)| rel_err(maps.global.irradiance(p, n, paths, &est), expected as f64))
            .collect();
        let sigma = poisson_sigma(Kernel::Epanechnikov, k, q) / m.sqrt();
        let mean_err = mean(&errors);
        println!(
            "furnace {paths:?}: mean error {mean_err:+.4} (4σ = {:.4})",
            4.0 * sigma
        );
        assert!(
            mean_err.abs() < (4.0 * sigma).min(0.03),
            "{paths:?}: {mean_err}"
        );
    }

    // Final gathering: every gather ray sees L = ρ·2π/π = 1, so E_ind = π; the fast path too.
    maps.precompute_irradiance(&scene, 4, &|_| {});
    let rays = 256;
    let mut gathered = Vec::new();
    let mut fast = Vec::new();
    for (i, &(p, n)) in points.iter().enumerate() {
        let at = kiln::geometry::SurfacePosition {
            p,
            error: Vec3::splat(1e-6),
        };
        let mut rng = Rng::new(seed + 1, Domain::Texel, i as u64);
        gathered.push(rel_err(
            maps.gather_indirect(&scene, &at, n, n, rays, &mut rng)
                .irradiance,
            PI as f64,
        ));
        fast.push(rel_err(maps.indirect_estimate(p, n), PI as f64));
    }
    // Each ray reads a precomputed point (a k = 100 estimate); the gather itself has no
    // variance here (the radiance is 1 everywhere). Measured over seeds 1–8 (photons traced
    // with seed s, gather streams seeded s + 1): σ of a point's error 0.75 % (pooled over the
    // 54 points, 0.30–1.17 % each); σ of their mean 0.23 %, more than the 0.10 % of
    // independent rays as the points' rays read the same precomputed points. The replicates'
    // mean is +0.17 % (±0.08 %); it was −0.37 % before the precomputed points near the cube's
    // edges were corrected for the part of their disc beyond the edge. Bounds: the mean
    // within 4σ + that bias (1.1 %), each point within 4σ (3.0 %).
    let (sigma_point, sigma_mean, bias) = (0.0075, 0.0023, 0.0017f64);
    let mean_gather = mean(&gathered);
    let worst = gathered.iter().fold(0.0f64, |w, e| w.max(e.abs()));
    let mean_bound = 4.0 * sigma_mean + bias.abs();
    println!(
        "furnace gather: mean error {mean_gather:+.4} (bound {mean_bound:.4}), worst point \
         {worst:.4} (bound {:.4})",
        4.0 * sigma_point
    );
    assert!(mean_gather.abs() < mean_bound, "mean {mean_gather}");
    assert!(worst < 4.0 * sigma_point, "{gathered:?}");
    let k_pre = maps.global_estimate.k;
    let sigma_fast = poisson_sigma(Kernel::Epanechnikov, k_pre, 0.5) / m.sqrt();
    let mean_fast = mean(&fast);
    println!(
        "furnace photons-only indirect: mean error {mean_fast:+.4} (4σ = {:.4})",
        4.0 * sigma_fast
    );
    assert!(mean_fast.abs() < 4.0 * sigma_fast, "{mean_fast}");
}

/// Spread of [`glass_slab_caustic`]'s relative errors, measured over seeds 1–8 (1 M photons
/// each, k = 1000). Under the slab: per point 0.95 % (pooled over the nine points, 0.42–1.35 %
/// each), which is the Bernoulli-thinning figure c·(1 − P)/(k − 2) (1.0 %; P = 0.923 is the
/// transmitted fraction, the Fresnel choices being the only randomness); their mean over the
/// nine points 0.18 %, its replicate mean +0.19 % (±0.06 %). Beside the slab (direct photons,
/// quasi-random): 0.16 % per point, mean −0.03 %.
const SLAB_SIGMA_MEAN: f64 = 0.0018;
const SLAB_BIAS: f64 = 0.0019;
const SLAB_BESIDE_SIGMA: f64 = 0.0016;

/// A glass slab (ior 1.5, 0.1 m thick) under a directional light over a black floor: under
/// the slab E = (1 − R)²/(1 − R²)·E0 (all orders of internal reflection), R = 0.04, all of it
/// caustic; beside the slab E = E0, all of it direct.
///
/// Bounds from the measured spreads ([`SLAB_SIGMA_MEAN`]): each point under the slab within
/// 4σ of the thinning model (4.0 %); their mean within 5σ_mean + the replicates' mean bias
/// (1.1 %), 5σ as the measured σ_mean is half the model's 0.34 % (8 replicates); each point
/// beside the slab within 5σ (0.8 %), 5σ as that σ rests on 16 values.
#[test]
fn glass_slab_caustic() {
    let e0 = 1.0f32;
    let mut b = SceneBuilder::new();
    black_floor(&mut b, 2.0);
    let glass = b.material(MaterialDesc::glass(1.5));
    b.cuboid(
        &Cuboid::new(Vec3::new(-1.0, 0.5, -1.0), Vec3::new(1.0, 0.6, 1.0)),
        Facing::Outward,
        glass,
    );
    b.light(LightDesc::Directional {
        direction: -Vec3::Y,
        irradiance: Rgb::splat(e0),
    });
    let scene = b.load("glass-slab").unwrap();
    let maps = trace(&scene, 1_000_000, 4);
    let r = fresnel_dielectric(1.0, 1.5) as f64;
    assert!((r - 0.04).abs() < 1e-6);
    let expected = (1.0 - r) * (1.0 - r) / (1.0 - r * r) * e0 as f64;
    let k = 1000;
    let est = settings(k, 0.3, Kernel::Epanechnikov);
    // The photons transmitted are a Bernoulli thinning, P = expected/E0, of an even set: a
    // kernel sum over them has relative variance c·(1 − P)/(k − 2).
    let transmitted = expected / e0 as f64;
    let sigma =
        (Kernel::Epanechnikov.variance_factor() * (1.0 - transmitted) / (k as f64 - 2.0)).sqrt();
    let mut errors = Vec::new();
    for (x, z) in [-0.5f32, 0.0, 0.5]
        .iter()
        .flat_map(|&x| [-0.5f32, 0.0, 0.5].map(|z| (x, z)))
    {
        let p = Vec3::new(x, 0.0, z);
        let e = maps.caustic.irradiance(p, Vec3::Y, PhotonPaths::All, &est);
        let err = rel_err(e, expected);
        assert!(err.abs() < 4.0 * sigma, "({x}, {z}): {err}");
        // No direct light reaches the floor under the slab.
        let direct = maps
            .global
            .irradiance(p, Vec3::Y, PhotonPaths::Direct, &est);
        assert_eq!(direct, Rgb::BLACK);
        errors.push(err);
    }
    let m = mean(&errors);
    let mean_bound = 5.0 * SLAB_SIGMA_MEAN + SLAB_BIAS;
    println!(
        "glass slab: caustic E mean {:.5} vs {expected:.5}, mean error {m:+.4} (bound \
         {mean_bound:.4}, per point {:.4})",
        expected * (1.0 + m),
        4.0 * sigma
    );
    assert!(m.abs() < mean_bound, "mean {m}");
    // Beside the slab (farther from it than the max radius): direct light only.
    for p in [Vec3::new(1.5, 0.0, 0.0), Vec3::new(0.0, 0.0, -1.5)] {
        let e = maps.global.irradiance(p, Vec3::Y, PhotonPaths::All, &est);
        let err = rel_err(e, e0 as f64);
        println!("beside slab {p}: E {:.5}, error {err:+.4}", e.r);
        assert!(err.abs() < 5.0 * SLAB_BESIDE_SIGMA, "{p}: {err}");
        assert_eq!(
            maps.caustic.irradiance(p, Vec3::Y, PhotonPaths::All, &est),
            Rgb::BLACK
        );
    }
}

/// The k-d tree estimate matches a brute-force k-NN over the same photons.
#[test]
fn estimate_matches_brute_force() {
    let mut rng = SplitMix64::new(8);
    let photons: Vec<Photon> = (0..20_000)
        .map(|i| {
            let p = Vec3::new(rng.next_f32(), 0.02 * rng.next_f32(), rng.next_f32());
            // Some photons on a tilted surface, some from behind, some indirect.
            let n = if i % 7 == 0 { Vec3::X } else { Vec3::Y };
            let incident = if i % 11 == 0 {
                -Vec3::Y
            } else {
                Vec3::new(0.3, 1.0, 0.0).normalize()
            };
            let flux = Rgb::new(rng.next_f32(), rng.next_f32(), 0.5);
            Photon::new(
                p,
                flux,
                incident,
                n,
                (i % 3) as u32,
                if i % 3 == 0 { DIRECT } else { 0 },
            )
        })
        .collect();
    let map = PhotonMap::build(photons.clone());
    for kernel in [Kernel::Epanechnikov, Kernel::Cone] {
        let est = settings(50, 0.2, kernel);
        for j in 0..50 {
            let q = Vec3::new(rng.next_f32(), 0.01, rng.next_f32());
            for paths in [PhotonPaths::All, PhotonPaths::Direct, PhotonPaths::Indirect] {
                let mut d: Vec<(f32, usize)> = photons
                    .iter()
                    .enumerate()
                    .map(|(i, ph)| ((ph.position() - q).length_squared(), i))
                    .filter(|&(d2, _)| d2 <= 0.04)
                    .collect();
                d.sort_by(|a, b| a.partial_cmp(b).unwrap());
                d.truncate(est.k);
                let r2 = if d.len() == est.k {
                    d[est.k - 1].0
                } else {
                    0.04
                };
                let mut sum = [0.0f64; 3];
                for &(d2, i) in &d {
                    let ph = &photons[i];
                    let keep = match paths {
                        PhotonPaths::All => true,
                        PhotonPaths::Direct => ph.flags() & DIRECT != 0,
                        _ => ph.flags() & DIRECT == 0,
                    };
                    if !keep || ph.normal().dot(Vec3::Y) < 0.9 || ph.incident().dot(Vec3::Y) <= 0.0
                    {
                        continue;
                    }
                    let s = (d2 / r2) as f64;
                    let w = match kernel {
                        Kernel::Epanechnikov => 1.0 - s,
                        Kernel::Cone => 1.0 - s.sqrt(),
                    };
                    for (c, f) in sum.iter_mut().zip(ph.flux().to_array()) {
                        *c += f as f64 * w;
                    }
                }
                let norm = match kernel {
                    Kernel::Epanechnikov => 0.5,
                    Kernel::Cone => 1.0 / 3.0,
                } * std::f64::consts::PI
                    * r2 as f64;
                let e = map.irradiance(q, Vec3::Y, paths, &est);
                for (got, want) in e.to_array().into_iter().zip(sum) {
                    let want = want / norm;
                    assert!(
                        (got as f64 - want).abs() <= 1e-4 * want.abs() + 1e-6,
                        "query {j} {kernel:?} {paths:?}: {got} vs {want}"
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The pieces: photon storage and the emission sequence.

#[test]
fn photon_is_32_bytes() {
    assert_eq!(std::mem::size_of::<Photon>(), 32);
}

#[test]
fn flux_round_trips_to_16_bits() {
    use kiln::photon::PackedRgb;
    for &c in &[
        Rgb::new(1.0, 0.5, 0.25),
        Rgb::new(3.1e-9, 7.7e-9, 0.0),
        Rgb::new(1.0e6, 2.0, 4.5e5),
        Rgb::splat(f32::MIN_POSITIVE),
    ] {
        let back = PackedRgb::pack(c).unpack();
        let tol = c.max_component() * 2f32.powi(-16);
        for (a, b) in back.to_array().into_iter().zip(c.to_array()) {
            assert!((a - b).abs() <= tol, "{c:?} -> {back:?}");
        }
    }
    assert_eq!(PackedRgb::pack(Rgb::BLACK).unpack(), Rgb::BLACK);
}

#[test]
fn directions_round_trip() {
    use kiln::photon::OctUnit;
    let mut rng = SplitMix64::new(1);
    for _ in 0..10_000 {
        let d = kiln::math::sampling::uniform_sphere(rng.next_vec2());
        let back = OctUnit::pack(d).unpack();
        // 16 bits per octahedral coordinate with plain rounding: Cigolle et al. (2014) measure
        // a worst angular error under 1e-4 rad (0.005°) for 2×16-bit octahedral vectors.
        // (1 − cos of that is below f32's resolution near 1, so the angle is measured through
        // the cross product.)
        assert!(
            back.dot(d) > 0.0 && back.cross(d).length() < 1e-4,
            "{d} -> {back}"
        );
    }
    for d in [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z] {
        assert!(OctUnit::pack(d).unpack().cross(d).length() < 1e-4);
    }
}

/// The position pair alone is even at a fine scale: every cell of a 32×32 grid over
/// dimensions 1 and 2 holds its 64 of 2¹⁶ points to within half (a Kronecker sequence's
/// banded projection leaves cells empty).
#[test]
fn emission_positions_have_no_bands() {
    let s = kiln::photon::EmissionSequence::new(3);
    let (n, cells) = (1u64 << 16, 32usize);
    let mut counts = vec![0u32; cells * cells];
    for i in 0..n {
        let p = s.point(i);
        let (x, y) = (
            (p[1] * cells as f32) as usize,
            (p[2] * cells as f32) as usize,
        );
        counts[y * cells + x] += 1;
    }
    let expected = n as f64 / (cells * cells) as f64;
    assert!(
        counts
            .iter()
            .all(|&c| (c as f64 - expected).abs() < 0.5 * expected),
        "{counts:?}"
    );
}

/// The sequence fills [0,1)⁵ evenly: every one of the 2⁵ half-boxes gets its share of 2¹⁵
/// points within a low-discrepancy margin.
#[test]
fn emission_sequence_is_even() {
    use kiln::photon::{EmissionSequence, EMISSION_DIMS};
    let s = EmissionSequence::new(7);
    let n = 1u64 << 15;
    let mut counts = [0u32; 32];
    for i in 0..n {
        let p = s.point(i);
        let cell = (0..EMISSION_DIMS).fold(0, |c, j| c * 2 + (p[j] >= 0.5) as usize);
        counts[cell] += 1;
    }
    let expected = n as f64 / 32.0;
    for c in counts {
        assert!((c as f64 - expected).abs() < 0.02 * expected, "{counts:?}");
    }
}
