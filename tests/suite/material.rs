//! BSDF sampling, Fresnel and Snell's law against closed forms.

use crate::common::chi2::Chi2;
use glam::{Vec2, Vec3};
use kiln::material::{fresnel_dielectric, refract, Bsdf, Lobe, Transport};
use kiln::math::Rgb;
use kiln_fixtures::SplitMix64;

#[test]
fn fresnel_matches_closed_forms() {
    // Normal incidence: ((n−1)/(n+1))².
    let r0 = fresnel_dielectric(1.0, 1.5);
    assert!((r0 - 0.04).abs() < 1e-6, "{r0}");
    // Brewster's angle: p-polarised reflectance vanishes, leaving half the s term.
    let theta_b = 1.5f32.atan();
    let (ci, ct) = (theta_b.cos(), (theta_b.sin() / 1.5).asin().cos());
    let rs = ((ci - 1.5 * ct) / (ci + 1.5 * ct)).powi(2);
    assert!((fresnel_dielectric(ci, 1.5) - 0.5 * rs).abs() < 1e-6);
    // Grazing incidence reflects everything; total internal reflection past the critical angle.
    assert!((fresnel_dielectric(0.0, 1.5) - 1.0).abs() < 1e-6);
    let critical = (1.0f32 / 1.5).asin();
    assert_eq!(fresnel_dielectric((critical + 0.01).cos(), 1.0 / 1.5), 1.0);
    assert!(fresnel_dielectric((critical - 0.01).cos(), 1.0 / 1.5) < 1.0);
    // Reciprocity: the same reflectance from either side for angles related by Snell's law.
    let theta_i = 0.5f32;
    let theta_t = (theta_i.sin() / 1.5).asin();
    let a = fresnel_dielectric(theta_i.cos(), 1.5);
    let b = fresnel_dielectric(theta_t.cos(), 1.0 / 1.5);
    assert!((a - b).abs() < 1e-5, "{a} vs {b}");
}

#[test]
fn refraction_obeys_snell() {
    let n = Vec3::Z;
    for deg in [0.0f32, 10.0, 30.0, 60.0, 85.0] {
        let t = deg.to_radians();
        let wo = Vec3::new(t.sin(), 0.0, t.cos());
        let wt = refract(wo, n, 1.5).unwrap();
        assert!((wt.length() - 1.0).abs() < 1e-5);
        assert!(wt.z < 0.0, "transmitted below the surface");
        let sin_t = (wt.x * wt.x + wt.y * wt.y).sqrt();
        assert!((t.sin() - 1.5 * sin_t).abs() < 1e-5, "Snell at {deg}°");
        assert!(wt.x <= 0.0, "refracted to the other side of the normal");
    }
    // Leaving glass beyond the critical angle: no transmitted direction.
    let t = 45f32.to_radians();
    assert!(refract(Vec3::new(t.sin(), 0.0, t.cos()), n, 1.0 / 1.5).is_none());
}

#[test]
fn dielectric_splits_by_fresnel_and_conserves_flux() {
    let glass = Bsdf::Dielectric {
        ior: 1.5,
        tint: Rgb::WHITE,
    };
    let t = 40f32.to_radians();
    let wo = Vec3::new(t.sin(), 0.0, t.cos());
    let f = fresnel_dielectric(t.cos(), 1.5) as f64;
    let mut rng = SplitMix64::new(3);
    let n = 200_000;
    let mut reflected = 0usize;
    for _ in 0..n {
        let s = glass
            .sample(
                Vec3::Z,
                wo,
                rng.next_vec2(),
                rng.next_f32(),
                Transport::Flux,
            )
            .unwrap();
        assert_eq!(
            s.weight,
            Rgb::WHITE,
            "flux weights are 1 for a clear dielectric"
        );
        if s.lobe == Lobe::SpecularReflection {
            reflected += 1;
            assert!((s.wi - Vec3::new(-wo.x, 0.0, wo.z)).length() < 1e-5);
        }
    }
    let se = (f * (1.0 - f) / n as f64).sqrt();
    assert!((reflected as f64 / n as f64 - f).abs() < 5.0 * se);
    // Radiance entering the denser medium is compressed into a smaller solid angle: 1/η².
    let s = (0..100)
        .filter_map(|_| glass.sample(Vec3::Z, wo, Vec2::ZERO, 0.999, Transport::Radiance))
        .next()
        .unwrap();
    assert_eq!(s.lobe, Lobe::SpecularTransmission);
    assert!((s.weight.r - 1.0 / 2.25).abs() < 1e-6);
}

#[test]
fn diffuse_sampling_matches_eval_over_pdf() {
    let albedo = Rgb::new(0.8, 0.5, 0.2);
    let bsdf = Bsdf::Diffuse { albedo };
    let n = Vec3::new(0.0, 0.6, 0.8);
    let wo = Vec3::new(0.0, 0.0, 1.0);
    let mut rng = SplitMix64::new(4);
    let frame = kiln::math::Frame::from_normal(n);
    let p = Chi2 {
        theta_bins: 10,
        phi_bins: 20,
    }
    .p_value(
        200_000,
        |_| {
            let s = bsdf.sample(n, wo, rng.next_vec2(), 0.0, Transport::Radiance)?;
            // f·cos/pdf of a cosine-sampled Lambertian lobe: (ρ/π)·cos/(cos/π) = ρ.
            assert!((s.weight - albedo).max_component().abs() < 1e-4);
            Some(frame.to_local(s.wi))
        },
        &|d| (d.z.max(0.0) as f64) / std::f64::consts::PI,
    );
    assert!(p > 0.01, "p = {p}");
}

#[test]
fn mirror_reflects_about_the_normal_from_either_side() {
    let m = Bsdf::Mirror {
        reflectance: Rgb::splat(0.9),
    };
    let wo = Vec3::new(0.6, 0.0, -0.8);
    let s = m
        .sample(Vec3::Z, wo, Vec2::ZERO, 0.0, Transport::Radiance)
        .unwrap();
    assert!((s.wi - Vec3::new(-0.6, 0.0, -0.8)).length() < 1e-6);
    assert_eq!(s.weight, Rgb::splat(0.9));
}
