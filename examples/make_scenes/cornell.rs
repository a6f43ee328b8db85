//! The measured Cornell box (its data in `kiln_fixtures::cornell`), scaled from
//! millimetres to metres, and its two-sphere caustic variant.

use std::path::Path;

use glam::{Quat, Vec3};
use kiln_fixtures::cornell::{
    block_inside, camera_yfov, mm, quad_m, QuadMm, BACK_WALL, CAMERA_MM, CEILING, FLOOR, GREEN,
    LEFT_WALL, LIGHT, RED, RIGHT_WALL, SHORT_BLOCK, TALL_BLOCK, WHITE,
};
use kiln_fixtures::document::{Camera, Document, Material, Node};
use kiln_fixtures::mesh::MeshData;

use crate::{Summary, GENERATOR};

/// A block (its top, then its four sides) with each face facing away from its inside.
fn block(faces: &[QuadMm; 5]) -> MeshData {
    let quads: Vec<[Vec3; 4]> = faces.iter().map(quad_m).collect();
    MeshData::closed_quads(&quads, block_inside(faces))
}

/// The room's materials, meshes and light, shared by both Cornell scenes.
struct Room {
    doc: Document,
    white: usize,
    roots: Vec<(String, usize)>,
}

fn room() -> Room {
    let mut doc = Document::new(GENERATOR);
    let white = doc.add_material(Material::diffuse("white", WHITE));
    let red = doc.add_material(Material::diffuse("red", RED));
    let green = doc.add_material(Material::diffuse("green", GREEN));
    let light = doc.add_material(Material::emitter(
        "light",
        [1.0, 12.0 / 17.0, 4.0 / 17.0],
        17.0,
        false,
    ));
    let surfaces = [
        ("floor", white, FLOOR, Vec3::Y),
        ("ceiling", white, CEILING, Vec3::NEG_Y),
        ("back_wall", white, BACK_WALL, Vec3::NEG_Z),
        ("right_wall", green, RIGHT_WALL, Vec3::X),
        ("left_wall", red, LEFT_WALL, Vec3::NEG_X),
        ("light", light, LIGHT, Vec3::NEG_Y),
    ];
    let mut roots = Vec::new();
    for (name, material, corners, facing) in surfaces {
        let mesh = doc.add_simple_mesh(name, MeshData::quad(quad_m(&corners), facing), material);
        roots.push((name.to_owned(), mesh));
    }
    Room { doc, white, roots }
}

fn finish(mut room: Room, dir: &Path, stem: &str) -> std::io::Result<Summary> {
    for (name, mesh) in std::mem::take(&mut room.roots) {
        room.doc.add_root(Node::named(&name).with_mesh(mesh));
    }
    let camera = room.doc.add_camera(Camera {
        name: "camera".into(),
        yfov: camera_yfov(),
        aspect_ratio: Some(1.0),
        znear: 0.01,
        zfar: Some(10.0),
    });
    // glTF cameras look down their −Z; a half turn about Y makes that +Z.
    room.doc
        .add_root(Node::named("camera").with_camera(camera).with_trs(
            mm(CAMERA_MM),
            Quat::from_xyzw(0.0, 1.0, 0.0, 0.0),
            Vec3::ONE,
        ));
    room.doc.write_gltf(dir, stem)?;
    Ok(Summary::of(stem, &room.doc))
}

/// `cornell-box.gltf`: the measured box with its short and tall blocks.
pub fn cornell_box(dir: &Path) -> std::io::Result<Summary> {
    let mut room = room();
    let (short, tall) = (block(&SHORT_BLOCK), block(&TALL_BLOCK));
    for (name, data) in [("short_block", short), ("tall_block", tall)] {
        let mesh = room.doc.add_simple_mesh(name, data, room.white);
        room.roots.push((name.to_owned(), mesh));
    }
    finish(room, dir, "cornell-box")
}

/// Radius of both spheres, metres.
pub const SPHERE_RADIUS: f32 = 0.1;

/// `cornell-spheres.gltf`: the empty box with a mirror sphere at the back left
/// and a glass sphere at the front right (as seen from the camera), both
/// resting on the floor.
pub fn cornell_spheres(dir: &Path) -> std::io::Result<Summary> {
    let mut room = room();
    let glass = room.doc.add_material(Material::glass("glass"));
    let mirror = room
        .doc
        .add_material(Material::mirror("mirror", [0.95, 0.95, 0.95]));
    let spheres = [
        ("mirror_sphere", mirror, mm([400.0, 100.0, 390.0])),
        ("glass_sphere", glass, mm([170.0, 100.0, 170.0])),
    ];
    for (name, material, centre) in spheres {
        let data = MeshData::uv_sphere(centre, SPHERE_RADIUS, 64, 32);
        let mesh = room.doc.add_simple_mesh(name, data, material);
        room.roots.push((name.to_owned(), mesh));
    }
    finish(room, dir, "cornell-spheres")
}
