//! Reads every written file back through the `gltf` crate and checks it: the
//! scenes against the conventions (names, attributes, camera, winding in world
//! space, instanced triangle counts, sun-room light tightness), the test inputs
//! against the outcome `tests/data/README.md` promises from `gltf::import`.

use std::path::Path;

use glam::{Mat3, Mat4, Vec3};

/// One world-space triangle of an imported scene.
struct WorldTriangle {
    corners: [Vec3; 3],
    /// Mean of the transformed vertex normals.
    shading_normal: Vec3,
    mesh: String,
}

impl WorldTriangle {
    fn geometric_normal(&self) -> Vec3 {
        let [a, b, c] = self.corners;
        (b - a).cross(c - a)
    }

    /// Möller–Trumbore: distance along `dir` to the hit, if any, beyond `t_min`.
    fn intersect(&self, origin: Vec3, dir: Vec3, t_min: f32) -> Option<f32> {
        let [a, b, c] = self.corners;
        let (e1, e2) = (b - a, c - a);
        let p = dir.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            return None;
        }
        let s = origin - a;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = dir.dot(q) / det;
        let t = e2.dot(q) / det;
        (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > t_min).then_some(t)
    }
}

type Check = Result<(), String>;

fn ensure(ok: bool, what: impl FnOnce() -> String) -> Check {
    if ok {
        Ok(())
    } else {
        Err(what())
    }
}

/// Imports `path` and checks the shared conventions; returns the world-space
/// triangles (instances expanded).
fn load_scene(path: &Path) -> Result<Vec<WorldTriangle>, String> {
    let (doc, buffers, _) = gltf::import(path).map_err(|e| format!("import: {e}"))?;
    ensure(
        doc.as_json().asset.generator.as_deref() == Some(crate::GENERATOR),
        || "asset.generator".into(),
    )?;
    ensure(doc.extensions_required().next().is_none(), || {
        "extensionsRequired must be empty".into()
    })?;
    for material in doc.materials() {
        ensure(material.name().is_some(), || "unnamed material".into())?;
    }
    for mesh in doc.meshes() {
        let name = mesh.name().ok_or("unnamed mesh")?;
        for primitive in mesh.primitives() {
            ensure(primitive.mode() == gltf::mesh::Mode::Triangles, || {
                format!("{name}: not triangles")
            })?;
            ensure(primitive.indices().is_some(), || {
                format!("{name}: no indices")
            })?;
            for semantic in [gltf::Semantic::Normals, gltf::Semantic::TexCoords(0)] {
                ensure(primitive.get(&semantic).is_some(), || {
                    format!("{name}: missing {semantic:?}")
                })?;
            }
        }
    }
    let scene = doc.default_scene().ok_or("no default scene")?;
    let mut triangles = Vec::new();
    let mut has_camera = false;
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        ensure(node.name().is_some(), || "unnamed node".into())?;
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        has_camera |= node.camera().is_some();
        if let Some(mesh) = node.mesh() {
            let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
            for primitive in mesh.primitives() {
                let reader = primitive.reader(|b| Some(&buffers[b.index()]));
                let positions: Vec<Vec3> = reader
                    .read_positions()
                    .ok_or("no positions")?
                    .map(|p| world.transform_point3(Vec3::from(p)))
                    .collect();
                let normals: Vec<Vec3> = reader
                    .read_normals()
                    .ok_or("no normals")?
                    .map(|n| normal_matrix * Vec3::from(n))
                    .collect();
                let indices: Vec<usize> = reader
                    .read_indices()
                    .ok_or("no indices")?
                    .into_u32()
                    .map(|i| i as usize)
                    .collect();
                for t in indices.chunks(3) {
                    let mut corners = [positions[t[0]], positions[t[1]], positions[t[2]]];
                    // A mirroring transform reverses the winding; undo it the
                    // way a loader must.
                    if world.determinant() < 0.0 {
                        corners.swap(1, 2);
                    }
                    triangles.push(WorldTriangle {
                        corners,
                        shading_normal: normals[t[0]] + normals[t[1]] + normals[t[2]],
                        mesh: mesh.name().unwrap_or_default().to_owned(),
                    });
                }
            }
        }
        stack.extend(node.children().map(|c| (c, world)));
    }
    ensure(has_camera, || "no camera node".into())?;
    for (i, t) in triangles.iter().enumerate() {
        let g = t.geometric_normal();
        if g.length() > 1e-9 {
            ensure(g.dot(t.shading_normal) > 0.0, || {
                format!(
                    "mesh {} world triangle {i} wound against its normals",
                    t.mesh
                )
            })?;
        }
    }
    Ok(triangles)
}

fn cornell(path: &Path, expected: usize) -> Check {
    let triangles = load_scene(path)?;
    ensure(triangles.len() == expected, || {
        format!("{} triangles, expected {expected}", triangles.len())
    })?;
    let centre = Vec3::new(0.278, 0.274, 0.28);
    for t in &triangles {
        let room = [
            "floor",
            "ceiling",
            "back_wall",
            "left_wall",
            "right_wall",
            "light",
        ];
        if room.contains(&t.mesh.as_str()) {
            ensure(
                (centre - t.corners[0]).dot(t.geometric_normal()) > 0.0,
                || format!("{} faces out of the box", t.mesh),
            )?;
        }
        if t.mesh == "light" {
            ensure(t.geometric_normal().normalize().y < -0.999, || {
                "light does not face down".into()
            })?;
        }
    }
    Ok(())
}

/// Sunlight must reach the inside of the sun room only through the window:
/// every floor point either sees the sun through the opening or is shadowed.
fn sun_room(path: &Path) -> Check {
    let triangles = load_scene(path)?;
    let to_sun = -crate::sun_room::sun_direction();
    let mut lit = 0;
    let samples = 60;
    for i in 0..samples {
        for j in 0..samples {
            let p = Vec3::new(
                -2.95 + 5.9 * i as f32 / (samples - 1) as f32,
                1e-4,
                -2.45 + 4.9 * j as f32 / (samples - 1) as f32,
            );
            let blocked = triangles
                .iter()
                .any(|t| t.intersect(p, to_sun, 1e-4).is_some());
            // Where the ray crosses the wall's inner and outer planes.
            let through = [-2.5f32, -2.75].iter().all(|&z| {
                let q = p + to_sun * ((z - p.z) / to_sun.z);
                (-1.0..=1.0).contains(&q.x) && (0.9..=2.1).contains(&q.y)
            });
            let under_table = triangles
                .iter()
                .filter(|t| t.mesh.starts_with("table"))
                .any(|t| t.intersect(p, to_sun, 1e-4).is_some());
            ensure(blocked != through || under_table, || {
                format!("floor point {p}: blocked {blocked}, through window {through}")
            })?;
            lit += usize::from(!blocked);
        }
    }
    ensure(lit > 0, || "no floor point sees the sun".into())?;
    println!(
        "  sun-room: {lit} of {} floor samples in sun",
        samples * samples
    );
    Ok(())
}

/// Checks every scene in `dir`; `expanded` gives each scene's triangle count.
pub fn scenes(dir: &Path, expanded: &[(String, usize)]) -> Check {
    let count = |name: &str| {
        expanded
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, c)| *c)
            .unwrap_or_default()
    };
    cornell(&dir.join("cornell-box.gltf"), count("cornell-box"))?;
    cornell(&dir.join("cornell-spheres.gltf"), count("cornell-spheres"))?;
    sun_room(&dir.join("sun-room.gltf")).map_err(|e| format!("sun-room: {e}"))?;
    for (file, name) in [("lights.gltf", "lights"), ("city.glb", "city")] {
        let triangles = load_scene(&dir.join(file)).map_err(|e| format!("{file}: {e}"))?;
        ensure(triangles.len() == count(name), || {
            format!(
                "{file}: {} triangles, expected {}",
                triangles.len(),
                count(name)
            )
        })?;
    }
    Ok(())
}

/// What `gltf::import` alone makes of each test input.
pub fn test_data(dir: &Path) -> Check {
    let expectations: [(&str, Option<&str>); 13] = [
        ("not-gltf.gltf", Some("Deserialize")),
        ("invalid-json.gltf", Some("Deserialize")),
        ("missing-buffer.gltf", Some("Io")),
        ("short-buffer.gltf", Some("BufferLength")),
        ("unknown-required-extension.gltf", Some("Validation")),
        ("index-out-of-range.gltf", None),
        ("nan-positions.gltf", None),
        ("degenerate.gltf", None),
        ("no-light.gltf", None),
        ("data-uri.gltf", None),
        ("matrix-transform.gltf", None),
        ("point-over-floor.gltf", None),
        ("emitter-over-floor.gltf", None),
    ];
    for (file, expected) in expectations {
        let outcome = gltf::import(dir.join(file));
        match (&outcome, expected) {
            (Ok(_), None) => {}
            (Err(e), Some(kind)) if format!("{e:?}").starts_with(kind) => {
                println!("  {file}: gltf::import fails as expected: {e}");
            }
            (Err(e), _) => return Err(format!("{file}: unexpected error {e:?}")),
            (Ok(_), Some(kind)) => return Err(format!("{file}: imported, expected {kind}")),
        }
    }
    Ok(())
}
