//! No lost work and scale-out: a bake killed part-way resumes (`--resume`) to the bits of an
//! uninterrupted bake, and shards (`--shard I/N`) merge (`kiln merge`) to the same bits as one
//! bake on one machine; tile files refuse to be read into another bake.

use crate::bake_support::TempDir;
use glam::Vec3;
use kiln::lightmap::tiles::{HalfBakes, TileBake, TileFormatError};
use kiln::math::{IncidentL1, Rgb};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn kiln() -> Command {
    Command::new(env!("CARGO_BIN_EXE_kiln"))
}

/// The Cornell box on 256-texel pages: seven pages, a band of tiles each or more.
const SCENE_ARGS: [&str; 4] = ["--max-atlas", "256", "--seed", "7"];

/// Runs `kiln <args>` quietly and checks it succeeds.
fn run_ok(args: &[&str], extra: &[&Path]) {
    let out = kiln()
        .arg("--quiet")
        .args(args)
        .args(extra)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "kiln {args:?} {extra:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The files of a bake that hold its light (maps, previews, the .glb), by name.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    for method in ["photon", "radiosity"] {
        for name in [
            "direct.exr",
            "indirect.exr",
            "total.exr",
            "noise.exr",
            "total.png",
            "directional-l0.exr",
            "directional-l1.exr",
        ] {
            let path = dir.join(method).join(name);
            if path.exists() {
                files.push((format!("{method}/{name}"), std::fs::read(path).unwrap()));
            }
        }
    }
    files.push((
        "scene.glb".into(),
        std::fs::read(dir.join("scene.glb")).unwrap(),
    ));
    files
}

fn assert_same_outputs(a: &Path, b: &Path) {
    let (a, b) = (outputs(a), outputs(b));
    assert!(a.len() >= 6, "the bake wrote its maps: {:?}", a.len());
    assert_eq!(a.len(), b.len());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs");
    }
}

fn report(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

#[test]
fn shards_merge_into_the_bits_of_one_bake() {
    let tmp = TempDir::new("shards");
    let one = tmp.join("one");
    // Both methods, radiosity on coarse patches (every shard solves it again).
    let mut args = vec!["bake", "--quality", "preview", "--method", "both"];
    args.extend(["--patch-size", "0.2", "--hemicube", "32"]);
    args.extend(SCENE_ARGS);
    run_ok(&[&args[..], &["--out"]].concat(), &[&one]);

    let shards: Vec<PathBuf> = (0..3).map(|i| tmp.join(&format!("shard-{i}"))).collect();
    for (i, dir) in shards.iter().enumerate() {
        let share = format!("{i}/3");
        run_ok(&[&args[..], &["--shard", &share, "--out"]].concat(), &[dir]);
        assert!(dir.join("shard.json").is_file());
        assert!(!dir.join("scene.glb").exists(), "a shard writes no outputs");
    }
    // A shard of other settings is refused, naming it; so is a missing or doubled shard.
    let other = tmp.join("other");
    let other_args: Vec<&str> = args
        .iter()
        .map(|&a| if a == "7" { "8" } else { a })
        .collect();
    assert_ne!(other_args, args, "the other shard has another seed");
    run_ok(
        &[&other_args[..], &["--shard", "2/3", "--out"]].concat(),
        &[&other],
    );
    let merged = tmp.join("merged");
    for (given, says) in [
        (
            vec![&shards[0], &shards[1], &other],
            "shard of another bake",
        ),
        (vec![&shards[0], &shards[1]], "shard 2/3 is missing"),
        (vec![&shards[0], &shards[1], &shards[1]], "also in"),
    ] {
        let out = kiln()
            .args(["--quiet", "merge"])
            .args(&given)
            .arg("--out")
            .arg(&merged)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(says), "{stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(!merged.exists());
    }

    // The shards in any order.
    let mut given: Vec<&Path> = vec![&shards[2], &shards[0], &shards[1]];
    given.push(Path::new("--out"));
    given.push(&merged);
    run_ok(&["merge"], &given);
    assert_same_outputs(&one, &merged);
    for method in ["photon", "radiosity"] {
        let read = |dir: &Path| report(dir)[method]["bake"]["tiles_read"].as_u64().unwrap();
        assert_eq!(read(&one), 0);
        assert!(
            read(&merged) >= 7,
            "every tile of seven pages came from the shards"
        );
    }
}

/// Runs `kiln ARGS --out OUT` on one thread (where a default bake's light map takes seconds)
/// and kills it once its checkpoint holds two photon tiles, long before it ends; returns the
/// tiles the checkpoint held when it was killed.
fn bake_killed_after_two_tiles(args: &[&str], out: &Path) -> usize {
    let name = out.file_name().unwrap().to_str().unwrap();
    let checkpoint = out.with_file_name(format!(".{name}.checkpoint"));
    let mut child = kiln()
        .args(["--quiet", "--threads", "1"])
        .args(args)
        .arg("--out")
        .arg(out)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let tiles = || {
        std::fs::read_dir(checkpoint.join("photon"))
            .map(|d| d.count())
            .unwrap_or(0)
    };
    let started = Instant::now();
    while tiles() < 2 {
        assert!(child.try_wait().unwrap().is_none(), "the bake ended first");
        assert!(started.elapsed() < Duration::from_secs(120));
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.exists(), "a killed bake leaves no output");
    tiles()
}

#[test]
fn a_killed_bake_resumes_to_the_bits_of_an_uninterrupted_one() {
    let tmp = TempDir::new("resume");
    let whole = tmp.join("whole");
    let mut args = vec!["bake"];
    args.extend(SCENE_ARGS);
    run_ok(&[&args[..], &["--out"]].concat(), &[&whole]);

    let out = tmp.join("bake");
    let checkpoint = tmp.join(".bake.checkpoint");
    let finished = bake_killed_after_two_tiles(&args, &out);

    // A plain bake would start over; --resume reads the finished tiles.
    run_ok(&[&args[..], &["--resume", "--out"]].concat(), &[&out]);
    assert_same_outputs(&whole, &out);
    let read = report(&out)["photon"]["bake"]["tiles_read"]
        .as_u64()
        .unwrap();
    assert!(
        read >= 2 && read as usize <= finished,
        "{read} of {finished}"
    );
    assert!(
        !checkpoint.exists(),
        "a finished bake removes its checkpoint"
    );
}

#[test]
fn tile_files_refuse_other_bakes_other_tiles_and_damage() {
    let tile = TileBake {
        tile: 5,
        texels: (0..3)
            .map(|k| HalfBakes {
                direct: [Rgb::splat(k as f32), Rgb::new(1.0, 2.0, 3.0)],
                indirect: [Rgb::splat(0.25), Rgb::splat(-0.0)],
            })
            .collect(),
        directional: Vec::new(),
        cache_records: 2,
    };
    let bytes = tile.to_bytes(42);
    assert_eq!(TileBake::from_bytes(&bytes, 42, 5).unwrap(), tile);
    // A directional tile keeps its moments, and cut back to a plain tile's length (with a
    // plain tile's digest) it is damaged, not plain.
    let moments = |k: f32| IncidentL1 {
        scalar: k,
        vector: Vec3::new(0.5, -k, 0.25),
    };
    let directional = TileBake {
        directional: (0..3).map(|k| [moments(k as f32), moments(7.0)]).collect(),
        ..tile.clone()
    };
    let directional_bytes = directional.to_bytes(42);
    assert_eq!(
        TileBake::from_bytes(&directional_bytes, 42, 5).unwrap(),
        directional
    );
    let mut cut = directional_bytes[..bytes.len() - 8].to_vec();
    cut.extend_from_slice(&bytes[bytes.len() - 8..]);
    assert!(matches!(
        TileBake::from_bytes(&cut, 42, 5),
        Err(TileFormatError::Damaged)
    ));
    assert!(matches!(
        TileBake::from_bytes(&bytes, 43, 5),
        Err(TileFormatError::OtherBake)
    ));
    assert!(matches!(
        TileBake::from_bytes(&bytes, 42, 6),
        Err(TileFormatError::OtherTile {
            found: 5,
            wanted: 6
        })
    ));
    let mut flipped = bytes.clone();
    flipped[40] ^= 1;
    assert!(matches!(
        TileBake::from_bytes(&flipped, 42, 5),
        Err(TileFormatError::Damaged)
    ));
    assert!(matches!(
        TileBake::from_bytes(&bytes[..bytes.len() - 3], 42, 5),
        Err(TileFormatError::Damaged)
    ));
    assert!(matches!(
        TileBake::from_bytes(b"not a tile", 42, 5),
        Err(TileFormatError::Header)
    ));
}

/// `--directional` survives an interruption: a directional bake killed once its first tiles
/// are in the checkpoint resumes to the bits (directional maps included) of an uninterrupted
/// one, and its shards merge to them; `--resume --directional` over a plain bake's checkpoint
/// is refused in one line (the flag is part of the bake's key).
#[test]
fn a_directional_bake_resumes_and_merges_to_the_same_bits() {
    let tmp = TempDir::new("resume-directional");
    let whole = tmp.join("whole");
    let mut args = vec!["bake", "--directional"];
    args.extend(SCENE_ARGS);
    run_ok(&[&args[..], &["--out"]].concat(), &[&whole]);
    assert!(
        whole.join("photon/directional-l1-6.exr").is_file(),
        "seven pages"
    );

    let out = tmp.join("bake");
    let checkpoint = tmp.join(".bake.checkpoint");

    // A plain bake's checkpoint is not a directional one's.
    let mut plain = vec!["bake"];
    plain.extend(SCENE_ARGS);
    bake_killed_after_two_tiles(&plain, &out);
    let refused = kiln()
        .arg("--quiet")
        .args(&args)
        .args(["--resume", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--resume") && stderr.contains("other settings"),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");

    std::fs::remove_dir_all(&checkpoint).unwrap();
    bake_killed_after_two_tiles(&args, &out);
    run_ok(&[&args[..], &["--resume", "--out"]].concat(), &[&out]);
    assert_same_outputs(&whole, &out);
    let read = report(&out)["photon"]["bake"]["tiles_read"]
        .as_u64()
        .unwrap();
    assert!(read >= 2, "{read} tiles read");
    assert!(
        report(&out)["photon"]["directional"]["pages"][6]["l1"]
            .as_str()
            .is_some_and(|f| f == "photon/directional-l1-6.exr"),
        "the report names every page's maps"
    );

    let shards: Vec<PathBuf> = (0..2).map(|i| tmp.join(&format!("shard-{i}"))).collect();
    for (i, dir) in shards.iter().enumerate() {
        let share = format!("{i}/2");
        run_ok(&[&args[..], &["--shard", &share, "--out"]].concat(), &[dir]);
    }
    let merged = tmp.join("merged");
    run_ok(&["merge", "--out"], &[&merged, &shards[0], &shards[1]]);
    assert_same_outputs(&whole, &merged);
}
