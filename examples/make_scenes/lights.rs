//! `lights.gltf`: every light type kiln reads, over a floor and a back wall
//! with mixed materials: a diffuse box, a mirror panel, a glass slab and a
//! checker-textured cube, lit by a point light, a spot light, a directional
//! light and a double-sided emissive strip.

use std::path::Path;

use glam::{Quat, Vec3};
use kiln_fixtures::document::{Camera, Document, Light, Material, Node};
use kiln_fixtures::mesh::{look_rotation, MeshData};

use crate::{Summary, GENERATOR};

/// The checker texture's file name, beside `lights.gltf`.
const CHECKER_PNG: &str = "lights-checker.png";

/// A 64 x 64 sRGB checker of 8 x 8 px squares in terracotta and cream.
fn write_checker(path: &Path) -> image::ImageResult<()> {
    let img = image::RgbImage::from_fn(64, 64, |x, y| {
        if (x / 8 + y / 8) % 2 == 0 {
            image::Rgb([200, 90, 60])
        } else {
            image::Rgb([235, 225, 200])
        }
    });
    img.save_with_format(path, image::ImageFormat::Png)
}

/// Adds a root node holding `mesh`, standing on the floor at `base` turned by
/// `yaw_deg` about Y.
fn place(doc: &mut Document, name: &str, mesh: usize, base: Vec3, yaw_deg: f32) {
    doc.add_root(Node::named(name).with_mesh(mesh).with_trs(
        base,
        Quat::from_rotation_y(yaw_deg.to_radians()),
        Vec3::ONE,
    ));
}

pub fn lights(dir: &Path) -> std::io::Result<Summary> {
    write_checker(&dir.join(CHECKER_PNG)).map_err(std::io::Error::other)?;
    let mut doc = Document::new(GENERATOR);
    let floor_mat = doc.add_material(Material::diffuse("floor_grey", [0.6, 0.6, 0.6]));
    let wall_mat = doc.add_material(Material::diffuse("wall_white", [0.75, 0.74, 0.72]));
    let blue = doc.add_material(Material::diffuse("blue_paint", [0.2, 0.35, 0.7]));
    let mirror = doc.add_material(Material::mirror("mirror", [0.9, 0.9, 0.9]));
    let glass = doc.add_material(Material::glass("glass"));
    let checker_texture = doc.add_png_texture("checker", CHECKER_PNG);
    let checker = doc.add_material(Material {
        base_color_texture: Some(checker_texture),
        ..Material::diffuse("checker", [1.0, 1.0, 1.0])
    });
    let strip_mat = doc.add_material(Material::emitter(
        "strip_emitter",
        [0.9, 0.95, 1.0],
        10.0,
        true,
    ));

    let v = Vec3::new;
    let floor = MeshData::quad(
        [
            v(-4.0, 0.0, -3.0),
            v(4.0, 0.0, -3.0),
            v(4.0, 0.0, 3.0),
            v(-4.0, 0.0, 3.0),
        ],
        Vec3::Y,
    );
    let floor = doc.add_simple_mesh("floor", floor, floor_mat);
    doc.add_root(Node::named("floor").with_mesh(floor));
    let wall = MeshData::quad(
        [
            v(-4.0, 0.0, -3.0),
            v(4.0, 0.0, -3.0),
            v(4.0, 4.0, -3.0),
            v(-4.0, 4.0, -3.0),
        ],
        Vec3::Z,
    );
    let wall = doc.add_simple_mesh("back_wall", wall, wall_mat);
    doc.add_root(Node::named("back_wall").with_mesh(wall));

    let solids = [
        ("box", v(0.6, 0.6, 0.6), blue, v(-2.0, 0.0, -1.0), 20.0),
        (
            "mirror_panel",
            v(1.2, 1.5, 0.03),
            mirror,
            v(2.2, 0.0, -2.0),
            -30.0,
        ),
        (
            "glass_slab",
            v(0.8, 0.6, 0.1),
            glass,
            v(0.4, 0.0, 0.2),
            15.0,
        ),
        (
            "textured_cube",
            v(0.5, 0.5, 0.5),
            checker,
            v(-0.9, 0.0, 1.2),
            40.0,
        ),
    ];
    for (name, size, material, base, yaw) in solids {
        let mesh = doc.add_simple_mesh(name, MeshData::block(Vec3::ZERO, size), material);
        place(&mut doc, name, mesh, base, yaw);
    }
    // A 3 m x 5 cm strip hanging at 2.6 m, front face down, lit on both sides.
    let strip = MeshData::quad(
        [
            v(-1.5, 0.0, -0.025),
            v(1.5, 0.0, -0.025),
            v(1.5, 0.0, 0.025),
            v(-1.5, 0.0, 0.025),
        ],
        Vec3::NEG_Y,
    );
    let strip = doc.add_simple_mesh("emissive_strip", strip, strip_mat);
    doc.add_root(
        Node::named("emissive_strip")
            .with_mesh(strip)
            .at(v(0.0, 2.6, -1.5)),
    );

    let point = doc.add_light(Light::Point {
        name: "point_light".into(),
        color: [1.0, 0.85, 0.7],
        intensity: 8.0,
    });
    doc.add_root(
        Node::named("point_light")
            .with_light(point)
            .at(v(1.5, 2.4, 1.2)),
    );
    let spot = doc.add_light(Light::Spot {
        name: "spot_light".into(),
        color: [1.0, 1.0, 1.0],
        intensity: 40.0,
        inner_cone_angle: 0.25,
        outer_cone_angle: 0.4,
    });
    let spot_at = v(-2.5, 3.2, 1.5);
    let spot_target = v(-2.0, 0.3, -1.0);
    doc.add_root(Node::named("spot_light").with_light(spot).with_trs(
        spot_at,
        look_rotation(spot_target - spot_at, Vec3::Y),
        Vec3::ONE,
    ));
    let sun = doc.add_light(Light::Directional {
        name: "sun".into(),
        color: [1.0, 0.97, 0.92],
        intensity: 1.0,
    });
    doc.add_root(Node::named("sun").with_light(sun).with_trs(
        v(0.0, 6.0, 3.0),
        look_rotation(v(0.3, -1.0, -0.5), Vec3::Y),
        Vec3::ONE,
    ));

    let eye = v(0.0, 1.8, 5.5);
    let camera = doc.add_camera(Camera {
        name: "camera".into(),
        yfov: 50f32.to_radians(),
        aspect_ratio: Some(1.5),
        znear: 0.05,
        zfar: Some(50.0),
    });
    doc.add_root(Node::named("camera").with_camera(camera).with_trs(
        eye,
        look_rotation(v(0.0, 0.7, -1.0) - eye, Vec3::Y),
        Vec3::ONE,
    ));
    doc.write_gltf(dir, "lights")?;
    Ok(Summary::of("lights", &doc))
}
