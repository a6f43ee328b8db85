//! Directional light maps (`kiln bake --directional`): the L0/L1 moments of one distant light,
//! exactly, and the maps an engine reads from them, against their closed forms.

use crate::bake_support::{options, write_scene, TempDir};
use crate::common::sphere_directions;
use glam::Vec3;
use kiln::geometry::SurfacePosition;
use kiln::math::rng::Domain;
use kiln::math::{Rgb, Rng};
use kiln::output::read_exr;
use kiln::pipeline::{run_bake, Progress, Quality};
use kiln::scene::DirectSampling;
use kiln_fixtures::{LightDesc, MaterialDesc, Parallelogram, SceneBuilder};

/// A black 1 m square facing up at y = 0 under one directional light of irradiance `e0`
/// (W/m² on a surface facing it) travelling along `travel`: nothing but the light reaches
/// the square.
fn sun_over_a_plane(e0: Rgb, travel: Vec3) -> SceneBuilder {
    let mut b = SceneBuilder::new();
    let black = b.material(MaterialDesc::diffuse(Rgb::BLACK));
    b.parallelogram(Parallelogram::square_facing_up(Vec3::ZERO, 1.0), black);
    b.light(LightDesc::Directional {
        direction: travel,
        irradiance: e0,
    });
    b
}

/// The light arrives from l = −travel; E0 = (3, 2, 1) W/m², cos₀ = l·n₀ = 0.8 at the plane.
fn sun() -> (Rgb, Vec3) {
    let travel = Vec3::new(0.6, -0.8, 0.0);
    (Rgb::new(3.0, 2.0, 1.0), travel)
}

/// The direct light's moments of a delta light are its projection, exactly: ∫L_Y dω = E0_Y
/// and ∫L_Y ω dω = E0_Y·l. Their L1 irradiance E0_Y (1/4 + c/2) at c = n·l departs from the
/// true E0_Y max(0, c) by E0_Y (1/4 + c/2 − max(0, c)), whose largest magnitude over
/// c ∈ [−1, 1] is E0_Y/4 (at c = −1, 0 and 1): checked over 400 normals, reached within 1 %.
#[test]
fn a_distant_lights_moments_are_its_l1_projection() {
    let tmp = TempDir::new("directional-moments");
    let (e0, travel) = sun();
    let path = write_scene(&tmp, "sun", &sun_over_a_plane(e0, travel));
    let scene = kiln::scene::load(&path).unwrap();
    let l = -travel;
    let y = e0.luminance();
    let at = SurfacePosition {
        p: Vec3::new(0.1, 0.0, -0.2),
        error: Vec3::splat(1e-6),
    };
    let mut rng = Rng::new(1, Domain::Texel, 0);
    let d = scene.direct_irradiance(
        &at,
        Vec3::Y,
        Vec3::Y,
        &DirectSampling::PUNCTUAL_ONLY,
        None,
        &mut rng,
    );
    assert!((d.l1.scalar - y).abs() <= 1e-6 * y, "{:?}", d.l1);
    assert!((d.l1.vector - l * y).length() <= 1e-6 * y, "{:?}", d.l1);

    let bound = 0.25;
    let mut worst = 0.0f64;
    for n in sphere_directions(400) {
        let c = n.dot(l) as f64;
        let closed_form = 0.25 + 0.5 * c;
        let got = d.l1.irradiance(n) as f64 / y as f64;
        assert!(
            (got - closed_form).abs() < 1e-5,
            "n = {n}: {got} vs {closed_form}"
        );
        let err = (got - c.max(0.0)).abs();
        assert!(err <= bound + 1e-5, "n = {n}: error {err}");
        worst = worst.max(err);
    }
    assert!(worst > 0.99 * bound, "worst {worst}");
}

/// The baked maps of the same scene reproduce the irradiance for any normal n within the L1
/// approximation's closed-form error. kiln rebalances the L1 expansion so that it gives the
/// map's E at the texel's own normal n₀: with c = n·l and c₀ = n₀·l = 0.8,
/// E(n) = L0 · max(0, 1 + L1·n) = E0 c₀ max(0, 1 + 2c) / (1 + 2c₀) (L1 = 2l, L0 = E0 c₀ / (1 +
/// 2c₀)). Against the true E0 max(0, c) it errs by E0 [c₀ max(0, 1 + 2c)/(1 + 2c₀) − max(0, c)],
/// largest in magnitude at c = 0 (E0 c₀/(1 + 2c₀)) or c = 1 (E0 (1 − c₀)/(1 + 2c₀)):
/// E0 max(c₀, 1 − c₀)/(1 + 2c₀) = 0.3077·E0 here, exactly 0 at n = n₀. Every texel's data
/// must give the closed form within float rounding over 400 normals, and so stay within the
/// bound and reach it.
#[test]
fn one_distant_light_over_a_plane_gives_the_l1_closed_form() {
    let tmp = TempDir::new("directional-sun");
    let (e0, travel) = sun();
    let path = write_scene(&tmp, "sun", &sun_over_a_plane(e0, travel));
    let mut opts = options(&path, tmp.join("out"), 20_000, 16.0, Quality::Preview);
    opts.directional = true;
    let baked = run_bake(&opts, &mut Progress::new(true)).unwrap();
    let report = baked.report().unwrap();
    let files = &report
        .photon
        .as_ref()
        .unwrap()
        .directional
        .as_ref()
        .unwrap();
    assert_eq!(files.pages.len(), 1);
    let read = |f: &str| read_exr(&baked.out.join(f)).unwrap();
    let (l0, l1) = (read(&files.pages[0].l0), read(&files.pages[0].l1));
    let total = read("photon/total.exr");

    let l = -travel;
    let c0 = l.dot(Vec3::Y) as f64;
    assert!((c0 - 0.8).abs() < 1e-6);
    let bound = c0.max(1.0 - c0) / (1.0 + 2.0 * c0);
    let normals = sphere_directions(400);
    let mut texels = 0;
    let mut worst = 0.0f64;
    for ((l0, l1), total) in l0.pixels.iter().zip(&l1.pixels).zip(&total.pixels) {
        if total[3] != 1.0 {
            continue;
        }
        texels += 1;
        assert_eq!((l0[3], l1[3]), (1.0, 1.0), "the same coverage");
        let u = Vec3::new(l1[0], l1[1], l1[2]);
        assert!((u - 2.0 * l).length() < 1e-5, "L1 = {u}");
        for (c, &e) in [e0.r, e0.g, e0.b].iter().enumerate() {
            let e = e as f64;
            let l0 = l0[c] as f64;
            assert!(
                (total[c] as f64 - e * c0).abs() < 1e-5 * e,
                "E = {}",
                total[c]
            );
            assert!(
                (l0 - e * c0 / (1.0 + 2.0 * c0)).abs() < 1e-5 * e,
                "L0 = {l0}"
            );
            for &n in &normals {
                let cos = n.dot(l) as f64;
                let got = l0 * (1.0 + u.dot(n) as f64).max(0.0);
                let closed_form = e * c0 * (1.0 + 2.0 * cos).max(0.0) / (1.0 + 2.0 * c0);
                assert!((got - closed_form).abs() < 1e-5 * e, "n = {n}: {got}");
                let err = (got - e * cos.max(0.0)).abs() / e;
                assert!(err <= bound + 1e-5, "n = {n}: error {err} × E0");
                worst = worst.max(err);
            }
            let at_own_normal = l0 * (1.0 + u.dot(Vec3::Y) as f64);
            assert!((at_own_normal - total[c] as f64).abs() < 1e-5 * e);
        }
    }
    assert!(texels >= 16 * 16, "{texels} texels");
    assert!(worst > 0.99 * bound, "worst {worst}, bound {bound}");
}
