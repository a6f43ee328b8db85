//! The `kiln` binary on bad flags, on outputs that would replace the user's data, on the
//! hostile glTF files of `tests/data/hostile/` and on the fuzz findings of `tests/data/fuzz/`:
//! each case runs in a fresh folder and must exit with code 2, print one line naming the flag
//! or the file and what is wrong (no panic), and leave the folder as it was: no output, the
//! user's files untouched.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The shipped Cornell box (small: a bake at preview quality takes a fraction of a second).
fn cornell() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/cornell-box.gltf")
        .to_string_lossy()
        .into_owned()
}

/// A fresh, empty folder for one case.
fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kiln-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Every file under `dir` with its content, sorted: what a case must leave unchanged.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                files.push((path.strip_prefix(dir).unwrap().to_path_buf(), Vec::new()));
                stack.push(path);
            } else {
                let bytes = std::fs::read(&path).unwrap();
                files.push((path.strip_prefix(dir).unwrap().to_path_buf(), bytes));
            }
        }
    }
    files.sort();
    files
}

/// Runs kiln with `args` in `dir`; kills it after `limit`. Returns the exit code (`None` when
/// killed or signalled) and stderr.
fn run_kiln(dir: &Path, args: &[String], limit: Duration) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_kiln"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut text).ok();
        text
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        if started.elapsed() > limit {
            child.kill().ok();
            child.wait().ok();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (status.and_then(|s| s.code()), reader.join().unwrap())
}

/// One bad invocation: its arguments (`{scene}` stands for the Cornell box), the flag its
/// message must name, and the files the folder holds before (and must hold after) the run.
struct Case {
    args: String,
    flag: &'static str,
    setup: fn(&Path),
}

fn nothing(_: &Path) {}

fn user_file(dir: &Path) {
    std::fs::write(dir.join("out"), "the user's notes\n").unwrap();
}

fn user_folder(dir: &Path) {
    std::fs::create_dir(dir.join("out")).unwrap();
    std::fs::write(dir.join("out/notes.txt"), "the user's notes\n").unwrap();
}

fn foreign_report(dir: &Path) {
    std::fs::create_dir(dir.join("out")).unwrap();
    std::fs::write(dir.join("out/report.json"), r#"{"quarter": 3}"#).unwrap();
}

fn empty_folder(dir: &Path) {
    std::fs::create_dir(dir.join("out")).unwrap();
}

const B: &str = "bake {scene} --out out --quality preview";

/// Every case: `B` prefixes the bake cases.
fn cases() -> Vec<Case> {
    let case = |args: String, flag: &'static str| Case {
        args,
        flag,
        setup: nothing,
    };
    let bake = |extra: &str| format!("{B} {extra}");
    let render =
        |extra: &str| format!("render {{scene}} --out out/render.png --indirect none {extra}");
    vec![
        case(bake("--patch-size 0"), "--patch-size"),
        case(bake("--patch-size -1"), "--patch-size"),
        case(bake("--patch-size NaN"), "--patch-size"),
        case(bake("--patch-size inf"), "--patch-size"),
        case(bake("--patch-size abc"), "--patch-size"),
        case(bake("--method bogus"), "--method"),
        case(bake("--method radiosity --patch-size 1e-6"), "--patch-size"),
        case(bake("--method both --patch-size 0.0005"), "--patch-size"),
        case(
            bake("--method radiosity --solver jacobi --patch-size 0.005"),
            "--solver",
        ),
        case(bake("--hemicube 0"), "--hemicube"),
        case(bake("--hemicube 1"), "--hemicube"),
        case(bake("--hemicube 3"), "--hemicube"),
        case(bake("--hemicube 100000"), "--hemicube"),
        case(bake("--hemicube -1"), "--hemicube"),
        case(bake("--photons 0"), "--photons"),
        case(bake("--photons 1e12"), "--photons"),
        case(bake("--photons 18446744073709551615"), "--photons"),
        case(bake("--photons -5"), "--photons"),
        case(bake("--tolerance -1"), "--tolerance"),
        case(bake("--tolerance 0"), "--tolerance"),
        case(bake("--tolerance 1"), "--tolerance"),
        case(bake("--tolerance NaN"), "--tolerance"),
        case(bake("--texels-per-unit 0"), "--texels-per-unit"),
        case(bake("--texels-per-unit NaN"), "--texels-per-unit"),
        case(bake("--texels-per-unit 100000"), "--texels-per-unit"),
        case(bake("--max-atlas 0"), "--max-atlas"),
        case(bake("--max-atlas 100000"), "--max-atlas"),
        case(bake("--probes --max-probes 0"), "--max-probes"),
        case(bake("--probes --max-probes 2000000"), "--max-probes"),
        case(bake("--threads 100000"), "--threads"),
        case(bake("--max-memory 0"), "--max-memory"),
        case(bake("--max-memory -1G"), "--max-memory"),
        case(bake("--max-memory NaN"), "--max-memory"),
        case(bake("--max-memory inf"), "--max-memory"),
        case(bake("--max-memory lots"), "--max-memory"),
        case(bake("--max-memory 12Q"), "--max-memory"),
        case(bake("--max-memory 1e400"), "--max-memory"),
        // Below the process itself (before loading), and below the Cornell box's estimate
        // (after loading, before anything is written).
        case(bake("--max-memory 1M"), "--max-memory"),
        case(bake("--max-memory 30M"), "--max-memory"),
        case(
            bake("--method radiosity --hemicube 2048 --max-memory 64M"),
            "--hemicube",
        ),
        case(bake("--threads 0"), "--threads"),
        case(render("--width 100000 --height 100000"), "--width"),
        case(render("--width 0"), "--width"),
        case(render("--height 0"), "--height"),
        case(render("--width 16384 --height 16384"), "--width"),
        case(render("--spp 0"), "--spp"),
        case(render("--max-memory 0"), "--max-memory"),
        case(render("--max-memory 1M"), "--max-memory"),
        case(
            render("--width 8192 --height 8192 --max-memory 512M"),
            "--width",
        ),
        case(render("--exposure NaN"), "--exposure"),
        case(render("--exposure 1e30"), "--exposure"),
        case(
            "render {scene} --out out/render.png --indirect gather --photons 1e12".to_string(),
            "--photons",
        ),
        case(
            "render {scene} --out out/render.png --indirect gather --photons 0".to_string(),
            "--photons",
        ),
        // User data: --out replaces only a folder kiln wrote; an input folder is never written.
        Case {
            args: B.to_string(),
            flag: "--out",
            setup: user_file,
        },
        Case {
            args: B.to_string(),
            flag: "--out",
            setup: user_folder,
        },
        Case {
            args: B.to_string(),
            flag: "--out",
            setup: foreign_report,
        },
        Case {
            args: "render {scene} --lightmaps out".to_string(),
            flag: "--lightmaps",
            setup: user_folder,
        },
        Case {
            args: "render {scene} --lightmaps out".to_string(),
            flag: "--lightmaps",
            setup: empty_folder,
        },
        // A chart larger than an atlas page is said in the flags that change it (found after
        // the load stage, whose line --quiet leaves out).
        case(
            bake("--quiet --texels-per-unit 1000 --max-atlas 512"),
            "--max-atlas",
        ),
        // Shards and checkpoints.
        case(bake("--shard 3/3"), "--shard"),
        case(bake("--shard 1/0"), "--shard"),
        case(bake("--shard -1/2"), "--shard"),
        case(bake("--shard half"), "--shard"),
        case(bake("--shard 1/70000"), "--shard"),
        case("merge".to_string(), "<SHARDS>"),
        case("merge no-such-shard".to_string(), "no-such-shard"),
        Case {
            args: "merge out".to_string(),
            flag: "not a shard",
            setup: user_folder,
        },
        Case {
            args: B.to_string(),
            flag: "not a kiln checkpoint",
            setup: foreign_checkpoint,
        },
        Case {
            args: format!("{B} --resume"),
            flag: "--resume",
            setup: other_checkpoint,
        },
    ]
}

/// A folder of the user's where a bake into `out` keeps its checkpoint.
fn foreign_checkpoint(dir: &Path) {
    std::fs::create_dir(dir.join(".out.checkpoint")).unwrap();
    std::fs::write(dir.join(".out.checkpoint/notes.txt"), "the user's notes\n").unwrap();
}

/// The checkpoint of a bake of other settings.
fn other_checkpoint(dir: &Path) {
    std::fs::create_dir(dir.join(".out.checkpoint")).unwrap();
    std::fs::write(
        dir.join(".out.checkpoint/checkpoint.json"),
        r#"{"kiln": "0.1.0", "settings": "0123456789abcdef", "key": "0123456789abcdef"}"#,
    )
    .unwrap();
}

/// What is wrong with a run that kiln must refuse, `None` when nothing: the exit code is 2,
/// stderr is one line that contains each of `says` and no panic, and the folder it ran in is
/// `unchanged`. The message ends with that line.
fn refusal_fault(
    code: Option<i32>,
    stderr: &str,
    says: &[&str],
    unchanged: bool,
) -> Option<String> {
    let lines: Vec<&str> = stderr.lines().collect();
    let mut wrong = Vec::new();
    if code != Some(2) {
        wrong.push(format!("exit code {code:?}, not 2"));
    }
    if lines.len() != 1 {
        wrong.push(format!("{} lines on stderr, not 1", lines.len()));
    }
    for s in says {
        if !stderr.contains(s) {
            wrong.push(format!("message does not say `{s}`"));
        }
    }
    if stderr.contains("panicked") {
        wrong.push("panicked".to_string());
    }
    if !unchanged {
        wrong.push("the folder changed".to_string());
    }
    let last = lines.last().copied().unwrap_or("");
    (!wrong.is_empty()).then(|| format!("{} ({last})", wrong.join("; ")))
}

#[test]
fn bad_flags_exit_2_with_one_line_and_write_nothing() {
    let scene = cornell();
    let mut failures = Vec::new();
    for (i, case) in cases().iter().enumerate() {
        let dir = fresh_dir(&format!("case-{i}"));
        (case.setup)(&dir);
        let before = snapshot(&dir);
        let args: Vec<String> = case
            .args
            .split_whitespace()
            .map(|a| a.replace("{scene}", &scene))
            .collect();
        let (code, stderr) = run_kiln(&dir, &args, Duration::from_secs(10));
        if let Some(fault) = refusal_fault(code, &stderr, &[case.flag], snapshot(&dir) == before) {
            failures.push(format!("`kiln {}`: {fault}", case.args));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases().len(),
        failures.join("\n")
    );
}

/// What the refusals leave possible: a bake replaces an earlier bake, `--force` replaces a
/// file, and `render --lightmaps` reads a bake without writing into it.
#[test]
fn out_replaces_a_bake_and_force_replaces_anything() {
    let scene = cornell();
    let dir = fresh_dir("replace");
    let bake = |out: &str, extra: &[&str]| {
        let mut args: Vec<String> = [
            "-q",
            "bake",
            &scene,
            "--out",
            out,
            "--quality",
            "preview",
            "--texels-per-unit",
            "20",
            "--photons",
            "20000",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        args.extend(extra.iter().map(|s| s.to_string()));
        run_kiln(&dir, &args, Duration::from_secs(120))
    };
    assert_eq!(bake("out", &[]).0, Some(0));
    let (code, stderr) = bake("out", &[]);
    assert_eq!(
        code,
        Some(0),
        "a bake must replace an earlier bake: {stderr}"
    );
    assert!(dir.join("out/report.json").is_file());

    std::fs::write(dir.join("file"), "the user's notes\n").unwrap();
    assert_eq!(bake("file", &[]).0, Some(2));
    let (code, stderr) = bake("file", &["--force"]);
    assert_eq!(code, Some(0), "--force must replace a file: {stderr}");
    assert!(dir.join("file/report.json").is_file());

    let before = snapshot(&dir.join("out"));
    let args: Vec<String> = [
        "-q",
        "render",
        &scene,
        "--lightmaps",
        "out",
        "--width",
        "16",
        "--height",
        "16",
        "--spp",
        "1",
        "--out",
        "image.png",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let (code, stderr) = run_kiln(&dir, &args, Duration::from_secs(120));
    assert_eq!(code, Some(0), "render from a bake: {stderr}");
    assert!(
        snapshot(&dir.join("out")) == before,
        "render wrote into --lightmaps"
    );
    assert!(dir.join("image.png").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every file in `tests/data/hostile/` with a fragment its one-line error must contain.
const HOSTILE: &[(&str, &str)] = &[
    (
        "id-beyond-u32.gltf",
        "bufferViews[0].buffer is 4294967296, beyond the largest glTF id",
    ),
    (
        "sparse-without-view-2-31-elements.gltf",
        "accessors[4]: 2147483648 elements without a bufferView",
    ),
    (
        "attribute-accessor-missing.gltf",
        "meshes[0].primitives[0].attributes: accessors[7] does not exist",
    ),
    (
        "stride-below-element.gltf",
        "accessors[0]: bufferViews[0] has byteStride 4",
    ),
    (
        "stride-not-multiple-of-4.gltf",
        "bufferViews[0]: byteStride 14",
    ),
    ("stride-too-large.gltf", "byteStride"),
    (
        "indices-float.gltf",
        "indices are accessors[3], a SCALAR of FLOAT",
    ),
    (
        "indices-short.gltf",
        "indices are accessors[3], a SCALAR of SHORT",
    ),
    (
        "indices-byte.gltf",
        "indices are accessors[3], a SCALAR of BYTE",
    ),
    ("indices-vec3.gltf", "indices are accessors[3], a VEC3"),
    (
        "indices-normalized.gltf",
        "indices are accessors[3], a normalized SCALAR",
    ),
    ("indices-with-stride.gltf", "which has a byteStride"),
    (
        "position-vec2.gltf",
        "attribute POSITION is accessors[0], a VEC2 of FLOAT",
    ),
    (
        "position-unsigned-byte.gltf",
        "attribute POSITION is accessors[0], a VEC3 of UNSIGNED_BYTE",
    ),
    ("position-quantized.gltf", "KHR_mesh_quantization"),
    (
        "normal-short.gltf",
        "attribute NORMAL is accessors[1], a normalized VEC3 of SHORT",
    ),
    (
        "texcoord-unnormalized-byte.gltf",
        "attribute TEXCOORD_0 is accessors[2], a VEC2 of UNSIGNED_BYTE",
    ),
    (
        "texcoord-unsigned-int.gltf",
        "attribute TEXCOORD_0 is accessors[2], a VEC2 of UNSIGNED_INT",
    ),
    ("normalized-float.gltf", "accessors[0]: normalized FLOAT"),
    (
        "attribute-counts-differ.gltf",
        "attribute TEXCOORD_0 (accessors[2]) has 2 elements, POSITION 3",
    ),
    ("accessor-past-view.gltf", "accessors[0]: 4 elements"),
    (
        "accessor-offset-past-view.gltf",
        "accessors[0]: 3 elements of 12 bytes at stride 12 from byte 4",
    ),
    ("accessor-misaligned.gltf", "accessors[3]: byteOffset 1"),
    ("accessor-count-zero.gltf", "accessors[3]: count is 0"),
    (
        "accessor-count-huge.gltf",
        "accessors[3]: 18446744073709551615 elements",
    ),
    (
        "view-past-buffer.gltf",
        "bufferViews[4] spans bytes 108..116",
    ),
    (
        "buffer-without-byte-length.gltf",
        "buffers[0]: byteLength is missing or 0",
    ),
    (
        "buffer-shorter-than-byte-length.gltf",
        "buffers[0] holds 112 bytes, fewer than its byteLength 200",
    ),
    ("buffer-without-uri.gltf", "buffers[0] has no uri"),
    (
        "buffer-dev-zero.gltf",
        "buffers[0]: /dev/zero is not a regular file",
    ),
    ("buffer-folder.gltf", "is not a regular file"),
    (
        "buffer-larger-than-byte-length.gltf",
        "more than the 112 it may",
    ),
    ("buffer-missing-file.gltf", "missing.bin does not exist"),
    (
        "buffer-file-scheme.gltf",
        "buffers[0]: uri \"file:///dev/zero\" is not a relative path or a data: URI",
    ),
    (
        "buffer-http-scheme.gltf",
        "is not a relative path or a data: URI",
    ),
    (
        "buffer-bad-percent-encoding.gltf",
        "percent-decodes to bytes that are not UTF-8",
    ),
    (
        "sparse-index-out-of-range.gltf",
        "accessors[0].sparse: index 0 is 7",
    ),
    (
        "sparse-indices-not-increasing.gltf",
        "accessors[0].sparse: index 1 is 1",
    ),
    (
        "sparse-count-above-count.gltf",
        "accessors[0].sparse: count 4 is not in 1..=3",
    ),
    ("sparse-count-zero.gltf", "accessors[0].sparse: count 0"),
    (
        "sparse-indices-with-stride.gltf",
        "which sparse storage forbids",
    ),
    (
        "image-without-source.gltf",
        "images[0] has neither a uri nor a bufferView",
    ),
    (
        "image-view-without-mime-type.gltf",
        "images[0] has a bufferView but no mimeType",
    ),
    (
        "image-uri-and-view.gltf",
        "images[0] has both a uri and a bufferView",
    ),
    ("image-gif-mime-type.gltf", "mimeType \"image/gif\""),
    (
        "image-view-not-an-image.gltf",
        "images[0] is not a PNG or JPEG image",
    ),
    (
        "image-file-not-an-image.gltf",
        "image-file-not-an-image.gltf) is not a PNG or JPEG image",
    ),
    (
        "image-dev-zero.gltf",
        "images[0]: /dev/zero is not a regular file",
    ),
    (
        "image-mime-type-mismatch.gltf",
        "images[0] holds image/png data, but its mimeType says image/jpeg",
    ),
    ("image-png-bomb.gltf", "images[0]: cannot decode"),
    ("version-1.gltf", "asset.version is \"1.0\""),
    ("version-3.gltf", "asset.version is \"3.0\""),
    ("min-version-2-1.gltf", "asset.minVersion is \"2.1\""),
    (
        "node-two-parents.gltf",
        "nodes[0] has two parents, nodes[2] and nodes[3]: a DAG",
    ),
    ("node-dag-40-levels.gltf", "has two parents"),
    (
        "node-cycle-unreachable.gltf",
        "the node hierarchy has a cycle",
    ),
    (
        "node-cycle-from-scene.gltf",
        "the node hierarchy has a cycle",
    ),
    (
        "node-own-child.gltf",
        "the node hierarchy has a cycle through nodes[0]",
    ),
    (
        "node-child-twice.gltf",
        "nodes[2] lists child nodes[0] twice",
    ),
    (
        "scene-lists-a-child.gltf",
        "scenes[0] lists nodes[0] as a root, but it is a child of nodes[2]",
    ),
    (
        "scene-lists-a-node-twice.gltf",
        "scenes[0] lists nodes[0] twice",
    ),
    (
        "base-color-1e39.gltf",
        "baseColorFactor[0] is inf, not a finite number",
    ),
    ("emissive-1e39.gltf", "emissiveFactor[0] is inf"),
    ("emissive-strength-1e39.gltf", "emissiveStrength is inf"),
    ("light-intensity-1e39.gltf", "lights[0].intensity is inf"),
    (
        "light-intensity-minus-1e39.gltf",
        "lights[0].intensity is -inf",
    ),
    ("light-colour-1e39.gltf", "lights[0].color[1] is inf"),
    ("spot-cone-1e39.gltf", "spot.outerConeAngle is inf"),
    (
        "camera-yfov-1e39.gltf",
        "cameras[0].perspective.yfov is inf",
    ),
    ("translation-1e39.gltf", "non-finite transform"),
    ("glb-truncated.glb", "not a glTF file"),
];

/// `kiln info` and `kiln bake` on every hostile file: exit code 2, one line naming the file
/// and the fault, no panic, nothing written. A file in the folder without an entry in
/// [`HOSTILE`] fails the test, so every regression file is run.
#[test]
fn hostile_files_exit_2_with_one_line_and_write_nothing() {
    refuse_every_file("tests/data/hostile", HOSTILE);
}

/// Every file in `tests/data/fuzz/` (the fuzz targets' findings, minimised; see its README)
/// with a fragment its one-line error must contain.
const FUZZ_FINDINGS: &[(&str, &str)] = &[
    (
        "glb-length-below-header.glb",
        "its GLB header declares a length of 0 bytes",
    ),
    (
        "version-with-newline.gltf",
        r#"asset.version is "2.0\nsecond line""#,
    ),
];

/// `kiln info` and `kiln bake` on every fuzz finding, as on the hostile files.
#[test]
fn fuzz_findings_exit_2_with_one_line_and_write_nothing() {
    refuse_every_file("tests/data/fuzz", FUZZ_FINDINGS);
}

/// Runs `kiln info` and `kiln bake` on every file of `table` in `folder` (relative to the
/// repository), each in a fresh folder, and fails unless each exits with code 2 and one line
/// naming the file and its fragment, without a panic, and writes nothing. A `.gltf` or `.glb`
/// in the folder without an entry in `table` fails it too.
fn refuse_every_file(folder: &str, table: &[(&str, &str)]) {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join(folder);
    let mut unlisted: Vec<String> = std::fs::read_dir(&folder)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with(".gltf") || name.ends_with(".glb"))
        .filter(|name| table.iter().all(|(file, _)| file != name))
        .collect();
    unlisted.sort();
    assert!(unlisted.is_empty(), "not in the table: {unlisted:?}");
    let tag = folder.file_name().unwrap().to_string_lossy().into_owned();
    let mut failures = Vec::new();
    let mut runs = 0;
    for (i, (file, fragment)) in table.iter().enumerate() {
        let scene = folder.join(file).to_string_lossy().into_owned();
        for command in ["info", "bake"] {
            runs += 1;
            let dir = fresh_dir(&format!("{tag}-{i}-{command}"));
            let args: Vec<String> = match command {
                "info" => vec!["info".into(), scene.clone()],
                _ => ["bake", &scene, "--out", "out", "--quality", "preview"]
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
            };
            let (code, stderr) = run_kiln(&dir, &args, Duration::from_secs(10));
            let nothing_written = snapshot(&dir).is_empty();
            if let Some(fault) = refusal_fault(code, &stderr, &[file, fragment], nothing_written) {
                failures.push(format!("`kiln {command} {file}`: {fault}"));
            }
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {runs} runs failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// A `kiln.toml` beside the scene sets flags by their long names; flags on the command line
/// override it; a file with an unknown key, a bad value, a key outside [bake] / [render] or
/// broken TOML is one line naming the file, exit 2, and nothing is written.
#[test]
fn kiln_toml_beside_the_scene_sets_flags_the_command_line_overrides() {
    let dir = fresh_dir("toml");
    let scene = dir.join("floor.gltf");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/data-uri.gltf"),
        &scene,
    )
    .unwrap();
    let settings = dir.join("kiln.toml");
    std::fs::write(
        &settings,
        "[bake]\nquality = \"preview\"\ntexels-per-unit = 20\nambient = false\n\n[render]\nspp = 4\n",
    )
    .unwrap();
    let bake = |extra: &[&str]| -> serde_json::Value {
        let output = Command::new(env!("CARGO_BIN_EXE_kiln"))
            .args(["--quiet", "bake"])
            .arg(&scene)
            .args(["--json", "--out"])
            .arg(dir.join("out"))
            .args(extra)
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        serde_json::from_slice(&output.stdout).unwrap()
    };
    let report = bake(&[]);
    assert_eq!(report["quality"], "preview");
    assert_eq!(report["atlas"]["texels_per_unit"], 20.0);
    let report = bake(&["--quality", "default", "--texels-per-unit", "30"]);
    assert_eq!(report["quality"], "default", "the command line wins");
    assert_eq!(report["atlas"]["texels_per_unit"], 30.0);

    for (text, names) in [
        ("[bake]\nqualty = \"preview\"\n", "--qualty"),
        ("[bake]\nquality = \"fast\"\n", "'fast'"),
        ("quality = \"preview\"\n", "'quality'"),
        ("[bake\n", "invalid TOML"),
        ("[bake]\nscene = \"x.gltf\"\n", "scene"),
    ] {
        std::fs::write(&settings, text).unwrap();
        let out = dir.join("refused");
        let args = [
            "bake".to_string(),
            scene.to_string_lossy().into_owned(),
            "--out".to_string(),
            out.to_string_lossy().into_owned(),
        ];
        let (code, stderr) = run_kiln(&dir, &args, Duration::from_secs(60));
        assert_eq!(code, Some(2), "{text:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{text:?}: {stderr}");
        assert!(
            stderr.contains("kiln.toml") && stderr.contains(names),
            "{text:?}: {stderr}"
        );
        assert!(!out.exists(), "{text:?}: wrote {}", out.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `kiln render` refuses light maps baked for another version of the scene (here the floor
/// scaled by half, so its chart moved in the atlas) with one line naming the bake's report,
/// instead of reading them with the wrong texels; the unchanged scene renders.
#[test]
fn render_refuses_maps_baked_for_another_atlas() {
    let dir = fresh_dir("changed-scene");
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/data-uri.gltf"),
    )
    .unwrap();
    let scene = dir.join("scene.gltf");
    std::fs::write(&scene, &text).unwrap();
    let kiln = |args: &str| {
        let args: Vec<String> = args.split(' ').map(String::from).collect();
        run_kiln(&dir, &args, Duration::from_secs(120))
    };
    let (code, stderr) =
        kiln("--quiet bake scene.gltf --quality preview --texels-per-unit 20 --out out");
    assert_eq!(code, Some(0), "{stderr}");
    let render =
        "--quiet render scene.gltf --lightmaps out --width 16 --height 16 --spp 1 --out r.png";
    let (code, stderr) = kiln(render);
    assert_eq!(code, Some(0), "{stderr}");

    let mut changed: serde_json::Value = serde_json::from_str(&text).unwrap();
    changed["nodes"][0]["scale"] = serde_json::json!([0.5, 1.0, 0.5]);
    std::fs::write(&scene, changed.to_string()).unwrap();
    let (code, stderr) = kiln(render);
    assert_eq!(code, Some(2), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("report.json") && stderr.contains("bake again"),
        "{stderr}"
    );
}

/// An output folder that cannot be made gets one line that names it once, as the user typed
/// it, with the operating system's reason, and not the temporary folder kiln writes into.
#[test]
fn an_unwritable_output_is_named_once_without_the_temporary_folder() {
    let dir = fresh_dir("unwritable");
    let args: Vec<String> = format!(
        "--quiet bake {} --quality preview --texels-per-unit 20 --out /proc/kiln-nope",
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/data-uri.gltf")
            .display()
    )
    .split(' ')
    .map(String::from)
    .collect();
    let (code, stderr) = run_kiln(&dir, &args, Duration::from_secs(60));
    assert_eq!(code, Some(1), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert_eq!(stderr.matches("/proc/kiln-nope").count(), 1, "{stderr}");
    assert!(
        !stderr.contains(".tmp") && stderr.contains("cannot write: No such file"),
        "{stderr}"
    );
}
