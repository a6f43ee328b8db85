//! Generates kiln's shipped scenes (`scenes/`) and the loader's test inputs
//! (`tests/data/`) as plain glTF 2.0, through kiln-fixtures' writer
//! (`kiln_fixtures::document`): `gltf::json` objects, geometry in little-endian binary
//! buffers. Output is deterministic: no clocks, fixed seeds.
//!
//! ```text
//! cargo run --release --example make_scenes              # both
//! cargo run --release --example make_scenes -- scenes    # scenes/ only
//! cargo run --release --example make_scenes -- test-data # tests/data/ only
//! ```
//!
//! Conventions (see `scenes/README.md`): metres, Y up, radiometric linear RGB;
//! point/spot intensity in W/sr, directional intensity in W/m², emissive
//! radiance = emissiveFactor x emissiveStrength; every triangle
//! counter-clockwise seen from its front; NORMAL and TEXCOORD_0 everywhere.

mod city;
mod cornell;
mod lights;
mod sun_room;
mod test_data;
mod verify;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use kiln_fixtures::document::Document;

/// The `asset.generator` of every file written here.
pub const GENERATOR: &str = "kiln make_scenes";

/// The repository tracks no file larger than this.
const MAX_FILE_BYTES: u64 = 2 * 1024 * 1024;

/// What one scene holds, for the printed table.
pub struct Summary {
    name: String,
    stored_triangles: usize,
    expanded_triangles: usize,
}

impl Summary {
    pub fn of(name: &str, doc: &Document) -> Self {
        Summary {
            name: name.to_owned(),
            stored_triangles: doc.stored_triangle_count(),
            expanded_triangles: doc.expanded_triangle_count(),
        }
    }
}

fn write_scenes(dir: &Path) -> std::io::Result<Vec<(String, usize)>> {
    fs::create_dir_all(dir)?;
    let summaries = [
        cornell::cornell_box(dir)?,
        cornell::cornell_spheres(dir)?,
        sun_room::sun_room(dir)?,
        lights::lights(dir)?,
        city::city(dir)?,
    ];
    println!("{:<16} {:>10} {:>12}", "scene", "stored", "expanded");
    for s in &summaries {
        println!(
            "{:<16} {:>10} {:>12}",
            s.name, s.stored_triangles, s.expanded_triangles
        );
    }
    Ok(summaries
        .into_iter()
        .map(|s| (s.name, s.expanded_triangles))
        .collect())
}

/// Lists `dir`'s files with their sizes, and fails if one is too large to track.
fn check_sizes(dir: &Path) -> std::io::Result<bool> {
    let mut entries: Vec<_> = fs::read_dir(dir)?.collect::<Result<_, _>>()?;
    entries.sort_by_key(|e| e.file_name());
    let mut ok = true;
    for entry in entries {
        let size = entry.metadata()?.len();
        let flag = if size > MAX_FILE_BYTES {
            ok = false;
            "  TOO LARGE"
        } else {
            ""
        };
        println!("  {:>9} B  {}{flag}", size, entry.path().display());
    }
    Ok(ok)
}

/// Prints the outcome of reading `what` back; true when it passed.
fn report(what: &str, outcome: Result<(), String>) -> bool {
    match outcome {
        Ok(()) => {
            println!("verified {what}");
            true
        }
        Err(e) => {
            eprintln!("verification of {what} failed: {e}");
            false
        }
    }
}

fn run() -> std::io::Result<bool> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let which = std::env::args().nth(1);
    let (scenes, tests) = match which.as_deref() {
        None => (true, true),
        Some("scenes") => (true, false),
        Some("test-data") | Some("--test-data") => (false, true),
        Some(other) => {
            eprintln!("unknown argument {other:?}; expected `scenes` or `test-data`");
            return Ok(false);
        }
    };
    let mut ok = true;
    if scenes {
        let dir = root.join("scenes");
        let expanded = write_scenes(&dir)?;
        ok &= check_sizes(&dir)?;
        ok &= report("scenes", verify::scenes(&dir, &expanded));
    }
    if tests {
        let dir = root.join("tests").join("data");
        fs::create_dir_all(&dir)?;
        test_data::write_all(&dir)?;
        ok &= check_sizes(&dir)?;
        ok &= report("test data", verify::test_data(&dir));
    }
    Ok(ok)
}

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("make_scenes: {e}");
            ExitCode::FAILURE
        }
    }
}
