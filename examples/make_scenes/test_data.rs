//! The loader's test inputs in `tests/data/`: one small file per bad-input
//! case, plus small valid scenes with known analytic answers.
//! `tests/data/README.md` says what the loader must make of each.

use std::fs;
use std::path::Path;

use glam::{Mat4, Quat, Vec3};
use kiln_fixtures::document::{
    to_pretty_string, write_json, BufferSource, Camera, Document, Light, Material, Mode, Node,
    Primitive,
};
use kiln_fixtures::mesh::{look_rotation, MeshData};

use crate::GENERATOR;

/// A square of side `size` at height `y` centred on the Y axis, facing `facing` (±Y).
fn square(size: f32, y: f32, facing: Vec3) -> MeshData {
    let h = size * 0.5;
    let v = Vec3::new;
    MeshData::quad([v(-h, y, -h), v(h, y, -h), v(h, y, h), v(-h, y, h)], facing)
}

fn add_camera(doc: &mut Document, eye: Vec3, target: Vec3) {
    let camera = doc.add_camera(Camera {
        name: "camera".into(),
        yfov: 60f32.to_radians(),
        aspect_ratio: Some(1.0),
        znear: 0.01,
        zfar: Some(100.0),
    });
    doc.add_root(Node::named("camera").with_camera(camera).with_trs(
        eye,
        look_rotation(target - eye, Vec3::Y),
        Vec3::ONE,
    ));
}

fn add_point_light(doc: &mut Document, at: Vec3, intensity: f32) {
    let light = doc.add_light(Light::Point {
        name: "point_light".into(),
        color: [1.0, 1.0, 1.0],
        intensity,
    });
    doc.add_root(Node::named("point_light").with_light(light).at(at));
}

/// A valid 2 x 2 m grey floor under a 1 W/sr point light at 1 m, with a camera:
/// the base the buffer and extension cases break.
fn tiny() -> Document {
    let mut doc = Document::new(GENERATOR);
    let grey = doc.add_material(Material::diffuse("grey", [0.5, 0.5, 0.5]));
    let floor = doc.add_simple_mesh("floor", square(2.0, 0.0, Vec3::Y), grey);
    doc.add_root(Node::named("floor").with_mesh(floor));
    add_point_light(&mut doc, Vec3::Y, 1.0);
    add_camera(&mut doc, Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO);
    doc
}

/// Writes the JSON only, with an external buffer URI `bin_uri`.
fn write_json_only(doc: &Document, dir: &Path, stem: &str, bin_uri: &str) -> std::io::Result<()> {
    let json = doc.to_json(stem, BufferSource::Uri(bin_uri));
    write_json(&dir.join(format!("{stem}.gltf")), &json)
}

fn not_gltf(dir: &Path) -> std::io::Result<()> {
    fs::write(
        dir.join("not-gltf.gltf"),
        "This is a plain text file, not glTF.\nA loader must reject it without panicking.\n",
    )
}

fn invalid_json(dir: &Path) -> std::io::Result<()> {
    let json = tiny().to_json("invalid-json", BufferSource::Uri("invalid-json.bin"));
    let text = to_pretty_string(&json);
    // Cut mid-document: unbalanced braces, the file simply stops.
    fs::write(dir.join("invalid-json.gltf"), &text[..text.len() / 2])
}

fn missing_buffer(dir: &Path) -> std::io::Result<()> {
    let _ = fs::remove_file(dir.join("missing-buffer.bin"));
    write_json_only(&tiny(), dir, "missing-buffer", "missing-buffer.bin")
}

fn short_buffer(dir: &Path) -> std::io::Result<()> {
    let doc = tiny();
    write_json_only(&doc, dir, "short-buffer", "short-buffer.bin")?;
    // The JSON declares the full byteLength; the file holds only the first half,
    // so the index and UV accessors point past the end of the data.
    let bin = doc.bin();
    fs::write(dir.join("short-buffer.bin"), &bin[..bin.len() / 2])
}

fn index_out_of_range(dir: &Path) -> std::io::Result<()> {
    let mut doc = Document::new(GENERATOR);
    let grey = doc.add_material(Material::diffuse("grey", [0.5, 0.5, 0.5]));
    let mut quad = square(2.0, 0.0, Vec3::Y);
    // Four vertices; the second triangle's last index is 7.
    quad.indices = vec![0, 1, 2, 0, 2, 7];
    let mesh = doc.add_simple_mesh("bad_indices", quad, grey);
    doc.add_root(Node::named("bad_indices").with_mesh(mesh));
    add_point_light(&mut doc, Vec3::Y, 1.0);
    add_camera(&mut doc, Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO);
    doc.write_gltf(dir, "index-out-of-range")
}

fn nan_positions(dir: &Path) -> std::io::Result<()> {
    let mut doc = Document::new(GENERATOR);
    let grey = doc.add_material(Material::diffuse("grey", [0.5, 0.5, 0.5]));
    let good = doc.add_simple_mesh("good_floor", square(2.0, 0.0, Vec3::Y), grey);
    doc.add_root(Node::named("good_floor").with_mesh(good));
    let mut bad = square(1.0, 0.5, Vec3::Y);
    bad.positions[1].x = f32::NAN;
    bad.positions[3].z = f32::INFINITY;
    let bad = doc.add_simple_mesh("non_finite", bad, grey);
    doc.add_root(Node::named("non_finite").with_mesh(bad));
    add_point_light(&mut doc, Vec3::Y * 2.0, 1.0);
    add_camera(&mut doc, Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO);
    doc.write_gltf(dir, "nan-positions")
}

fn degenerate(dir: &Path) -> std::io::Result<()> {
    let mut doc = Document::new(GENERATOR);
    let grey = doc.add_material(Material::diffuse("grey", [0.5, 0.5, 0.5]));
    let mut mesh = square(2.0, 0.0, Vec3::Y);
    // Vertex 4 is the midpoint of edge 0-1 (collinear); vertex 5 repeats vertex 2's position.
    let (p, uv) = (mesh.positions.clone(), mesh.uvs.clone());
    mesh.positions.extend([(p[0] + p[1]) * 0.5, p[2]]);
    mesh.normals.extend([Vec3::Y, Vec3::Y]);
    mesh.uvs.extend([(uv[0] + uv[1]) * 0.5, uv[2]]);
    mesh.indices.extend([
        0, 0, 1, // repeated index
        0, 4, 1, // three collinear points
        2, 5, 3, // two coincident positions under different indices
    ]);
    let floor = doc.add_simple_mesh("floor_with_degenerates", mesh, grey);
    doc.add_root(Node::named("floor_with_degenerates").with_mesh(floor));
    let cube = MeshData::cuboid(Vec3::new(-0.25, 0.0, -0.25), Vec3::new(0.25, 0.5, 0.25));
    let cube = doc.add_simple_mesh("good_box", cube, grey);
    doc.add_root(Node::named("good_box").with_mesh(cube));
    add_point_light(&mut doc, Vec3::new(0.5, 1.5, 0.5), 2.0);
    add_camera(&mut doc, Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO);
    doc.write_gltf(dir, "degenerate")
}

fn unknown_required_extension(dir: &Path) -> std::io::Result<()> {
    let mut doc = tiny();
    doc.extensions_required = vec!["KHR_draco_mesh_compression".into()];
    doc.write_gltf(dir, "unknown-required-extension")
}

fn no_light(dir: &Path) -> std::io::Result<()> {
    let mut doc = Document::new(GENERATOR);
    let grey = doc.add_material(Material::diffuse("grey", [0.5, 0.5, 0.5]));
    let floor = doc.add_simple_mesh("floor", square(2.0, 0.0, Vec3::Y), grey);
    doc.add_root(Node::named("floor").with_mesh(floor));
    let cube = MeshData::cuboid(Vec3::new(-0.25, 0.0, -0.25), Vec3::new(0.25, 0.5, 0.25));
    let cube = doc.add_simple_mesh("box", cube, grey);
    doc.add_root(Node::named("box").with_mesh(cube));
    add_camera(&mut doc, Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO);
    doc.write_gltf(dir, "no-light")
}

fn data_uri(dir: &Path) -> std::io::Result<()> {
    tiny().write_gltf_embedded(dir, "data-uri")
}

/// The world transforms here are spelled out in `tests/data/README.md`.
fn matrix_transform(dir: &Path) -> std::io::Result<()> {
    let mut doc = Document::new(GENERATOR);
    let grey = doc.add_material(Material::diffuse("grey", [0.5, 0.5, 0.5]));
    let unit_quad = doc.add_simple_mesh("unit_quad", square(1.0, 0.0, Vec3::Y), grey);

    let child = doc.add_node(Node::named("trs_child").with_mesh(unit_quad).with_trs(
        Vec3::new(0.0, 0.5, 0.0),
        Quat::IDENTITY,
        Vec3::splat(0.5),
    ));
    let parent = Mat4::from_translation(Vec3::X)
        * Mat4::from_rotation_y(90f32.to_radians())
        * Mat4::from_scale(Vec3::splat(2.0));
    doc.add_root(
        Node::named("matrix_parent")
            .with_mesh(unit_quad)
            .with_matrix(parent)
            .with_children(vec![child]),
    );

    let marker = MeshData::triangle([Vec3::ZERO, Vec3::X, Vec3::NEG_Z], Vec3::Y);
    let marker = doc.add_simple_mesh("marker_triangle", marker, grey);
    let mirror = Mat4::from_translation(Vec3::new(-2.0, 0.0, 0.0))
        * Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
    doc.add_root(
        Node::named("mirrored")
            .with_mesh(marker)
            .with_matrix(mirror),
    );

    let unindexed = doc.add_mesh(
        "unindexed_quad",
        &[Primitive {
            indexed: false,
            ..Primitive::triangles(square(1.0, 0.0, Vec3::Y), grey)
        }],
    );
    doc.add_root(
        Node::named("unindexed")
            .with_mesh(unindexed)
            .at(Vec3::new(0.0, 0.0, 2.0)),
    );

    let outline = MeshData {
        indices: vec![0, 1, 1, 2, 2, 3, 3, 0],
        ..square(1.0, 0.0, Vec3::Y)
    };
    let mixed = doc.add_mesh(
        "mixed_modes",
        &[
            Primitive::triangles(square(1.0, 0.0, Vec3::Y), grey),
            Primitive {
                data: outline,
                material: Some(grey),
                mode: Mode::Lines,
                indexed: true,
            },
        ],
    );
    doc.add_root(
        Node::named("with_lines")
            .with_mesh(mixed)
            .at(Vec3::new(0.0, 0.0, -2.0)),
    );
    add_point_light(&mut doc, Vec3::Y * 2.0, 5.0);
    add_camera(&mut doc, Vec3::new(0.0, 4.0, 5.0), Vec3::ZERO);
    doc.write_gltf(dir, "matrix-transform")
}

fn point_over_floor(dir: &Path) -> std::io::Result<()> {
    let mut doc = Document::new(GENERATOR);
    let black = doc.add_material(Material::diffuse("black", [0.0, 0.0, 0.0]));
    let floor = doc.add_simple_mesh("floor", square(10.0, 0.0, Vec3::Y), black);
    doc.add_root(Node::named("floor").with_mesh(floor));
    add_point_light(&mut doc, Vec3::Y, 10.0);
    add_camera(&mut doc, Vec3::new(0.0, 3.0, 6.0), Vec3::ZERO);
    doc.write_gltf(dir, "point-over-floor")
}

fn emitter_over_floor(dir: &Path) -> std::io::Result<()> {
    let mut doc = Document::new(GENERATOR);
    let black = doc.add_material(Material::diffuse("black", [0.0, 0.0, 0.0]));
    let emitter = doc.add_material(Material::emitter("emitter", [1.0, 1.0, 1.0], 1.0, false));
    let floor = doc.add_simple_mesh("floor", square(10.0, 0.0, Vec3::Y), black);
    doc.add_root(Node::named("floor").with_mesh(floor));
    let panel = doc.add_simple_mesh("emitter", square(1.0, 1.0, Vec3::NEG_Y), emitter);
    doc.add_root(Node::named("emitter").with_mesh(panel));
    add_camera(&mut doc, Vec3::new(0.0, 3.0, 6.0), Vec3::ZERO);
    doc.write_gltf(dir, "emitter-over-floor")
}

/// Writes every file of `tests/data/` (except its README).
pub fn write_all(dir: &Path) -> std::io::Result<()> {
    not_gltf(dir)?;
    invalid_json(dir)?;
    missing_buffer(dir)?;
    short_buffer(dir)?;
    index_out_of_range(dir)?;
    nan_positions(dir)?;
    degenerate(dir)?;
    unknown_required_extension(dir)?;
    no_light(dir)?;
    data_uri(dir)?;
    matrix_transform(dir)?;
    point_over_floor(dir)?;
    emitter_over_floor(dir)
}
