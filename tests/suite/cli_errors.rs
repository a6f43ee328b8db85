//! The `kiln` binary on bad flags and on outputs that would replace the user's data: each case
//! runs in a fresh folder and must exit with code 2, print one line naming the flag (no panic),
//! and leave the folder as it was: no output, the user's files untouched.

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
        case(bake("--threads 100000"), "--threads"),
        case(bake("--threads 0"), "--threads"),
        case(render("--width 100000 --height 100000"), "--width"),
        case(render("--width 0"), "--width"),
        case(render("--height 0"), "--height"),
        case(render("--width 16384 --height 16384"), "--width"),
        case(render("--spp 0"), "--spp"),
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
    ]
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
        let lines: Vec<&str> = stderr.lines().collect();
        let mut wrong = Vec::new();
        if code != Some(2) {
            wrong.push(format!("exit code {code:?}, not 2"));
        }
        if lines.len() != 1 {
            wrong.push(format!("{} lines on stderr, not 1", lines.len()));
        }
        if !stderr.contains(case.flag) {
            wrong.push(format!("message does not name {}", case.flag));
        }
        if stderr.contains("panicked") {
            wrong.push("panicked".to_string());
        }
        if snapshot(&dir) != before {
            wrong.push("the folder changed".to_string());
        }
        if !wrong.is_empty() {
            let last = lines.last().copied().unwrap_or("");
            failures.push(format!(
                "`kiln {}`: {} ({last})",
                case.args,
                wrong.join("; ")
            ));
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
