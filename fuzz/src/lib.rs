//! What the fuzz targets share: the folder their inputs' relative URIs resolve in, and
//! [`exercise`], which loads one input as a scene and checks what kiln promises of the result.
//!
//! `load_bytes` hands the fuzzer's bytes straight to [`kiln::scene::load_bytes`];
//! `mutate_scene` builds a glTF or GLB from a shipped scene and a list of edits ([`mutation`]),
//! so that most inputs get past the JSON parser and into validation and scene building.

pub mod mutation;

use kiln::error::Error;
use kiln::geometry::Ray;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The repository root (the fuzz crate's parent folder).
pub fn repository() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The folders whose buffers and images the seed scenes name by relative URI.
const RESOURCE_FOLDERS: &[&str] = &["scenes", "tests/data"];

/// The path every input is loaded as: a file that does not exist, in a temporary folder that
/// holds a copy of every `.bin` and `.png` of [`RESOURCE_FOLDERS`] (their names do not
/// collide), so that the seeds' relative URIs resolve whichever folder a seed came from.
pub fn input_path() -> &'static Path {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let folder = std::env::temp_dir().join(format!("kiln-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&folder).expect("create the resource folder");
        for from in RESOURCE_FOLDERS {
            for entry in std::fs::read_dir(repository().join(from)).expect("read a seed folder") {
                let file = entry.expect("list a seed folder").path();
                if file.extension().is_some_and(|e| e == "bin" || e == "png") {
                    std::fs::copy(&file, folder.join(file.file_name().unwrap()))
                        .expect("copy a resource");
                }
            }
        }
        folder.join("fuzz-input.gltf")
    })
}

/// Loads `bytes` as the scene file [`input_path`] and checks the outcome; panics (a finding)
/// where kiln breaks a promise. A refusal must be an [`Error::Input`] (the CLI's exit code 2)
/// on one line, and must not come from the guard around the `gltf` crate (a panic that
/// validation should have prevented). A scene that loads must summarise, and its BVH must
/// answer rays.
pub fn exercise(bytes: &[u8]) {
    match kiln::scene::load_bytes(input_path(), bytes) {
        Err(e) => {
            let message = format!("{e:#}");
            assert!(
                matches!(e, Error::Input { .. }),
                "not an input error: {message}"
            );
            assert!(!message.contains('\n'), "not one line: {message:?}");
            assert!(
                !message.contains("the gltf crate failed on this file"),
                "validation let a gltf panic through: {message}"
            );
        }
        Ok(scene) => {
            let summary = scene.summary();
            let _ = format!("{summary}");
            serde_json::to_string(&summary).expect("the summary serialises");
            // Rays from the middle of the scene along the axes and the diagonals.
            let centre = scene.bounding_sphere().center;
            for k in 0..27 {
                let d = glam::IVec3::new(k % 3 - 1, k / 3 % 3 - 1, k / 9 % 3 - 1);
                let Some(dir) = d.as_vec3().try_normalize() else {
                    continue;
                };
                let ray = Ray::new(centre, dir);
                let _ = scene.intersect(&ray, f32::INFINITY);
                let _ = scene.unoccluded(&ray, f32::INFINITY);
            }
        }
    }
}
