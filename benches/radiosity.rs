//! Radiosity throughput: hemicube shooter rows per second (N = 128, 1 and 2 threads) in a
//! Cornell box of a few thousand patches, and that box solved to residual 1e-3 by shooting and
//! by Gauss-Seidel gathering.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use kiln::math::Rgb;
use kiln::radiosity::{
    solve, FormFactors, HemicubeFormFactors, PatchSet, RadiositySettings, RadiosityStats, Solver,
};
use kiln_fixtures::cornell_box;
use rayon::prelude::*;
use std::time::Duration;

fn hemicube_rows(c: &mut Criterion) {
    let scene = cornell_box(0.55, Rgb::splat(20.0))
        .load("bench-cornell-rows")
        .unwrap();
    let settings = RadiositySettings::default();
    let patches = PatchSet::build(&scene, settings.patch_size);
    let ff = HemicubeFormFactors::new(&scene, &patches, 128);
    let n = patches.len();
    let shooters: Vec<usize> = (0..64).map(|k| k * n / 64).collect();
    let mut group = c.benchmark_group(format!("hemicube N=128, Cornell box {n} patches"));
    group.throughput(Throughput::Elements(shooters.len() as u64));
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(5));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        group.bench_with_input(BenchmarkId::new("threads", threads), &threads, |b, _| {
            b.iter(|| {
                pool.install(|| {
                    shooters
                        .par_iter()
                        .map_init(
                            || (ff.scratch(), vec![0.0f32; n]),
                            |(s, row), &i| {
                                ff.row(i, s, row);
                                row[0]
                            },
                        )
                        .sum::<f32>()
                })
            })
        });
    }
    group.finish();
}

fn cornell_solve(c: &mut Criterion) {
    let scene = cornell_box(0.55, Rgb::splat(20.0))
        .load("bench-cornell-solve")
        .unwrap();
    let mut group = c.benchmark_group("Cornell box to residual 1e-3");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(30));
    for solver in [Solver::Shooting, Solver::GaussSeidel] {
        let settings = RadiositySettings {
            solver,
            ..Default::default()
        };
        // Statistics of one solve, printed once and only when this benchmark is selected.
        let mut reported = false;
        group.bench_function(format!("{solver:?}"), |b| {
            if !reported {
                report(&solve(&scene, &settings, &|_| {}).unwrap().stats);
                reported = true;
            }
            b.iter(|| solve(&scene, &settings, &|_| {}).unwrap().stats.iterations)
        });
    }
    group.finish();
}

fn report(s: &RadiosityStats) {
    eprintln!(
        "Cornell box {:?}: {} patches, {} steps, {} shots, residual {:.2e}, form factors {:.2} s, \
         solve {:.2} s, row sums {:.4}..{:.4}, reciprocity mean {:.3} max {:.3} ({} pairs)",
        s.solver,
        s.patches,
        s.iterations,
        s.shots,
        s.residual,
        s.form_factor_seconds,
        s.solve_seconds,
        s.row_sums.min,
        s.row_sums.max,
        s.reciprocity.mean_relative_error,
        s.reciprocity.max_relative_error,
        s.reciprocity.pairs
    );
}

criterion_group!(benches, hemicube_rows, cornell_solve);
criterion_main!(benches);
