//! The renderer against analytic scenes: emitters seen directly, through a mirror and through a
//! glass slab; a point light over a diffuse plane; a furnace box in path and light-map modes;
//! caustics left to the light map; determinism across thread counts.
//!
//! Zero-variance estimators are checked to float tolerance per pixel. Noisy ones are checked
//! on the image mean, whose standard error is estimated from the spread of the pixels (every
//! pixel of those scenes has the same expectation, and pixels draw independent streams):
//! |mean − expected| < 5 σ_mean + a bound on the estimator's known bias.

use glam::{Vec2, Vec3};
use kiln::math::rng::Domain;
use kiln::math::{Rgb, Rng};
use kiln::render::{
    framing_camera, render, IndirectIrradiance, IndirectMode, Integrator, PinholeCamera,
    RenderSettings, RenderedImage,
};
use kiln::scene::{Camera, Scene, SurfaceHit};
use kiln_fixtures::{Cuboid, Facing, LightDesc, MaterialDesc, Parallelogram, SceneBuilder};
use std::f32::consts::PI;

/// A light map holding the same indirect irradiance everywhere.
struct Constant(Option<Rgb>);

impl IndirectIrradiance for Constant {
    fn indirect_irradiance(&self, _hit: &SurfaceHit, _rng: &mut Rng) -> Option<Rgb> {
        self.0
    }
}

const ZERO_MAP: Constant = Constant(Some(Rgb::BLACK));

fn camera(position: Vec3, forward: Vec3, up: Vec3, yfov_degrees: f32) -> Camera {
    Camera {
        name: "test".into(),
        position,
        forward: forward.normalize(),
        up,
        yfov: yfov_degrees.to_radians(),
        aspect: None,
    }
}

fn settings(indirect: IndirectMode, size: u32, spp: u32) -> RenderSettings {
    RenderSettings {
        camera: 0,
        width: size,
        height: size,
        spp,
        seed: 7,
        max_depth: 64,
        indirect,
    }
}

/// The Cornell box fixture (2 m, with its camera), loaded.
fn cornell_box() -> Scene {
    kiln_fixtures::cornell_box(2.0, Rgb::new(17.0, 12.0, 4.0))
        .load("cornell-box")
        .expect("fixture loads")
}

/// A Lambertian emitter of radiance `le` (W/(m²·sr)) and albedo 0.
fn emitter(le: Rgb) -> MaterialDesc {
    MaterialDesc::diffuse(Rgb::BLACK).emitting(le)
}

fn draw(scene: &Scene, settings: &RenderSettings) -> RenderedImage {
    let image = render(scene, settings, &|_| {}).expect("render");
    assert_eq!(
        image.pixels.len(),
        (settings.width * settings.height) as usize
    );
    image
}

/// Every mode, with a light map that holds nothing where the mode reads one.
fn all_modes() -> [IndirectMode<'static>; 4] {
    [
        IndirectMode::Lightmap(&ZERO_MAP),
        IndirectMode::Gather(&ZERO_MAP),
        IndirectMode::Path,
        IndirectMode::None,
    ]
}

/// Asserts every pixel equals `expected` to relative float tolerance `rel`.
fn assert_pixels(image: &RenderedImage, expected: Rgb, rel: f32, what: &str) {
    for (i, p) in image.pixels.iter().enumerate() {
        let err = (*p - expected).map(f32::abs).max_component();
        assert!(
            err <= rel * expected.max_component(),
            "{what}: pixel {i} = {p:?}, expected {expected:?}"
        );
    }
}

/// Mean and standard error of the mean of one channel over the pixels.
fn mean_and_error(pixels: &[Rgb], channel: fn(Rgb) -> f32) -> (f64, f64) {
    let n = pixels.len() as f64;
    let mean = pixels.iter().map(|&p| channel(p) as f64).sum::<f64>() / n;
    let var = pixels
        .iter()
        .map(|&p| (channel(p) as f64 - mean).powi(2))
        .sum::<f64>()
        / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Asserts the image mean of every channel is `expected` within 5 σ_mean + `bias`.
fn assert_mean(image: &RenderedImage, expected: Rgb, bias: f64, what: &str) {
    for (c, channel) in [
        (0, (|p: Rgb| p.r) as fn(Rgb) -> f32),
        (1, |p| p.g),
        (2, |p| p.b),
    ] {
        let (mean, sigma) = mean_and_error(&image.pixels, channel);
        let want = expected.to_array()[c] as f64;
        let err = (mean - want).abs();
        assert!(
            err <= 5.0 * sigma + bias,
            "{what}: channel {c} mean {mean} vs {want}: error {err}, σ_mean {sigma}"
        );
        eprintln!(
            "{what}: channel {c}: mean {mean:.6} expected {want:.6} error {err:.2e} σ_mean {sigma:.2e}"
        );
    }
}

#[test]
fn an_emitter_seen_head_on_renders_its_radiance_in_every_mode() {
    let le = Rgb::new(1.5, 2.0, 0.25);
    let mut b = SceneBuilder::new();
    let m = b.material(emitter(le));
    b.parallelogram(
        Parallelogram::new(
            Vec3::new(-5.0, -5.0, -1.0),
            Vec3::new(10.0, 0.0, 0.0),
            Vec3::new(0.0, 10.0, 0.0),
        ),
        m,
    );
    b.camera(camera(Vec3::ZERO, -Vec3::Z, Vec3::Y, 60.0));
    let scene = b.load("emitter").unwrap();
    for mode in all_modes() {
        let image = draw(&scene, &settings(mode, 16, 4));
        assert_pixels(&image, le, 0.0, mode.name());
    }
}

/// The point-light scene: a plane y = 0 of albedo ρ, a point light of intensity I at height 1.
fn point_light_scene(albedo: Rgb, intensity: Rgb, light: Vec3) -> Scene {
    let mut b = SceneBuilder::new();
    let m = b.material(MaterialDesc::diffuse(albedo));
    b.parallelogram(
        Parallelogram::new(
            Vec3::new(-4.0, 0.0, 4.0),
            Vec3::new(8.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, -8.0),
        ),
        m,
    );
    b.light(LightDesc::Point {
        position: light,
        intensity,
    });
    b.camera(camera(
        Vec3::new(0.3, 1.5, 2.0),
        Vec3::new(-0.3, -1.5, -2.0),
        Vec3::Y,
        40.0,
    ));
    b.load("point-light").unwrap()
}

/// L = ρ/π · I cos θ / d² at the point where `ray` meets the plane y = 0.
fn point_light_radiance(albedo: Rgb, intensity: Rgb, light: Vec3, p: Vec3) -> Rgb {
    let d = light - p;
    let cos = d.y / d.length();
    albedo * intensity * (cos / (PI * d.length_squared()))
}

#[test]
fn a_point_light_over_a_diffuse_plane_matches_the_closed_form() {
    let (albedo, intensity) = (Rgb::new(0.8, 0.5, 0.2), Rgb::new(3.0, 2.0, 1.0));
    let light = Vec3::new(0.2, 1.0, -0.1);
    let scene = point_light_scene(albedo, intensity, light);
    let size = 24;

    // Per ray, exactly: NEE of a point light has no variance.
    let integrator = Integrator::new(&scene, IndirectMode::None, 8);
    let pinhole = PinholeCamera::new(&scene.cameras[0], size, size);
    let mut worst = 0.0f32;
    for y in 0..size {
        for x in 0..size {
            let ray = pinhole.ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            let mut rng = Rng::new(1, Domain::Pixel, (y * size + x) as u64);
            let mut rays = 0;
            let l = integrator.radiance(&ray, [0.0; 3], &mut rng, &mut rays);
            assert_eq!(rays, 2, "one camera ray, one shadow ray");
            let t = -ray.origin.y / ray.dir.y;
            let want = point_light_radiance(albedo, intensity, light, ray.at(t));
            let err = (l - want).map(f32::abs).max_component() / want.max_component();
            worst = worst.max(err);
        }
    }
    eprintln!("point light: worst relative error per ray {worst:.2e}");
    assert!(worst < 1e-5, "worst relative error {worst}");

    // Per pixel through render(): a pixel's value is the mean of the closed form over its
    // footprint, so it lies within the closed form's range over the pixel.
    let image = draw(&scene, &settings(IndirectMode::None, size, 16));
    for y in 0..size {
        for x in 0..size {
            let (mut lo, mut hi) = (Rgb::splat(f32::INFINITY), Rgb::BLACK);
            for j in 0..=8 {
                for i in 0..=8 {
                    let film = Vec2::new(x as f32 + i as f32 / 8.0, y as f32 + j as f32 / 8.0);
                    let ray = pinhole.ray(film);
                    let t = -ray.origin.y / ray.dir.y;
                    let l = point_light_radiance(albedo, intensity, light, ray.at(t));
                    lo = Rgb::new(lo.r.min(l.r), lo.g.min(l.g), lo.b.min(l.b));
                    hi = Rgb::new(hi.r.max(l.r), hi.g.max(l.g), hi.b.max(l.b));
                }
            }
            let p = image.pixels[(y * size + x) as usize];
            let slack = 1e-5 * hi.max_component();
            for c in 0..3 {
                let (v, l, h) = (p.to_array()[c], lo.to_array()[c], hi.to_array()[c]);
                assert!(
                    v >= l - slack && v <= h + slack,
                    "pixel ({x},{y}) channel {c}: {v} outside [{l}, {h}]"
                );
            }
        }
    }
}

#[test]
fn a_mirror_shows_its_reflectance_times_the_emitter_behind_it() {
    let le = Rgb::new(2.0, 1.0, 4.0);
    let reflectance = Rgb::new(0.9, 0.5, 0.25);
    let mut b = SceneBuilder::new();
    let light = b.material(emitter(le));
    let m = b.material(MaterialDesc::mirror(reflectance));
    // A mirror at 45° turns the camera's −Z view up (+Y) onto an emitter facing down.
    let (u, v) = (Vec3::new(4.0, 0.0, 0.0), Vec3::new(0.0, 3.0, -3.0));
    b.parallelogram(
        Parallelogram::new(Vec3::new(0.0, 0.0, -2.0) - 0.5 * (u + v), u, v),
        m,
    );
    b.parallelogram(
        Parallelogram::new(
            Vec3::new(-10.0, 3.0, -12.0),
            Vec3::new(20.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 20.0),
        ),
        light,
    );
    b.camera(camera(Vec3::ZERO, -Vec3::Z, Vec3::Y, 20.0));
    let scene = b.load("mirror").unwrap();
    for mode in all_modes() {
        let image = draw(&scene, &settings(mode, 16, 4));
        assert_pixels(&image, reflectance * le, 1e-6, mode.name());
    }
}

#[test]
fn a_glass_slab_transmits_one_minus_r_over_one_plus_r() {
    // At normal incidence every internal reflection adds a term: T = (1−R)² Σ R^(2k)
    // = (1−R)²/(1−R²) = (1−R)/(1+R).
    let ior = 1.5f32;
    let r = ((ior - 1.0) / (ior + 1.0)).powi(2);
    let t = (1.0 - r) / (1.0 + r);
    let le = Rgb::new(1.0, 2.0, 0.5);
    let mut b = SceneBuilder::new();
    let light = b.material(emitter(le));
    let g = b.material(MaterialDesc::glass(ior));
    let big = |z: f32| {
        Parallelogram::new(
            Vec3::new(-3.0, -3.0, z),
            Vec3::new(6.0, 0.0, 0.0),
            Vec3::new(0.0, 6.0, 0.0),
        )
    };
    b.parallelogram(big(-1.0), g)
        .parallelogram(big(-1.2).flipped(), g);
    b.parallelogram(big(-3.0), light);
    // A 2° field of view: incidence within 1.5° of normal, where Fresnel differs from its
    // normal-incidence value by O(θ⁴) < 1e-6.
    b.camera(camera(Vec3::ZERO, -Vec3::Z, Vec3::Y, 2.0));
    let scene = b.load("slab").unwrap();
    for mode in all_modes() {
        let image = draw(&scene, &settings(mode, 32, 16));
        assert_mean(&image, le * t, 1e-5, mode.name());
    }
}

/// A closed box of inward faces, all emitting `le` with albedo `albedo`, seen from its centre
/// looking at the middle of one face (no edges in view).
fn furnace(le: f32, albedo: f32) -> Scene {
    let mut b = SceneBuilder::new();
    let m = b.material(MaterialDesc::diffuse(Rgb::splat(albedo)).emitting(Rgb::splat(le)));
    b.cuboid(&Cuboid::centered(Vec3::ZERO, Vec3::ONE), Facing::Inward, m);
    b.camera(camera(Vec3::ZERO, -Vec3::Z, Vec3::Y, 60.0));
    b.load("furnace").unwrap()
}

#[test]
fn path_tracing_a_furnace_gives_le_over_one_minus_albedo() {
    // L = Le + ρ L everywhere, so L = Le/(1−ρ) = 2. Truncation at max_depth 64 is < 1e-19.
    let scene = furnace(1.0, 0.5);
    let image = draw(&scene, &settings(IndirectMode::Path, 32, 8));
    assert_mean(&image, Rgb::splat(2.0), 1e-6, "path");
}

#[test]
fn a_furnace_with_its_indirect_irradiance_in_the_light_map_gives_the_same() {
    // Direct irradiance π from the walls plus indirect π from the map:
    // L = Le + ρ (π + π)/π = 1 + 0.5 · 2 = 2.
    let scene = furnace(1.0, 0.5);
    let map = Constant(Some(Rgb::splat(PI)));
    for mode in [IndirectMode::Lightmap(&map), IndirectMode::Gather(&map)] {
        let image = draw(&scene, &settings(mode, 32, 8));
        assert_mean(&image, Rgb::splat(2.0), 1e-6, mode.name());
    }
    // Where the map has nothing, the renderer traces the indirect light itself.
    let empty = Constant(None);
    let image = draw(&scene, &settings(IndirectMode::Lightmap(&empty), 32, 8));
    assert_mean(&image, Rgb::splat(2.0), 1e-6, "lightmap without data");
}

/// Transmittance of a lossless dielectric slab of index `ior` at incidence cos θ = `cos`, every
/// order of internal reflection summed: (1 − R)² Σ R^(2k) = (1 − R)/(1 + R), R the
/// unpolarised Fresnel reflectance (the same at both faces, by reciprocity).
fn slab_transmittance(cos: f64, ior: f32) -> f64 {
    let r = kiln::material::fresnel_dielectric(cos as f32, ior) as f64;
    (1.0 - r) / (1.0 + r)
}

/// The slab's transmittance for light of uniform radiance over the hemisphere, cosine
/// weighted: T_h = ∫₀¹ T(μ) 2μ dμ (Simpson's rule).
fn hemispherical_slab_transmittance(ior: f32) -> f64 {
    let n = 2000;
    let h = 1.0 / n as f64;
    (0..=n)
        .map(|i| {
            let mu = i as f64 * h;
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * slab_transmittance(mu, ior) * 2.0 * mu
        })
        .sum::<f64>()
        * h
        / 3.0
}

#[test]
fn caustics_are_left_to_the_light_map() {
    // A floor of albedo ρ lit only through a glass slab above it, by an emitter of radiance L
    // above the slab: light reaches it as a caustic. The planes are wide (100 m) against the
    // gaps (0.1 m), so the closed form of infinite planes holds: the floor receives πL·T_h
    // through the slab and π·L_floor·(1 − T_h) of its own light back off the slab (lossless
    // glass; the emitter is black), so E = πL·T_h/(1 − ρ(1 − T_h)) and the floor's radiance
    // is ρE/π. What the planes' finite size leaves out is under (0.3 m/50 m)² = 4e-5 of it.
    let (albedo, le, ior, half) = (0.8f32, 2.0f32, 1.5f32, 50.0f32);
    let mut b = SceneBuilder::new();
    let floor = b.material(MaterialDesc::diffuse(Rgb::splat(albedo)));
    let g = b.material(MaterialDesc::glass(ior));
    let light = b.material(emitter(Rgb::splat(le)));
    let square = |y: f32| Parallelogram::square_facing_up(Vec3::new(0.0, y, 0.0), 2.0 * half);
    b.parallelogram(square(0.0), floor);
    b.parallelogram(square(0.2), g)
        .parallelogram(square(0.1).flipped(), g);
    b.parallelogram(square(0.3).flipped(), light);
    // Looking straight down at the floor from under the slab.
    b.camera(camera(Vec3::new(0.0, 0.05, 0.0), -Vec3::Y, Vec3::Z, 10.0));
    let scene = b.load("caustic").unwrap();
    // Shadow rays are blocked by the glass and a light-mapped hit traces nothing further, so
    // with an empty light map (and in None mode) the floor is black...
    for mode in [IndirectMode::Lightmap(&ZERO_MAP), IndirectMode::None] {
        let image = draw(&scene, &settings(mode, 16, 4));
        assert_pixels(&image, Rgb::BLACK, 0.0, mode.name());
    }
    // ...while the path tracer finds the caustic, as bright as the closed form says.
    let t_h = hemispherical_slab_transmittance(ior);
    let rho = albedo as f64;
    let expected = rho * le as f64 * t_h / (1.0 - rho * (1.0 - t_h));
    eprintln!("caustic under the slab: T_h {t_h:.5}, expected radiance {expected:.5}");
    let image = draw(&scene, &settings(IndirectMode::Path, 32, 64));
    assert_mean(
        &image,
        Rgb::splat(expected as f32),
        4e-5 * expected,
        "caustic (path)",
    );
}

#[test]
fn images_are_identical_whatever_the_thread_count() {
    let scene = cornell_box();
    let on = |threads: usize, mode: IndirectMode| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| draw(&scene, &settings(mode, 40, 2)))
    };
    let map = Constant(Some(Rgb::splat(0.5)));
    for mode in [IndirectMode::Path, IndirectMode::Lightmap(&map)] {
        let (a, b) = (on(1, mode), on(2, mode));
        let bits = |im: &RenderedImage| -> Vec<u32> {
            im.pixels
                .iter()
                .flat_map(|p| p.to_array().map(f32::to_bits))
                .collect()
        };
        assert_eq!(bits(&a), bits(&b), "{}", mode.name());
        assert_eq!(a.stats.rays, b.stats.rays);
        assert!(a.stats.rays >= 40 * 40 * 2);
    }
}

#[test]
fn progress_counts_every_pixel_once() {
    let scene = cornell_box();
    let done = std::sync::atomic::AtomicU64::new(0);
    let s = RenderSettings {
        width: 37,
        height: 21,
        ..settings(IndirectMode::None, 1, 1)
    };
    let image = render(&scene, &s, &|n| {
        done.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(done.into_inner(), 37 * 21);
    assert_eq!((image.width, image.height), (37, 21));
}

#[test]
fn a_scene_without_cameras_is_framed_and_a_missing_camera_is_an_error() {
    let mut b = SceneBuilder::new();
    let m = b.material(MaterialDesc::diffuse(Rgb::splat(0.5)));
    b.cuboid(
        &Cuboid::centered(Vec3::new(1.0, 2.0, 3.0), Vec3::new(1.0, 0.5, 2.0)).turned(0.3),
        Facing::Outward,
        m,
    );
    let scene = b.load("no-camera").unwrap();
    let cam = framing_camera(&scene);
    let sphere = scene.bounding_sphere();
    let to_center = (sphere.center - cam.position).normalize();
    assert!(to_center.dot(cam.forward) > 1.0 - 1e-6);
    // The whole bounding sphere is inside the vertical field of view.
    let distance = (sphere.center - cam.position).length();
    assert!((sphere.radius / distance).asin() <= cam.yfov * 0.5 + 1e-6);
    assert!(render(&scene, &settings(IndirectMode::None, 8, 1), &|_| {}).is_ok());

    let scene = cornell_box();
    let s = RenderSettings {
        camera: 3,
        ..settings(IndirectMode::None, 8, 1)
    };
    let err = render(&scene, &s, &|_| {}).unwrap_err().to_string();
    assert!(err.contains("camera 3"), "{err}");
}

#[test]
fn shadow_ray_geometry_keeps_off_the_surface() {
    // A point light just above a floor lights it in None mode (the shadow ray does not hit
    // the floor it leaves), and nothing leaks through to the floor's back.
    let (albedo, intensity) = (Rgb::splat(0.5), Rgb::splat(1.0));
    let light = Vec3::new(0.0, 0.01, 0.0);
    let scene = point_light_scene(albedo, intensity, light);
    let integrator = Integrator::new(&scene, IndirectMode::None, 4);
    let p = Vec3::new(0.05, 0.0, 0.0);
    let origin = Vec3::new(0.05, 1.0, 0.0);
    let ray = kiln::geometry::Ray::new(origin, (p - origin).normalize());
    let mut rays = 0;
    let l = integrator.radiance(
        &ray,
        [0.0; 3],
        &mut Rng::new(3, Domain::Pixel, 0),
        &mut rays,
    );
    let want = point_light_radiance(albedo, intensity, light, p);
    assert!((l - want).max_component().abs() < 1e-4 * want.max_component());
    let below = kiln::geometry::Ray::new(Vec3::new(0.05, -1.0, 0.0), Vec3::Y);
    let l = integrator.radiance(
        &below,
        [0.0; 3],
        &mut Rng::new(3, Domain::Pixel, 1),
        &mut rays,
    );
    assert_eq!(l, Rgb::BLACK);
}

#[test]
fn cameras_are_chosen_by_index_or_name() {
    use kiln::pipeline::{run_render, CameraChoice, Progress, RenderIndirect, RenderOptions};
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.gltf");
    let out = std::env::temp_dir().join(format!("kiln-camera-{}", std::process::id()));
    let render = |camera: &str| {
        run_render(
            &RenderOptions {
                scene: scene.clone(),
                lightmaps: None,
                camera: camera.parse().unwrap(),
                width: 8,
                height: 8,
                spp: 1,
                out: Some(out.join("render.png")),
                indirect: RenderIndirect::None,
                seed: 1,
                photons: 0,
                exposure_stops: 0.0,
                max_memory: None,
            },
            &mut Progress::new(true),
        )
    };
    assert_eq!("2".parse::<CameraChoice>().unwrap(), CameraChoice::Index(2));
    let image = |camera: &str| kiln::output::read_exr(&render(camera).unwrap()[0]).unwrap();
    assert_eq!(
        image("camera"),
        image("0"),
        "the shipped camera is named \"camera\""
    );
    let err = render("nope").unwrap_err().to_string();
    assert!(
        err.contains("cornell-box.gltf") && err.contains("no camera named \"nope\""),
        "{err}"
    );
    assert!(render("7").is_err());
    std::fs::remove_dir_all(&out).unwrap();
}
