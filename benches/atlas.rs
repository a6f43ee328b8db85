//! Light-map atlas benches: unwrap (triangles/s) and texel rasterisation
//! (covered texels/s) on the Cornell box and on a city of ~1M drawn triangles
//! made of a few instanced building meshes.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::Vec3;
use kiln::lightmap::{
    build_atlas, rasterize, AtlasMeshInput, AtlasSettings, InstanceGeometry, RayProbe,
};

// The Cornell box, mesh type and brute-force probe shared with the tests.
#[allow(dead_code, unused_imports)]
#[path = "../tests/suite/lightmap_atlas.rs"]
mod fixtures;
use fixtures::{
    brute_force_probe, cornell_box, single_geometry, single_inputs, triangle_ids, Mesh,
};

/// A building: a box of `floors × bays` window cells per facade, each window
/// recessed 0.2 m (frame, four reveal quads and the glass), and a roof.
fn building(bays: u32, floors: u32) -> Mesh {
    let (bay, storey, inset, depth) = (3.0f32, 3.0f32, 0.5f32, 0.2f32);
    let width = bays as f32 * bay;
    let centre = Vec3::new(width / 2.0, floors as f32 * storey / 2.0, width / 2.0);
    let mut m = Mesh::default();
    // Facade k: origin, along-facade axis, outward normal.
    let facades = [
        (Vec3::ZERO, Vec3::X, -Vec3::Z),
        (Vec3::new(width, 0.0, 0.0), Vec3::Z, Vec3::X),
        (Vec3::new(width, 0.0, width), -Vec3::X, Vec3::Z),
        (Vec3::new(0.0, 0.0, width), -Vec3::Z, -Vec3::X),
    ];
    for (origin, along, out) in facades {
        let at = |u: f32, v: f32, d: f32| origin + along * u + Vec3::Y * v - out * d;
        let quad = |m: &mut Mesh, u0: f32, v0: f32, u1: f32, v1: f32, d: f32| {
            let q = [at(u0, v0, d), at(u1, v0, d), at(u1, v1, d), at(u0, v1, d)];
            let face = q.iter().sum::<Vec3>() / 4.0;
            m.quad(q, face + out);
        };
        for f in 0..floors {
            for b in 0..bays {
                let (u0, v0) = (b as f32 * bay, f as f32 * storey);
                let (u1, v1) = (u0 + bay, v0 + storey);
                let (wu0, wv0, wu1, wv1) = (u0 + inset, v0 + inset, u1 - inset, v1 - inset);
                // Frame around the window.
                quad(&mut m, u0, v0, u1, wv0, 0.0);
                quad(&mut m, u0, wv1, u1, v1, 0.0);
                quad(&mut m, u0, wv0, wu0, wv1, 0.0);
                quad(&mut m, wu1, wv0, u1, wv1, 0.0);
                // Glass, then the reveals facing into the opening.
                quad(&mut m, wu0, wv0, wu1, wv1, depth);
                let mid = at((wu0 + wu1) / 2.0, (wv0 + wv1) / 2.0, 0.0);
                for (a, b) in [
                    ((wu0, wv0), (wu1, wv0)),
                    ((wu1, wv0), (wu1, wv1)),
                    ((wu1, wv1), (wu0, wv1)),
                    ((wu0, wv1), (wu0, wv0)),
                ] {
                    let q = [
                        at(a.0, a.1, 0.0),
                        at(b.0, b.1, 0.0),
                        at(b.0, b.1, depth),
                        at(a.0, a.1, depth),
                    ];
                    m.quad(q, mid);
                }
            }
        }
    }
    let top = floors as f32 * storey;
    m.quad(
        [
            Vec3::new(0.0, top, 0.0),
            Vec3::new(width, top, 0.0),
            Vec3::new(width, top, width),
            Vec3::new(0.0, top, width),
        ],
        centre + Vec3::Y * top,
    );
    m
}

/// A city: eight building types, each drawn at scales 1 and 1.25 on a street
/// grid, to about `triangles` drawn triangles.
struct City {
    types: Vec<Mesh>,
    scales: Vec<Vec<f32>>,
    /// World positions of each (type, instance).
    world: Vec<Vec<Vec<Vec3>>>,
    ids: Vec<Vec<u32>>,
}

fn city(triangles: usize) -> City {
    let types: Vec<Mesh> = (0..8).map(|i| building(4 + i % 3, 6 + 2 * i)).collect();
    let per_type = triangles / types.len();
    let scales: Vec<Vec<f32>> = types
        .iter()
        .map(|m| {
            let n = (per_type / m.triangle_count()).max(1);
            (0..n)
                .map(|i| if i % 2 == 0 { 1.0 } else { 1.25 })
                .collect()
        })
        .collect();
    let mut slot = 0;
    let world = types
        .iter()
        .zip(&scales)
        .map(|(m, s)| {
            s.iter()
                .map(|&k| {
                    let offset =
                        Vec3::new((slot % 20) as f32 * 40.0, 0.0, (slot / 20) as f32 * 40.0);
                    slot += 1;
                    m.positions.iter().map(|p| *p * k + offset).collect()
                })
                .collect()
        })
        .collect();
    let ids = triangle_ids(&types);
    City {
        types,
        scales,
        world,
        ids,
    }
}

fn no_hit(_: Vec3, _: Vec3, _: f32) -> Option<RayProbe> {
    None
}

fn cornell(c: &mut Criterion) {
    let meshes = cornell_box();
    let triangles: Vec<[Vec3; 3]> = meshes.iter().flat_map(Mesh::triangles).collect();
    let settings = AtlasSettings::default();
    let inputs = single_inputs(&meshes);
    let mut group = c.benchmark_group("cornell");
    group.throughput(Throughput::Elements(triangles.len() as u64));
    group.bench_function("unwrap", |b| {
        b.iter(|| build_atlas(&inputs, &settings).unwrap())
    });

    let atlas = build_atlas(&inputs, &settings).unwrap();
    let ids = triangle_ids(&meshes);
    let geometry = single_geometry(&meshes, &ids);
    let probe = |o: Vec3, d: Vec3, t: f32| brute_force_probe(&triangles, o, d, t);
    let covered = rasterize(&atlas, &geometry, 4, &probe, &|_| {}).covered_count();
    group.throughput(Throughput::Elements(covered as u64));
    for spt in [1, 4] {
        group.bench_with_input(BenchmarkId::new("rasterise", spt), &spt, |b, &spt| {
            b.iter(|| rasterize(&atlas, &geometry, spt, &probe, &|_| {}))
        });
    }
    // The same without the brute-force probe's cost (36 triangles a ray).
    group.bench_function("rasterise_no_probe_hits/4", |b| {
        b.iter(|| rasterize(&atlas, &geometry, 4, &no_hit, &|_| {}))
    });
    group.finish();
}

fn city_bench(c: &mut Criterion) {
    let city = city(1_000_000);
    let drawn: usize = city
        .types
        .iter()
        .zip(&city.scales)
        .map(|(m, s)| m.triangle_count() * s.len())
        .sum();
    let inputs: Vec<AtlasMeshInput> = city
        .types
        .iter()
        .zip(&city.scales)
        .map(|(m, s)| AtlasMeshInput {
            positions: &m.positions,
            indices: &m.indices,
            instance_scales: s,
        })
        .collect();
    let settings = AtlasSettings {
        texels_per_unit: 2.0,
        ..AtlasSettings::default()
    };
    let mut group = c.benchmark_group("city");
    group.sample_size(10);
    group.throughput(Throughput::Elements(drawn as u64));
    group.bench_function(format!("unwrap_{drawn}_drawn_triangles"), |b| {
        b.iter(|| build_atlas(&inputs, &settings).unwrap())
    });

    let atlas = build_atlas(&inputs, &settings).unwrap();
    let geometry: Vec<InstanceGeometry> = city
        .world
        .iter()
        .enumerate()
        .flat_map(|(mi, instances)| {
            let (types, ids) = (&city.types, &city.ids);
            instances
                .iter()
                .enumerate()
                .map(move |(i, world)| InstanceGeometry {
                    mesh: mi,
                    instance: i,
                    positions: world,
                    normals: &types[mi].normals,
                    triangle_ids: &ids[mi],
                })
        })
        .collect();
    let covered = rasterize(&atlas, &geometry, 4, &no_hit, &|_| {}).covered_count();
    eprintln!(
        "city: {} types, {drawn} drawn triangles, atlas {} × {} × {} pages, {covered} covered texels",
        city.types.len(),
        atlas.width,
        atlas.height,
        atlas.pages
    );
    group.throughput(Throughput::Elements(covered as u64));
    group.bench_function("rasterise_4spp_no_probe_hits", |b| {
        b.iter(|| rasterize(&atlas, &geometry, 4, &no_hit, &|_| {}))
    });
    group.finish();
}

criterion_group!(benches, cornell, city_bench);
criterion_main!(benches);
