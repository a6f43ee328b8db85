//! Every light's analytic power against a quasi-Monte Carlo estimate of the flux through a
//! sphere around it, and its photon emission against its radiant intensity and power as the
//! glTF parameters give them.

use crate::common::chi2::Chi2;
use glam::{Vec2, Vec3};
use kiln::geometry::Triangle;
use kiln::light::{spot_falloff, AreaLight, BoundingSphere, Light};
use kiln::math::{sampling, Frame, Rgb};
use kiln_fixtures::{LightDesc, MaterialDesc, Parallelogram, SceneBuilder, SplitMix64};
use std::f64::consts::PI;

const SPHERE: BoundingSphere = BoundingSphere {
    center: Vec3::ZERO,
    radius: 1.0,
};

/// The light arriving at `p` from `light`: its direction and the irradiance per unit
/// receiver cosine over the sample's pdf. Punctual and directional lights through the
/// library; an area light by a point drawn uniformly in area by `u` (pdf 1/A, that is
/// d²/(A cos θ_light) in solid angle), written out here as an independent estimator.
fn incident(light: &Light, p: Vec3, u: Vec2) -> Option<(Vec3, Rgb)> {
    let Light::Area(a) = light else {
        return light
            .sample_incident(p, SPHERE)
            .map(|s| (s.wi, s.contribution));
    };
    let (b1, b2) = sampling::uniform_triangle(u);
    let t = &a.triangle;
    let q = t.v0 + (t.v1 - t.v0) * b1 + (t.v2 - t.v0) * b2;
    let d = q - p;
    let dist2 = d.length_squared();
    let wi = d / dist2.sqrt();
    let cos_light = -wi.dot(a.normal);
    if dist2 == 0.0 || cos_light == 0.0 || (cos_light < 0.0 && !a.two_sided) {
        return None;
    }
    Some((
        wi,
        a.radiance_at(&[], b1, b2) * a.area * cos_light.abs() / dist2,
    ))
}

/// Flux through a sphere of radius `r` around the origin: ∮ E·n dA from the incident samples,
/// over an R2 point set on the sphere (and `area_samples` light samples per point).
fn flux_through_sphere(light: &Light, r: f32, points: u32, area_samples: u32) -> Rgb {
    let mut sum = Rgb::BLACK;
    for i in 0..points {
        let n_out = sampling::uniform_sphere(sampling::r2(i, Vec2::new(0.1, 0.7)));
        let p = n_out * r;
        for j in 0..area_samples {
            let u = sampling::r2(j, Vec2::new(0.3, 0.2));
            if let Some((wi, contribution)) = incident(light, p, u) {
                // Flux leaving through the surface element: light arrives from inside.
                let cos = wi.dot(-n_out).max(0.0);
                sum += contribution * cos / area_samples as f32;
            }
        }
    }
    sum * (4.0 * std::f32::consts::PI * r * r / points as f32)
}

fn close(a: Rgb, b: Rgb, rel: f32) -> bool {
    (a - b).map(f32::abs).max_component() <= rel * b.max_component()
}

#[test]
fn point_light_power_is_4_pi_i() {
    let l = Light::Point {
        position: Vec3::new(0.1, -0.2, 0.05),
        intensity: Rgb::new(2.0, 1.0, 0.5),
    };
    assert!(close(
        l.power(SPHERE),
        Rgb::new(2.0, 1.0, 0.5) * 4.0 * std::f32::consts::PI,
        1e-6
    ));
    let est = flux_through_sphere(&l, 3.0, 20_000, 1);
    assert!(
        close(est, l.power(SPHERE), 0.01),
        "{est:?} vs {:?}",
        l.power(SPHERE)
    );
}

#[test]
fn spot_light_power_matches_its_falloff_integral() {
    let l = Light::Spot {
        position: Vec3::ZERO,
        direction: Vec3::new(0.0, -1.0, 0.0),
        intensity: Rgb::splat(10.0),
        cos_inner: 20f32.to_radians().cos(),
        cos_outer: 35f32.to_radians().cos(),
    };
    let est = flux_through_sphere(&l, 2.0, 100_000, 1);
    assert!(
        close(est, l.power(SPHERE), 0.01),
        "{est:?} vs {:?}",
        l.power(SPHERE)
    );
    assert_eq!(spot_falloff(1.0, 0.9, 0.8), 1.0);
    assert_eq!(spot_falloff(0.7, 0.9, 0.8), 0.0);
    assert!((spot_falloff(0.85, 0.9, 0.8) - 0.25).abs() < 1e-5);
}

fn square_emitter(two_sided: bool) -> Vec<Light> {
    // A 0.5 × 0.5 square in the y = 0 plane facing down (−y), radiance 3.
    let (a, b, c, d) = (
        Vec3::new(-0.25, 0.0, -0.25),
        Vec3::new(0.25, 0.0, -0.25),
        Vec3::new(0.25, 0.0, 0.25),
        Vec3::new(-0.25, 0.0, 0.25),
    );
    [
        Triangle {
            v0: a,
            v1: b,
            v2: c,
        },
        Triangle {
            v0: a,
            v1: c,
            v2: d,
        },
    ]
    .into_iter()
    .enumerate()
    .map(|(i, t)| {
        Light::Area(AreaLight {
            triangle_id: i as u32,
            triangle: t,
            normal: t.normal(),
            area: t.area(),
            uv0: [Vec2::ZERO; 3],
            radiance: Rgb::splat(3.0),
            texture: None,
            mean_texture: Rgb::WHITE,
            two_sided,
        })
    })
    .collect()
}

#[test]
fn area_light_power_is_pi_l_a_per_side() {
    for two_sided in [false, true] {
        let lights = square_emitter(two_sided);
        assert!(
            matches!(&lights[0], Light::Area(a) if a.normal.y < -0.99),
            "faces down"
        );
        let analytic: Rgb = lights.iter().map(|l| l.power(SPHERE)).sum();
        let sides = if two_sided { 2.0 } else { 1.0 };
        assert!(close(
            analytic,
            Rgb::splat(3.0 * std::f32::consts::PI * 0.25 * sides),
            1e-5
        ));
        let est: Rgb = lights
            .iter()
            .map(|l| flux_through_sphere(l, 2.0, 20_000, 16))
            .sum();
        assert!(close(est, analytic, 0.01), "{est:?} vs {analytic:?}");
    }
}

/// Bins of the emission tests: the light's axis is put along +x, so that a spot's cone spans
/// about 70 of them and an emitter's hemisphere 400.
const EMISSION_BINS: Chi2 = Chi2 {
    theta_bins: 20,
    phi_bins: 40,
};

/// `d` in a frame whose +x is the unit `axis`.
fn along_x(axis: Vec3, d: Vec3) -> Vec3 {
    let f = Frame::from_normal(axis);
    Vec3::new(d.dot(f.n), d.dot(f.s), d.dot(f.t))
}

/// Whether `p` lies on the face `f` (its edges `u`, `v` at right angles), to `tol` metres.
fn on_face(f: Parallelogram, p: Vec3, tol: f32) -> bool {
    assert!(f.u.dot(f.v).abs() < 1e-6, "edges at right angles");
    let d = p - f.origin;
    let (a, b) = (d.dot(f.u) / f.u.length(), d.dot(f.v) / f.v.length());
    let off_plane = d.dot(f.u.cross(f.v).normalize()).abs();
    off_plane < tol
        && (-tol..=f.u.length() + tol).contains(&a)
        && (-tol..=f.v.length() + tol).contains(&b)
}

/// What a test knows of a light from the parameters its glTF was written with: whether a
/// photon origin is on the light, the light's axis, its radiant intensity (W/sr, red channel)
/// as a function of the direction in the frame of [`along_x`], and its power (W).
struct Expected {
    on_light: Box<dyn Fn(Vec3) -> bool>,
    axis: Vec3,
    intensity: Box<dyn Fn(Vec3) -> f64>,
    power: Rgb,
}

/// Photon emission from each light of a glTF scene against the light's radiant intensity and
/// power, worked out here from the parameters the scene was written with (not from
/// [`Light::power`]): the flux of 200 000 photons from independent uniforms, binned by
/// direction, is χ²-tested against ∫_bin I dω ([`Chi2::weighted_p_value`]), and its mean is
/// checked against the closed-form power, to 4σ of the flux's spread (to float rounding where
/// every photon carries the same flux). A point light is I in every direction, 4πI in all; a
/// spot I·t², t = (cos θ − cos θ_o)/(cos θ_i − cos θ_o) clamped to [0, 1]
/// (KHR_lights_punctual's falloff), 2πI[(1 − cos θ_i) + (cos θ_i − cos θ_o)/3] in all; an
/// emitting triangle of area A and radiance L is L·A·cos θ on each emitting side, πLA per side.
/// A directional light: [`check_directional_emission`].
#[test]
fn photon_emission_follows_each_lights_radiant_intensity() {
    let (point_at, point_i) = (Vec3::new(0.3, 1.2, -0.4), Rgb::new(2.0, 1.0, 0.5));
    let (spot_at, spot_axis, spot_i) = (
        Vec3::new(-0.5, 1.5, 0.2),
        Vec3::new(1.0, -2.0, 0.5).normalize(),
        Rgb::new(4.0, 3.0, 1.0),
    );
    let (inner, outer) = (0.25f32, 0.6f32);
    let (sun_dir, sun_e) = (
        Vec3::new(0.2, -1.0, 0.3).normalize(),
        Rgb::new(1.5, 1.5, 1.0),
    );
    let (side, radiance) = (0.5f32, Rgb::new(3.0, 1.5, 0.75));
    // A square facing down at y = 2, and a two-sided one standing turned beside it.
    let down = Parallelogram::square_facing_up(Vec3::new(0.0, 2.0, 0.0), side).flipped();
    let turned = Parallelogram::new(
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, side, 0.0),
        Vec3::new(side * 0.6, 0.0, side * 0.8),
    );
    let mut b = SceneBuilder::new();
    let one_sided = b.material(MaterialDesc::diffuse(Rgb::BLACK).emitting(radiance));
    let two_sided = b.material(
        MaterialDesc::diffuse(Rgb::BLACK)
            .emitting(radiance)
            .two_sided(),
    );
    b.parallelogram(down, one_sided)
        .parallelogram(turned, two_sided);
    b.light(LightDesc::Point {
        position: point_at,
        intensity: point_i,
    });
    b.light(LightDesc::Spot {
        position: spot_at,
        direction: spot_axis,
        intensity: spot_i,
        inner_cone_angle: inner,
        outer_cone_angle: outer,
    });
    b.light(LightDesc::Directional {
        direction: sun_dir,
        irradiance: sun_e,
    });
    let scene = b.load("lights").unwrap();
    let sphere = scene.bounding_sphere();

    let (cos_i, cos_o) = (inner.cos() as f64, outer.cos() as f64);
    let spot_power = 2.0 * PI * ((1.0 - cos_i) + (cos_i - cos_o) / 3.0);
    let n = 200_000;
    let mut kinds = Vec::new();
    for (index, light) in scene.lights.iter().enumerate() {
        kinds.push(light.kind());
        let expected = match light {
            Light::Point { .. } => Expected {
                on_light: Box::new(move |o| (o - point_at).length() < 1e-5),
                axis: Vec3::Y,
                intensity: Box::new(move |_| point_i.r as f64),
                power: point_i * (4.0 * std::f32::consts::PI),
            },
            Light::Spot { .. } => Expected {
                on_light: Box::new(move |o| (o - spot_at).length() < 1e-5),
                axis: spot_axis,
                intensity: Box::new(move |v| {
                    let t = ((v.x as f64 - cos_o) / (cos_i - cos_o)).clamp(0.0, 1.0);
                    spot_i.r as f64 * t * t
                }),
                power: spot_i * spot_power as f32,
            },
            Light::Area(a) => {
                let (face, sides) = if a.two_sided {
                    (turned, 2.0)
                } else {
                    (down, 1.0)
                };
                // Each of a parallelogram's two fan triangles is half of it.
                let area = face.u.cross(face.v).length() as f64 / 2.0;
                let two_sided = a.two_sided;
                Expected {
                    on_light: Box::new(move |o| on_face(face, o, 1e-4)),
                    axis: face.u.cross(face.v).normalize(),
                    intensity: Box::new(move |v| {
                        let cos = if two_sided { v.x.abs() } else { v.x.max(0.0) };
                        radiance.r as f64 * area * cos as f64
                    }),
                    power: radiance * (std::f32::consts::PI * area as f32 * sides),
                }
            }
            Light::Directional { .. } => {
                check_directional_emission(light, sun_dir, sun_e, sphere, n);
                continue;
            }
        };
        let mut rng = SplitMix64::new((5 << 32) | index as u64);
        let (mut sum, mut square) = ([0.0f64; 3], [0.0f64; 3]);
        let p = EMISSION_BINS.weighted_p_value(
            n as usize,
            |_| {
                let e = light.sample_emission(rng.next_vec2(), rng.next_vec2(), sphere, &[]);
                assert!((e.ray.dir.length() - 1.0).abs() < 1e-4);
                assert!(
                    (expected.on_light)(e.ray.origin),
                    "{}: {:?}",
                    light.kind(),
                    e.ray
                );
                for (c, f) in e.flux.to_array().into_iter().enumerate() {
                    sum[c] += f as f64;
                    square[c] += (f as f64).powi(2);
                }
                Some((along_x(expected.axis, e.ray.dir), e.flux.r as f64))
            },
            &*expected.intensity,
        );
        // Six tests at 1e-3 each: a false alarm for one seed in 170.
        assert!(p > 1e-3, "{}: flux by direction, p = {p}", light.kind());
        for c in 0..3 {
            let mean = sum[c] / n as f64;
            let sigma = ((square[c] / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
            let want = expected.power.to_array()[c] as f64;
            assert!(
                (mean - want).abs() <= 4.0 * sigma + 1e-5 * want,
                "{}: channel {c}: mean flux {mean} vs power {want} (σ {sigma})",
                light.kind()
            );
        }
    }
    kinds.sort_unstable();
    assert_eq!(
        kinds,
        [
            "area",
            "area",
            "area",
            "area",
            "directional",
            "point",
            "spot"
        ]
    );
}

/// A directional light of irradiance E along `direction` launches its photons from outside
/// the scene's bounding sphere (radius R), all along its direction, through the sphere's disc
/// across it, uniformly there (a quarter of the photons in each of four rings of equal
/// area, to 4σ of the binomial count), each carrying E·πR².
fn check_directional_emission(
    light: &Light,
    direction: Vec3,
    irradiance: Rgb,
    sphere: BoundingSphere,
    n: u32,
) {
    let mut rng = SplitMix64::new((5 << 32) | 1000);
    let r = sphere.radius;
    let mut rings = [0u32; 4];
    for _ in 0..n {
        let e = light.sample_emission(rng.next_vec2(), rng.next_vec2(), sphere, &[]);
        assert!((e.ray.dir - direction).length() < 1e-5, "{:?}", e.ray.dir);
        let d = e.ray.origin - sphere.center;
        let lateral = d - direction * d.dot(direction);
        assert!(
            d.dot(direction) <= -r,
            "starts inside the sphere: {:?}",
            e.ray
        );
        assert!(lateral.length() <= r * (1.0 + 1e-5), "{:?}", e.ray);
        rings[((lateral.length_squared() / (r * r) * 4.0) as usize).min(3)] += 1;
        assert!(
            close(e.flux, irradiance * (std::f32::consts::PI * r * r), 1e-5),
            "{:?}",
            e.flux
        );
    }
    let sigma = (n as f64 * 0.25 * 0.75).sqrt();
    for c in rings {
        assert!((c as f64 - n as f64 / 4.0).abs() < 4.0 * sigma, "{rings:?}");
    }
}
