//! Time to the converged image: how fast `kiln render --indirect lightmap` reaches the path
//! tracer's converged image, against the path tracer itself (issue target: mean relative error
//! under 2% outside specular surfaces, at least 50× sooner).
//!
//! 1. Bakes the scene at default quality into `baked/<scene>/convergence/bake/`.
//! 2. Renders the reference: the path tracer at `KILN_REFERENCE_SPP` samples per pixel
//!    (default 16384) at `KILN_CONVERGENCE_SIZE`² pixels (default 64).
//! 3. Doubles the samples per pixel of each mode, from 1, until the image's mean relative
//!    error against the reference (luminance, over pixels whose camera ray hits a non-specular
//!    surface) is under 2%, printing each step's error and render time.
//! 4. Writes the reference, both images at the spp that reached 2%, their false-colour
//!    differences from the reference and `convergence.json` into `baked/<scene>/convergence/`.
//! 5. Times both of those renders with criterion.
//!
//! The reference's own noise is part of every error measured against it, so the path tracer is
//! not asked for more than a quarter of the reference's samples. `KILN_CONVERGENCE_SCENE`
//! picks another shipped scene (default `cornell-box`).

use criterion::{criterion_group, criterion_main, Criterion};
use kiln::lightmap::bake::Component;
use kiln::lightmap::lookup::LightmapLookup;
use kiln::output::{self, RgbaImage};
use kiln::pipeline::{load_lightmap, run_bake, BakeOptions, Progress};
use kiln::render::{render, select_camera, IndirectMode, PinholeCamera, RenderSettings};
use kiln::scene::Scene;
use serde_json::json;
use std::path::{Path, PathBuf};

/// The error both modes must reach.
const TARGET_ERROR: f64 = 0.02;

fn env_or(name: &str, default: u32) -> u32 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn luminance(p: kiln::math::Rgb) -> f64 {
    p.luminance() as f64
}

/// Pixels compared: the camera ray through the pixel's centre hits a surface with no mirror or
/// glass lobe, and the reference is not black there.
fn diffuse_pixels(scene: &Scene, size: u32, reference: &[kiln::math::Rgb]) -> Vec<bool> {
    let camera = PinholeCamera::new(&select_camera(scene, 0).expect("camera"), size, size);
    (0..size * size)
        .map(|i| {
            let film = glam::Vec2::new((i % size) as f32 + 0.5, (i / size) as f32 + 0.5);
            scene
                .intersect(&camera.ray(film), f32::INFINITY)
                .is_some_and(|hit| scene.surface_material(&hit).diffuse_weight() == 1.0)
                && luminance(reference[i as usize]) > 0.0
        })
        .collect()
}

fn mean_relative_error(
    image: &[kiln::math::Rgb],
    reference: &[kiln::math::Rgb],
    mask: &[bool],
) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for ((a, r), &m) in image.iter().zip(reference).zip(mask) {
        if m {
            sum += (luminance(*a) - luminance(*r)).abs() / luminance(*r);
            n += 1;
        }
    }
    sum / n.max(1) as f64
}

fn settings(indirect: IndirectMode, size: u32, spp: u32, seed: u64) -> RenderSettings {
    RenderSettings {
        camera: 0,
        width: size,
        height: size,
        spp,
        seed,
        max_depth: 16,
        indirect,
    }
}

fn to_rgba(size: u32, pixels: &[kiln::math::Rgb]) -> RgbaImage {
    RgbaImage {
        width: size,
        height: size,
        pixels: pixels.iter().map(|c| [c.r, c.g, c.b, 1.0]).collect(),
    }
}

/// One mode's convergence: the spp that reached the target (or the last tried), its error
/// and render seconds, and every step's (spp, error, seconds).
struct Convergence {
    spp: u32,
    error: f64,
    seconds: f64,
    steps: Vec<(u32, f64, f64)>,
    image: Vec<kiln::math::Rgb>,
}

fn converge(
    scene: &Scene,
    mode: IndirectMode,
    size: u32,
    max_spp: u32,
    reference: &[kiln::math::Rgb],
    mask: &[bool],
) -> Convergence {
    let mut spp = 1;
    let mut steps = Vec::new();
    loop {
        let image = render(scene, &settings(mode, size, spp, 1), &|_| {}).expect("render");
        let error = mean_relative_error(&image.pixels, reference, mask);
        eprintln!(
            "  {:>8} {spp:>6} spp: mean relative error {:.4}, {:.3} s",
            mode.name(),
            error,
            image.stats.seconds
        );
        steps.push((spp, error, image.stats.seconds));
        if error < TARGET_ERROR || spp >= max_spp {
            return Convergence {
                spp,
                error,
                seconds: image.stats.seconds,
                steps,
                image: image.pixels,
            };
        }
        spp *= 2;
    }
}

fn write_png(path: &Path, image: &RgbaImage, exposure: f32) {
    output::write_png_preview(path, image, exposure).expect("png");
}

fn convergence(c: &mut Criterion) {
    let name = std::env::var("KILN_CONVERGENCE_SCENE").unwrap_or_else(|_| "cornell-box".into());
    let size = env_or("KILN_CONVERGENCE_SIZE", 64);
    let reference_spp = env_or("KILN_REFERENCE_SPP", 16384);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let source = root.join("scenes").join(format!("{name}.gltf"));
    let out: PathBuf = root.join("baked").join(&name).join("convergence");
    let bake_dir = out.join("bake");
    let _ = std::fs::remove_dir_all(&bake_dir);
    let bake = BakeOptions {
        out: Some(bake_dir.clone()),
        ..BakeOptions::new(source.clone())
    };
    let bake_start = std::time::Instant::now();
    run_bake(&bake, &mut Progress::new(true)).expect("bake");
    let bake_seconds = bake_start.elapsed().as_secs_f64();
    let scene = kiln::scene::load(&source).expect("scene");
    let map: LightmapLookup =
        load_lightmap(&scene, &bake_dir, None, Component::Indirect).expect("light map");

    eprintln!("{name}: reference, path tracer at {reference_spp} spp, {size}×{size}");
    let reference = render(
        &scene,
        &settings(IndirectMode::Path, size, reference_spp, 1000),
        &|_| {},
    )
    .expect("reference");
    eprintln!("  {:.1} s", reference.stats.seconds);
    let mask = diffuse_pixels(&scene, size, &reference.pixels);
    let mapped = converge(
        &scene,
        IndirectMode::Lightmap(&map),
        size,
        reference_spp / 4,
        &reference.pixels,
        &mask,
    );
    let path = converge(
        &scene,
        IndirectMode::Path,
        size,
        reference_spp / 4,
        &reference.pixels,
        &mask,
    );
    let speedup = path.seconds / mapped.seconds;
    eprintln!(
        "light map: {} spp, error {:.4}, {:.3} s (+ {bake_seconds:.1} s bake); path: {} spp, \
         error {:.4}, {:.3} s; speed-up {speedup:.0}× ({:.1}× with the bake)",
        mapped.spp,
        mapped.error,
        mapped.seconds,
        path.spp,
        path.error,
        path.seconds,
        path.seconds / (mapped.seconds + bake_seconds),
    );

    let reference_rgba = to_rgba(size, &reference.pixels);
    let exposure = output::auto_exposure(&reference_rgba);
    write_png(&out.join("reference.png"), &reference_rgba, exposure);
    for (label, run) in [("lightmap", &mapped), ("path", &path)] {
        let image = to_rgba(size, &run.image);
        write_png(
            &out.join(format!("{label}-{}spp.png", run.spp)),
            &image,
            exposure,
        );
        let diff = output::false_colour_relative_difference(&image, &reference_rgba).expect("diff");
        let png = out.join(format!("{label}-{}spp-vs-reference.png", run.spp));
        output::encode_png_srgb8(&png, &diff.image).expect("png");
    }
    let steps = |run: &Convergence| {
        run.steps
            .iter()
            .map(|&(spp, error, seconds)| json!({"spp": spp, "error": error, "seconds": seconds}))
            .collect::<Vec<_>>()
    };
    output::write_report(
        &out.join("convergence.json"),
        &json!({
            "scene": name,
            "size": size,
            "reference_spp": reference_spp,
            "reference_seconds": reference.stats.seconds,
            "target_mean_relative_error": TARGET_ERROR,
            "bake_seconds": bake_seconds,
            "lightmap": steps(&mapped),
            "path": steps(&path),
            "speedup": speedup,
            "speedup_with_bake": path.seconds / (mapped.seconds + bake_seconds),
        }),
    )
    .expect("report");
    eprintln!("images and convergence.json in {}", out.display());

    let mut group = c.benchmark_group(format!("convergence/{name}-{size}x{size}"));
    group.sample_size(10);
    for (mode, spp) in [
        (IndirectMode::Lightmap(&map), mapped.spp),
        (IndirectMode::Path, path.spp),
    ] {
        let s = settings(mode, size, spp, 1);
        group.bench_function(format!("{}-{spp}spp", mode.name()), |b| {
            b.iter(|| render(&scene, &s, &|_| {}).expect("render"))
        });
    }
    group.finish();
}

criterion_group!(benches, convergence);
criterion_main!(benches);
