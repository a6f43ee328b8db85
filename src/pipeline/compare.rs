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
use crate::render::{diffuse_view_hit, lightmap_view, view_camera};
use crate::scene::DirectSampling;
use crate::scene::Scene;
use glam::Vec2;
use rayon::prelude::*;
use serde::Serialize;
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

    fn group(self) -> GroupComparison {
        GroupComparison {
            mean_ratio: (self.radiosity > 0.0).then(|| self.photon / self.radiosity),
            rms_relative_difference: (self.squared_relative / self.texels.max(1) as f64).sqrt(),
            texels: self.texels,
        }
    }
}

/// `compare/summary.json`: photon against radiosity, per light component.
#[derive(Clone, Debug, Serialize)]
pub struct CompareSummary {
    pub scene: String,
    pub direct: ComponentComparison,
    pub indirect: ComponentComparison,
    pub total: ComponentComparison,
    /// Meshes whose mirror or glass materials radiosity does not model.
    pub outside_radiosity_model: Vec<String>,
    /// The SVG plots written (radiosity residual, photon convergence), where the bake has
    /// their numbers.
    pub plots: Vec<PathBuf>,
    /// The photon-convergence study's points, from the bake's report.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub photon_convergence: Option<Vec<ConvergencePoint>>,
}

/// One light component compared in atlas space and seen from the camera.
#[derive(Clone, Debug, Serialize)]
pub struct ComponentComparison {
    /// Over every texel both maps cover (first atlas page).
    pub all: GroupComparison,
    pub by_mesh: BTreeMap<String, GroupComparison>,
    pub by_material: BTreeMap<String, GroupComparison>,
    /// The false-colour difference map in atlas space.
    pub false_colour: PathBuf,
    pub camera: CameraComparison,
}

/// Texels of one group: mean luminance ratio photon / radiosity (absent where radiosity has
/// no light) and the RMS symmetric relative difference per texel.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct GroupComparison {
    pub mean_ratio: Option<f64>,
    pub rms_relative_difference: f64,
    pub texels: usize,
}

/// The two maps seen from the scene's camera.
#[derive(Clone, Debug, Serialize)]
pub struct CameraComparison {
    pub false_colour: PathBuf,
    /// Σ photon / Σ radiosity luminance over the pixels both views cover.
    pub mean_ratio: f64,
    pub mean_relative_difference: f64,
    pub rms_relative_difference: f64,
    pub pixels: usize,
}

/// Compares the photon and radiosity maps in `dir`, writes `dir/compare/`, returns the summary.
pub fn run_compare(dir: &Path, progress: &mut Progress) -> Result<CompareSummary> {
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
    // Written into a temporary folder and renamed into place when complete; the summary names
    // the files where they end up.
    let folder = dir.join("compare");
    let out = OutputDir::create(&folder).map_err(|e| Error::output(&folder, e))?;
    let file = |name: &str| (out.join(name), folder.join(name));
    let inputs = ComparisonInputs {
        dir,
        scene: &scene,
        atlas: &atlas,
        layout: &layout,
        file: &file,
    };

    let mut plots = Vec::new();
    for plot in report.plots() {
        let (path, shown) = file(&format!("{}.svg", plot.name));
        output::write_plot(&path, &plot).map_err(|e| Error::output(&shown, e))?;
        plots.push(shown);
    }
    let summary = CompareSummary {
        scene: scene.name.clone(),
        direct: compare_component(&inputs, Component::Direct)?,
        indirect: compare_component(&inputs, Component::Indirect)?,
        total: compare_component(&inputs, Component::Total)?,
        outside_radiosity_model: specular_meshes(&scene),
        plots,
        photon_convergence: report.photon_convergence.clone(),
    };
    let (path, _) = file("summary.json");
    output::write_report(&path, &summary).map_err(|e| Error::output(&path, e))?;
    out.commit().map_err(|e| Error::output(&folder, e))?;
    report.write_html(dir)?;
    progress.finish(stage);

    print_summary(&summary, progress);
    Ok(summary)
}

/// What every component's comparison reads: the bake, its scene and atlas, and where files go
/// (`file(name)` is the path to write and the path to name in the summary).
struct ComparisonInputs<'a> {
    dir: &'a Path,
    scene: &'a Scene,
    atlas: &'a BakedAtlas,
    layout: &'a crate::lightmap::TexelLayout,
    file: &'a dyn Fn(&str) -> (PathBuf, PathBuf),
}

impl ComparisonInputs<'_> {
    /// The first atlas page of `pixels` (all pages, page after page) as an image.
    fn first_page(&self, pixels: &[[f32; 4]]) -> RgbaImage {
        RgbaImage {
            width: self.atlas.scene_atlas.atlas.width,
            height: self.atlas.scene_atlas.atlas.height,
            pixels: pixels[..self.atlas.page_texels()].to_vec(),
        }
    }
}

/// Photon against radiosity for light component `c`: per group in atlas space, and seen from
/// the camera; writes the two false-colour maps.
fn compare_component(inputs: &ComparisonInputs, c: Component) -> Result<ComponentComparison> {
    let photon_pixels = inputs.atlas.read("photon", c)?;
    let radiosity_pixels = inputs.atlas.read("radiosity", c)?;
    let photon = inputs.first_page(&photon_pixels);
    let radiosity = inputs.first_page(&radiosity_pixels);
    let diff = output::false_colour_relative_difference(&photon, &radiosity)
        .map_err(|e| Error::input(inputs.dir, e.to_string()))?;
    let (png, false_colour) = (inputs.file)(&format!("{}.png", c.name()));
    output::encode_png_srgb8(&png, &diff.image).map_err(|e| Error::output(&png, e))?;
    let (by_mesh, by_material, all) =
        group_texels(inputs.scene, inputs.layout, &photon, &radiosity);
    let groups =
        |m: BTreeMap<String, Accumulator>| m.into_iter().map(|(k, a)| (k, a.group())).collect();

    let views = [
        lightmap_view(
            inputs.scene,
            &inputs.atlas.lookup(photon_pixels),
            VIEW_WIDTH,
        ),
        lightmap_view(
            inputs.scene,
            &inputs.atlas.lookup(radiosity_pixels),
            VIEW_WIDTH,
        ),
    ];
    let diff = output::false_colour_relative_difference(&views[0], &views[1])
        .map_err(|e| Error::input(inputs.dir, e.to_string()))?;
    let (png, camera_false_colour) = (inputs.file)(&format!("camera-{}.png", c.name()));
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
    Ok(ComponentComparison {
        all: all.group(),
        by_mesh: groups(by_mesh),
        by_material: groups(by_material),
        false_colour,
        camera: CameraComparison {
            false_colour: camera_false_colour,
            mean_ratio: sum_photon / sum_radiosity,
            mean_relative_difference: diff.stats.mean,
            rms_relative_difference: diff.stats.rms,
            pixels: diff.stats.compared_texels,
        },
    })
}

/// The comparison as a table on the terminal: mean ratios per mesh and component, the camera
/// views, the photon study, and what radiosity does not model.
fn print_summary(summary: &CompareSummary, progress: &Progress) {
    progress.note(&format!(
        "{:<24} {:>10} {:>10} {:>10}",
        "photon / radiosity", "direct", "indirect", "total"
    ));
    let components = [&summary.direct, &summary.indirect, &summary.total];
    for name in std::iter::once("all").chain(summary.total.by_mesh.keys().map(String::as_str)) {
        let cell = |c: &ComponentComparison| {
            let group = if name == "all" {
                Some(&c.all)
            } else {
                c.by_mesh.get(name)
            };
            // A ratio is shown only where radiosity has light to compare against.
            group
                .and_then(|g| g.mean_ratio)
                .map_or("-".into(), |r| format!("{r:.3}"))
        };
        progress.note(&format!(
            "{:<24} {:>10} {:>10} {:>10}",
            name,
            cell(components[0]),
            cell(components[1]),
            cell(components[2])
        ));
    }
    for (c, comparison) in Component::ALL.iter().zip(components) {
        let camera = &comparison.camera;
        progress.note(&format!(
            "seen from the camera, {:<8}: ratio {:.3}, mean relative difference {:+.4}, \
             RMS {:.4} over {} pixels",
            c.name(),
            camera.mean_ratio,
            camera.mean_relative_difference,
            camera.rms_relative_difference,
            camera.pixels
        ));
    }
    if let Some(points) = &summary.photon_convergence {
        progress.note("photon-map error at the camera's view (indirect, RMS vs radiosity):");
        progress.note(&format!(
            "{:>12} {:>12} {:>12}",
            "photons", "gather", "density"
        ));
        for p in points {
            progress.note(&format!(
                "{:>12} {:>12.4} {:>12.4}",
                p.photons, p.gather_rms, p.density_rms
            ));
        }
    }
    let specular = &summary.outside_radiosity_model;
    if !specular.is_empty() {
        progress.note(&format!(
            "note: radiosity does not model mirrors and glass ({}); their caustics and \
             reflections are photon-only",
            specular.join(", ")
        ));
    }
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

/// Width of the camera views in pixels; the height follows the camera's aspect ratio.
const VIEW_WIDTH: u32 = 512;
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
                maps.precompute_irradiance(scene, 4, &|_| {});
                traced = maps;
                &traced
            };
            let estimator = |indirect| PhotonEstimator {
                scene,
                maps,
                direct: DirectSampling::PUNCTUAL_ONLY,
                gather_rays: gather_rays * STUDY_GATHER_FACTOR,
                indirect,
                directional: false,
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
                    let gathered = gather.smooth_indirect(s, &mut rng).light.irradiance
                        + gather.sharp_indirect(s, &mut rng).irradiance;
                    let density = density.smooth_indirect(s, &mut rng).light.irradiance;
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
