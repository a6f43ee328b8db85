//! kiln-fixtures, the scenes built in code: shapes and boxes face the way they are told, what
//! a builder describes is what loading its glTF gives, and numbers keep their short form.

use glam::Mat4;
use glam::Vec3;
use kiln::light::Light;
use kiln::math::Rgb;
use kiln::scene::Camera;
use kiln_fixtures::document::num;
use kiln_fixtures::mesh::{look_rotation, MeshData};
use kiln_fixtures::{
    cornell_box, Cuboid, Facing, LightDesc, MaterialDesc, Parallelogram, SceneBuilder,
};

#[test]
fn cuboid_faces_look_the_way_they_are_told() {
    let boxes = [
        Cuboid::new(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0)),
        Cuboid::centered(Vec3::new(1.0, 2.0, 3.0), Vec3::new(1.0, 0.5, 2.0)).turned(0.3),
    ];
    for c in boxes {
        let centre = (c.min + c.max) / 2.0;
        for facing in [Facing::Outward, Facing::Inward] {
            for q in c.faces(facing) {
                let n = (q[1] - q[0]).cross(q[2] - q[0]);
                // Planar, and its other triangle faces the same way.
                assert!((q[3] - q[0]).dot(n).abs() < 1e-5);
                assert!((q[2] - q[0]).cross(q[3] - q[0]).dot(n) > 0.0);
                let out = (q[0] - centre).dot(n) > 0.0;
                assert_eq!(out, facing == Facing::Outward);
            }
        }
    }
}

#[test]
fn flipping_a_parallelogram_turns_its_normal() {
    let p = Parallelogram::square_facing_up(Vec3::new(1.0, 2.0, 3.0), 2.0);
    let normal = |p: Parallelogram| p.u.cross(p.v).normalize();
    assert_eq!(normal(p), Vec3::Y);
    assert_eq!(normal(p.flipped()), -Vec3::Y);
    assert_eq!(p.corners()[0], Vec3::new(0.0, 2.0, 2.0));
}

#[test]
fn materials_lights_and_cameras_load_as_described() {
    let mut b = SceneBuilder::new();
    let descs = [
        MaterialDesc::diffuse(Rgb::new(0.5, 0.25, 0.125)),
        MaterialDesc::mirror(Rgb::splat(0.9)),
        MaterialDesc::glass(1.33),
        MaterialDesc::diffuse(Rgb::splat(0.7))
            .emitting(Rgb::new(1.5, 2.0, 0.25))
            .two_sided(),
        MaterialDesc::diffuse(Rgb::BLACK).emitting(Rgb::splat(0.5)),
    ];
    for (i, &m) in descs.iter().enumerate() {
        let id = b.material(m);
        let x = i as f32;
        b.parallelogram(Parallelogram::new(Vec3::X * x, Vec3::X, Vec3::Y), id);
    }
    let spot_dir = Vec3::new(0.0, -1.0, 0.5).normalize();
    b.light(LightDesc::Point {
        position: Vec3::new(1.0, 2.0, 3.0),
        intensity: Rgb::new(3.0, 2.0, 1.0),
    })
    .light(LightDesc::Spot {
        position: Vec3::Y,
        direction: spot_dir,
        intensity: Rgb::splat(4.0),
        inner_cone_angle: 0.2,
        outer_cone_angle: 0.5,
    })
    .light(LightDesc::Directional {
        direction: -Vec3::Y,
        irradiance: Rgb::splat(0.5),
    });
    let forward = Vec3::new(-0.3, -1.5, -2.0).normalize();
    b.camera(Camera {
        name: "test".into(),
        position: Vec3::new(0.3, 1.5, 2.0),
        forward,
        up: Vec3::Y,
        yfov: 0.7,
        aspect: None,
    });
    let scene = b.load("described").unwrap();
    assert_eq!(scene.name, "described");
    assert_eq!(scene.triangles.len(), 2 * descs.len());
    // The loader's default material follows the fixture's.
    assert_eq!(scene.materials.len(), descs.len() + 1);
    for (m, d) in scene.materials.iter().zip(&descs) {
        let c = d.base_color;
        assert_eq!(m.base_color, [c.r, c.g, c.b, 1.0]);
        assert_eq!(
            (m.metallic, m.roughness, m.transmission, m.ior),
            (d.metallic, d.roughness, d.transmission, d.ior)
        );
        assert_eq!(m.emission, d.emission);
        assert_eq!(m.double_sided, d.double_sided);
    }
    // Punctual lights first, in the order added, then the emissive triangles.
    let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-6;
    assert_eq!(scene.lights.len(), 3 + 4);
    let point = match scene.lights[0] {
        Light::Point {
            position,
            intensity,
        } => (position, intensity),
        ref l => panic!("{l:?}"),
    };
    assert_eq!(point, (Vec3::new(1.0, 2.0, 3.0), Rgb::new(3.0, 2.0, 1.0)));
    let Light::Spot {
        position,
        direction,
        intensity,
        cos_inner,
        cos_outer,
    } = scene.lights[1]
    else {
        panic!("{:?}", scene.lights[1]);
    };
    assert_eq!((position, intensity), (Vec3::Y, Rgb::splat(4.0)));
    assert!(close(direction, spot_dir), "{direction}");
    assert_eq!((cos_inner, cos_outer), (0.2f32.cos(), 0.5f32.cos()));
    let Light::Directional {
        direction,
        irradiance,
    } = scene.lights[2]
    else {
        panic!("{:?}", scene.lights[2]);
    };
    assert!(close(direction, -Vec3::Y), "{direction}");
    assert_eq!(irradiance, Rgb::splat(0.5));
    let sides: Vec<(u32, bool)> = scene.lights[3..]
        .iter()
        .map(|l| match l {
            Light::Area(a) => (a.triangle_id, a.two_sided),
            _ => panic!("{l:?}"),
        })
        .collect();
    assert_eq!(sides, [(6, true), (7, true), (8, false), (9, false)]);
    let cam = &scene.cameras[0];
    assert_eq!(
        (cam.name.as_str(), cam.yfov, cam.aspect),
        ("test", 0.7, None)
    );
    assert!(close(cam.position, Vec3::new(0.3, 1.5, 2.0)));
    assert!(close(cam.forward, forward), "{}", cam.forward);
    assert!(cam.up.dot(forward).abs() < 1e-6 && cam.up.y > 0.0);
}

#[test]
fn polygons_are_fans_in_the_order_added() {
    let mut b = SceneBuilder::new();
    let m = b.material(MaterialDesc::diffuse(Rgb::splat(0.5)));
    b.parallelogram(Parallelogram::new(Vec3::ZERO, Vec3::X, Vec3::Y), m)
        .disc(Vec3::Z, -Vec3::Z, 0.5, 16, m);
    let scene = b.load("fans").unwrap();
    assert_eq!(scene.triangles.len(), 2 + 14);
    assert_eq!(scene.triangles[1].v2, Vec3::Y);
    for t in &scene.triangles[2..] {
        assert!(t.normal().dot(-Vec3::Z) > 0.999);
    }
}

#[test]
fn the_cornell_box_has_its_walls_light_and_camera() {
    let scene = cornell_box(0.55, Rgb::splat(10.0)).load("cornell").unwrap();
    assert_eq!(scene.triangles.len(), 32);
    let area = scene
        .lights
        .iter()
        .filter(|l| matches!(l, Light::Area(a) if a.normal.dot(-Vec3::Y) > 0.999))
        .count();
    assert_eq!((area, scene.lights.len()), (2, 2));
    assert!((scene.bounds.max - Vec3::splat(0.55)).abs().max_element() < 1e-6);
    assert_eq!(scene.bounds.min, Vec3::ZERO);
    assert_eq!(scene.cameras.len(), 1);
}

#[test]
fn numbers_keep_their_short_form() {
    assert_eq!(num(0.725).to_string(), "0.725");
    assert_eq!(num(17.0).to_string(), "17.0");
}

#[test]
fn a_quad_keeps_its_counter_clockwise_order_and_newell_normal() {
    let square = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
    let quad = MeshData::quad(square, Vec3::Z);
    assert_eq!(quad.positions, square);
    assert!((quad.normals[0] - Vec3::Z).length() < 1e-6);
    let flipped = MeshData::quad(square, -Vec3::Z);
    assert!((flipped.normals[0] + Vec3::Z).length() < 1e-6);
    flipped.check_winding("flipped quad");
}

#[test]
fn look_rotation_maps_minus_z_to_forward() {
    let forward = Vec3::new(0.3, -0.5, 1.0).normalize();
    let q = look_rotation(forward, Vec3::Y);
    assert!((q * Vec3::NEG_Z - forward).length() < 1e-5);
}

#[test]
fn shapes_wind_outwards() {
    MeshData::cuboid(Vec3::ZERO, Vec3::ONE).check_winding("cuboid");
    MeshData::uv_sphere(Vec3::ZERO, 1.0, 16, 8).check_winding("sphere");
    let mirrored = MeshData::cuboid(Vec3::ZERO, Vec3::ONE)
        .transformed(Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)));
    mirrored.check_winding("mirrored cuboid");
}
