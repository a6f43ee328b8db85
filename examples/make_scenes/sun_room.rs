//! `sun-room.gltf`: a closed 6 x 3 x 5 m room with 0.25 m thick walls, lit only
//! by a low sun through a 2 x 1.2 m window opening in the south (−Z) wall.
//!
//! Interior: x in [−3, 3], y in [0, 3], z in [−2.5, 2.5]. The wall shell is a
//! closed solid (inner faces facing in, outer faces facing out, four reveal
//! faces lining the window tunnel), so sunlight reaches the inside only through
//! the opening.

use std::path::Path;

use glam::{Quat, Vec3};
use kiln_fixtures::document::{Camera, Document, Light, Material, Node};
use kiln_fixtures::mesh::{look_rotation, MeshData};

use crate::{Summary, GENERATOR};

const HALF_X: f32 = 3.0;
const HEIGHT: f32 = 3.0;
const HALF_Z: f32 = 2.5;
const WALL: f32 = 0.25;
/// Window opening in the south wall: x range and y range, metres.
const WINDOW_X: [f32; 2] = [-1.0, 1.0];
const WINDOW_Y: [f32; 2] = [0.9, 2.1];

/// The direction sunlight travels (into the room through the window, down).
pub fn sun_direction() -> Vec3 {
    Vec3::new(0.35, -0.55, 1.0).normalize()
}

/// A wall rectangle spanned from `origin` along `u` and `v` with the window
/// opening cut out where `hole` is given (as u and v ranges).
fn wall(
    origin: Vec3,
    u: Vec3,
    v: Vec3,
    size: [f32; 2],
    hole: Option<([f32; 2], [f32; 2])>,
    facing: Vec3,
) -> MeshData {
    match hole {
        Some((hu, hv)) => MeshData::planar_grid(
            origin,
            u,
            v,
            &[0.0, hu[0], hu[1], size[0]],
            &[0.0, hv[0], hv[1], size[1]],
            facing,
            |i, j| i == 1 && j == 1,
        ),
        None => MeshData::planar_grid(
            origin,
            u,
            v,
            &[0.0, size[0]],
            &[0.0, size[1]],
            facing,
            |_, _| false,
        ),
    }
}

/// The faces of an axis-aligned box of half extents `half` in x and z, from
/// `y0` to `y1`, facing `sign` (+1 outward, −1 inward); the −Z face gets the
/// window hole.
fn shell(half: Vec3, y0: f32, y1: f32, sign: f32) -> Vec<(&'static str, MeshData)> {
    let (x, z) = (half.x, half.z);
    let h = y1 - y0;
    // Window hole in the −Z face's own (u = +X from −x, v = +Y from y0) frame.
    let hole = (
        [WINDOW_X[0] + x, WINDOW_X[1] + x],
        [WINDOW_Y[0] - y0, WINDOW_Y[1] - y0],
    );
    vec![
        (
            "floor",
            wall(
                Vec3::new(-x, y0, -z),
                Vec3::X,
                Vec3::Z,
                [2.0 * x, 2.0 * z],
                None,
                Vec3::NEG_Y * sign,
            ),
        ),
        (
            "ceiling",
            wall(
                Vec3::new(-x, y1, -z),
                Vec3::X,
                Vec3::Z,
                [2.0 * x, 2.0 * z],
                None,
                Vec3::Y * sign,
            ),
        ),
        (
            "south_wall",
            wall(
                Vec3::new(-x, y0, -z),
                Vec3::X,
                Vec3::Y,
                [2.0 * x, h],
                Some(hole),
                Vec3::NEG_Z * sign,
            ),
        ),
        (
            "north_wall",
            wall(
                Vec3::new(-x, y0, z),
                Vec3::X,
                Vec3::Y,
                [2.0 * x, h],
                None,
                Vec3::Z * sign,
            ),
        ),
        (
            "west_wall",
            wall(
                Vec3::new(-x, y0, -z),
                Vec3::Z,
                Vec3::Y,
                [2.0 * z, h],
                None,
                Vec3::NEG_X * sign,
            ),
        ),
        (
            "east_wall",
            wall(
                Vec3::new(x, y0, -z),
                Vec3::Z,
                Vec3::Y,
                [2.0 * z, h],
                None,
                Vec3::X * sign,
            ),
        ),
    ]
}

/// The four faces lining the window tunnel through the south wall, facing
/// into the opening.
fn window_reveal() -> MeshData {
    let (zi, zo) = (-HALF_Z, -HALF_Z - WALL);
    let [x0, x1] = WINDOW_X;
    let [y0, y1] = WINDOW_Y;
    let v = Vec3::new;
    MeshData::merged(&[
        MeshData::quad(
            [v(x0, y0, zi), v(x1, y0, zi), v(x1, y0, zo), v(x0, y0, zo)],
            Vec3::Y,
        ),
        MeshData::quad(
            [v(x0, y1, zi), v(x1, y1, zi), v(x1, y1, zo), v(x0, y1, zo)],
            Vec3::NEG_Y,
        ),
        MeshData::quad(
            [v(x0, y0, zi), v(x0, y1, zi), v(x0, y1, zo), v(x0, y0, zo)],
            Vec3::X,
        ),
        MeshData::quad(
            [v(x1, y0, zi), v(x1, y1, zi), v(x1, y1, zo), v(x1, y0, zo)],
            Vec3::NEG_X,
        ),
    ])
}

pub fn sun_room(dir: &Path) -> std::io::Result<Summary> {
    let mut doc = Document::new(GENERATOR);
    let wood = doc.add_material(Material::diffuse("wood_floor", [0.5, 0.32, 0.18]));
    let wall_paint = doc.add_material(Material::diffuse("wall_paint", [0.8, 0.78, 0.74]));
    let ceiling_paint = doc.add_material(Material::diffuse("ceiling_paint", [0.85, 0.85, 0.85]));
    let exterior = doc.add_material(Material::diffuse("exterior", [0.45, 0.45, 0.45]));
    let table_wood = doc.add_material(Material::diffuse("table_wood", [0.3, 0.17, 0.08]));

    let inner = shell(Vec3::new(HALF_X, 0.0, HALF_Z), 0.0, HEIGHT, -1.0);
    for (name, data) in inner {
        let material = match name {
            "floor" => wood,
            "ceiling" => ceiling_paint,
            _ => wall_paint,
        };
        let mesh = doc.add_simple_mesh(name, data, material);
        doc.add_root(Node::named(name).with_mesh(mesh));
    }
    let reveal = doc.add_simple_mesh("window_reveal", window_reveal(), wall_paint);
    doc.add_root(Node::named("window_reveal").with_mesh(reveal));
    let outer_parts: Vec<MeshData> = shell(
        Vec3::new(HALF_X + WALL, 0.0, HALF_Z + WALL),
        -WALL,
        HEIGHT + WALL,
        1.0,
    )
    .into_iter()
    .map(|(_, data)| data)
    .collect();
    let outer = doc.add_simple_mesh("exterior_shell", MeshData::merged(&outer_parts), exterior);
    doc.add_root(Node::named("exterior_shell").with_mesh(outer));

    // Table: a 1.6 x 0.04 x 0.9 m top at 0.72–0.76 m on four 6 cm legs.
    let top = doc.add_simple_mesh(
        "table_top",
        MeshData::cuboid(Vec3::new(-0.8, 0.72, -0.45), Vec3::new(0.8, 0.76, 0.45)),
        table_wood,
    );
    let leg = doc.add_simple_mesh(
        "table_leg",
        MeshData::cuboid(Vec3::new(-0.03, 0.0, -0.03), Vec3::new(0.03, 0.72, 0.03)),
        table_wood,
    );
    let mut parts = vec![doc.add_node(Node::named("table_top").with_mesh(top))];
    for (i, (x, z)) in [(-0.72, -0.37), (0.72, -0.37), (0.72, 0.37), (-0.72, 0.37)]
        .into_iter()
        .enumerate()
    {
        let name = format!("table_leg_{}", i + 1);
        parts.push(doc.add_node(Node::named(&name).with_mesh(leg).at(Vec3::new(x, 0.0, z))));
    }
    doc.add_root(
        Node::named("table")
            .with_trs(
                Vec3::new(1.0, 0.0, 0.6),
                Quat::from_rotation_y(10f32.to_radians()),
                Vec3::ONE,
            )
            .with_children(parts),
    );

    let sun = doc.add_light(Light::Directional {
        name: "sun".into(),
        color: [1.0, 0.96, 0.9],
        intensity: 5.0,
    });
    doc.add_root(Node::named("sun").with_light(sun).with_trs(
        Vec3::new(-1.5, 4.0, -8.0),
        look_rotation(sun_direction(), Vec3::Y),
        Vec3::ONE,
    ));

    let eye = Vec3::new(-2.6, 1.6, 2.2);
    let target = Vec3::new(0.6, 0.8, -1.2);
    let camera = doc.add_camera(Camera {
        name: "camera".into(),
        yfov: 60f32.to_radians(),
        aspect_ratio: Some(1.5),
        znear: 0.05,
        zfar: Some(50.0),
    });
    doc.add_root(Node::named("camera").with_camera(camera).with_trs(
        eye,
        look_rotation(target - eye, Vec3::Y),
        Vec3::ONE,
    ));
    doc.write_gltf(dir, "sun-room")?;
    Ok(Summary::of("sun-room", &doc))
}
