//! `kiln compare DIR`: photon-mapped and radiosity light maps of the same bake, texel by
//! texel: per mesh and per material the mean ratio (photon / radiosity) and the RMS relative
//! difference for direct, indirect and total light; false-colour difference maps in atlas
//! space and seen from the scene's camera; plots of the radiosity residual history and of the
//! photon-map error against photon count; a summary table and `summary.json`.
//!
//! The photon-count study ([`photon_convergence`]) needs the photon maps, so `--method both`
//! runs it during the bake and keeps its figures in `report.json`; `kiln compare` plots them.
//!
//! Radiosity models diffuse surfaces only: mirrors and glass are not patches, so their light
//! paths (caustics, light seen in mirrors) are missing from the radiosity maps. The summary
//! says so, and lists the meshes whose materials are specular.

use super::baked::BakedAtlas;
use super::report::Report;
use super::{PhotonEstimator, PhotonIndirect, Progress};
use crate::error::{Error, Result};
use crate::lightmap::bake::{Component, IrradianceEstimator};
use crate::lightmap::lookup::LightmapLookup;
use crate::lightmap::TexelSample;
use crate::math::rng::Domain;
use crate::math::{Rgb, Rng};
use crate::output::{self, OutputDir, RgbaImage};
use crate::photon::{trace_photons, PhotonMaps, PhotonSettings};
use crate::render::{select_camera, PinholeCamera};
use crate::scene::DirectSampling;
use crate::scene::{Scene, SurfaceHit};
use glam::Vec2;
use rayon::prelude::*;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::Path;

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

/// Compares the photon and radiosity maps in `dir`, writes `dir/compare/`, returns the summary.
pub fn run_compare(dir: &Path, progress: &mut Progress) -> Result<serde_json::Value> {
    let report = Report::read(dir)?;
    let source = report.source.clone();
    let stage = progress.stage("compare", 0);
    let scene = crate::scene::load(&source)?;
    for method in ["photon", "radiosity"] {
        let maps = dir.join(method);
        if !maps.is_dir() {
            return Err(Error::input(
                &maps,
                "missing: bake with --method both to compare photon and radiosity maps",
            ));
        }
    }
    let atlas = BakedAtlas::new(&scene, dir, &report)?;
    let layout = atlas.scene_atlas.texels(&scene, 1, &|_| {});
    let first_page = |pixels: &[[f32; 4]]| RgbaImage {
        width: atlas.scene_atlas.atlas.width,
        height: atlas.scene_atlas.atlas.height,
        pixels: pixels[..atlas.page_texels()].to_vec(),
    };
    // Written into a temporary folder and renamed into place when complete; the summary names
    // the files where they end up.
    let folder = dir.join("compare");
    let out = OutputDir::create(&folder).map_err(|e| Error::output(&folder, e))?;
    let file = |name: &str| (out.join(name), folder.join(name));

    let mut summary = json!({ "scene": scene.name });
    let mut table = Vec::new();
    for c in Component::ALL {
        let photon_pixels = atlas.read("photon", c)?;
        let radiosity_pixels = atlas.read("radiosity", c)?;
        let (photon, radiosity) = (first_page(&photon_pixels), first_page(&radiosity_pixels));
        let diff = output::false_colour_relative_difference(&photon, &radiosity)
            .map_err(|e| Error::input(dir, e.to_string()))?;
        let (png, shown) = file(&format!("{}.png", c.name()));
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
            "false_colour": shown,
        });

        let views = [
            camera_view(&scene, &atlas.lookup(photon_pixels)),
            camera_view(&scene, &atlas.lookup(radiosity_pixels)),
        ];
        let diff = output::false_colour_relative_difference(&views[0], &views[1])
            .map_err(|e| Error::input(dir, e.to_string()))?;
        let (png, shown) = file(&format!("camera-{}.png", c.name()));
        output::encode_png_srgb8(&png, &diff.image).map_err(|e| Error::output(&png, e))?;
        // Σ photon / Σ radiosity luminance over the pixels both views cover: how much
        // brighter the photon map makes the picture.
        let (sum_photon, sum_radiosity) = views[0]
            .pixels
            .iter()
            .zip(&views[1].pixels)
            .filter(|(a, b)| a[3] > 0.0 && b[3] > 0.0)
            .fold((0.0, 0.0), |(x, y), (a, b)| {
                (x + pixel_luminance(a), y + pixel_luminance(b))
            });
        summary[c.name()]["camera"] = json!({
            "false_colour": shown,
            "mean_ratio": sum_photon / sum_radiosity,
            "mean_relative_difference": diff.stats.mean,
            "rms_relative_difference": diff.stats.rms,
            "pixels": diff.stats.compared_texels,
        });
    }
    summary["outside_radiosity_model"] = json!(specular_meshes(&scene));
    if let Some(radiosity) = &report.radiosity {
        let values: Vec<f64> = radiosity
            .solve
            .residual_history
            .iter()
            .map(|&v| f64::from(v))
            .collect();
        let (plot, shown) = file("radiosity-residual.png");
        write_log_plot(&plot, &[(&values, RESIDUAL_COLOUR)])?;
        summary["radiosity_residual_plot"] = json!({
            "plot": shown,
            "plot_axes": "x: solver step (shooting step or iteration); \
                          y: log10 of the residual (grey lines at the decades)",
        });
    }
    if let Some(points) = &report.photon_convergence {
        let gather: Vec<f64> = points.iter().map(|p| p.gather_rms).collect();
        let density: Vec<f64> = points.iter().map(|p| p.density_rms).collect();
        let (plot, shown) = file("photon-convergence.png");
        write_log_plot(
            &plot,
            &[(&gather, GATHER_COLOUR), (&density, DENSITY_COLOUR)],
        )?;
        summary["photon_convergence"] = json!({
            "points": points,
            "plot": shown,
            "plot_axes": "x: photons, doubling from the first point to the bake's count; \
                          y: log10 of the RMS relative difference (grey lines at the decades); \
                          blue: final gather, orange: density estimate",
        });
    }
    let (path, _) = file("summary.json");
    output::write_report(&path, &summary).map_err(|e| Error::output(&path, e))?;
    out.commit().map_err(|e| Error::output(&folder, e))?;
    report.write_html(dir)?;
    progress.finish(stage);

    progress.note(&format!(
        "{:<24} {:>10} {:>10} {:>10}",
        "photon / radiosity", "direct", "indirect", "total"
    ));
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
        progress.note(&format!(
            "{:<24} {:>10} {:>10} {:>10}",
            name,
            cell(0),
            cell(1),
            cell(2)
        ));
    }
    for c in Component::ALL {
        let camera = &summary[c.name()]["camera"];
        progress.note(&format!(
            "seen from the camera, {:<8}: ratio {:.3}, mean relative difference {:+.4}, \
             RMS {:.4} over {} pixels",
            c.name(),
            camera["mean_ratio"].as_f64().unwrap_or(f64::NAN),
            camera["mean_relative_difference"]
                .as_f64()
                .unwrap_or(f64::NAN),
            camera["rms_relative_difference"]
                .as_f64()
                .unwrap_or(f64::NAN),
            camera["pixels"]
        ));
    }
    if let Some(points) = summary["photon_convergence"]["points"].as_array() {
        progress.note("photon-map error at the camera's view (indirect, RMS vs radiosity):");
        progress.note(&format!(
            "{:>12} {:>12} {:>12}",
            "photons", "gather", "density"
        ));
        for p in points {
            progress.note(&format!(
                "{:>12} {:>12.4} {:>12.4}",
                p["photons"].as_u64().unwrap_or(0),
                p["gather_rms"].as_f64().unwrap_or(f64::NAN),
                p["density_rms"].as_f64().unwrap_or(f64::NAN)
            ));
        }
    }
    let specular = specular_meshes(&scene);
    if !specular.is_empty() {
        progress.note(&format!(
            "note: radiosity does not model mirrors and glass ({}); their caustics and \
             reflections are photon-only",
            specular.join(", ")
        ));
    }
    Ok(summary)
}

/// Rec. 709 luminance of an RGBA pixel's colour.
fn pixel_luminance(p: &[f32; 4]) -> f64 {
    Rgb::new(p[0], p[1], p[2]).luminance() as f64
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
        let (pa, pb) = (pixel_luminance(&a), pixel_luminance(&b));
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
pub(super) fn specular_meshes(scene: &Scene) -> Vec<String> {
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

/// Line colours of the plots (display-linear RGB).
const RESIDUAL_COLOUR: [f32; 3] = [0.1, 0.2, 0.8];
const GATHER_COLOUR: [f32; 3] = [0.1, 0.2, 0.8];
const DENSITY_COLOUR: [f32; 3] = [0.9, 0.4, 0.0];

/// A line plot, 640×360, of log10(value) against index for each series (drawn in its colour,
/// non-positive values left out), over horizontal grid lines at the decades. The series share
/// the y axis; the x axis spans the longest series.
fn write_log_plot(path: &Path, series: &[(&[f64], [f32; 3])]) -> Result<()> {
    let (w, h) = (640u32, 360u32);
    let mut img = RgbaImage {
        width: w,
        height: h,
        pixels: vec![[1.0, 1.0, 1.0, 1.0]; (w * h) as usize],
    };
    let logs: Vec<Vec<Option<f64>>> = series
        .iter()
        .map(|(values, _)| {
            values
                .iter()
                .map(|&v| (v > 0.0).then(|| v.log10()))
                .collect()
        })
        .collect();
    let (lo, hi) = logs
        .iter()
        .flatten()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let count = logs.iter().map(Vec::len).max().unwrap_or(0);
    if count >= 2 && lo <= hi {
        let span = (hi - lo).max(1e-9);
        let margin = 20.0;
        let to_px = |i: usize, v: f64| {
            let x = margin + (w as f64 - 2.0 * margin) * i as f64 / (count - 1) as f64;
            let y = margin + (h as f64 - 2.0 * margin) * (hi - v) / span;
            (x, y)
        };
        for d in (lo.floor() as i32)..=(hi.ceil() as i32) {
            let (_, y) = to_px(0, d as f64);
            if (0.0..h as f64).contains(&y) {
                for x in 0..w {
                    img.pixels[(y as u32 * w + x) as usize] = [0.85, 0.85, 0.85, 1.0];
                }
            }
        }
        for (values, (_, [r, g, b])) in logs.iter().zip(series) {
            for i in 1..values.len() {
                let (Some(v0), Some(v1)) = (values[i - 1], values[i]) else {
                    continue;
                };
                let ((x0, y0), (x1, y1)) = (to_px(i - 1, v0), to_px(i, v1));
                let steps = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
                for s in 0..=steps {
                    let t = s as f64 / steps as f64;
                    let (x, y) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
                    for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)] {
                        let (px, py) = (x + dx, y + dy);
                        if px >= 0.0 && py >= 0.0 && (px as u32) < w && (py as u32) < h {
                            img.pixels[(py as u32 * w + px as u32) as usize] = [*r, *g, *b, 1.0];
                        }
                    }
                }
            }
        }
    }
    output::encode_png_srgb8(path, &img).map_err(|e| Error::output(path, e))
}

/// The camera the comparison views use: the scene's first (or the framing camera), as a
/// pinhole `width` pixels wide with the camera's aspect ratio.
fn view_camera(scene: &Scene, width: u32) -> PinholeCamera {
    let camera = select_camera(scene, 0).unwrap_or_else(|_| crate::render::framing_camera(scene));
    let aspect = camera.aspect.unwrap_or(1.0).max(1e-3);
    let height = ((width as f32 / aspect).round() as u32).max(1);
    PinholeCamera::new(&camera, width, height)
}

/// What the camera ray through `film` sees first, if it is the front face of a purely diffuse
/// surface: where light maps of both methods mean the same thing. Mirrors and glass are
/// outside radiosity's model; back faces carry no light map.
fn diffuse_view_hit(scene: &Scene, camera: &PinholeCamera, film: Vec2) -> Option<SurfaceHit> {
    let ray = camera.ray(film);
    let hit = scene.intersect(&ray, f32::INFINITY)?;
    let diffuse_only = scene.surface_material(&hit).diffuse_weight() == 1.0;
    (ray.dir.dot(hit.geometric_normal) < 0.0 && diffuse_only).then_some(hit)
}

/// Width of the camera views in pixels; the height follows the camera's aspect ratio.
const VIEW_WIDTH: u32 = 512;
/// Camera rays per pixel of a view, on a 2×2 grid.
const VIEW_RAYS: u32 = 4;

/// The scene from its camera ([`view_camera`]) with `map`'s irradiance on every diffuse,
/// light-mapped front face, for a false-colour comparison of two maps in the image the user
/// sees. A pixel is uncovered (alpha 0, left out of the comparison) unless all its rays see
/// such a surface ([`diffuse_view_hit`]).
fn camera_view(scene: &Scene, map: &LightmapLookup) -> RgbaImage {
    let camera = view_camera(scene, VIEW_WIDTH);
    let (w, h) = (camera.width(), camera.height());
    let pixels = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let corner = Vec2::new((i % w) as f32, (i / w) as f32);
            let mut sum = Rgb::BLACK;
            for k in 0..VIEW_RAYS {
                let offset = Vec2::new((k % 2) as f32 + 0.5, (k / 2) as f32 + 0.5) * 0.5;
                let hit = diffuse_view_hit(scene, &camera, corner + offset);
                match hit.and_then(|hit| map.irradiance(hit.triangle, hit.b1, hit.b2)) {
                    Some(e) => sum += e,
                    None => return [0.0; 4],
                }
            }
            let e = sum / VIEW_RAYS as f32;
            [e.r, e.g, e.b, 1.0]
        })
        .collect();
    RgbaImage {
        width: w,
        height: h,
        pixels,
    }
}

/// One photon count of the convergence study: RMS symmetric relative difference (as in the
/// rest of the comparison) of the photon estimates of indirect irradiance from the radiosity
/// solution's, over the study's points.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct ConvergencePoint {
    pub photons: u64,
    /// With final gathering (the bake's estimator, caustic map included).
    pub gather_rms: f64,
    /// With the raw density estimate of the global map at the point.
    pub density_rms: f64,
}

/// Width of the grid of camera rays that picks the study's points.
const STUDY_WIDTH: u32 = 24;
/// Photon counts of the study: the bake's count divided by 2^k for k = STUDY_HALVINGS..=0.
const STUDY_HALVINGS: u32 = 5;
/// The study's final gathers use this many times the bake's gather rays, so that the gather's
/// own noise (which the bake's irradiance cache smooths further) does not hide the photons'.
const STUDY_GATHER_FACTOR: u32 = 4;

/// The photon-map error against photon count, where the user looks: at the points a
/// [`STUDY_WIDTH`]-wide grid of camera rays sees on diffuse, light-mapped front faces, the
/// photon estimates of indirect irradiance from maps of the bake's count and of 1/2, 1/4, ...,
/// 1/32 of it (traced with `settings`' seed) are compared with the radiosity light map
/// `radiosity` (the independent solution: the error levels off where the two methods' own
/// biases meet). `full` are the bake's maps, with precomputed irradiance; the others are traced
/// here.
pub fn photon_convergence(
    scene: &Scene,
    full: &PhotonMaps,
    settings: &PhotonSettings,
    gather_rays: u32,
    radiosity: &LightmapLookup,
) -> Vec<ConvergencePoint> {
    let camera = view_camera(scene, STUDY_WIDTH);
    let points: Vec<(TexelSample, f32)> = (0..camera.width() * camera.height())
        .filter_map(|i| {
            let film = Vec2::new((i % camera.width()) as f32, (i / camera.width()) as f32) + 0.5;
            let hit = diffuse_view_hit(scene, &camera, film)?;
            let reference = radiosity
                .irradiance(hit.triangle, hit.b1, hit.b2)?
                .luminance();
            let sample = TexelSample {
                position: hit.position.p,
                normal: hit.shading_normal,
                geometric_normal: hit.geometric_normal,
                triangle: hit.triangle,
                weight: 1.0,
            };
            (reference > 0.0).then_some((sample, reference))
        })
        .collect();
    (0..=STUDY_HALVINGS)
        .rev()
        .map(|k| {
            let photons = settings.photons >> k;
            let traced;
            let maps = if k == 0 {
                full
            } else {
                let mut maps = trace_photons(
                    scene,
                    &PhotonSettings {
                        photons,
                        ..settings.clone()
                    },
                    &|_| {},
                );
                maps.precompute_irradiance(4, &|_| {});
                traced = maps;
                &traced
            };
            let estimator = |indirect| PhotonEstimator {
                scene,
                maps,
                direct: DirectSampling::PUNCTUAL_ONLY,
                gather_rays: gather_rays * STUDY_GATHER_FACTOR,
                indirect,
            };
            let (gather, density) = (
                estimator(PhotonIndirect::Gather),
                estimator(PhotonIndirect::Photons),
            );
            let squares: Vec<(f64, f64)> = points
                .par_iter()
                .enumerate()
                .map(|(i, (s, reference))| {
                    let mut rng = Rng::new(settings.seed, Domain::Texel, i as u64);
                    let gathered = gather.smooth_indirect(s, &mut rng).irradiance
                        + gather.sharp_indirect(s, &mut rng);
                    let density = density.smooth_indirect(s, &mut rng).irradiance;
                    let relative = |e: Rgb| {
                        output::symmetric_relative_difference(e.luminance(), *reference) as f64
                    };
                    (relative(gathered).powi(2), relative(density).powi(2))
                })
                .collect();
            let n = points.len().max(1) as f64;
            let (g, d) = squares
                .iter()
                .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x, b + y));
            ConvergencePoint {
                photons,
                gather_rms: (g / n).sqrt(),
                density_rms: (d / n).sqrt(),
            }
        })
        .collect()
}
