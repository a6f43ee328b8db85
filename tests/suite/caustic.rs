//! The caustic of `cornell-spheres.gltf`: light from the ceiling lamp focused by the glass
//! sphere onto the floor. Rendered with the baked light maps it must carry the same power as
//! in the path tracer, and appear once: shadow rays do not pass through glass and a
//! light-mapped hit traces no further rays, so nothing but the light map contributes it.
//!
//! The floor under the sphere is "rendered" by probe rays that start just above the floor and
//! look straight down (a camera could not see under the sphere without looking through it):
//! each probe's radiance is albedo·E/π of the floor, so Σ π L/albedo · ΔA over a grid of
//! probes is the power arriving on the region, in every mode of the same integrator.

use glam::Vec3;
use kiln::geometry::Ray;
use kiln::light::Light;
use kiln::lightmap::bake::Component;
use kiln::math::rng::Domain;
use kiln::math::Rng;
use kiln::pipeline::{load_lightmap, run_bake, BakeOptions, Progress, Quality};
use kiln::render::{IndirectMode, Integrator};
use kiln::scene::Scene;
use std::path::Path;

/// Grid spacing of the probes on the floor, metres.
const STEP: f32 = 0.005;
/// Height of the probe rays' origins above the floor, metres.
const HEIGHT: f32 = 2e-4;

/// The glass sphere's centre and radius, from its triangles' bounds.
fn glass_sphere(scene: &Scene) -> (Vec3, f32) {
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for (id, t) in scene.triangles.iter().enumerate() {
        if scene.triangle_material(id as u32).transmission > 0.0 {
            for v in [t.v0, t.v1, t.v2] {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    assert!(lo.x < hi.x, "no glass in the scene");
    ((lo + hi) * 0.5, (hi.x - lo.x) * 0.5)
}

/// Area-weighted centre of the emissive triangles.
fn lamp_centre(scene: &Scene) -> Vec3 {
    let (mut sum, mut area) = (Vec3::ZERO, 0.0);
    for light in &scene.lights {
        if let Light::Area(a) = light {
            sum += (a.triangle.v0 + a.triangle.v1 + a.triangle.v2) / 3.0 * a.area;
            area += a.area;
        }
    }
    sum / area
}

/// The power (W, mean of the channels) arriving on the floor points within `radius` of
/// `centre` (y = floor height), as `mode` renders it with `spp` samples a probe, and the
/// estimate's standard error. Probes whose ray does not reach the floor first (under the
/// sphere's contact point) are left out, the same ones in every mode.
fn floor_power(
    scene: &Scene,
    mode: IndirectMode,
    centre: Vec3,
    radius: f32,
    spp: u32,
) -> (f64, f64) {
    let integrator = Integrator::new(scene, mode, 16);
    let n = (radius / STEP).ceil() as i32;
    let (mut power, mut variance) = (0.0f64, 0.0f64);
    let mut probe = 0u64;
    for i in -n..=n {
        for k in -n..=n {
            let offset = Vec3::new(i as f32 * STEP, 0.0, k as f32 * STEP);
            if offset.length() > radius {
                continue;
            }
            probe += 1;
            let ray = Ray::new(centre + offset + Vec3::Y * HEIGHT, -Vec3::Y);
            let Some(hit) = scene.intersect(&ray, 1.0) else {
                continue;
            };
            let albedo = scene.surface_material(&hit).diffuse_albedo();
            if scene.triangle_material(hit.triangle).transmission > 0.0 || albedo.average() == 0.0 {
                continue;
            }
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            let mut rays = 0;
            for s in 0..spp {
                let mut rng = Rng::new(11, Domain::Pixel, (probe << 24) | s as u64);
                let l = integrator.radiance(&ray, rng.next_f32x3(), &mut rng, &mut rays);
                let e = std::f64::consts::PI / 3.0
                    * (l.r / albedo.r + l.g / albedo.g + l.b / albedo.b) as f64;
                sum += e;
                sum2 += e * e;
            }
            let mean = sum / spp as f64;
            let var_mean = (sum2 / spp as f64 - mean * mean).max(0.0) / (spp - 1) as f64;
            let area = (STEP * STEP) as f64;
            power += mean * area;
            variance += var_mean * area * area;
        }
    }
    (power, variance.sqrt())
}

#[test]
fn cornell_spheres_caustic_has_the_same_power_in_lightmap_and_path_modes() {
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-spheres.gltf");
    let out = std::env::temp_dir().join(format!("kiln-caustic-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let bake = BakeOptions {
        out: Some(out.clone()),
        quality: Quality::Preview,
        ..BakeOptions::new(source.clone())
    };
    run_bake(&bake, &mut Progress::new(true)).unwrap();
    let scene = kiln::scene::load(&source).unwrap();
    let map = load_lightmap(&scene, &out, None, Component::Indirect).unwrap();

    // The caustic's middle: where the line from the lamp through the sphere's centre meets
    // the floor.
    let (sphere, r) = glass_sphere(&scene);
    let lamp = lamp_centre(&scene);
    let floor_y = scene.bounds.min.y;
    let d = sphere - lamp;
    let centre = lamp + d * ((floor_y - lamp.y) / d.y);
    let (direct, _) = floor_power(&scene, IndirectMode::None, centre, r, 16);
    let (mapped, mapped_error) = floor_power(&scene, IndirectMode::Lightmap(&map), centre, r, 16);
    let (path, path_error) = floor_power(&scene, IndirectMode::Path, centre, r, 256);
    // The same disc mirrored to the other side of the floor, under no sphere: there the
    // indirect light is what the walls reflect, the level the caustic stands out from.
    let control = Vec3::new(
        scene.bounds.max.x + scene.bounds.min.x - centre.x,
        floor_y,
        centre.z,
    );
    let (control_direct, _) = floor_power(&scene, IndirectMode::None, control, r, 16);
    let (control_total, _) = floor_power(&scene, IndirectMode::Lightmap(&map), control, r, 16);
    let control_indirect = control_total - control_direct;
    eprintln!(
        "power under the glass sphere: direct {direct:.5} W, light-mapped {mapped:.5} ± \
         {mapped_error:.5} W, path-traced {path:.5} ± {path_error:.5} W; indirect under no \
         sphere {control_indirect:.5} W"
    );
    let _ = std::fs::remove_dir_all(&out);

    // The disc lies in the sphere's shadow: what reaches it came through the glass.
    assert!(direct < 0.05 * path, "direct {direct} W of {path} W");
    // The caustic appears in both modes, well above the walls' indirect light.
    for (mode, power) in [("light-mapped", mapped), ("path-traced", path)] {
        assert!(
            power > 3.0 * control_indirect,
            "{mode}: {power} W under the sphere, {control_indirect} W of indirect elsewhere"
        );
    }
    // ...with the same power, within the 5% (the path tracer's standard error is
    // about 1% here, checked so the bar means something). Counted twice (the light map and
    // explicit rays through the glass) or not at all, the light-mapped power would be off by
    // the caustic's share, most of the total.
    assert!(
        path_error < 0.015 * path,
        "path tracer too noisy: {path} ± {path_error}"
    );
    assert!(
        (mapped / path - 1.0).abs() < 0.05,
        "light-mapped {mapped} W vs path-traced {path} W"
    );
}
