//! Rays per second through the BVH: closest hit and occlusion, camera (coherent) and
//! cosine bounce (incoherent) rays, on one and two threads, over a Cornell box, a furnished
//! ~57k-triangle interior and a ~1M-triangle terrain; and BVH build time on each.

#[path = "../tests/suite/geometry_support/mod.rs"]
mod geometry_support;

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use geometry_support::{
    bounce_rays, camera_rays, cornell_box, cornell_camera, interior, terrain, trace, Query,
    INTERIOR_CAMERA, TERRAIN_CAMERA,
};
use glam::Vec3;
use kiln::geometry::{Bvh, Triangle};

/// Rays traced per measured iteration.
const RAYS: usize = 1 << 17;

/// A benchmark scene: its triangles and the camera to shoot from.
struct Scene {
    name: &'static str,
    triangles: Vec<Triangle>,
    camera: (Vec3, Vec3, f32),
}

fn scenes() -> Vec<Scene> {
    vec![
        Scene {
            name: "cornell",
            triangles: cornell_box(),
            camera: cornell_camera(),
        },
        Scene {
            name: "interior57k",
            triangles: interior(1),
            camera: INTERIOR_CAMERA,
        },
        Scene {
            name: "terrain1m",
            triangles: terrain(2),
            camera: TERRAIN_CAMERA,
        },
    ]
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("rayon pool")
}

fn rays(c: &mut Criterion) {
    for scene in scenes() {
        let bvh = Bvh::build(&scene.triangles);
        let side = (RAYS as f32).sqrt() as usize;
        let ray_sets = [
            ("camera", camera_rays(scene.camera, side, RAYS / side)),
            ("bounce", bounce_rays(&scene.triangles, RAYS, 7)),
        ];
        let mut group = c.benchmark_group(format!("rays/{}", scene.name));
        group.sample_size(10);
        group.warm_up_time(Duration::from_millis(500));
        group.measurement_time(Duration::from_secs(2));
        for (kind, rays) in &ray_sets {
            group.throughput(Throughput::Elements(rays.len() as u64));
            for threads in [1, 2] {
                let pool = pool(threads);
                for (label, query) in [("closest", Query::Closest), ("occluded", Query::Occluded)] {
                    group.bench_with_input(
                        BenchmarkId::new(format!("{kind}/{label}"), format!("{threads}t")),
                        rays,
                        |b, rays| b.iter(|| trace(&pool, &bvh, rays, query)),
                    );
                }
            }
        }
        group.finish();
    }
}

fn build(c: &mut Criterion) {
    let mut group = c.benchmark_group("build");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    for scene in scenes() {
        group.throughput(Throughput::Elements(scene.triangles.len() as u64));
        for threads in [1, 2] {
            let pool = pool(threads);
            group.bench_with_input(
                BenchmarkId::new(scene.name, format!("{threads}t")),
                &scene.triangles,
                |b, tris| b.iter(|| pool.install(|| Bvh::build(tris).memory_bytes())),
            );
        }
    }
    group.finish();
}

criterion_group!(benches, rays, build);
criterion_main!(benches);
