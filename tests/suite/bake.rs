//! `kiln bake` end to end against closed forms: every test runs `run_bake` into a temporary
//! folder, reads the EXRs back and compares texels with the analytic irradiance at the
//! texel's own sample points (rebuilt through the same public API), weighted like the texel.

use crate::bake_support::*;
use glam::Vec3;
use kiln::error::Error;
use kiln::math::Rgb;
use kiln::photon::{Kernel, CAUSTIC_K};
use kiln::pipeline::{run_bake, Progress, Quality};
use kiln_fixtures::{Cuboid, Facing, LightDesc, MaterialDesc, Parallelogram, SceneBuilder};
use std::f64::consts::PI;
use std::path::Path;

/// A point light of intensity I at height h over a black floor: E = I·h/d³ at every texel
/// (weighted over its samples); nothing bounces, so indirect is exactly zero.
#[test]
fn point_light_over_black_floor() {
    let tmp = TempDir::new("point");
    let b = bake(&options(
        Path::new("tests/data/point-over-floor.gltf"),
        tmp.join("out"),
        50_000,
        10.0,
        Quality::Preview,
    ));
    let (intensity, light) = (10.0f64, glam::DVec3::new(0.0, 1.0, 0.0));
    let mut worst = 0.0f64;
    let mut probed = 0;
    for (i, samples) in b.covered() {
        // Direct light from a point light is one exact shadow ray per sample: the only error
        // is f32 rounding, far inside the 2 % the specification allows.
        let expected: f64 = samples
            .iter()
            .map(|s| {
                let d = light - s.position.as_dvec3();
                s.weight as f64 * intensity * d.y / d.length().powi(3)
            })
            .sum();
        let err = rel_err(&b.direct, i, expected);
        assert!(
            err.abs() < 0.02,
            "texel {i}: E {} vs {expected}",
            red(&b.direct, i)
        );
        assert_eq!(b.indirect.pixels[i][..3], [0.0; 3], "texel {i}: indirect");
        assert_eq!(b.total.pixels[i][..3], b.direct.pixels[i][..3]);
        worst = worst.max(err.abs());
        probed += 1;
    }
    println!("point light: {probed} texels, worst error {worst:.2e}");
    assert!(probed > 5000);
}

/// A 1×1 m emitter of radiance L = 1 facing down at h = 1 over a black floor: E equals
/// π·L·F with F the point-to-parallel-rectangle form factor. Nothing occludes the emitter, so
/// the analytic estimator's visibility ratio is exactly 1 and every texel is exact to f32
/// rounding: no shadow-ray noise at all.
#[test]
fn square_emitter_over_black_floor() {
    let tmp = TempDir::new("emitter");
    let b = bake(&options(
        Path::new("tests/data/emitter-over-floor.gltf"),
        tmp.join("out"),
        50_000,
        10.0,
        Quality::Default,
    ));
    let (radiance, height) = (1.0f64, 1.0f64);
    let (mut worst, mut probed) = (0.0f64, 0usize);
    let mut centre = None;
    for (i, samples) in b.covered() {
        let s0 = &samples[0];
        // Floor texels within 1.5 m of the emitter's centre (E > 0.03 W/m² there).
        if b.surface_of(s0) != "floor" || s0.position.x.abs().max(s0.position.z.abs()) > 1.5 {
            continue;
        }
        let expected: f64 = samples
            .iter()
            .map(|s| {
                let (x, z) = (s.position.x as f64, s.position.z as f64);
                let h = height - s.position.y as f64;
                let e = rectangle_irradiance(radiance, h, -0.5 - x, 0.5 - x, -0.5 - z, 0.5 - z);
                s.weight as f64 * e
            })
            .sum();
        let err = rel_err(&b.direct, i, expected);
        assert!(
            err.abs() < 1e-4,
            "texel {i} at {}: E {} vs {expected}, error {err:+.2e}",
            s0.position,
            red(&b.direct, i)
        );
        assert_eq!(b.indirect.pixels[i][..3], [0.0; 3], "texel {i}: indirect");
        worst = worst.max(err.abs());
        probed += 1;
        if s0.position.x.abs().max(s0.position.z.abs()) < 0.06 {
            centre = Some((red(&b.direct, i), expected));
        }
    }
    println!(
        "emitter: {probed} texels, worst error {worst:.2e}, centre {centre:?} (closed form \
         0.75227)"
    );
    assert!(probed > 500);
    // No shadow-ray noise at all: the two independent half-bakes agree bit for bit.
    let quality = &b.report.photon.as_ref().unwrap().map_quality;
    assert_eq!(quality.noise_p95, 0.0, "map quality {quality:?}");
}

/// One furnace texel: its first sample's position, whether it lies on a junction (a sample
/// within a texel of another face), the relative errors of direct, indirect and total light,
/// and σ of the direct estimate.
struct FurnaceTexel {
    index: usize,
    at: Vec3,
    junction: bool,
    errors: [f64; 3],
}

/// Quads per side of each furnace face: 6 faces × 8² quads × 2 = 768 emitting triangles.
const FURNACE_GRID: usize = 8;

/// Bakes the furnace box, every face split into a grid of quads, and measures every covered
/// texel.
fn furnace_texels() -> Vec<FurnaceTexel> {
    let tmp = TempDir::new("furnace");
    let mut builder = SceneBuilder::new();
    let wall = builder.material(MaterialDesc::diffuse(Rgb::splat(0.5)).emitting(Rgb::WHITE));
    for [a, b, _, d] in Cuboid::new(Vec3::ZERO, Vec3::ONE).faces(Facing::Inward) {
        let (u, v) = ((b - a) / FURNACE_GRID as f32, (d - a) / FURNACE_GRID as f32);
        for j in 0..FURNACE_GRID {
            for i in 0..FURNACE_GRID {
                let o = a + u * i as f32 + v * j as f32;
                builder.polygon(&[o, o + u, o + u + v, o + v], wall);
            }
        }
    }
    let path = write_scene(&tmp, "furnace", &builder);
    let b = bake(&options(
        &path,
        tmp.join("out"),
        2_000_000,
        20.0,
        Quality::Production,
    ));
    assert!(b.scene.lights.len() >= 6 * FURNACE_GRID * FURNACE_GRID * 2);
    b.covered()
        .map(|(i, samples)| FurnaceTexel {
            index: i,
            at: samples[0].position,
            // Distances to the four faces meeting the sample's own (the axis its normal is not
            // along).
            junction: samples.iter().any(|s| {
                (0..3).any(|a| {
                    s.normal[a].abs() < 0.5 && s.position[a].min(1.0 - s.position[a]) < 0.05
                })
            }),
            errors: [
                rel_err(&b.direct, i, PI),
                rel_err(&b.indirect, i, PI),
                rel_err(&b.total, i, 2.0 * PI),
            ],
        })
        .collect()
}

/// Checks the furnace texels `texels` against per-component bounds and prints what it
/// measured under `label`.
fn check_furnace(label: &str, texels: &[FurnaceTexel], bounds: [f64; 3]) {
    let mut worst = [0.0f64; 3];
    let mut mean = [0.0f64; 3];
    let mut failures = Vec::new();
    for t in texels {
        for c in 0..3 {
            worst[c] = worst[c].max(t.errors[c].abs());
            mean[c] += t.errors[c] / texels.len() as f64;
            if t.errors[c].abs() >= bounds[c] {
                failures.push((t.index, t.at, c, t.errors[c], bounds[c]));
            }
        }
    }
    println!(
        "furnace, {label}: {} texels; worst |error| / mean error: direct {:.4} / {:+.5}, \
         indirect {:.4} / {:+.5}, total {:.4} / {:+.5}; {} components out of bounds",
        texels.len(),
        worst[0],
        mean[0],
        worst[1],
        mean[1],
        worst[2],
        mean[2],
        failures.len()
    );
    assert!(
        failures.is_empty(),
        "{label}: (texel, position, component, error, bound): {:?}",
        &failures[..failures.len().min(10)]
    );
}

/// A closed cube whose six faces have albedo ρ = 0.5 and emit L = 1 inward, split into 768
/// emitting triangles: the irradiance at every interior point is π·L/(1 − ρ) = 2π, of which π
/// direct (the other faces fill the hemisphere) and π after one or more bounces. Every texel
/// is probed, those at the cube's edges and corners included.
///
/// Direct light is the analytic sum over the emitters with a visibility ratio that is exactly
/// 1 here, so it is exact to rounding wherever a sample sees the whole hemisphere; 1 % bounds
/// it (the specification's bound). Total light must be within 1 % everywhere, the junctions
/// (a sample within 5 cm of another face) included, which holds the indirect part (final
/// gathering through the irradiance cache) to 2 % off the junctions and 3 % on them. Measured
/// at 2 M photons: worst total error 0.57 % off the junctions and 0.97 % on them (mean
/// +0.04 % and +0.00 %). The junctions were 1.10 % (mean −0.16 %) before the precomputed
/// irradiance near concave edges counted only the part of its disc on its own face.
#[test]
fn furnace_box() {
    let texels = furnace_texels();
    assert!(texels.len() > 6 * 20 * 20, "{} texels", texels.len());
    let (junction, inner): (Vec<FurnaceTexel>, Vec<FurnaceTexel>) =
        texels.into_iter().partition(|t| t.junction);
    check_furnace("texels off the junctions", &inner, [0.01, 0.02, 0.01]);
    check_furnace("junction texels", &junction, [0.01, 0.03, 0.01]);
}

/// A directional light straight down through a closed 0.1 m glass slab (ior 1.5) onto a
/// black floor: under the slab E = (1 − R)²/(1 − R²)·E0 with R = 0.04, all of it caustic
/// (indirect); beside it E0, all of it direct.
#[test]
fn glass_slab_caustic() {
    let tmp = TempDir::new("slab");
    let e0 = 1.0f32;
    let mut builder = SceneBuilder::new();
    let black = builder.material(MaterialDesc::diffuse(Rgb::BLACK));
    builder.parallelogram(Parallelogram::square_facing_up(Vec3::ZERO, 3.0), black);
    let glass = builder.material(MaterialDesc::glass(1.5));
    builder.cuboid(
        &Cuboid::new(Vec3::new(-0.5, 0.5, -0.5), Vec3::new(0.5, 0.6, 0.5)),
        Facing::Outward,
        glass,
    );
    builder.light(LightDesc::Directional {
        direction: -Vec3::Y,
        irradiance: Rgb::splat(e0),
    });
    let path = write_scene(&tmp, "slab", &builder);
    let b = bake(&options(
        &path,
        tmp.join("out"),
        400_000,
        20.0,
        Quality::Preview,
    ));
    let r = kiln::material::fresnel_dielectric(1.0, 1.5) as f64;
    assert!((r - 0.04).abs() < 1e-6);
    let expected = (1.0 - r) * (1.0 - r) / (1.0 - r * r) * e0 as f64;
    let margin = 0.1f32;
    let (mut under, mut beside) = (Vec::new(), 0usize);
    for (i, samples) in b.covered() {
        let extent = samples
            .iter()
            .map(|s| s.position.x.abs().max(s.position.z.abs()))
            .fold((f32::INFINITY, 0.0f32), |(lo, hi), e| {
                (lo.min(e), hi.max(e))
            });
        if extent.1 < 0.5 - margin {
            assert_eq!(
                b.direct.pixels[i][..3],
                [0.0; 3],
                "texel {i}: glass blocks shadow rays"
            );
            under.push(rel_err(&b.indirect, i, expected));
        } else if extent.0 > 0.5 + margin {
            assert!(rel_err(&b.direct, i, e0 as f64).abs() < 1e-5, "texel {i}");
            assert_eq!(b.indirect.pixels[i][..3], [0.0; 3], "texel {i}");
            beside += 1;
        }
    }
    // Under the slab a texel holds the caustic map's k-NN cone estimate. The photons reaching
    // the slab are an image of the low-discrepancy emission sequence, each carrying the same
    // flux; the only randomness is the Fresnel choice at each face, so the photons arriving
    // under the slab are a Bernoulli thinning with P = 0.923 (the expected ratio). The kernel
    // sum over such a set has relative variance c·(1 − P)/(k − 2) (c = E[w²]/E[w]² of the
    // cone, k = CAUSTIC_K), against c/(k − 2) for Poisson photons; the mean over the probed
    // texels is the estimate over all N photons in their area: c·(1 − P)/N.
    let (c, k) = (Kernel::Cone.variance_factor(), CAUSTIC_K as f64);
    let p = expected / e0 as f64;
    let sigma = (c * (1.0 - p) / (k - 2.0)).sqrt();
    let m = under.len() as f64;
    let mean = under.iter().sum::<f64>() / m;
    let rms = (under.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / m).sqrt();
    let worst = under.iter().fold(0.0f64, |w, e| w.max(e.abs()));
    let caustic = b.report.photon.as_ref().unwrap().photons.stored_caustic as f64;
    // Caustic photons within the probed square (the slab's shadow, 1 m², less the margin).
    let n_probed = caustic * (1.0 - 2.0 * (margin as f64 + 0.025)).powi(2);
    let sigma_mean = (c * (1.0 - p) / n_probed).sqrt();
    println!(
        "glass slab: {} texels under, {beside} beside; under: mean error {mean:+.4} \
         (4σ {:.4}), rms {rms:.4} (σ {sigma:.4}), worst {worst:.4}",
        under.len(),
        4.0 * sigma_mean
    );
    assert!(
        worst < 4.0 * sigma,
        "worst texel {worst} > 4σ = {}",
        4.0 * sigma
    );
    assert!(mean.abs() < (4.0 * sigma_mean).min(0.05), "mean {mean}");
    assert!(under.len() > 200 && beside > 2000);
}

/// The same seed gives bit-identical EXRs and light probes on one and on two threads.
#[test]
fn bake_is_bit_identical_across_thread_counts() {
    let tmp = TempDir::new("threads");
    let run = |threads: usize| {
        let mut opts = options(
            Path::new("scenes/cornell-box.gltf"),
            tmp.join(&format!("out-{threads}")),
            50_000,
            30.0,
            Quality::Preview,
        );
        opts.probes = true;
        opts.max_probes = 600;
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run_bake(&opts, &mut Progress::new(true)).unwrap())
            .out
    };
    let (one, two) = (run(1), run(2));
    let probes = std::fs::read(one.join("probes.json")).unwrap();
    assert!(probes.len() > 1000, "probes.json holds probes");
    for file in [
        "photon/direct.exr",
        "photon/indirect.exr",
        "photon/total.exr",
        "probes.json",
    ] {
        let (a, b) = (
            std::fs::read(one.join(file)).unwrap(),
            std::fs::read(two.join(file)).unwrap(),
        );
        assert!(a == b, "{file} differs between 1 and 2 threads");
    }
}

/// The measured Cornell box's block footprints on the floor (x, z in metres, from
/// /work/shared/reference/cornell-box.md).
const SHORT_BLOCK: [(f64, f64); 4] = [
    (0.130, 0.065),
    (0.082, 0.225),
    (0.240, 0.272),
    (0.290, 0.114),
];
const TALL_BLOCK: [(f64, f64); 4] = [
    (0.423, 0.247),
    (0.265, 0.296),
    (0.314, 0.456),
    (0.472, 0.406),
];
/// The light quad (x, z), 0.5 mm under the ceiling.
const LIGHT: [(f64, f64); 4] = [
    (0.213, 0.227),
    (0.343, 0.227),
    (0.343, 0.332),
    (0.213, 0.332),
];

/// No texel of the Cornell box is black at wall junctions or chart borders.
///
/// The threshold: a texel's total irradiance is at least 1/8 of the median *indirect*
/// irradiance of its surface. Indirect light reaches every point in the box that is not
/// enclosed (the floor under a block, the ceiling above the light quad, both excluded by their
/// measured footprints): even in a trihedral corner with its direct light shadowed, a quarter
/// of the cosine-weighted hemisphere stays open onto the room, and the surfaces it sees are
/// lit no less than half as much as the typical ones — 1/4 × 1/2. A texel made black by a
/// sample inside a wall or a gather from behind one reads ~0, far below.
#[test]
fn cornell_box_has_no_black_texels() {
    let tmp = TempDir::new("cornell");
    let b = bake(&options(
        Path::new("scenes/cornell-box.gltf"),
        tmp.join("out"),
        200_000,
        60.0,
        Quality::Preview,
    ));
    // Texels legitimately dark: floor under a block, ceiling above the light quad.
    let hidden = |s: &kiln::lightmap::TexelSample, surface: &str| {
        let xz = (s.position.x as f64, s.position.z as f64);
        match surface {
            "floor" => inside_convex(&SHORT_BLOCK, xz) || inside_convex(&TALL_BLOCK, xz),
            "ceiling" => inside_convex(&LIGHT, xz),
            _ => false,
        }
    };
    // Within 2 cm of the light quad's rectangle, outside it.
    let around_light = |s: &kiln::lightmap::TexelSample| {
        let (x, z) = (s.position.x as f64, s.position.z as f64);
        let (dx, dz) = ((0.213 - x).max(x - 0.343), (0.227 - z).max(z - 0.332));
        dx.max(dz) > 0.0 && dx < 0.02 && dz < 0.02
    };
    // Per surface: (texel, total, indirect, near a chart border, ceiling around the light).
    type Texel = (usize, f64, f64, bool, bool);
    let mut by_surface: std::collections::BTreeMap<String, Vec<Texel>> = Default::default();
    for (i, samples) in b.covered() {
        let surface = b.surface_of(&samples[0]).to_string();
        if samples.iter().any(|s| hidden(s, &surface)) {
            continue;
        }
        let ring = surface == "ceiling" && samples.iter().all(around_light);
        by_surface.entry(surface).or_default().push((
            i,
            red(&b.total, i),
            red(&b.indirect, i),
            b.near_border(i, 2),
            ring,
        ));
    }
    let (mut borders, mut ring) = (0, 0);
    for (surface, texels) in &by_surface {
        let mut indirect: Vec<f64> = texels.iter().map(|t| t.2).collect();
        let threshold = median(&mut indirect) / 8.0;
        let lowest = |keep: &dyn Fn(&Texel) -> bool| {
            texels
                .iter()
                .filter(|t| keep(t))
                .fold(f64::INFINITY, |m, t| m.min(t.1))
        };
        println!(
            "{surface}: {} texels, threshold {threshold:.4}; lowest total / threshold: all \
             {:.2}, within 2 texels of a chart border {:.2}, ceiling around the light {:.2}",
            texels.len(),
            lowest(&|_| true) / threshold,
            lowest(&|t| t.3) / threshold,
            lowest(&|t| t.4) / threshold,
        );
        for &(i, total, _, border, around) in texels {
            assert!(
                total >= threshold,
                "{surface} texel {i} (border {border}, around the light {around}): total \
                 {total:.4} < {threshold:.4}"
            );
            borders += border as usize;
            ring += around as usize;
        }
    }
    assert!(
        borders > 1000 && ring >= 8,
        "{borders} border texels, {ring} around the light"
    );
}

/// Bad input fails with `Error::Input` and leaves no output folder, not even a temporary one.
#[test]
fn bad_input_leaves_no_output() {
    for file in [
        "tests/data/no-light.gltf",
        "tests/data/invalid-json.gltf",
        "tests/data/not-gltf.gltf",
        "tests/data/index-out-of-range.gltf",
        "tests/data/missing-buffer.gltf",
    ] {
        let tmp = TempDir::new("bad");
        let opts = options(
            Path::new(file),
            tmp.join("out"),
            1000,
            10.0,
            Quality::Preview,
        );
        match run_bake(&opts, &mut Progress::new(true)) {
            Err(Error::Input { file: f, .. }) => assert_eq!(f, Path::new(file)),
            Err(e) => panic!("{file}: not an input error: {e}"),
            Ok(_) => panic!("{file}: baked"),
        }
        let left: Vec<_> = std::fs::read_dir(&tmp.0).unwrap().collect();
        assert!(left.is_empty(), "{file}: left {left:?}");
    }
}
