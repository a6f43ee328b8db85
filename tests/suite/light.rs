//! Every light's analytic power against a quasi-Monte Carlo estimate of the flux through a
//! sphere around it, and its photon emission against its power.

use glam::{Vec2, Vec3};
use kiln::geometry::Triangle;
use kiln::light::{spot_falloff, AreaLight, BoundingSphere, Light};
use kiln::math::{sampling, Rgb};

const SPHERE: BoundingSphere = BoundingSphere {
    center: Vec3::ZERO,
    radius: 1.0,
};

/// Flux through a sphere of radius `r` around the origin: ∮ E·n dA from the incident samples,
/// over an R2 point set on the sphere (and `area_samples` light samples per point).
fn flux_through_sphere(light: &Light, r: f32, points: u32, area_samples: u32) -> Rgb {
    let mut sum = Rgb::BLACK;
    for i in 0..points {
        let n_out = sampling::uniform_sphere(sampling::r2(i, Vec2::new(0.1, 0.7)));
        let p = n_out * r;
        for j in 0..area_samples {
            let u = sampling::r2(j, Vec2::new(0.3, 0.2));
            if let Some(s) = light.sample_incident(p, u, SPHERE, &[]) {
                // Flux leaving through the surface element: light arrives from inside.
                let cos = s.wi.dot(-n_out).max(0.0);
                sum += s.contribution * cos / area_samples as f32;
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

#[test]
fn photon_emission_carries_the_light_power() {
    let mut lights = square_emitter(true);
    lights.push(Light::Spot {
        position: Vec3::ZERO,
        direction: Vec3::X,
        intensity: Rgb::splat(4.0),
        cos_inner: 0.9,
        cos_outer: 0.7,
    });
    lights.push(Light::Directional {
        direction: Vec3::new(0.0, -1.0, 0.0),
        irradiance: Rgb::splat(2.0),
    });
    for l in &lights {
        let n = 50_000;
        let mut mean = Rgb::BLACK;
        for i in 0..n {
            let u = sampling::r2(i, Vec2::new(0.5, 0.25));
            let v = sampling::r2(i, Vec2::new(0.125, 0.75));
            let e = l.sample_emission(u, v, SPHERE, &[]);
            assert!((e.ray.dir.length() - 1.0).abs() < 1e-4);
            mean += e.flux / n as f32;
        }
        assert!(
            close(mean, l.power(SPHERE), 0.01),
            "{}: {mean:?} vs {:?}",
            l.kind(),
            l.power(SPHERE)
        );
    }
}
