//! Radiosity against closed forms: the lecture's Jacobi / Gauss-Seidel tables, form factors of
//! standard configurations for both estimators, the closed furnace box, an emitter above a
//! black floor, overshooting, reciprocity and determinism.

use glam::Vec3;
use kiln::math::Rgb;
use kiln::radiosity::linear::{iterates, DenseMatrix, Iteration};
use kiln::radiosity::{
    solve, FormFactorMethod, FormFactors, HemicubeFormFactors, PatchSet, RadiositySettings,
    RadiositySolution, RayCastFormFactors, Solver,
};
use kiln::scene::Scene;
use kiln_fixtures::{
    cornell_box, Cuboid, Facing, LightDesc, MaterialDesc, Parallelogram, SceneBuilder,
};
use rayon::prelude::*;
use std::f64::consts::PI;

// ---------------------------------------------------------------------------------------------
// The lecture's 2 × 2 example: [[2, 1], [1, 2]] (x, y) = (8, 10), exact (2, 4).

/// Rows "x y" as printed in the lecture (iteration 1 = the initial guess).
const JACOBI_FROM_ZERO: &str = "0 0|4 5|1.5 3|2.5 4.25|1.875 3.75|2.125 4.0625|1.96875 3.9375|\
2.03125 4.015625|1.9921875 3.984375|2.0078125 4.00390625|1.998046875 3.99609375|\
2.001953125 4.000976563|1.999511719 3.999023438|2.000488281 4.000244141|1.99987793 3.999755859|\
2.00012207 4.000061035|1.999969482 3.999938965|2.000030518 4.000015259|1.999992371 3.999984741|\
2.000007629 4.000003815";
const GAUSS_SEIDEL_FROM_ZERO: &str = "0 0|4 3|2.5 3.75|2.125 3.9375|2.03125 3.984375|\
2.007813 3.996094|2.001953 3.999023|2.000488 3.999756|2.000122 3.999939|2.000031 3.999985|\
2.000008 3.999996|2.000002 3.999999|2 4|2 4|2 4|2 4|2 4|2 4|2 4|2 4";
const JACOBI_FROM_GUESS: &str = "2 3|2.5 4|2 3.75|2.125 4|2 3.9375|2.03125 4|2 3.984375|\
2.0078125 4|2 3.99609375|2.001953125 4|2 3.999023438|2.000488281 4|2 3.999755859|2.00012207 4|\
2 3.999938965|2.000030518 4|2 3.999984741|2.000007629 4|2 3.999996185|2.000001907 4";
const GAUSS_SEIDEL_FROM_GUESS: &str = "2 3|2.5 3.75|2.125 3.9375|2.03125 3.984375|\
2.007813 3.996094|2.001953 3.999023|2.000488 3.999756|2.000122 3.999939|2.000031 3.999985|\
2.000008 3.999996|2.000002 3.999999|2 4|2 4|2 4|2 4|2 4|2 4|2 4|2 4|2 4";

/// |value − printed| within half a unit of the printed number's last digit. Where the table
/// prints an integer for a Gauss-Seidel value, its column has six decimals.
fn matches_printed(value: f64, printed: &str, decimals_when_integer: usize) -> bool {
    let decimals = printed
        .split_once('.')
        .map_or(decimals_when_integer, |(_, f)| f.len());
    let p: f64 = printed.parse().unwrap();
    (value - p).abs() <= 0.5 * 10f64.powi(-(decimals as i32)) + 1e-12
}

fn check_table(method: Iteration, x0: [f64; 2], table: &str, decimals_when_integer: usize) {
    let a = DenseMatrix::from_rows(&[&[2.0, 1.0], &[1.0, 2.0]]);
    let rows: Vec<&str> = table.split('|').collect();
    assert_eq!(rows.len(), 20);
    let xs = iterates(method, &a, &[8.0, 10.0], &x0, rows.len() - 1);
    for (k, (row, x)) in rows.iter().zip(&xs).enumerate() {
        let printed: Vec<&str> = row.split_whitespace().collect();
        for c in 0..2 {
            assert!(
                matches_printed(x[c], printed[c], decimals_when_integer),
                "{method:?} from {x0:?}, iteration {}: {} printed {}",
                k + 1,
                x[c],
                printed[c]
            );
        }
    }
}

#[test]
fn lecture_jacobi_and_gauss_seidel_tables() {
    check_table(Iteration::Jacobi, [0.0, 0.0], JACOBI_FROM_ZERO, 0);
    check_table(
        Iteration::GaussSeidel,
        [0.0, 0.0],
        GAUSS_SEIDEL_FROM_ZERO,
        6,
    );
    check_table(Iteration::Jacobi, [2.0, 3.0], JACOBI_FROM_GUESS, 0);
    check_table(
        Iteration::GaussSeidel,
        [2.0, 3.0],
        GAUSS_SEIDEL_FROM_GUESS,
        6,
    );
}

// ---------------------------------------------------------------------------------------------
// Form factors against closed forms.

/// Parallel, directly opposed rectangles a × b at distance c (Siegel & Howell).
fn parallel_rectangles(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (x2, y2) = (x * x, y * y);
    2.0 / (PI * x * y)
        * (((1.0 + x2) * (1.0 + y2) / (1.0 + x2 + y2)).sqrt().ln()
            + x * (1.0 + y2).sqrt() * (x / (1.0 + y2).sqrt()).atan()
            + y * (1.0 + x2).sqrt() * (y / (1.0 + x2).sqrt()).atan()
            - x * x.atan()
            - y * y.atan())
}

/// Perpendicular rectangles sharing an edge of length l: from the one of width w to the one
/// of height h (Siegel & Howell).
fn perpendicular_rectangles(l: f64, w: f64, h: f64) -> f64 {
    let (hh, ww) = (h / l, w / l);
    let (h2, w2) = (hh * hh, ww * ww);
    let s = (h2 + w2).sqrt();
    let log = ((1.0 + w2) * (1.0 + h2) / (1.0 + w2 + h2)).ln()
        + w2 * (w2 * (1.0 + w2 + h2) / ((1.0 + w2) * (w2 + h2))).ln()
        + h2 * (h2 * (1.0 + h2 + w2) / ((1.0 + h2) * (h2 + w2))).ln();
    (ww * (1.0 / ww).atan() + hh * (1.0 / hh).atan() - s * (1.0 / s).atan() + 0.25 * log)
        / (PI * ww)
}

/// Differential area facing a parallel a × b rectangle at height c, above one of its corners.
fn point_to_rectangle_corner(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

/// Area-weighted form factor from the patches of triangles `from` to those of triangles `to`.
fn surface_form_factor(ff: &impl FormFactors, patches: &PatchSet, from: &[u32], to: &[u32]) -> f64 {
    let n = patches.len();
    // Rows in parallel (one scratch and row buffer per rayon job), summed in patch order so
    // the result does not depend on the thread count.
    let rows: Vec<(f64, f64)> = patches
        .patches
        .par_iter()
        .enumerate()
        .filter(|(_, p)| from.contains(&p.triangle))
        .map_init(
            || (ff.scratch(), vec![0.0f32; n]),
            |(scratch, row), (i, p)| {
                ff.row(i, scratch, row);
                let to_sum: f64 = patches
                    .patches
                    .iter()
                    .zip(row.iter())
                    .filter(|(q, _)| to.contains(&q.triangle))
                    .map(|(_, &f)| f as f64)
                    .sum();
                (p.area as f64 * to_sum, p.area as f64)
            },
        )
        .collect();
    let (sum, area) = rows
        .iter()
        .fold((0.0, 0.0), |(s, a), (ds, da)| (s + ds, a + da));
    sum / area
}

/// Both estimators' surface form factors from triangles `from` to `to` (and back, for
/// reciprocity), each within `tolerance` (relative) of `exact`.
fn check_both_methods(
    scene: &Scene,
    patch_size: f32,
    from: &[u32],
    to: &[u32],
    exact: f64,
    what: &str,
) {
    let patches = PatchSet::build(scene, patch_size);
    let hemicube = HemicubeFormFactors::new(scene, &patches, 256);
    let raycast = RayCastFormFactors::new(scene, &patches, 16, 7);
    let area = |ids: &[u32]| -> f64 {
        patches
            .patches
            .iter()
            .filter(|p| ids.contains(&p.triangle))
            .map(|p| p.area as f64)
            .sum()
    };
    for (name, f_ab, f_ba) in [
        (
            "hemicube",
            surface_form_factor(&hemicube, &patches, from, to),
            surface_form_factor(&hemicube, &patches, to, from),
        ),
        (
            "ray-cast",
            surface_form_factor(&raycast, &patches, from, to),
            surface_form_factor(&raycast, &patches, to, from),
        ),
    ] {
        let err = (f_ab - exact).abs() / exact;
        println!(
            "{what} {name}: F = {f_ab:.5}, exact {exact:.5}, error {:.3}%",
            100.0 * err
        );
        assert!(err < 0.01, "{what} {name}: F = {f_ab} vs exact {exact}");
        let recip = (area(from) * f_ab - area(to) * f_ba).abs() / (area(from) * f_ab);
        println!(
            "{what} {name}: surface reciprocity error {:.3}%",
            100.0 * recip
        );
        assert!(
            recip < 0.01,
            "{what} {name}: A_a F_ab vs A_b F_ba differ by {recip}"
        );
    }
}

fn black() -> MaterialDesc {
    MaterialDesc::diffuse(Rgb::BLACK)
}

/// The parallelogram `origin + s·u + t·v`, s, t in [0, 1], facing u × v.
fn quad(origin: Vec3, u: Vec3, v: Vec3) -> Parallelogram {
    Parallelogram::new(origin, u, v)
}

#[test]
fn parallel_squares_form_factor() {
    let mut s = SceneBuilder::new();
    let m = s.material(black());
    s.parallelogram(quad(Vec3::ZERO, Vec3::X, Vec3::Y), m); // z = 0, facing +z
    s.parallelogram(quad(Vec3::Z, Vec3::Y, Vec3::X), m); // z = 1, facing −z
    let scene = s.load("parallel-squares").unwrap();
    check_both_methods(
        &scene,
        0.1,
        &[0, 1],
        &[2, 3],
        parallel_rectangles(1.0, 1.0, 1.0),
        "parallel squares",
    );
}

#[test]
fn perpendicular_rectangles_form_factor() {
    let mut s = SceneBuilder::new();
    let m = s.material(black());
    // Shared edge along x (length 1); floor of width 0.5 along y, wall of height 0.8 along z.
    s.parallelogram(quad(Vec3::ZERO, Vec3::X, Vec3::Y * 0.5), m); // floor, facing +z
    s.parallelogram(quad(Vec3::ZERO, Vec3::Z * 0.8, Vec3::X), m); // wall at y = 0, facing +y
    let scene = s.load("perpendicular").unwrap();
    check_both_methods(
        &scene,
        0.05,
        &[0, 1],
        &[2, 3],
        perpendicular_rectangles(1.0, 0.5, 0.8),
        "perpendicular rectangles",
    );
}

#[test]
fn differential_area_to_coaxial_disc() {
    let (r, h) = (0.5f32, 1.0f32);
    let mut s = SceneBuilder::new();
    let m = s.material(black());
    let e = 0.002;
    s.parallelogram(
        quad(Vec3::new(-e, -e, 0.0), Vec3::X * 2.0 * e, Vec3::Y * 2.0 * e),
        m,
    ); // the receiver
    s.disc(Vec3::Z * h, -Vec3::Z, r, 256, m);
    let scene = s.load("disc").unwrap();
    let disc: Vec<u32> = (2..scene.triangles.len() as u32).collect();
    let patches = PatchSet::build(&scene, 0.1);
    let exact = (r * r / (r * r + h * h)) as f64;
    let hemicube = HemicubeFormFactors::new(&scene, &patches, 256);
    let raycast = RayCastFormFactors::new(&scene, &patches, 16, 3);
    for (name, f) in [
        (
            "hemicube",
            surface_form_factor(&hemicube, &patches, &[0, 1], &disc),
        ),
        (
            "ray-cast",
            surface_form_factor(&raycast, &patches, &[0, 1], &disc),
        ),
    ] {
        let err = (f - exact).abs() / exact;
        println!(
            "disc {name}: F = {f:.5}, exact {exact:.5}, error {:.3}%",
            100.0 * err
        );
        assert!(err < 0.01, "disc {name}: {f} vs {exact}");
    }
}

// ---------------------------------------------------------------------------------------------
// Whole solutions.

/// Area-weighted mean of `f` over the patches.
fn mean_over_patches(sol: &RadiositySolution, f: impl Fn(usize) -> f64) -> f64 {
    let (mut s, mut a) = (0.0, 0.0);
    for (i, p) in sol.patches.patches.iter().enumerate() {
        s += f(i) * p.area as f64;
        a += p.area as f64;
    }
    s / a
}

/// The closed unit box, every face of albedo `albedo` emitting radiance 1.
fn furnace_scene(albedo: f32) -> Scene {
    let mut s = SceneBuilder::new();
    let wall = s.material(MaterialDesc::diffuse(Rgb::splat(albedo)).emitting(Rgb::WHITE));
    s.cuboid(&Cuboid::new(Vec3::ZERO, Vec3::ONE), Facing::Inward, wall);
    s.load("furnace").unwrap()
}

#[test]
fn closed_furnace_box() {
    // Every wall: albedo 0.5, emitted radiance 1. Direct irradiance π everywhere; total
    // πLe / (1 − ρ) = 2π.
    let scene = furnace_scene(0.5);
    for (ff, solver) in [
        (FormFactorMethod::Hemicube, Solver::Shooting),
        (FormFactorMethod::Hemicube, Solver::GaussSeidel),
        (FormFactorMethod::RayCast, Solver::Jacobi),
    ] {
        let settings = RadiositySettings {
            patch_size: 0.25,
            hemicube_resolution: 64,
            form_factors: ff,
            solver,
            ..Default::default()
        };
        let sol = solve(&scene, &settings, &|_| {}).unwrap();
        let direct = mean_over_patches(&sol, |i| sol.patch_irradiance[i].direct.average() as f64);
        let total = mean_over_patches(&sol, |i| sol.patch_irradiance[i].total().average() as f64);
        let worst = sol
            .patch_irradiance
            .iter()
            .map(|e| (e.total().average() as f64 - 2.0 * PI).abs() / (2.0 * PI))
            .fold(0.0, f64::max);
        let at = sol.irradiance_at(0, 0.3, 0.3).unwrap().total().average() as f64;
        let s = &sol.stats;
        println!(
            "furnace {ff:?} {solver:?}: {} patches, direct {direct:.5} (π = {:.5}), total {total:.5} \
             (2π = {:.5}), worst patch {:.2}%, interpolated {at:.4}, {} iterations, {} shots, \
             residual {:.2e}, row sums {:.4}..{:.4}, reciprocity mean {:.3} max {:.3} over {} pairs",
            s.patches,
            PI,
            2.0 * PI,
            100.0 * worst,
            s.iterations,
            s.shots,
            s.residual,
            s.row_sums.min,
            s.row_sums.max,
            s.reciprocity.mean_relative_error,
            s.reciprocity.max_relative_error,
            s.reciprocity.pairs,
        );
        assert!((direct - PI).abs() < 0.01 * PI, "direct {direct}");
        assert!((total - 2.0 * PI).abs() < 0.01 * 2.0 * PI, "total {total}");
        assert!((at - 2.0 * PI).abs() < 0.03 * 2.0 * PI, "interpolated {at}");
        assert!(s.residual <= settings.tolerance);
        assert!(s.row_sums.max <= 1.0 + 1e-3);
    }
}

#[test]
fn overshooting_converges_to_plain_shooting_in_fewer_shots() {
    // A bright furnace (albedo 0.8: many bounces), where shooting has the most to gain. Both
    // runs stop at the same residual, so they agree to about the tolerance times the
    // interreflection factor 1 / (1 − ρ) = 5.
    let scene = furnace_scene(0.8);
    let run = |overshoot: f32| {
        let settings = RadiositySettings {
            patch_size: 0.25,
            hemicube_resolution: 32,
            overshoot,
            ..Default::default()
        };
        solve(&scene, &settings, &|_| {}).unwrap()
    };
    let (plain, over) = (run(0.0), run(RadiositySettings::default().overshoot));
    println!(
        "furnace ρ = 0.8: plain {} shots, overshooting {} shots",
        plain.stats.shots, over.stats.shots
    );
    assert!(over.stats.residual <= 1e-3 && plain.stats.residual <= 1e-3);
    assert!(
        over.stats.shots * 4 < plain.stats.shots * 3,
        "{} vs {} shots",
        over.stats.shots,
        plain.stats.shots
    );
    let exact = PI / (1.0 - 0.8);
    for (a, b) in plain.patch_irradiance.iter().zip(&over.patch_irradiance) {
        let (a, b) = (a.total().average() as f64, b.total().average() as f64);
        assert!((a - b).abs() < 0.01 * exact, "{a} vs {b}");
    }
    let total = mean_over_patches(&over, |i| over.patch_irradiance[i].total().average() as f64);
    assert!((total - exact).abs() < 0.01 * exact, "{total} vs {exact}");
}

/// Barycentrics (b1, b2) of `p` in the scene triangle containing it, with its id.
fn locate(scene: &Scene, p: Vec3) -> (u32, f32, f32) {
    for (id, t) in scene.triangles.iter().enumerate() {
        let (e1, e2, d) = (t.v1 - t.v0, t.v2 - t.v0, p - t.v0);
        let n = e1.cross(e2);
        if d.dot(n).abs() > 1e-5 * n.length() {
            continue;
        }
        let b1 = d.cross(e2).dot(n) / n.length_squared();
        let b2 = e1.cross(d).dot(n) / n.length_squared();
        if b1 >= -1e-6 && b2 >= -1e-6 && b1 + b2 <= 1.0 + 1e-6 {
            return (id as u32, b1, b2);
        }
    }
    panic!("no triangle contains {p}");
}

#[test]
fn emitter_above_black_floor() {
    // A 1 × 1 emitter of radiance L at height c above a black 2 × 2 floor: E = πL·F(point →
    // rectangle), by superposition of the four corner rectangles around the point.
    let (c, l) = (0.5f32, 2.0f32);
    let mut s = SceneBuilder::new();
    let floor = s.material(black());
    let light = s.material(MaterialDesc::diffuse(Rgb::BLACK).emitting(Rgb::splat(l)));
    s.parallelogram(
        quad(Vec3::new(-1.0, -1.0, 0.0), Vec3::X * 2.0, Vec3::Y * 2.0),
        floor,
    );
    s.parallelogram(quad(Vec3::new(-0.5, -0.5, c), Vec3::Y, Vec3::X), light);
    let scene = s.load("emitter-floor").unwrap();
    let exact = |x: f64, y: f64| -> f64 {
        let f: f64 = [
            (0.5 - x, 0.5 - y),
            (0.5 + x, 0.5 - y),
            (0.5 - x, 0.5 + y),
            (0.5 + x, 0.5 + y),
        ]
        .iter()
        .map(|&(a, b)| point_to_rectangle_corner(a, b, c as f64))
        .sum();
        PI * l as f64 * f
    };
    for ff in [FormFactorMethod::Hemicube, FormFactorMethod::RayCast] {
        let settings = RadiositySettings {
            patch_size: 0.08,
            form_factors: ff,
            ..Default::default()
        };
        let sol = solve(&scene, &settings, &|_| {}).unwrap();
        for (x, y) in [(0.0, 0.0), (0.2, 0.1), (-0.3, 0.3), (0.4, -0.4)] {
            let (t, b1, b2) = locate(&scene, Vec3::new(x, y, 0.0));
            let e = sol.irradiance_at(t, b1, b2).unwrap();
            let want = exact(x as f64, y as f64);
            let err = (e.direct.average() as f64 - want).abs() / want;
            println!(
                "emitter {ff:?} at ({x}, {y}): E = {:.4}, exact {want:.4}, error {:.2}%",
                e.direct.average(),
                100.0 * err
            );
            assert!(
                err < 0.03,
                "{ff:?} at ({x}, {y}): {} vs {want}",
                e.direct.average()
            );
            assert!(e.indirect.is_black(), "black floor reflects nothing");
        }
    }
}

#[test]
fn point_light_direct_and_specular_triangles() {
    // A point light of intensity I at height 1 over a floor: E = I cos θ / d² (shadow rays);
    // a mirror quad is no patch but still casts its shadow.
    let intensity = 3.0;
    let mut s = SceneBuilder::new();
    let floor = s.material(MaterialDesc::diffuse(Rgb::splat(0.5)));
    let mirror = s.material(MaterialDesc::mirror(Rgb::WHITE));
    s.parallelogram(
        quad(Vec3::new(-2.0, -2.0, 0.0), Vec3::X * 4.0, Vec3::Y * 4.0),
        floor,
    );
    s.parallelogram(
        quad(Vec3::new(0.5, 0.5, 0.5), Vec3::Y * 0.3, Vec3::X * 0.3),
        mirror,
    );
    s.light(LightDesc::Point {
        position: Vec3::Z,
        intensity: Rgb::splat(intensity),
    });
    let scene = s.load("point-light").unwrap();
    let settings = RadiositySettings {
        patch_size: 0.1,
        ..Default::default()
    };
    let sol = solve(&scene, &settings, &|_| {}).unwrap();
    assert_eq!(sol.stats.specular_triangles_skipped, 2);
    assert!(sol.irradiance_at(2, 0.3, 0.3).is_none());
    for (x, y) in [(0.0, 0.0), (0.5, -0.3), (-0.8, 0.6)] {
        let (t, b1, b2) = locate(&scene, Vec3::new(x, y, 0.0));
        let e = sol.irradiance_at(t, b1, b2).unwrap().direct.average() as f64;
        let d2 = (x * x + y * y + 1.0) as f64;
        let want = intensity as f64 / d2 * (1.0 / d2.sqrt());
        println!("point light at ({x}, {y}): E = {e:.4}, exact {want:.4}");
        assert!((e - want).abs() < 0.03 * want, "({x}, {y}): {e} vs {want}");
    }
    // Inside the mirror's shadow, [1.0, 1.6]² on the floor.
    let (t, b1, b2) = locate(&scene, Vec3::new(1.3, 1.3, 0.0));
    let shadowed = sol.patch_irradiance_at(t, b1, b2).unwrap().direct.average();
    assert_eq!(shadowed, 0.0);
}

#[test]
fn deterministic_across_thread_counts() {
    let mut s = cornell_box(0.55, Rgb::splat(10.0));
    s.light(LightDesc::Point {
        position: Vec3::new(0.2, 0.4, 0.3),
        intensity: Rgb::splat(0.2),
    });
    let scene = s.load("determinism").unwrap();
    for ff in [FormFactorMethod::Hemicube, FormFactorMethod::RayCast] {
        let settings = RadiositySettings {
            patch_size: 0.2,
            hemicube_resolution: 32,
            raycast_samples: 4,
            form_factors: ff,
            ..Default::default()
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| solve(&scene, &settings, &|_| {}).unwrap())
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one.patch_irradiance, two.patch_irradiance, "{ff:?}");
        assert_eq!(
            one.stats.residual_history, two.stats.residual_history,
            "{ff:?}"
        );
    }
}

#[test]
fn a_bake_uses_the_chosen_form_factors_and_solver() {
    use kiln::pipeline::{run_bake, BakeOptions, Method, Progress, Quality};
    let source = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.gltf");
    let out = std::env::temp_dir().join(format!("kiln-radiosity-choice-{}", std::process::id()));
    let baked = run_bake(
        &BakeOptions {
            out: Some(out.clone()),
            method: Method::Radiosity,
            quality: Quality::Preview,
            texels_per_unit: Some(40.0),
            patch_size: 0.1,
            form_factors: FormFactorMethod::RayCast,
            solver: Solver::GaussSeidel,
            tolerance: 1e-4,
            ..BakeOptions::new(source)
        },
        &mut Progress::new(true),
    )
    .unwrap();
    // The report spells them as the command line does.
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let r = &report["radiosity"];
    assert_eq!(r["form_factors"], "ray-cast", "{r}");
    assert_eq!(r["solver"], "gauss-seidel", "{r}");
    let solve = &baked.report().unwrap().radiosity.as_ref().unwrap().solve;
    assert_eq!(solve.solver, kiln::radiosity::Solver::GaussSeidel);
    assert!(solve.residual <= 1e-4, "{solve:?}");
    assert!(out.join("radiosity/total.exr").is_file());
    std::fs::remove_dir_all(&out).unwrap();
}

// ---------------------------------------------------------------------------------------------
// The pieces: the sub-triangle grid, the hemicube's cells, the facing test.

#[test]
fn sub_triangles_tile_the_grid() {
    use kiln::radiosity::patches::{grid_row_start, sub_triangle, sub_triangle_index};
    for n in 1..6 {
        let mut area2 = 0;
        for k in 0..n * n {
            let [p, q, r] = sub_triangle(k, n);
            let cross = (q.0 as i64 - p.0 as i64) * (r.1 as i64 - p.1 as i64)
                - (q.1 as i64 - p.1 as i64) * (r.0 as i64 - p.0 as i64);
            assert_eq!(cross, 1, "n={n} k={k} not counter-clockwise unit");
            area2 += cross;
            let (i, j) = (p.0.min(r.0), p.1.min(q.1));
            let downward = p.0 > r.0;
            assert_eq!(sub_triangle_index(i, j, downward, n), k);
        }
        assert_eq!(area2, (n * n) as i64);
    }
    // Row j of the vertex grid holds n + 1 − j vertices, rows stored one after another.
    for n in 1..8 {
        let mut next = 0;
        for j in 0..=n {
            assert_eq!(grid_row_start(j, n), next);
            next += n + 1 - j;
        }
        assert_eq!(next, (n + 1) * (n + 2) / 2);
    }
}

#[test]
fn delta_form_factors_sum_to_one_and_match_the_textbook() {
    let n = 64;
    let cube = kiln::radiosity::Hemicube::new(n);
    assert!(
        (cube.delta_sum() - 1.0).abs() < 1e-5,
        "{}",
        cube.delta_sum()
    );
    let h = 2.0 / n as f64;
    // A top-face cell and a side cell against the small-cell formulas.
    let (c, r) = (40, 20);
    let (x, y) = (-1.0 + (c as f64 + 0.5) * h, -1.0 + (r as f64 + 0.5) * h);
    let top = h * h / (PI * (x * x + y * y + 1.0).powi(2));
    let got = cube.delta()[r * n + c] as f64;
    assert!((got - top).abs() < 1e-3 * top, "{got} vs {top}");
    let (c, r) = (10, 5);
    let (yy, zz) = (-1.0 + (c as f64 + 0.5) * h, (r as f64 + 0.5) * h);
    let side = zz * h * h / (PI * (yy * yy + zz * zz + 1.0).powi(2));
    let got = cube.delta()[n * n + r * n + c] as f64;
    assert!((got - side).abs() < 1e-2 * side, "{got} vs {side}");
}

#[test]
fn facing_any_sees_corners() {
    use glam::Vec2;
    use kiln::radiosity::raycast::facing_any;
    use kiln::radiosity::{Patch, Side};
    let p = |z: f32, n: Vec3| Patch {
        corners: [
            Vec3::new(0.0, 0.0, z),
            Vec3::new(1.0, 0.0, z),
            Vec3::new(0.0, 1.0, z),
        ],
        region: [Vec2::ZERO; 3],
        area: 0.5,
        normal: n,
        centroid: Vec3::new(1.0 / 3.0, 1.0 / 3.0, z),
        albedo: Rgb::BLACK,
        emission: Rgb::BLACK,
        triangle: 0,
        side: Side::Front,
        has_twin: false,
    };
    assert!(facing_any(&p(1.0, -Vec3::Z), &p(0.0, Vec3::Z)));
    assert!(!facing_any(&p(-1.0, -Vec3::Z), &p(0.0, Vec3::Z)));
}
