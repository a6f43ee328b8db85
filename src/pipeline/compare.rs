//! `kiln compare DIR`: photon-mapped and radiosity light maps of the same bake, texel by
//! texel: per mesh and per material the mean ratio (photon / radiosity) and the RMS relative
//! difference for direct, indirect and total light; false-colour difference maps in atlas
//! space; the radiosity residual history as a plot; a summary table and `summary.json`.
//!
//! Radiosity models diffuse surfaces only: mirrors and glass are not patches, so their light
//! paths (caustics, light seen in mirrors) are missing from the radiosity maps. The summary
//! says so, and lists the meshes whose materials are specular.

use super::{unwrap, Progress};
use crate::error::{Error, Result};
use crate::lightmap::bake::Component;
use crate::lightmap::AtlasSettings;
use crate::output::{self, RgbaImage};
use crate::scene::Scene;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Running sums of one group's texel comparison.
#[derive(Clone, Copy, Debug, Default)]
struct Accumulator {
    photon: f64,
    radiosity: f64,
    squared_relative: f64,
    texels: usize,
}

impl Accumulator {
    fn add(&mut self, photon: f64, radiosity: f64) {
        self.photon += photon;
        self.radiosity += radiosity;
        let mean = 0.5 * (photon + radiosity);
        if mean > 0.0 {
            self.squared_relative += ((photon - radiosity) / mean).powi(2);
        }
        self.texels += 1;
    }

    fn to_json(self) -> serde_json::Value {
        json!({
            "mean_ratio": if self.radiosity > 0.0 { self.photon / self.radiosity } else { f64::NAN },
            "rms_relative_difference": (self.squared_relative / self.texels.max(1) as f64).sqrt(),
            "texels": self.texels,
        })
    }
}

fn read_report(dir: &Path) -> Result<serde_json::Value> {
    let path = dir.join("report.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| Error::input(&path, format!("cannot read: {e}")))?;
    serde_json::from_str(&text).map_err(|e| Error::input(&path, format!("invalid report: {e}")))
}

fn read_map(dir: &Path, method: &str, c: Component) -> Result<RgbaImage> {
    let path = dir.join(method).join(format!("{}.exr", c.name()));
    if !path.exists() {
        return Err(Error::input(
            &path,
            "missing: bake with --method both to compare photon and radiosity maps",
        ));
    }
    output::read_exr(&path).map_err(|e| Error::input(&path, e.to_string()))
}

/// Compares the photon and radiosity maps in `dir`, writes `dir/compare/`, returns the summary.
pub fn run_compare(dir: &Path, progress: &mut Progress) -> Result<serde_json::Value> {
    let report = read_report(dir)?;
    let source = PathBuf::from(
        report["source"]
            .as_str()
            .ok_or_else(|| Error::input(&dir.join("report.json"), "no source scene"))?,
    );
    let stage = progress.stage("compare", 0);
    let scene = crate::scene::load(&source)?;
    let scene_atlas = unwrap(
        &scene,
        &AtlasSettings {
            texels_per_unit: report["atlas"]["texels_per_unit"].as_f64().unwrap_or(0.0) as f32,
            max_size: report["atlas"]["max_size"].as_u64().unwrap_or(4096) as u32,
            ..AtlasSettings::default()
        },
    )?;
    let layout = scene_atlas.texels(&scene, 1);
    let folder = dir.join("compare");
    std::fs::create_dir_all(&folder).map_err(|e| Error::output(&folder, e))?;

    let mut summary = json!({ "scene": scene.name });
    let mut table = Vec::new();
    for c in Component::ALL {
        let photon = read_map(dir, "photon", c)?;
        let radiosity = read_map(dir, "radiosity", c)?;
        let diff = output::false_colour_relative_difference(&photon, &radiosity)
            .map_err(|e| Error::input(dir, e.to_string()))?;
        let png = folder.join(format!("{}.png", c.name()));
        output::encode_png_srgb8(&png, &diff.image).map_err(|e| Error::output(&png, e))?;
        let (by_mesh, by_material, all) = group_texels(&scene, &layout, &photon, &radiosity);
        let groups = |m: BTreeMap<String, Accumulator>| {
            m.into_iter()
                .map(|(k, a)| (k, a.to_json()))
                .collect::<serde_json::Map<_, _>>()
        };
        table.push((c.name(), all, by_mesh.clone()));
        summary[c.name()] = json!({
            "all": all.to_json(),
            "by_mesh": groups(by_mesh),
            "by_material": groups(by_material),
            "false_colour": png,
        });
    }
    summary["outside_radiosity_model"] = json!(specular_meshes(&scene));
    if let Some(history) = report["radiosity"]["residual_history"].as_array() {
        let values: Vec<f64> = history.iter().filter_map(|v| v.as_f64()).collect();
        let plot = folder.join("radiosity-residual.png");
        write_log_plot(&plot, &values)?;
        summary["radiosity_residual_plot"] = json!(plot);
    }
    let path = folder.join("summary.json");
    output::write_report(&path, &summary).map_err(|e| Error::output(&path, e))?;
    progress.finish(stage);

    println!(
        "{:<24} {:>10} {:>10} {:>10}",
        "photon / radiosity", "direct", "indirect", "total"
    );
    let names: Vec<String> = table[0].2.keys().cloned().collect();
    for name in std::iter::once("all".to_string()).chain(names) {
        let cell = |i: usize| {
            let a = if name == "all" {
                Some(table[i].1)
            } else {
                table[i].2.get(&name).copied()
            };
            // A ratio is shown only where radiosity has light to compare against.
            a.filter(|a| a.radiosity > 0.0)
                .map_or("-".into(), |a| format!("{:.3}", a.photon / a.radiosity))
        };
        println!(
            "{:<24} {:>10} {:>10} {:>10}",
            name,
            cell(0),
            cell(1),
            cell(2)
        );
    }
    let specular = specular_meshes(&scene);
    if !specular.is_empty() {
        println!(
            "note: radiosity does not model mirrors and glass ({}); their caustics and reflections are photon-only",
            specular.join(", ")
        );
    }
    Ok(summary)
}

/// Luminance sums per mesh, per material and overall, over texels covered in both maps.
fn group_texels(
    scene: &Scene,
    layout: &crate::lightmap::TexelLayout,
    photon: &RgbaImage,
    radiosity: &RgbaImage,
) -> (
    BTreeMap<String, Accumulator>,
    BTreeMap<String, Accumulator>,
    Accumulator,
) {
    let lum = |p: [f32; 4]| (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]) as f64;
    let (mut by_mesh, mut by_material, mut all) =
        (BTreeMap::new(), BTreeMap::new(), Accumulator::default());
    let page = (layout.width * layout.height) as usize;
    for i in 0..page.min(photon.pixels.len()) {
        let samples = layout.texel_samples(i);
        let (a, b) = (photon.pixels[i], radiosity.pixels[i]);
        if samples.is_empty() || a[3] <= 0.0 || b[3] <= 0.0 {
            continue;
        }
        let (prim, _) = scene.triangle_vertices(samples[0].triangle);
        let material = &scene.materials[prim.material as usize].name;
        let (pa, pb) = (lum(a), lum(b));
        by_mesh
            .entry(prim.name.clone())
            .or_insert_with(Accumulator::default)
            .add(pa, pb);
        by_material
            .entry(material.clone())
            .or_insert_with(Accumulator::default)
            .add(pa, pb);
        all.add(pa, pb);
    }
    (by_mesh, by_material, all)
}

/// Names of the primitives whose materials have mirror or glass lobes.
fn specular_meshes(scene: &Scene) -> Vec<String> {
    scene
        .primitives
        .iter()
        .filter(|p| {
            scene.materials[p.material as usize]
                .nominal()
                .diffuse_weight()
                < 1.0
        })
        .map(|p| p.name.clone())
        .collect()
}

/// A line plot of log10(value) against index, 640×360, for convergence histories.
fn write_log_plot(path: &Path, values: &[f64]) -> Result<()> {
    let (w, h) = (640u32, 360u32);
    let mut img = RgbaImage {
        width: w,
        height: h,
        pixels: vec![[1.0, 1.0, 1.0, 1.0]; (w * h) as usize],
    };
    let logs: Vec<f64> = values
        .iter()
        .filter(|v| **v > 0.0)
        .map(|v| v.log10())
        .collect();
    if logs.len() >= 2 {
        let (lo, hi) = logs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let span = (hi - lo).max(1e-9);
        let margin = 20.0;
        let to_px = |i: usize, v: f64| {
            let x = margin + (w as f64 - 2.0 * margin) * i as f64 / (logs.len() - 1) as f64;
            let y = margin + (h as f64 - 2.0 * margin) * (hi - v) / span;
            (x, y)
        };
        // Decade grid lines.
        for d in (lo.floor() as i32)..=(hi.ceil() as i32) {
            let (_, y) = to_px(0, d as f64);
            if (0.0..h as f64).contains(&y) {
                for x in 0..w {
                    img.pixels[(y as u32 * w + x) as usize] = [0.85, 0.85, 0.85, 1.0];
                }
            }
        }
        for i in 1..logs.len() {
            let (x0, y0) = to_px(i - 1, logs[i - 1]);
            let (x1, y1) = to_px(i, logs[i]);
            let steps = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
            for s in 0..=steps {
                let t = s as f64 / steps as f64;
                let (x, y) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
                if x >= 0.0 && y >= 0.0 && (x as u32) < w && (y as u32) < h {
                    img.pixels[(y as u32 * w + x as u32) as usize] = [0.1, 0.2, 0.8, 1.0];
                }
            }
        }
    }
    output::encode_png_srgb8(path, &img).map_err(|e| Error::output(path, e))
}
