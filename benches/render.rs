//! Rays per second of the renderer on the in-code Cornell box (128×128, 4 spp), in None mode
//! (direct light and specular rays) and Path mode (the reference path tracer).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use kiln::math::Rgb;
use kiln::render::{render, IndirectMode, RenderSettings};
use kiln_fixtures::cornell_box;

fn cornell(c: &mut Criterion) {
    let scene = cornell_box(2.0, Rgb::new(17.0, 12.0, 4.0))
        .load("cornell-box")
        .expect("fixture loads");
    let mut group = c.benchmark_group("render/cornell-128x128-4spp");
    group.sample_size(10);
    for mode in [IndirectMode::None, IndirectMode::Path] {
        let settings = RenderSettings {
            camera: 0,
            width: 128,
            height: 128,
            spp: 4,
            seed: 1,
            max_depth: 16,
            indirect: mode,
        };
        // The ray count is the same every time for a fixed seed.
        let first = render(&scene, &settings, &|_| {}).expect("render");
        eprintln!(
            "{}: {} rays in {:.3} s, {:.2} Mrays/s",
            mode.name(),
            first.stats.rays,
            first.stats.seconds,
            first.stats.rays_per_second * 1e-6
        );
        group.throughput(Throughput::Elements(first.stats.rays));
        group.bench_function(mode.name(), |b| {
            b.iter(|| render(&scene, &settings, &|_| {}).expect("render"))
        });
    }
    group.finish();
}

criterion_group!(benches, cornell);
criterion_main!(benches);
