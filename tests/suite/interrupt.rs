//! An interrupted bake (Ctrl-C, SIGTERM) leaves the previous output as it was and no
//! temporary folder behind (only its checkpoint, which `--resume` reads: tests/suite/resume.rs);
//! a folder left by a bake killed outright is removed by the next.

use crate::bake_support::TempDir;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

fn kiln() -> Command {
    Command::new(env!("CARGO_BIN_EXE_kiln"))
}

/// The names in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn interrupted_bakes_leave_the_previous_output_and_nothing_else() {
    let tmp = TempDir::new("interrupt");
    let out = tmp.join("bake");
    let bake = |quality: &str| {
        let mut cmd = kiln();
        cmd.args(["bake", "--quiet", "--quality", quality, "--out"])
            .arg(&out)
            .stderr(Stdio::null());
        cmd
    };
    assert!(bake("preview").status().unwrap().success());
    let report = std::fs::read(out.join("report.json")).unwrap();
    // A bake killed outright (SIGKILL) leaves its temporary folder, named by its pid.
    let stale = tmp.join(".bake.tmp-4000000");
    std::fs::create_dir(&stale).unwrap();
    std::fs::write(stale.join("direct.exr"), b"half written").unwrap();
    for signal in ["-INT", "-TERM"] {
        // A default-quality bake of the Cornell box takes seconds: it is mid-bake when the
        // signal comes.
        let mut child = bake("default").spawn().unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        let sent = Command::new("kill")
            .arg(signal)
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(sent.success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(130), "{signal}: {status:?}");
        // The previous output, and the checkpoint of the tiles the bake finished (for
        // `--resume`), if it got that far.
        let mut left = listing(&tmp.0);
        left.retain(|name| name != ".bake.checkpoint");
        assert_eq!(left, ["bake"], "{signal}: only the previous output is left");
        assert_eq!(std::fs::read(out.join("report.json")).unwrap(), report);
    }
}
