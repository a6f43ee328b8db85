//! glTF loading: the shipped malformed inputs give one-line errors naming the file and the
//! problem; valid files load with the right transforms, windings, lights and warnings.

use glam::Vec3;
use kiln::error::Error;
use kiln::light::Light;
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// Loads a file that must fail; returns the one-line message.
fn load_error(name: &str) -> String {
    let err = match kiln::scene::load(&data(name)) {
        Ok(_) => panic!("{name} loaded but should not"),
        Err(e) => e,
    };
    assert!(matches!(err, Error::Input { .. }), "{name}: {err}");
    assert_eq!(err.exit_code(), 2);
    let msg = err.to_string();
    assert!(!msg.contains('\n'), "one line: {msg}");
    assert!(msg.contains(name), "names the file: {msg}");
    msg
}

#[test]
fn missing_file() {
    let msg = load_error("does-not-exist.gltf");
    assert!(msg.contains("cannot read"), "{msg}");
}

#[test]
fn not_gltf_and_invalid_json() {
    assert!(load_error("not-gltf.gltf").contains("not a glTF file"));
    assert!(load_error("invalid-json.gltf").contains("not a glTF file"));
}

#[test]
fn missing_and_short_buffers() {
    let msg = load_error("missing-buffer.gltf");
    assert!(msg.contains("does not exist"), "{msg}");
    let msg = load_error("short-buffer.gltf");
    assert!(
        msg.contains("buffers[0]") && msg.contains("fewer than"),
        "{msg}"
    );
}

#[test]
fn index_out_of_range_names_the_mesh() {
    let msg = load_error("index-out-of-range.gltf");
    assert!(msg.contains("mesh") && msg.contains("vertex"), "{msg}");
}

#[test]
fn unknown_required_extension() {
    let msg = load_error("unknown-required-extension.gltf");
    assert!(msg.contains("requires glTF extension"), "{msg}");
}

#[test]
fn non_finite_and_degenerate_triangles_are_skipped_with_warnings() {
    let s = kiln::scene::load(&data("nan-positions.gltf")).unwrap();
    assert!(s.stats.non_finite_triangles > 0);
    assert!(s
        .triangles
        .iter()
        .all(|t| t.v0.is_finite() && t.v1.is_finite() && t.v2.is_finite()));
    assert!(
        s.warnings.iter().any(|w| w.contains("NaN")),
        "{:?}",
        s.warnings
    );

    let s = kiln::scene::load(&data("degenerate.gltf")).unwrap();
    assert!(s.stats.degenerate_triangles > 0);
    assert!(s.triangles.iter().all(|t| t.area() > 0.0));
    assert!(s.warnings.iter().any(|w| w.contains("degenerate")));
}

#[test]
fn a_scene_without_light_loads_with_a_warning() {
    let s = kiln::scene::load(&data("no-light.gltf")).unwrap();
    assert!(s.lights.is_empty());
    assert!(s.warnings.iter().any(|w| w.contains("no light")));
}

#[test]
fn data_uri_buffers_load() {
    let s = kiln::scene::load(&data("data-uri.gltf")).unwrap();
    assert!(!s.triangles.is_empty());
    assert!(matches!(s.lights[0], Light::Point { .. }));
}

#[test]
fn transforms_mirroring_and_modes() {
    let s = kiln::scene::load(&data("matrix-transform.gltf")).unwrap();
    assert_eq!(s.stats.skipped_primitives, 1, "the LINES primitive");
    assert!(s.instances.iter().any(|i| i.mirrored));
    // Every world triangle's front face agrees with its shading normal, also when mirrored:
    // the loader reverses the winding under a negative determinant.
    for id in 0..s.triangles.len() as u32 {
        let (prim, _) = s.triangle_vertices(id);
        if prim.normals.is_empty() {
            continue;
        }
        let hit = s.surface_at(id, 1.0 / 3.0, 1.0 / 3.0, 0.0);
        let inst = &s.instances[s.triangle_instance[id as usize] as usize];
        let [a, b, c] = prim.indices[(id - inst.first_triangle) as usize];
        let n =
            (prim.normals[a as usize] + prim.normals[b as usize] + prim.normals[c as usize]) / 3.0;
        let world_n = (inst.normal_matrix * n).normalize();
        assert!(
            world_n.dot(hit.geometric_normal) > 0.5,
            "triangle {id}: shading normal {world_n} vs front face {}",
            hit.geometric_normal
        );
    }
}

#[test]
fn shipped_cornell_box_matches_the_measured_data() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.gltf");
    let s = kiln::scene::load(&path).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    // Box in metres: 0..0.556 × 0..0.5488 × 0..0.5592.
    assert!(
        (s.bounds.max - Vec3::new(0.556, 0.5488, 0.5592))
            .abs()
            .max_element()
            < 1e-3
    );
    assert!(s.bounds.min.abs().max_element() < 1e-3);
    // The light: 0.13 × 0.105 m of radiance (17, 12, 4) facing down.
    let area: f32 = s
        .lights
        .iter()
        .map(|l| match l {
            Light::Area(a) => {
                assert!(a.normal.y < -0.99);
                assert!((a.radiance.r - 17.0).abs() < 1e-4 && (a.radiance.b - 4.0).abs() < 1e-4);
                a.area
            }
            _ => panic!("only the emitter lights the Cornell box"),
        })
        .sum();
    assert!((area - 0.13 * 0.105).abs() < 1e-5, "{area}");
    let cam = &s.cameras[0];
    assert!((cam.position - Vec3::new(0.278, 0.273, -0.8)).length() < 1e-4);
    assert!((cam.forward - Vec3::Z).length() < 1e-4);
    assert!((cam.yfov.to_degrees() - 39.3).abs() < 0.1);
    // Every wall's front faces into the box: a ray from the centre hits front faces only.
    let centre = Vec3::new(0.278, 0.27, 0.28);
    for d in [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z] {
        let hit = s
            .intersect(&kiln::geometry::Ray::new(centre, d), f32::INFINITY)
            .unwrap();
        assert!(hit.geometric_normal.dot(d) < 0.0, "{d}: back face hit");
    }
}

#[test]
fn out_of_range_factors_are_clamped_with_warnings() {
    let s = kiln::scene::load(&data("clamped-factors.gltf")).unwrap();
    let m = &s.materials[0];
    assert_eq!(m.base_color, [1.0, 0.5, 0.0, 1.0]);
    assert_eq!(m.roughness, 1.0);
    match &s.lights[0] {
        Light::Point { intensity, .. } => {
            assert_eq!(
                intensity.to_array(),
                [0.0, 2.5, 5.0],
                "colour [0, 0.5, 1] × 5 W/sr"
            );
        }
        other => panic!("expected the point light, got {other:?}"),
    }
    for what in [
        "baseColorFactor[0] is 2",
        "baseColorFactor[2] is -0.5",
        "roughnessFactor is 1.5",
        "color[0] is -1",
        "color[2] is 2",
    ] {
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains(what) && w.contains("clamped")),
            "no warning for {what}: {:?}",
            s.warnings
        );
    }
}

/// A 200-level chain of nodes (each with one parent) is a tree, not a cycle: its transforms
/// compose to a 2 m lift.
#[test]
fn a_deep_node_chain_loads() {
    let s = kiln::scene::load(&data("deep-chain.gltf")).unwrap();
    assert_eq!(s.instances.len(), 1);
    let lift = s.instances[0].transform.w_axis.y;
    assert!((lift - 2.0).abs() < 1e-4, "{lift}");
}
