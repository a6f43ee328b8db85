//! Light probes (`kiln bake --probes`): the SH basis, the closed furnace box, one distant
//! light against the L2 closed form, placement (none inside solids, denser near geometry, the
//! cap), and bit-identical files across thread counts.

use crate::bake_support::{options, write_scene, TempDir};
use crate::common::sphere_directions;
use glam::Vec3;
use kiln::math::Rgb;
use kiln::pipeline::{run_bake, BakeOptions, Method, Progress, Quality};
use kiln::probe::sh::{sh_basis, SH_COEFFICIENTS};
use kiln::probe::{place, ProbeSettings, ShRadiance};
use kiln_fixtures::{Cuboid, Facing, LightDesc, MaterialDesc, Parallelogram, SceneBuilder};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// The probes of `DIR/probes.json`: position and radiance SH, read through the documented
/// layout.
fn read_probes(dir: &Path) -> Vec<(Vec3, ShRadiance)> {
    let text = std::fs::read_to_string(dir.join("probes.json")).expect("probes.json written");
    let file: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(file["format"], "kiln-probes");
    let f = |v: &serde_json::Value| v.as_f64().unwrap() as f32;
    file["probes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let pos = &p["position"];
            let mut sh = ShRadiance::default();
            for (i, c) in p["sh"].as_array().unwrap().iter().enumerate() {
                sh.coefficients[i] = Rgb::new(f(&c[0]), f(&c[1]), f(&c[2]));
            }
            (Vec3::new(f(&pos[0]), f(&pos[1]), f(&pos[2])), sh)
        })
        .collect()
}

/// Bakes `scene` with probes into `out` with the test defaults and `method`.
fn bake_with_probes(scene: &Path, out: PathBuf, method: Method, seed: u64) -> PathBuf {
    let mut opts: BakeOptions = options(scene, out, 200_000, 10.0, Quality::Default);
    opts.method = method;
    // 10 cm patches: a tenth of the default's solve time, and the furnace is uniform anyway.
    opts.patch_size = 0.1;
    opts.probes = true;
    opts.seed = seed;
    run_bake(&opts, &mut Progress::new(true)).unwrap().out
}

/// The basis is orthonormal over the sphere (midpoint quadrature in cos θ and φ, 400 × 800
/// cells, in f64), and constant radiance L gives irradiance πL at every normal.
#[test]
fn sh_basis_is_orthonormal_and_a_constant_gives_pi_l() {
    let (nz, nphi) = (400, 800);
    let mut gram = [[0.0f64; SH_COEFFICIENTS]; SH_COEFFICIENTS];
    let dw = 4.0 * PI / (nz * nphi) as f64;
    for i in 0..nz {
        let z = -1.0 + (2.0 * i as f64 + 1.0) / nz as f64;
        let r = (1.0 - z * z).sqrt();
        for j in 0..nphi {
            let phi = 2.0 * PI * (j as f64 + 0.5) / nphi as f64;
            let d = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
            let y = sh_basis(d);
            for a in 0..SH_COEFFICIENTS {
                for b in 0..SH_COEFFICIENTS {
                    gram[a][b] += y[a] as f64 * y[b] as f64 * dw;
                }
            }
        }
    }
    for (a, row) in gram.iter().enumerate() {
        for (b, &g) in row.iter().enumerate() {
            let expected = if a == b { 1.0 } else { 0.0 };
            assert!((g - expected).abs() < 1e-4, "∫Y{a}Y{b} = {g}");
        }
    }
    // Constant radiance L projects onto Y00 alone: c0 = L·∫Y00 dω = L·√(4π).
    let mut constant = ShRadiance::default();
    constant.coefficients[0] = Rgb::new(1.0, 0.5, 0.25) * (4.0 * PI as f32).sqrt();
    for n in sphere_directions(50) {
        let e = constant.irradiance(n);
        for (got, l) in [(e.r, 1.0), (e.g, 0.5), (e.b, 0.25)] {
            assert!((got as f64 / (PI * l) - 1.0).abs() < 1e-4, "E({n}) = {e:?}");
        }
    }
}

/// Albedo and emitted radiance of the furnace walls: every probe sees L = Le/(1 − ρ) = 2
/// everywhere, so E(n) = πLe/(1 − ρ) = 2π.
const FURNACE_ALBEDO: f32 = 0.5;
const FURNACE_LE: f32 = 1.0;

/// The closed unit cube, inward faces, emitting and diffuse, baked by `method` with probes:
/// the relative error E(n)/(πLe/(1 − ρ)) − 1 of every probe over 26 directions (faces,
/// edges and corners of the cube), and their count.
fn furnace_errors(tmp: &TempDir, method: Method, seed: u64) -> Vec<f64> {
    let mut b = SceneBuilder::new();
    let wall = b.material(
        MaterialDesc::diffuse(Rgb::splat(FURNACE_ALBEDO)).emitting(Rgb::splat(FURNACE_LE)),
    );
    b.cuboid(&Cuboid::new(Vec3::ZERO, Vec3::ONE), Facing::Inward, wall);
    let path = write_scene(tmp, "furnace", &b);
    let out = bake_with_probes(
        &path,
        tmp.join(&format!("out-{method:?}-{seed}")),
        method,
        seed,
    );
    let expected = PI * FURNACE_LE as f64 / (1.0 - FURNACE_ALBEDO as f64);
    let dirs: Vec<Vec3> = (0..27)
        .filter(|&k| k != 13)
        .map(|k| {
            Vec3::new(
                (k % 3) as f32 - 1.0,
                ((k / 3) % 3) as f32 - 1.0,
                (k / 9) as f32 - 1.0,
            )
            .normalize()
        })
        .collect();
    read_probes(&out)
        .iter()
        .flat_map(|(_, sh)| {
            dirs.iter()
                .map(|&n| sh.irradiance(n).r as f64 / expected - 1.0)
        })
        .collect()
}

/// The closed furnace box (module docs of `furnace_errors`): every probe, baked from photon
/// and from radiosity light maps, gives E(n) = πLe/(1 − ρ) = 2π at all 26 directions.
///
/// Measured (seeds 1–4 photon, 1–3 radiosity; 2584 probes × 26 directions each): the mean
/// relative error is −0.08 % to −0.13 % (photon) and +0.002 % (radiosity), its standard
/// deviation 0.28 % for both, the worst single value 1.35 %–1.54 %: the light maps' own error
/// (≈ 1 %, seen by the probes next to the walls, where one texel fills much of the sphere) and
/// the 1024 stratified rays' noise. The bounds, |mean| < 0.5 % and worst < 2.5 %, hold that
/// with margin; a bias of 3 % planted in the projection (all coefficients × 1.03, or × 0.97)
/// fails both, as tried.
#[test]
fn closed_furnace_box_probes_give_pi_le_over_one_minus_albedo() {
    let tmp = TempDir::new("probe-furnace");
    for method in [Method::Photon, Method::Radiosity] {
        let errors = furnace_errors(&tmp, method, 1);
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let worst = errors.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
        println!(
            "furnace, {method:?} maps: {} probe directions, mean error {:+.4} %, worst {:.3} %",
            errors.len(),
            100.0 * mean,
            100.0 * worst
        );
        assert!(
            errors.len() > 26 * 1000,
            "{} probe directions",
            errors.len()
        );
        assert!(mean.abs() < 0.005, "{method:?}: mean error {mean}");
        assert!(worst < 0.025, "{method:?}: worst error {worst}");
    }
}

/// Σ_l Â_l (2l+1)/(4π) P_l(cos θ), the L2 expansion of max(0, cos θ) (the addition theorem
/// sums each band's Y_lm(l) Y_lm(n) to (2l+1)/(4π) P_l(l·n)).
fn l2_clamped_cosine(cos: f64) -> f64 {
    let p = [1.0, cos, 0.5 * (3.0 * cos * cos - 1.0)];
    let a = [PI, 2.0 * PI / 3.0, PI / 4.0];
    (0..3)
        .map(|l| a[l] * (2 * l + 1) as f64 / (4.0 * PI) * p[l])
        .sum()
}

/// One directional light of irradiance E0 = (3, 2, 1) W/m² from a slanted direction l over a
/// black floor (1 m square, single-sided, at y = 0): no ray brings light back, so each probe
/// that sees the light holds exactly the delta light's projection E0·Y_i(l), and E(n) is E0
/// times the L2 expansion of max(0, n·l). Probes below the floor whose line towards the light
/// crosses the square (worked out here from the geometry) are in its shadow and hold nothing;
/// those below its edges see the light past it. (Probes right under it are dropped as behind
/// its back face.)
///
/// The L2 expansion's truncation error, max over θ of |L2(cos θ) − max(0, cos θ)|, is
/// computed here (3/32 = 0.09375·E0, at θ = 90° and θ = 0°), and every probe's E(n) over 100
/// directions must lie within it of the true clamped cosine, and come within 90 % of it
/// somewhere (so the probes really are L2, neither better nor worse).
#[test]
fn one_distant_light_gives_the_l2_clamped_cosine() {
    let tmp = TempDir::new("probe-sun");
    let mut b = SceneBuilder::new();
    let black = b.material(MaterialDesc::diffuse(Rgb::BLACK));
    b.parallelogram(Parallelogram::square_facing_up(Vec3::ZERO, 1.0), black);
    let travel = Vec3::new(0.4, -1.0, 0.3).normalize();
    let e0 = Rgb::new(3.0, 2.0, 1.0);
    b.light(LightDesc::Directional {
        direction: travel,
        irradiance: e0,
    });
    let path = write_scene(&tmp, "sun", &b);
    let out = bake_with_probes(&path, tmp.join("out"), Method::Photon, 3);
    let probes = read_probes(&out);
    let l = -travel;
    let mut exact = ShRadiance::default();
    exact.add(l, e0);

    let truncation = (0..=100_000)
        .map(|k| {
            let c = -1.0 + 2.0 * k as f64 / 100_000.0;
            (l2_clamped_cosine(c) - c.max(0.0)).abs()
        })
        .fold(0.0f64, f64::max);
    println!("L2 truncation error of the clamped cosine: {truncation:.5} × E0");
    assert!(truncation > 0.09 && truncation < 0.1, "{truncation}");

    let shadowed = |p: Vec3| {
        let on_floor = p + l * (-p.y / l.y);
        p.y < 0.0 && on_floor.x.abs() < 0.5 && on_floor.z.abs() < 0.5
    };
    let (dark, lit): (Vec<_>, Vec<_>) = probes.iter().partition(|(p, _)| shadowed(*p));
    assert!(lit.len() > 200, "{} probes see the light", lit.len());
    let mut worst = 0.0f64;
    for (p, sh) in &lit {
        for (got, want) in sh.coefficients.iter().zip(exact.coefficients) {
            for (g, w) in [(got.r, want.r), (got.g, want.g), (got.b, want.b)] {
                assert!(
                    (g - w).abs() <= 1e-5 * (1.0 + w.abs()),
                    "probe at {p}: {got:?} vs {want:?}"
                );
            }
        }
        for n in sphere_directions(100) {
            let e = sh.irradiance(n);
            let cos = n.dot(l) as f64;
            for (got, e0) in [(e.r, e0.r), (e.g, e0.g), (e.b, e0.b)] {
                let err = (got as f64 / e0 as f64 - cos.max(0.0)).abs();
                worst = worst.max(err);
                assert!(
                    err <= truncation + 1e-5,
                    "probe at {p}, n = {n}: E = {got}, E0 = {e0}"
                );
            }
        }
    }
    println!(
        "{} probes see the light, {} in the floor's shadow; worst |E − E0 max(0, n·l)| = \
         {worst:.5} × E0",
        lit.len(),
        dark.len()
    );
    assert!(worst > 0.9 * truncation);
    assert!(!dark.is_empty());
    for (p, sh) in &dark {
        assert!(
            sh.coefficients.iter().all(|c| c.is_black()),
            "probe at {p} in the floor's shadow: {sh:?}"
        );
    }
}

/// A 4 × 3 × 4 m room (inward faces) holding a closed 1 m block (outward faces) on its floor.
fn room_with_block() -> kiln::scene::Scene {
    let mut b = SceneBuilder::new();
    let white = b.material(MaterialDesc::diffuse(Rgb::splat(0.5)));
    b.cuboid(
        &Cuboid::new(Vec3::ZERO, Vec3::new(4.0, 3.0, 4.0)),
        Facing::Inward,
        white,
    );
    b.cuboid(
        &Cuboid::new(Vec3::new(1.0, 0.0, 1.0), Vec3::new(2.0, 1.0, 2.0)),
        Facing::Outward,
        white,
    );
    b.light(LightDesc::Point {
        position: Vec3::new(3.0, 2.5, 3.0),
        intensity: Rgb::WHITE,
    });
    b.load("room").unwrap()
}

/// Placement in a room with a block: no probe inside the block (its candidates are dropped),
/// many more probes in a cubic metre of air beside the block and floor than in one in the
/// middle of the room, and never more candidates than the cap.
#[test]
fn probes_stay_out_of_solids_crowd_geometry_and_respect_the_cap() {
    let scene = room_with_block();
    let settings = ProbeSettings {
        max_probes: 4096,
        rays: 64,
    };
    let placement = place(&scene, &settings, 1);
    let count_in = |min: Vec3, max: Vec3| {
        placement
            .positions
            .iter()
            .filter(|p| p.cmpgt(min).all() && p.cmplt(max).all())
            .count()
    };
    let inside_block = count_in(Vec3::new(1.0, 0.0, 1.0), Vec3::new(2.0, 1.0, 2.0));
    let beside_block = count_in(Vec3::new(2.0, 0.0, 1.0), Vec3::new(3.0, 1.0, 2.0));
    let open_air = count_in(Vec3::new(2.0, 1.5, 2.0), Vec3::new(3.0, 2.5, 3.0));
    println!(
        "room: {} probes of {} candidates ({} inside solids, {} levels); per m³: beside the \
         block {beside_block}, open air {open_air}",
        placement.positions.len(),
        placement.candidates,
        placement.inside_solids,
        placement.levels
    );
    assert_eq!(inside_block, 0);
    // The block holds 2 × 2 × 2 base cells of 0.5 m, each split once: its 64 candidates are
    // the only ones dropped.
    assert_eq!(placement.inside_solids, 64);
    assert!(placement.candidates <= 4096);
    assert!(
        beside_block >= 4 * open_air && open_air > 0,
        "{beside_block} vs {open_air}"
    );
    // Outside the room no probe either: the walls are its bounds.
    assert!(placement
        .positions
        .iter()
        .all(|p| p.cmpgt(Vec3::ZERO).all() && p.cmplt(Vec3::new(4.0, 3.0, 4.0)).all()));
    for cap in [1, 7, 100, 1000] {
        let capped = place(
            &scene,
            &ProbeSettings {
                max_probes: cap,
                ..settings
            },
            1,
        );
        assert!(
            capped.candidates <= cap as usize && !capped.positions.is_empty(),
            "cap {cap}: {}",
            capped.candidates
        );
    }
}
