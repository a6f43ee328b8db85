//! The measured Cornell box (`/work/shared/reference/cornell-box.md`), scaled
//! from millimetres to metres, and its two-sphere caustic variant.

use std::path::Path;

use glam::{Quat, Vec3};

use crate::gltf_doc::{Camera, Document, Material, Node};
use crate::mesh::MeshData;
use crate::Summary;

/// The reference data is in millimetres.
const MM_PER_M: f32 = 1000.0;
/// The light quad sits this far (millimetres) below the ceiling plane.
const LIGHT_DROP_MM: f32 = 0.5;
const CEILING_Y_MM: f32 = 548.8;

/// A point given in millimetres, in metres (divided, so 278 mm is exactly the
/// `f32` nearest 0.278 m).
fn p(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z) / MM_PER_M
}

fn quad_mm(c: [[f32; 3]; 4], facing: Vec3) -> MeshData {
    MeshData::quad(c.map(|[x, y, z]| p(x, y, z)), facing)
}

/// A block given as its top quad and four side quads (millimetres), each face
/// facing away from the block's axis.
fn block_mm(faces: [[[f32; 3]; 4]; 5], height_mm: f32) -> MeshData {
    let top = faces[0].map(|[x, y, z]| p(x, y, z));
    let mut inside = (top[0] + top[1] + top[2] + top[3]) * 0.25;
    inside.y = height_mm * 0.5 / MM_PER_M;
    let quads: Vec<[Vec3; 4]> = faces
        .iter()
        .map(|f| f.map(|[x, y, z]| p(x, y, z)))
        .collect();
    MeshData::closed_quads(&quads, inside)
}

/// The room's materials, meshes and light, shared by both Cornell scenes.
struct Room {
    doc: Document,
    white: usize,
    roots: Vec<(String, usize)>,
}

fn room() -> Room {
    let mut doc = Document::new();
    let white = doc.add_material(Material::diffuse("white", [0.725, 0.71, 0.68]));
    let red = doc.add_material(Material::diffuse("red", [0.63, 0.065, 0.05]));
    let green = doc.add_material(Material::diffuse("green", [0.14, 0.45, 0.091]));
    let light = doc.add_material(Material::emitter(
        "light",
        [1.0, 12.0 / 17.0, 4.0 / 17.0],
        17.0,
        false,
    ));
    let ly = CEILING_Y_MM - LIGHT_DROP_MM;
    let surfaces = [
        (
            "floor",
            white,
            [
                [552.8, 0.0, 0.0],
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 559.2],
                [549.6, 0.0, 559.2],
            ],
            Vec3::Y,
        ),
        (
            "ceiling",
            white,
            [
                [556.0, 548.8, 0.0],
                [556.0, 548.8, 559.2],
                [0.0, 548.8, 559.2],
                [0.0, 548.8, 0.0],
            ],
            Vec3::NEG_Y,
        ),
        (
            "back_wall",
            white,
            [
                [549.6, 0.0, 559.2],
                [0.0, 0.0, 559.2],
                [0.0, 548.8, 559.2],
                [556.0, 548.8, 559.2],
            ],
            Vec3::NEG_Z,
        ),
        (
            "right_wall",
            green,
            [
                [0.0, 0.0, 559.2],
                [0.0, 0.0, 0.0],
                [0.0, 548.8, 0.0],
                [0.0, 548.8, 559.2],
            ],
            Vec3::X,
        ),
        (
            "left_wall",
            red,
            [
                [552.8, 0.0, 0.0],
                [549.6, 0.0, 559.2],
                [556.0, 548.8, 559.2],
                [556.0, 548.8, 0.0],
            ],
            Vec3::NEG_X,
        ),
        (
            "light",
            light,
            [
                [343.0, ly, 227.0],
                [343.0, ly, 332.0],
                [213.0, ly, 332.0],
                [213.0, ly, 227.0],
            ],
            Vec3::NEG_Y,
        ),
    ];
    let mut roots = Vec::new();
    for (name, material, corners, facing) in surfaces {
        let mesh = doc.add_simple_mesh(name, quad_mm(corners, facing), material);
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
        yfov: 2.0 * (12.5f32 / 35.0).atan(),
        aspect_ratio: 1.0,
        znear: 0.01,
        zfar: Some(10.0),
    });
    // glTF cameras look down their −Z; a half turn about Y makes that +Z.
    room.doc
        .add_root(Node::named("camera").with_camera(camera).with_trs(
            p(278.0, 273.0, -800.0),
            Quat::from_xyzw(0.0, 1.0, 0.0, 0.0),
            Vec3::ONE,
        ));
    room.doc.write_gltf(dir, stem)?;
    Ok(Summary::of(stem, &room.doc))
}

/// `cornell-box.gltf`: the measured box with its short and tall blocks.
pub fn cornell_box(dir: &Path) -> std::io::Result<Summary> {
    let mut room = room();
    let short = block_mm(
        [
            [
                [130.0, 165.0, 65.0],
                [82.0, 165.0, 225.0],
                [240.0, 165.0, 272.0],
                [290.0, 165.0, 114.0],
            ],
            [
                [290.0, 0.0, 114.0],
                [290.0, 165.0, 114.0],
                [240.0, 165.0, 272.0],
                [240.0, 0.0, 272.0],
            ],
            [
                [130.0, 0.0, 65.0],
                [130.0, 165.0, 65.0],
                [290.0, 165.0, 114.0],
                [290.0, 0.0, 114.0],
            ],
            [
                [82.0, 0.0, 225.0],
                [82.0, 165.0, 225.0],
                [130.0, 165.0, 65.0],
                [130.0, 0.0, 65.0],
            ],
            [
                [240.0, 0.0, 272.0],
                [240.0, 165.0, 272.0],
                [82.0, 165.0, 225.0],
                [82.0, 0.0, 225.0],
            ],
        ],
        165.0,
    );
    let tall = block_mm(
        [
            [
                [423.0, 330.0, 247.0],
                [265.0, 330.0, 296.0],
                [314.0, 330.0, 456.0],
                [472.0, 330.0, 406.0],
            ],
            [
                [423.0, 0.0, 247.0],
                [423.0, 330.0, 247.0],
                [472.0, 330.0, 406.0],
                [472.0, 0.0, 406.0],
            ],
            [
                [472.0, 0.0, 406.0],
                [472.0, 330.0, 406.0],
                [314.0, 330.0, 456.0],
                [314.0, 0.0, 456.0],
            ],
            [
                [314.0, 0.0, 456.0],
                [314.0, 330.0, 456.0],
                [265.0, 330.0, 296.0],
                [265.0, 0.0, 296.0],
            ],
            [
                [265.0, 0.0, 296.0],
                [265.0, 330.0, 296.0],
                [423.0, 330.0, 247.0],
                [423.0, 0.0, 247.0],
            ],
        ],
        330.0,
    );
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
        ("mirror_sphere", mirror, p(400.0, 100.0, 390.0)),
        ("glass_sphere", glass, p(170.0, 100.0, 170.0)),
    ];
    for (name, material, centre) in spheres {
        let data = MeshData::uv_sphere(centre, SPHERE_RADIUS, 64, 32);
        let mesh = room.doc.add_simple_mesh(name, data, material);
        room.roots.push((name.to_owned(), mesh));
    }
    finish(room, dir, "cornell-spheres")
}
