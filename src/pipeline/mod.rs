//! The one place the stages are wired together: `kiln bake` runs
//! load → atlas → texels → photons and/or radiosity → light maps → (with `--probes`) light
//! probes → output, each stage with a progress bar, its time and peak memory in the report.

mod baked;
mod compare;
mod estimators;
mod progress;
mod render;
mod settings;
mod unwrap;

pub use baked::load_lightmap;
pub use compare::run_compare;
pub use estimators::{sample_position, PhotonEstimator, PhotonIndirect, RadiosityEstimator};
pub use progress::{peak_memory_mib, Progress, Stage, StageTiming};
pub use render::{compare_images, run_render, CameraChoice, RenderIndirect, RenderOptions};
pub use settings::{
    max_photons, max_threads, memory_limit_bytes, validate_for_scene, validate_threads,
};
pub use unwrap::{unwrap, SceneAtlas};

use crate::error::{Error, Result};
use crate::lightmap::bake::{bake, BakeSettings, BakeStats, Component, Lightmap};
use crate::lightmap::lookup::LightmapLookup;
use crate::lightmap::quality::{MapQuality, SeamTriangle};
use crate::lightmap::{AtlasSettings, DEFAULT_TEXELS_PER_UNIT};
use crate::math::Rgb;
use crate::output::{self, LightmapEncoding, OutputDir, RgbaImage};
use crate::photon::{trace_photons, PhotonSettings};
use crate::probe::{ProbeFile, ProbeSettings};
use crate::radiosity::{FormFactorMethod, RadiositySettings, Solver};
use crate::scene::{DirectSampling, Scene};
use rayon::prelude::*;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Probe candidates at most when `--max-probes` is not given: the Cornell box takes 2829.
pub const DEFAULT_MAX_PROBES: u32 = 4096;

/// Which global-illumination method fills the light maps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Photon,
    Radiosity,
    Both,
}

/// Preset effort levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Quality {
    Preview,
    Default,
    Production,
}

/// The numbers a quality preset stands for.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct QualitySettings {
    pub photons: u64,
    /// Final-gather rays per irradiance-cache record.
    pub gather_rays: u32,
    /// Direct light from area lights per texel sample: shadow rays per round, their cap in
    /// penumbrae and the error target.
    pub direct: DirectSampling,
    /// Sample points per partly covered texel.
    pub samples_per_texel: u32,
    /// Texels between irradiance-cache seeds.
    pub cache_spacing: u32,
    /// Most texels of surface the default density gives a scene: larger scenes get a
    /// proportionally lower density (see [`default_density`]).
    pub texel_budget: f64,
    /// Sphere rays per light probe (`--probes`).
    pub probe_rays: u32,
}

impl Quality {
    pub fn settings(self) -> QualitySettings {
        match self {
            Quality::Preview => QualitySettings {
                photons: 200_000,
                gather_rays: 64,
                direct: DirectSampling {
                    shadow_rays: 2,
                    max_shadow_rays: 16,
                    target_error: 0.05,
                },
                samples_per_texel: 2,
                cache_spacing: 4,
                texel_budget: 1.0e6,
                probe_rays: 256,
            },
            Quality::Default => QualitySettings {
                photons: 300_000,
                gather_rays: 256,
                direct: DirectSampling {
                    shadow_rays: 8,
                    max_shadow_rays: 128,
                    target_error: 0.02,
                },
                samples_per_texel: 4,
                cache_spacing: 4,
                texel_budget: 4.0e6,
                probe_rays: 1024,
            },
            Quality::Production => QualitySettings {
                photons: 2_000_000,
                gather_rays: 1024,
                direct: DirectSampling {
                    shadow_rays: 32,
                    max_shadow_rays: 512,
                    target_error: 0.01,
                },
                samples_per_texel: 8,
                cache_spacing: 2,
                texel_budget: 16.0e6,
                probe_rays: 4096,
            },
        }
    }
}

/// Everything `kiln bake` is asked to do.
#[derive(Clone, Debug)]
pub struct BakeOptions {
    pub scene: PathBuf,
    /// Output folder; `baked/<scene name>/` when `None`.
    pub out: Option<PathBuf>,
    pub method: Method,
    pub quality: Quality,
    /// Overrides the preset's photon count.
    pub photons: Option<u64>,
    /// Light-map density in texels per metre; `None`: [`DEFAULT_TEXELS_PER_UNIT`], lowered
    /// for large scenes so the atlas holds at most the quality's texel budget.
    pub texels_per_unit: Option<f32>,
    pub max_atlas: u32,
    pub seed: u64,
    pub indirect: PhotonIndirect,
    /// Radiosity patch size (m) and hemicube resolution (cells per side).
    pub patch_size: f32,
    pub hemicube: usize,
    /// Radiosity form factors, solver and its stopping residual.
    pub form_factors: FormFactorMethod,
    pub solver: Solver,
    pub tolerance: f32,
    /// Add shooting's ambient term (the light still unshot) to the radiosity indirect map,
    /// for a preview of a solve stopped early by a loose tolerance.
    pub ambient: bool,
    /// Replace whatever lies at the output folder, also what kiln did not write.
    pub force: bool,
    /// How scene.glb stores the light-map pages.
    pub glb_encoding: LightmapEncoding,
    /// Also bake L2 SH light probes into `probes.json`.
    pub probes: bool,
    /// Most probe candidates (`--max-probes`).
    pub max_probes: u32,
}

impl BakeOptions {
    /// The defaults for baking `scene`.
    pub fn new(scene: PathBuf) -> BakeOptions {
        let radiosity = RadiositySettings::default();
        BakeOptions {
            scene,
            out: None,
            method: Method::Photon,
            quality: Quality::Default,
            photons: None,
            texels_per_unit: None,
            max_atlas: 4096,
            seed: 1,
            indirect: PhotonIndirect::Gather,
            patch_size: radiosity.patch_size,
            hemicube: radiosity.hemicube_resolution,
            form_factors: radiosity.form_factors,
            solver: radiosity.solver,
            tolerance: radiosity.tolerance,
            ambient: radiosity.ambient,
            force: false,
            glb_encoding: LightmapEncoding::default(),
            probes: false,
            max_probes: DEFAULT_MAX_PROBES,
        }
    }

    /// The output folder: `out`, or `baked/<scene name>/`.
    pub fn out_dir(&self) -> PathBuf {
        self.out
            .clone()
            .unwrap_or_else(|| default_out_dir(&self.scene))
    }
}

/// [`DEFAULT_TEXELS_PER_UNIT`], or less where the scene's surface would exceed `budget` texels
/// at that density: a room or a street then bakes in the time and memory of a few million
/// texels (the Cornell box's 2 m² takes 175 k texels at the default density; a 280 m² room
/// would take 25 M).
pub fn default_density(scene: &Scene, budget: f64) -> f32 {
    let area: f64 = scene.triangles.iter().map(|t| t.area() as f64).sum();
    let at_default = area * (DEFAULT_TEXELS_PER_UNIT as f64).powi(2);
    if at_default <= budget {
        DEFAULT_TEXELS_PER_UNIT
    } else {
        (budget / area).sqrt() as f32
    }
}

/// The output folder for `scene` when none is given: `baked/<file stem>/`.
pub fn default_out_dir(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
    Path::new("baked").join(stem)
}

/// What a finished bake produced.
pub struct Baked {
    pub out: PathBuf,
    pub report: serde_json::Value,
}

/// Runs `kiln bake`: checks the settings ([`BakeOptions::validate`], and
/// [`validate_for_scene`] once the scene is loaded) before anything is written.
pub fn run_bake(opts: &BakeOptions, progress: &mut Progress) -> Result<Baked> {
    opts.validate()?;
    let q = opts.quality.settings();
    let out = opts.out_dir();

    let stage = progress.stage("load", 0);
    let scene = crate::scene::load(&opts.scene)?;
    if scene.lights.is_empty() {
        return Err(Error::input(
            &opts.scene,
            "the scene has no light (no punctual light, no emissive material): nothing to bake",
        ));
    }
    // Before the stage's line, so that a bad setting prints one line.
    validate_for_scene(opts, &scene)?;
    progress.finish(stage);
    for w in &scene.warnings {
        progress.note(&format!("warning: {}: {w}", opts.scene.display()));
    }
    let dir = OutputDir::create(&out).map_err(|e| Error::output(&out, e))?;

    let texels_per_unit = opts
        .texels_per_unit
        .unwrap_or_else(|| default_density(&scene, q.texel_budget));
    if texels_per_unit < DEFAULT_TEXELS_PER_UNIT && opts.texels_per_unit.is_none() {
        progress.note(&format!(
            "large scene: light-map density lowered to {texels_per_unit:.3} texels/m \
             (at most {:.0} M texels of surface at this quality; set --texels-per-unit to \
             override)",
            q.texel_budget / 1e6
        ));
    }
    let stage = progress.stage("atlas", 0);
    let atlas_settings = AtlasSettings {
        texels_per_unit,
        max_size: opts.max_atlas,
        ..AtlasSettings::default()
    };
    let scene_atlas = unwrap(&scene, &atlas_settings)?;
    progress.finish(stage);
    let stage = progress.stage("texels", 1000);
    let layout = scene_atlas.texels(&scene, q.samples_per_texel, &stage.fraction());
    progress.finish(stage);
    let covered = layout.covered_count() as u64;
    let bake_settings = BakeSettings {
        seed: opts.seed,
        cache_spacing: q.cache_spacing,
        ..BakeSettings::default()
    };

    let mut report = json!({
        "scene": scene.name,
        "source": std::fs::canonicalize(&opts.scene).unwrap_or_else(|_| opts.scene.clone()),
        "seed": opts.seed,
        "method": opts.method,
        "quality": opts.quality,
        "settings": q,
        "atlas": {
            "width": scene_atlas.atlas.width,
            "height": scene_atlas.atlas.height,
            "pages": scene_atlas.atlas.pages,
            "texels_per_unit": texels_per_unit,
            "max_size": opts.max_atlas,
            "covered_texels": covered,
            "coverage": covered as f64 / layout.texel_count().max(1) as f64,
            "samples": layout.samples.len(),
        },
        "triangles": scene.triangles.len(),
        "warnings": scene.warnings,
    });
    let mut maps_written: Vec<(&str, Lightmap)> = Vec::new();
    let photon_settings = PhotonSettings {
        photons: opts.photons.unwrap_or(q.photons),
        seed: opts.seed,
        ..PhotonSettings::default()
    };
    let mut photon_maps = None;

    if matches!(opts.method, Method::Photon | Method::Both) {
        let photons = photon_settings.photons;
        let stage = progress.stage("photons", photons);
        let counter = stage.counter();
        let mut maps = trace_photons(&scene, &photon_settings, &counter);
        drop(counter);
        progress.finish(stage);
        if opts.indirect == PhotonIndirect::Gather {
            let stage = progress.stage("irradiance", 1000);
            maps.precompute_irradiance(4, &stage.fraction());
            progress.finish(stage);
        }
        // Each of the bake's two half-bakes gathers half the rays; direct light is cheap and
        // sampled to its error target in each.
        let estimator = PhotonEstimator {
            scene: &scene,
            maps: &maps,
            direct: q.direct,
            gather_rays: q.gather_rays.div_ceil(2),
            indirect: opts.indirect,
        };
        let stage = progress.stage("light map", covered);
        let counter = stage.counter();
        let (mut lightmap, stats) = bake(&layout, &estimator, &bake_settings, &counter);
        drop(counter);
        progress.finish(stage);
        let non_finite = drop_non_finite(&mut lightmap, "photon", progress);
        let quality = map_quality(&scene, &scene_atlas, &layout, &lightmap, &atlas_settings);
        progress.note(&quality_line("photon", &quality));
        report["photon"] = json!({
            "map_quality": quality,
            "photons": maps.stats,
            "energy_imbalance": maps.stats.energy_imbalance(),
            "photon_bytes": std::mem::size_of::<crate::photon::Photon>(),
            "global_map_bytes": maps.global.memory_bytes(),
            "caustic_map_bytes": maps.caustic.memory_bytes(),
            "bake": stats,
            "indirect": opts.indirect,
            "non_finite_texels": non_finite,
        });
        maps_written.push(("photon", lightmap));
        photon_maps = Some(maps);
    }

    if matches!(opts.method, Method::Radiosity | Method::Both) {
        let (mut lightmap, stats, radiosity_report) =
            radiosity_lightmap(&scene, &layout, opts, &bake_settings, progress)?;
        let non_finite = drop_non_finite(&mut lightmap, "radiosity", progress);
        let quality = map_quality(&scene, &scene_atlas, &layout, &lightmap, &atlas_settings);
        report["radiosity"] = radiosity_report;
        report["radiosity"]["non_finite_texels"] = json!(non_finite);
        report["radiosity"]["map_quality"] = json!(quality);
        report["radiosity"]["bake"] = json!(stats);
        maps_written.push(("radiosity", lightmap));
    }
    if let (Some(maps), [_, (_, radiosity)]) = (&photon_maps, &maps_written[..]) {
        if opts.indirect == PhotonIndirect::Gather {
            let stage = progress.stage("photon study", 0);
            let reference = LightmapLookup::new(
                radiosity.width,
                radiosity.height,
                radiosity.rgba(Component::Indirect, atlas_settings.padding),
                scene_atlas.triangle_uvs(&scene),
            );
            let points = compare::photon_convergence(
                &scene,
                maps,
                &photon_settings,
                q.gather_rays,
                &reference,
            );
            progress.finish(stage);
            report["photon_convergence"] = json!(points);
        }
    }
    drop(photon_maps);

    // Probes read the light map the .glb carries: photon mapping's, else radiosity's.
    let probe_file = if opts.probes {
        let (_, map) = &maps_written[0];
        let lookup = LightmapLookup::new(
            map.width,
            map.height,
            map.rgba(Component::Total, atlas_settings.padding),
            scene_atlas.triangle_uvs(&scene),
        );
        let settings = ProbeSettings {
            max_probes: opts.max_probes,
            rays: q.probe_rays,
        };
        let (file, probe_report) = bake_probes(&scene, &lookup, &settings, opts.seed, progress);
        report["probes"] = probe_report;
        Some(file)
    } else {
        None
    };

    // Progress in files: per method and page three EXRs, a PNG and the noise EXR; the .glb.
    let files: u64 = maps_written
        .iter()
        .map(|(_, map)| u64::from(map.pages) * LIGHTMAP_FILES_PER_PAGE)
        .sum::<u64>()
        + 1;
    let stage = progress.stage("output", files);
    let written = stage.counter();
    for (method, lightmap) in &maps_written {
        write_lightmaps(&dir, method, lightmap, atlas_settings.padding, &written)?;
    }
    // The .glb carries the photon map when there is one (the radiosity one otherwise), every
    // page of it.
    let (_, glb_map) = &maps_written[0];
    let pages = page_images(glb_map, Component::Total, atlas_settings.padding);
    let glb_path = dir.join("scene.glb");
    let glb = output::write_lightmapped_glb(
        &scene.source,
        &scene_atlas.lightmapped_primitives(&scene),
        &pages,
        opts.glb_encoding,
        &glb_path,
    )
    .map_err(|e| Error::output(&glb_path, e))?;
    written(1);
    drop(written);
    report["glb"] = json!({ "lightmap_intensity": glb.lightmap_intensity, "encoding": opts.glb_encoding, "bytes": glb.byte_length });
    if let Some(file) = &probe_file {
        let path = dir.join("probes.json");
        output::write_report(&path, file).map_err(|e| Error::output(&path, e))?;
    }
    progress.finish(stage);
    report["stages"] = json!(progress.timings);
    report["seconds"] = json!(progress.timings.iter().map(|t| t.seconds).sum::<f64>());
    report["peak_memory_mib"] = json!(peak_memory_mib());
    let report_path = dir.join("report.json");
    output::write_report(&report_path, &report).map_err(|e| Error::output(&report_path, e))?;
    output::write_report_html(dir.path(), &report)
        .map_err(|e| Error::output(&dir.join("report.html"), e))?;
    let out = dir.commit().map_err(|e| Error::output(&out, e))?;
    if opts.method == Method::Both {
        run_compare(&out, progress)?;
    }
    Ok(Baked { out, report })
}

/// Places and bakes the light probes of `scene` from its total light map `lookup` (stages
/// "probe place" and "probes"): the file to write and the report's "probes" entry.
fn bake_probes(
    scene: &Scene,
    lookup: &LightmapLookup,
    settings: &ProbeSettings,
    seed: u64,
    progress: &mut Progress,
) -> (ProbeFile, serde_json::Value) {
    let stage = progress.stage("probe place", 0);
    let placement = crate::probe::place(scene, settings, seed);
    progress.finish(stage);
    let stage = progress.stage("probes", placement.positions.len() as u64);
    let counter = stage.counter();
    let baked = crate::probe::bake_probes(
        scene,
        lookup,
        &placement.positions,
        settings,
        seed,
        &counter,
    );
    drop(counter);
    let seconds = progress.finish(stage);
    progress.note(&format!(
        "{} light probes ({} candidates, {} inside solids dropped, {} refinement levels), \
         {:.2} Mrays/s",
        baked.probes.len(),
        placement.candidates,
        placement.inside_solids,
        placement.levels,
        baked.rays as f64 / seconds.max(1e-9) / 1e6
    ));
    let report = json!({
        "settings": settings,
        "count": baked.probes.len(),
        "candidates": placement.candidates,
        "inside_solids": placement.inside_solids,
        "levels": placement.levels,
        "rays_per_probe": baked.rays_per_probe,
        "rays": baked.rays,
    });
    (ProbeFile::new(&baked), report)
}

/// Writes as black the texels of `map` whose direct or indirect irradiance or noise is not
/// finite, with a warning, so that no output file holds NaN or Inf; returns how many there
/// were. Loading refuses non-finite inputs, so this is the last guard, not the cure.
fn drop_non_finite(map: &mut Lightmap, method: &str, progress: &Progress) -> usize {
    let mut dropped = 0;
    for ((direct, indirect), noise) in map
        .direct
        .iter_mut()
        .zip(&mut map.indirect)
        .zip(&mut map.noise)
    {
        if !(direct.is_finite() && indirect.is_finite() && noise.is_finite()) {
            (*direct, *indirect, *noise) = (Rgb::BLACK, Rgb::BLACK, 0.0);
            dropped += 1;
        }
    }
    if dropped > 0 {
        progress.note(&format!(
            "warning: {method}: {dropped} texels had non-finite irradiance; written as black"
        ));
    }
    dropped
}

/// The map-quality figures of a baked light map ([`crate::lightmap::quality`]).
fn map_quality(
    scene: &Scene,
    scene_atlas: &SceneAtlas,
    layout: &crate::lightmap::TexelLayout,
    map: &Lightmap,
    atlas: &AtlasSettings,
) -> MapQuality {
    let triangles: Vec<Option<SeamTriangle>> = scene_atlas
        .triangle_uvs(scene)
        .into_iter()
        .zip(&scene.triangles)
        .map(|(uv, t)| {
            uv.map(|uv| SeamTriangle {
                corners: [t.v0, t.v1, t.v2],
                uv,
            })
        })
        .collect();
    crate::lightmap::quality::measure(map, &triangles, atlas.padding, layout.leak_candidates)
}

/// The map-quality figures as one terminal line.
fn quality_line(method: &str, q: &MapQuality) -> String {
    format!(
        "{method} map quality: noise median {:.2}% p95 {:.2}%; {} of {} chart-edge rows depart \
         from their neighbours (worst {:.1}%); {} seam edges, discontinuity {:.2}%; {} leak \
         candidates",
        100.0 * q.noise_median,
        100.0 * q.noise_p95,
        q.edge_rows_departing,
        q.edge_rows,
        100.0 * q.edge_worst_departure,
        q.seam_edges,
        100.0 * q.seam_discontinuity,
        q.leak_candidates
    )
}

/// Fills the atlas from a radiosity solution of the scene.
fn radiosity_lightmap(
    scene: &Scene,
    layout: &crate::lightmap::TexelLayout,
    opts: &BakeOptions,
    bake_settings: &BakeSettings,
    progress: &mut Progress,
) -> Result<(Lightmap, BakeStats, serde_json::Value)> {
    let settings = RadiositySettings {
        seed: bake_settings.seed,
        patch_size: opts.patch_size,
        hemicube_resolution: opts.hemicube,
        form_factors: opts.form_factors,
        solver: opts.solver,
        tolerance: opts.tolerance,
        ambient: opts.ambient,
        ..RadiositySettings::default()
    };
    // Progress in thousandths of the way, in log residual, to the tolerance.
    let stage = progress.stage("radiosity", 1000);
    let solution = crate::radiosity::solve(scene, &settings, &stage.fraction())
        .map_err(|e| Error::input(&scene.source, format!("radiosity: {e}")))?;
    progress.finish(stage);
    let stage = progress.stage("rad. map", layout.covered_count() as u64);
    let counter = stage.counter();
    let (lightmap, stats) = bake(
        layout,
        &RadiosityEstimator {
            scene,
            solution: &solution,
        },
        bake_settings,
        &counter,
    );
    drop(counter);
    progress.finish(stage);
    let mut report = json!(solution.stats);
    report["texels_per_patch"] = texels_per_patch(scene, layout, &solution.patches);
    let specular = compare::specular_meshes(scene);
    if !specular.is_empty() {
        let note = format!(
            "outside radiosity's model: mirror and glass surfaces ({}) are not patches, only \
             occluders; their reflections, refractions and caustics are missing from the \
             radiosity maps",
            specular.join(", ")
        );
        progress.note(&format!("note: {note}"));
        report["outside_model"] = json!(note);
    }
    Ok((lightmap, stats, report))
}

/// How many atlas texels each patch covers (those with a sample on its front face), as
/// statistics for the report: texels per patch (min, mean, max) and the patches no texel
/// samples, which the light map cannot show (patches much smaller than texels).
fn texels_per_patch(
    scene: &Scene,
    layout: &crate::lightmap::TexelLayout,
    patches: &crate::radiosity::PatchSet,
) -> serde_json::Value {
    let mut count = vec![0usize; patches.len()];
    let mut last_texel = vec![usize::MAX; patches.len()];
    for t in 0..layout.texel_count() {
        for s in layout.texel_samples(t) {
            let (b1, b2) = scene.triangles[s.triangle as usize].barycentrics(s.position);
            if let Some(k) = patches.front_patch_at(s.triangle, b1, b2) {
                let k = k as usize;
                if last_texel[k] != t {
                    last_texel[k] = t;
                    count[k] += 1;
                }
            }
        }
    }
    json!({
        "min": count.iter().min().copied().unwrap_or(0),
        "mean": count.iter().sum::<usize>() as f64 / count.len().max(1) as f64,
        "max": count.iter().max().copied().unwrap_or(0),
        "patches_without_texels": count.iter().filter(|&&c| c == 0).count(),
    })
}

/// Every page of one component, page after page, as images.
pub fn page_images(map: &Lightmap, c: Component, padding: u32) -> Vec<RgbaImage> {
    let n = (map.width * map.height) as usize;
    map.rgba(c, padding)
        .chunks_exact(n)
        .map(|pixels| RgbaImage {
            width: map.width,
            height: map.height,
            pixels: pixels.to_vec(),
        })
        .collect()
}

/// Files [`write_lightmaps`] writes per atlas page: three EXRs, the PNG preview, noise.exr.
const LIGHTMAP_FILES_PER_PAGE: u64 = 5;

/// `DIR/<method>/{direct,indirect,total}.exr` (with `-<page>` for pages after the first), the
/// tone-mapped `total.png` preview, and `noise.exr`: each texel's relative noise in total
/// light, |A − B|/(A + B) of its two half-bakes, in every channel. The files are written in
/// parallel, one component's pages at a time; `written` counts them.
fn write_lightmaps(
    dir: &OutputDir,
    method: &str,
    map: &Lightmap,
    padding: u32,
    written: &(dyn Fn(u64) + Sync),
) -> Result<()> {
    let folder = dir.join(method);
    std::fs::create_dir_all(&folder).map_err(|e| Error::output(&folder, e))?;
    let suffix = |page: usize| {
        if page == 0 {
            String::new()
        } else {
            format!("-{page}")
        }
    };
    for c in Component::ALL {
        page_images(map, c, padding)
            .par_iter()
            .enumerate()
            .try_for_each(|(page, img)| {
                let path = folder.join(format!("{}{}.exr", c.name(), suffix(page)));
                output::write_exr(&path, img).map_err(|e| Error::output(&path, e))?;
                written(1);
                if c == Component::Total {
                    let png = folder.join(format!("total{}.png", suffix(page)));
                    output::write_png_preview(&png, img, output::auto_exposure(img))
                        .map_err(|e| Error::output(&png, e))?;
                    written(1);
                }
                Ok::<(), Error>(())
            })?;
    }
    let n = (map.width * map.height) as usize;
    (0..map.pages as usize)
        .into_par_iter()
        .try_for_each(|page| {
            let noise = RgbaImage {
                width: map.width,
                height: map.height,
                pixels: (page * n..(page + 1) * n)
                    .map(|i| {
                        let v = map.noise[i];
                        [v, v, v, if map.covered[i] { 1.0 } else { 0.0 }]
                    })
                    .collect(),
            };
            let path = folder.join(format!("noise{}.exr", suffix(page)));
            output::write_exr(&path, &noise).map_err(|e| Error::output(&path, e))?;
            written(1);
            Ok(())
        })
}
