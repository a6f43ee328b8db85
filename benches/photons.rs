//! Photon mapping throughput on the Cornell box: tracing (photons/s; bounces/s printed beside
//! it) on 1 and 2 threads, k-d tree build, k-NN irradiance estimates and final-gather rays.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::Vec3;
use kiln::math::rng::Domain;
use kiln::math::{sampling, Rgb, Rng};
use kiln::photon::{trace_photons, PhotonMap, PhotonPaths, PhotonSettings};
use kiln_fixtures::{cornell_box, SplitMix64};
use std::hint::black_box;
use std::time::Duration;

const PHOTONS: u64 = 20_000;
const QUERIES: u64 = 10_000;

fn settings(photons: u64) -> PhotonSettings {
    PhotonSettings {
        photons,
        ..PhotonSettings::default()
    }
}

fn bench(c: &mut Criterion) {
    let scene = cornell_box(1.0, Rgb::splat(10.0))
        .load("cornell-box")
        .unwrap();

    let mut group = c.benchmark_group("photon_tracing");
    group.throughput(Throughput::Elements(PHOTONS));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let probe = pool.install(|| trace_photons(&scene, &settings(PHOTONS), &|_| {}));
        let s = &probe.stats;
        println!(
            "{threads} thread(s): {} photons, {:.3} bounces and {:.3} rays per photon, \
             {:.0} bounces/s in {:.3} s (incl. tree build), {} global + {} caustic stored",
            s.emitted,
            s.bounces as f64 / s.emitted as f64,
            s.rays as f64 / s.emitted as f64,
            s.bounces as f64 / s.seconds,
            s.seconds,
            s.stored_global,
            s.stored_caustic
        );
        group.bench_function(BenchmarkId::new("trace", format!("{threads}t")), |b| {
            b.iter(|| pool.install(|| trace_photons(&scene, &settings(PHOTONS), &|_| {})))
        });
    }
    group.finish();

    // A larger map for the tree and the queries (a Cornell box gets ~2.5 stored per photon).
    let maps = trace_photons(&scene, &settings(200_000), &|_| {});
    let photons = maps.global.photons().to_vec();
    println!(
        "map: {} photons, {} bytes ({} per photon)",
        maps.global.len(),
        maps.global.memory_bytes(),
        maps.global.memory_bytes() / maps.global.len().max(1)
    );
    let mut group = c.benchmark_group("photon_map");
    group.throughput(Throughput::Elements(photons.len() as u64));
    group.bench_function("kd_tree_build", |b| {
        b.iter(|| PhotonMap::build(black_box(photons.clone())))
    });

    // Query points on the floor and walls of the box.
    let mut rng = SplitMix64::new(1);
    let queries: Vec<(Vec3, Vec3)> = (0..QUERIES)
        .map(|i| {
            let u = sampling::r2(i as u32, rng.next_vec2());
            match i % 3 {
                0 => (Vec3::new(u.x, 0.0, u.y), Vec3::Y),
                1 => (Vec3::new(0.0, u.x, u.y), Vec3::X),
                _ => (Vec3::new(u.x, u.y, 0.0), Vec3::Z),
            }
        })
        .collect();
    group.throughput(Throughput::Elements(QUERIES));
    for k in [50, 100, 200] {
        let est = kiln::photon::EstimateSettings {
            k,
            ..maps.global_estimate
        };
        group.bench_function(BenchmarkId::new("knn_estimate_1t", k), |b| {
            b.iter(|| {
                queries
                    .iter()
                    .map(|&(p, n)| maps.global.irradiance(p, n, PhotonPaths::All, &est).r)
                    .sum::<f32>()
            })
        });
    }
    group.finish();

    let mut maps = maps;
    maps.precompute_irradiance(&scene, 4, &|_| {});
    let rays = 64u32;
    let mut group = c.benchmark_group("final_gather");
    group.throughput(Throughput::Elements(1000 * rays as u64));
    group.bench_function("gather_rays_1t", |b| {
        b.iter(|| {
            let mut rng = Rng::new(3, Domain::Texel, 0);
            queries[..1000]
                .iter()
                .map(|&(p, n)| {
                    let at = kiln::geometry::SurfacePosition {
                        p,
                        error: Vec3::splat(1e-6),
                    };
                    maps.gather_indirect(&scene, &at, n, n, rays, &mut rng)
                        .irradiance
                        .r
                })
                .sum::<f32>()
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
