//! Memory guards: `--max-memory` sizes, the estimate against the measured peak, and how soon
//! a bake over the limit is refused.

use kiln::pipeline::memory::parse_size;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

fn cornell() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/cornell-box.gltf")
        .to_string_lossy()
        .into_owned()
}

#[test]
fn sizes_take_binary_units_and_refuse_nonsense() {
    let gib = 1u64 << 30;
    for (text, bytes) in [
        ("1", 1),
        ("1000000", 1_000_000),
        ("512M", 512 << 20),
        ("512mb", 512 << 20),
        ("8G", 8 * gib),
        ("1.5GiB", 3 * gib / 2),
        ("2 T", 2 << 40),
        ("64k", 64 << 10),
        ("100B", 100),
    ] {
        assert_eq!(parse_size(text), Ok(bytes), "{text}");
    }
    for text in [
        "", "0", "0G", "-1", "-1G", "NaN", "inf", "1e400", "lots", "12Q", "G", "0.1", "1..5G",
    ] {
        assert!(parse_size(text).is_err(), "{text} was taken");
    }
}

/// The estimate of a small bake lies within a sane factor of the peak it measures (both from
/// report.json, so no timing is involved). The shipped scenes' table in BENCHMARKS.md holds
/// the 10% figures; the factor here leaves room for the allocator on a busy machine.
#[test]
fn the_estimate_is_near_the_peak_of_a_small_bake() {
    let out = std::env::temp_dir().join(format!("kiln-memory-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_kiln"))
        .args([
            "--quiet",
            "bake",
            &cornell(),
            "--quality",
            "preview",
            "--force",
        ])
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let estimate = report["memory_estimate_mib"].as_f64().unwrap();
    let peak = report["peak_memory_mib"].as_f64().unwrap();
    let phases = report["memory_estimate"]["phases"].as_array().unwrap();
    assert!(
        phases.iter().any(|p| p["name"] == "light map"),
        "{phases:?}"
    );
    assert!(report["max_memory_mib"].as_f64().unwrap() > estimate);
    if peak > 0.0 {
        let ratio = peak / estimate;
        assert!(
            (0.67..1.5).contains(&ratio),
            "peak {peak:.1} MiB against an estimate of {estimate:.1} MiB"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// A bake over the limit is refused right after loading, long before the texels: the Cornell
/// box's refusal takes about 0.1 s (the bound leaves room for a loaded machine).
#[test]
fn a_bake_over_the_limit_is_refused_at_once() {
    let out = std::env::temp_dir().join(format!("kiln-memory-refused-{}", std::process::id()));
    let started = Instant::now();
    let output = Command::new(env!("CARGO_BIN_EXE_kiln"))
        .args(["bake", &cornell(), "--max-memory", "30M"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let elapsed = started.elapsed();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    for says in ["--max-memory", "30 MiB", "estimated", "lower --"] {
        assert!(stderr.contains(says), "no `{says}` in: {stderr}");
    }
    assert!(!out.exists(), "{} was written", out.display());
    assert!(
        elapsed < Duration::from_secs(3),
        "refused after {elapsed:?}"
    );
}
