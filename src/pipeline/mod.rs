//! The one place the stages are wired together: `kiln bake` runs
//! load → atlas → texels → photons and/or radiosity → light maps → (with `--probes`) light
//! probes → output, each stage with a progress bar, its time and peak memory in the report.

mod baked;
mod checkpoint;
mod compare;
mod estimators;
pub mod memory;
mod progress;
mod render;
mod report;
mod settings;
mod unwrap;

pub use baked::load_lightmap;
pub use checkpoint::{checkpoint_folder, ShardManifest};
pub use compare::run_compare;
pub use estimators::{sample_position, PhotonEstimator, PhotonIndirect, RadiosityEstimator};
pub use memory::{max_photons, memory_limit_bytes, MemoryEstimate, MemoryLimit};
pub use progress::{peak_memory_mib, Progress, Stage, StageTiming};
pub use render::{compare_images, run_render, CameraChoice, RenderIndirect, RenderOptions};
pub use report::{
    AtlasReport, DirectionalReport, GlbReport, PhotonReport, ProbeReport, RadiosityReport, Report,
    TexelsPerPatch,
};
pub use settings::{max_threads, validate_for_scene, validate_threads};
pub use unwrap::{unwrap, SceneAtlas};

use crate::error::{Error, Result};
use crate::lightmap::bake::{
    bake_tiles, BakeSettings, BakeStats, Component, DirectionalPart, IrradianceEstimator, Lightmap,
};
use crate::lightmap::directional::TexelDirection;
use crate::lightmap::lookup::{LightmapLookup, TriangleUv};
use crate::lightmap::quality::{MapQuality, SeamTriangle};
use crate::lightmap::tiles::{Shard, TileGrid};
use crate::lightmap::{AtlasSettings, TexelLayout, DEFAULT_TEXELS_PER_UNIT};
use crate::math::Rgb;
use crate::output::{self, DirectionalFiles, LightmapEncoding, OutputDir, RgbaImage};
use crate::photon::{trace_photons, PhotonMaps, PhotonSettings};
use crate::probe::{ProbeFile, ProbeSettings};
use crate::radiosity::{FormFactorMethod, RadiositySettings, Solver};
use crate::scene::{DirectSampling, Scene};
use checkpoint::{Shards, Tiles};
use compare::ConvergencePoint;
use rayon::prelude::*;
use report::uv_digest;
use std::path::{Path, PathBuf};

/// Probe candidates at most when `--max-probes` is not given: the Cornell box takes 2829.
pub const DEFAULT_MAX_PROBES: u32 = 4096;

/// Which global-illumination method fills the light maps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Photon,
    Radiosity,
    Both,
}

/// Preset effort levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Quality {
    Preview,
    Default,
    Production,
}

impl Method {
    /// The method's name as `--method` and the report spell it.
    pub fn name(self) -> &'static str {
        match self {
            Method::Photon => "photon",
            Method::Radiosity => "radiosity",
            Method::Both => "both",
        }
    }
}

impl Quality {
    /// The preset's name as `--quality` and the report spell it.
    pub fn name(self) -> &'static str {
        match self {
            Quality::Preview => "preview",
            Quality::Default => "default",
            Quality::Production => "production",
        }
    }
}

/// The numbers a quality preset stands for.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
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
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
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
    /// Also bake directional light maps (L0 and an L1 vector per texel) for the photon method.
    #[serde(default)]
    pub directional: bool,
    /// Also bake L2 SH light probes into `probes.json`.
    pub probes: bool,
    /// Most probe candidates (`--max-probes`).
    pub max_probes: u32,
    /// Bake only this share of the light-map tiles, into a shard folder for `kiln merge`.
    pub shard: Option<Shard>,
    /// Read the tiles an interrupted bake of the same scene and settings finished.
    pub resume: bool,
    /// Most bytes the bake may take (`--max-memory`); `None`: half the machine's memory.
    pub max_memory: Option<u64>,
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
            directional: false,
            probes: false,
            max_probes: DEFAULT_MAX_PROBES,
            shard: None,
            resume: false,
            max_memory: None,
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

/// What a finished bake produced: the bake's report, or a shard's manifest.
pub struct Baked {
    pub out: PathBuf,
    pub outcome: Outcome,
}

/// A whole bake, or one shard of it.
pub enum Outcome {
    Bake(Box<Report>),
    Shard(Box<ShardManifest>),
}

impl Baked {
    /// The report of a whole bake; `None` for a shard.
    pub fn report(&self) -> Option<&Report> {
        match &self.outcome {
            Outcome::Bake(report) => Some(report),
            Outcome::Shard(_) => None,
        }
    }
}

/// What every step of a bake reads: the options, the quality's numbers, the scene and its
/// atlas.
struct BakeInputs<'a> {
    opts: &'a BakeOptions,
    quality: QualitySettings,
    scene: &'a Scene,
    scene_atlas: &'a SceneAtlas,
    /// Per scene triangle, where it lies in the atlas (computed once for every step).
    triangle_uvs: Vec<Option<TriangleUv>>,
    layout: &'a TexelLayout,
    atlas_settings: AtlasSettings,
    bake_settings: BakeSettings,
    /// Where the light-map stages read and write finished tiles.
    tiles: Tiles,
}

/// A method's light map and the name of its folder.
struct MethodMap {
    method: &'static str,
    map: Lightmap,
}

/// Runs `kiln bake`: checks the settings ([`BakeOptions::validate`], and
/// [`validate_for_scene`] once the scene is loaded) before anything is written.
pub fn run_bake(opts: &BakeOptions, progress: &mut Progress) -> Result<Baked> {
    bake_with(opts, None, progress)
}

/// Runs `kiln merge`: bakes the scene of the shards in `shards` (folders that `kiln bake
/// --shard` wrote) with every light-map tile read from them, into `out` (default
/// `baked/<scene>/`; `force` as `--force`): the bits one uninterrupted bake gives.
pub fn run_merge(
    shards: &[PathBuf],
    out: Option<PathBuf>,
    force: bool,
    progress: &mut Progress,
) -> Result<Baked> {
    let shards = checkpoint::read_shards(shards)?;
    let opts = BakeOptions {
        out,
        force,
        shard: None,
        resume: false,
        ..shards.options.clone()
    };
    bake_with(&opts, Some(shards), progress)
}

/// A bake, or with `shards` (their key and stores) a merge.
fn bake_with(opts: &BakeOptions, shards: Option<Shards>, progress: &mut Progress) -> Result<Baked> {
    opts.validate()?;
    if shards.is_none() {
        checkpoint::check_checkpoint(opts)?;
    }
    let out = opts.out_dir();
    let (scene, sizes) = load_scene(opts, progress)?;
    let dir = OutputDir::create(&out).map_err(|e| Error::output(&out, e))?;
    let outcome = bake_into(&dir, opts, &scene, &sizes, shards, progress)
        .map_err(|e| e.with_folder(dir.path(), &out))?;
    let out = dir.commit().map_err(|e| Error::output(&out, e))?;
    checkpoint::remove_checkpoint(&out);
    if opts.method == Method::Both && matches!(outcome, Outcome::Bake(_)) {
        run_compare(&out, progress)?;
    }
    Ok(Baked { out, outcome })
}

/// Every step of a bake after loading, writing into `dir`: the report.
fn bake_into(
    dir: &OutputDir,
    opts: &BakeOptions,
    scene: &Scene,
    sizes: &memory::BakeSizes,
    shards: Option<Shards>,
    progress: &mut Progress,
) -> Result<Outcome> {
    let quality = opts.quality.settings();
    let atlas_settings = AtlasSettings {
        texels_per_unit: texel_density(opts, scene, &quality, progress),
        max_size: opts.max_atlas,
        ..AtlasSettings::default()
    };
    let stage = progress.stage("atlas", 0);
    let scene_atlas = unwrap(scene, &atlas_settings)?;
    progress.finish(stage);
    let limit = MemoryLimit::new(opts.max_memory);
    let sizes = memory::atlas_sizes(sizes, &scene_atlas.atlas, quality.samples_per_texel);
    let memory_estimate = memory::bake_estimate(opts, &sizes);
    memory_estimate.check("the bake", &limit)?;
    progress.note(&format!("memory estimate: {}", memory_estimate.describe()));
    let stage = progress.stage("texels", 1000);
    let layout = scene_atlas.texels(scene, quality.samples_per_texel, &stage.fraction());
    progress.finish(stage);
    memory::bake_estimate(opts, &memory::layout_sizes(&sizes, &layout))
        .check("the bake", &limit)?;
    let mut inputs = BakeInputs {
        opts,
        quality,
        scene,
        scene_atlas: &scene_atlas,
        triangle_uvs: scene_atlas.triangle_uvs(scene),
        layout: &layout,
        atlas_settings,
        bake_settings: BakeSettings {
            seed: opts.seed,
            cache_spacing: quality.cache_spacing,
            ..BakeSettings::default()
        },
        tiles: Tiles {
            from: Vec::new(),
            to: None,
        },
    };
    inputs.tiles = tile_sources(&inputs, dir, shards, progress)?;

    let mut maps = Vec::new();
    let (mut photon, mut photon_maps) = (None, None);
    if matches!(opts.method, Method::Photon | Method::Both) {
        if let Some((map, section, traced)) = photon_lightmap(&inputs, progress)? {
            maps.push(map);
            (photon, photon_maps) = (Some(section), Some(traced));
        }
    }
    let mut radiosity = None;
    if matches!(opts.method, Method::Radiosity | Method::Both) {
        if let Some((map, section)) = radiosity_lightmap(&inputs, progress)? {
            maps.push(map);
            radiosity = Some(section);
        }
    }
    if let Some(shard) = opts.shard {
        return Ok(Outcome::Shard(Box::new(finish_shard(
            &inputs, dir, shard, progress,
        )?)));
    }
    let photon_convergence = match (&photon_maps, &maps[..]) {
        (Some(photon_maps), [_, radiosity]) if opts.indirect == PhotonIndirect::Gather => {
            Some(photon_study(&inputs, photon_maps, &radiosity.map, progress))
        }
        _ => None,
    };
    drop(photon_maps);
    // Probes read the light map the .glb carries: photon mapping's, else radiosity's.
    let probes = opts
        .probes
        .then(|| bake_probes(&inputs, &maps[0].map, progress));
    let glb = write_outputs(&inputs, dir, &maps, probes.as_ref().map(|p| &p.0), progress)?;

    let report = Report {
        scene: scene.name.clone(),
        source: std::fs::canonicalize(&opts.scene).unwrap_or_else(|_| opts.scene.clone()),
        seed: opts.seed,
        method: opts.method,
        quality: opts.quality,
        settings: quality,
        atlas: atlas_report(&inputs),
        triangles: scene.triangles.len(),
        warnings: scene.warnings.clone(),
        photon,
        radiosity,
        photon_convergence,
        probes: probes.map(|p| p.1),
        glb,
        stages: progress.timings.clone(),
        seconds: progress.timings.iter().map(|t| t.seconds).sum(),
        peak_memory_mib: peak_memory_mib(),
        memory_estimate_mib: memory_estimate.peak_mib(),
        max_memory_mib: limit.bytes as f64 / (1024.0 * 1024.0),
        memory_estimate,
    };
    report.write(dir.path())?;
    report.write_html(dir.path())?;
    Ok(Outcome::Bake(Box::new(report)))
}

/// Where the light-map stages read and write tiles: a merge reads the shards' (`shards`, whose
/// key must be this bake's); any other bake writes its checkpoint, and reads it with
/// `--resume`.
fn tile_sources(
    inputs: &BakeInputs,
    dir: &OutputDir,
    shards: Option<Shards>,
    progress: &Progress,
) -> Result<Tiles> {
    let key = checkpoint::bake_key(inputs);
    if let Some(shards) = shards {
        if shards.key != key {
            return Err(Error::setting(
                "merge",
                "the shards were baked from another scene or atlas than the scene's file \
                 holds now: bake the shards again",
            ));
        }
        return Ok(Tiles {
            from: shards.stores,
            to: None,
        });
    }
    let (store, held) = checkpoint::open_checkpoint(inputs.opts, key)?;
    if inputs.opts.resume {
        progress.note(&format!(
            "resuming: {held} finished tiles in {}",
            checkpoint_folder(dir.final_path()).display()
        ));
    }
    let from = if inputs.opts.resume {
        vec![store.clone()]
    } else {
        Vec::new()
    };
    Ok(Tiles {
        from,
        to: Some(store),
    })
}

/// Ends a shard's bake: its tiles and manifest into `dir`.
fn finish_shard(
    inputs: &BakeInputs,
    dir: &OutputDir,
    shard: Shard,
    progress: &Progress,
) -> Result<ShardManifest> {
    let store = inputs
        .tiles
        .to
        .as_ref()
        .expect("a shard writes its checkpoint");
    let grid = TileGrid::new(inputs.layout);
    let tiles = grid.shard(inputs.layout, shard);
    let mut options = inputs.opts.clone();
    options.scene = std::fs::canonicalize(&options.scene).unwrap_or(options.scene);
    let manifest = ShardManifest {
        kiln: env!("CARGO_PKG_VERSION").to_string(),
        key: store.key_hex(),
        shard,
        options,
        tiles: tiles.len() as u32,
        seconds: progress.timings.iter().map(|t| t.seconds).sum(),
    };
    checkpoint::finish_shard(store, dir.path(), &manifest)?;
    Ok(manifest)
}

/// Fills the atlas for `method` from `estimator` (the progress stage `stage`), tile by tile:
/// the tiles that the checkpoint or the shards hold are read, the others of this run's share
/// baked and checkpointed. `None` for a shard, which bakes only its share.
fn bake_method(
    inputs: &BakeInputs,
    method: &str,
    estimator: &dyn IrradianceEstimator,
    stage: &str,
    progress: &mut Progress,
) -> Result<Option<(Lightmap, BakeStats)>> {
    let layout = inputs.layout;
    let grid = TileGrid::new(layout);
    let share = match inputs.opts.shard {
        Some(shard) => grid.shard(layout, shard),
        None => 0..grid.count(),
    };
    let texels = share.clone().map(|t| grid.covered(layout, t)).sum();
    let stage = progress.stage(stage, texels);
    let counter = stage.counter();
    let mut tiles = Vec::new();
    let mut todo = Vec::new();
    'tiles: for t in share {
        for store in &inputs.tiles.from {
            if let Some(tile) = store.read(method, t)? {
                counter(tile.texels.len() as u64);
                tiles.push(tile);
                continue 'tiles;
            }
        }
        todo.push(t);
    }
    let read = tiles.len();
    match (&inputs.tiles.to, todo.first()) {
        (Some(store), _) => bake_tiles(
            layout,
            estimator,
            &inputs.bake_settings,
            &todo,
            &counter,
            |tile| {
                store.write(method, &tile)?;
                tiles.push(tile);
                Ok::<(), Error>(())
            },
        )?,
        (None, Some(t)) => {
            return Err(Error::setting(
                "merge",
                format!("no shard holds tile {t} of the {method} light map"),
            ))
        }
        (None, None) => {}
    }
    drop(counter);
    progress.finish(stage);
    if inputs.opts.shard.is_some() {
        return Ok(None);
    }
    let (map, mut stats) = Lightmap::from_tiles(layout, &tiles, estimator.directional());
    stats.tiles_read = read;
    Ok(Some((map, stats)))
}

/// Loads the scene (stage "load"), refuses one without lights and checks the settings
/// against it; prints the loader's warnings. Returns it with the memory estimate's counts.
fn load_scene(opts: &BakeOptions, progress: &mut Progress) -> Result<(Scene, memory::BakeSizes)> {
    let stage = progress.stage("load", 0);
    let scene = crate::scene::load(&opts.scene)?;
    if scene.lights.is_empty() {
        return Err(Error::input(
            &opts.scene,
            "the scene has no light (no punctual light, no emissive material): nothing to bake",
        ));
    }
    // Before the stage's line, so that a bad setting prints one line.
    let density = opts
        .texels_per_unit
        .unwrap_or_else(|| default_density(&scene, opts.quality.settings().texel_budget));
    let sizes = validate_for_scene(opts, &scene, density)?;
    progress.finish(stage);
    for w in &scene.warnings {
        progress.note(&format!("warning: {}: {w}", opts.scene.display()));
    }
    Ok((scene, sizes))
}

/// `--texels-per-unit`, or the default density lowered for a large scene (with a note).
fn texel_density(
    opts: &BakeOptions,
    scene: &Scene,
    quality: &QualitySettings,
    progress: &Progress,
) -> f32 {
    if let Some(density) = opts.texels_per_unit {
        return density;
    }
    let density = default_density(scene, quality.texel_budget);
    if density < DEFAULT_TEXELS_PER_UNIT {
        progress.note(&format!(
            "large scene: light-map density lowered to {density:.3} texels/m \
             (at most {:.0} M texels of surface at this quality; set --texels-per-unit to \
             override)",
            quality.texel_budget / 1e6
        ));
    }
    density
}

/// The report's account of the atlas.
fn atlas_report(inputs: &BakeInputs) -> AtlasReport {
    let (atlas, layout) = (&inputs.scene_atlas.atlas, inputs.layout);
    let covered = layout.covered_count() as u64;
    AtlasReport {
        width: atlas.width,
        height: atlas.height,
        pages: atlas.pages,
        texels_per_unit: inputs.atlas_settings.texels_per_unit,
        max_size: inputs.atlas_settings.max_size,
        padding: inputs.atlas_settings.padding,
        covered_texels: covered,
        coverage: covered as f64 / layout.texel_count().max(1) as f64,
        samples: layout.samples.len(),
        uv_digest: uv_digest(&inputs.triangle_uvs),
    }
}

/// The photon settings of a bake.
fn photon_settings(opts: &BakeOptions, quality: &QualitySettings) -> PhotonSettings {
    PhotonSettings {
        photons: opts.photons.unwrap_or(quality.photons),
        seed: opts.seed,
        ..PhotonSettings::default()
    }
}

/// Traces the photons (stage "photons"), precomputes irradiance for final gathering
/// ("irradiance") and fills the atlas ("light map"): the map, its report and the photon maps.
fn photon_lightmap(
    inputs: &BakeInputs,
    progress: &mut Progress,
) -> Result<Option<(MethodMap, PhotonReport, PhotonMaps)>> {
    let (opts, scene) = (inputs.opts, inputs.scene);
    let settings = photon_settings(opts, &inputs.quality);
    let stage = progress.stage("photons", settings.photons);
    let counter = stage.counter();
    let mut maps = trace_photons(scene, &settings, &counter);
    drop(counter);
    progress.finish(stage);
    if opts.indirect == PhotonIndirect::Gather {
        let stage = progress.stage("irradiance", 1000);
        maps.precompute_irradiance(scene, 4, &stage.fraction());
        progress.finish(stage);
    }
    // Each of the bake's two half-bakes gathers half the rays; direct light is cheap and
    // sampled to its error target in each.
    let estimator = PhotonEstimator {
        scene,
        maps: &maps,
        direct: inputs.quality.direct,
        gather_rays: inputs.quality.gather_rays.div_ceil(2),
        indirect: opts.indirect,
        directional: opts.directional,
    };
    let Some((mut map, bake_stats)) =
        bake_method(inputs, "photon", &estimator, "light map", progress)?
    else {
        return Ok(None);
    };
    let non_finite_texels = drop_non_finite(&mut map, "photon", progress);
    let map_quality = map_quality(inputs, &map, progress);
    progress.note(&quality_line("photon", &map_quality));
    let report = PhotonReport {
        map_quality,
        photons: maps.stats.clone(),
        energy_imbalance: maps.stats.energy_imbalance(),
        photon_bytes: std::mem::size_of::<crate::photon::Photon>(),
        global_map_bytes: maps.global.memory_bytes(),
        caustic_map_bytes: maps.caustic.memory_bytes(),
        bake: bake_stats,
        indirect: opts.indirect,
        non_finite_texels,
        directional: opts.directional.then(|| DirectionalReport {
            formula: DIRECTIONAL_FORMULA.into(),
            pages: directional_files("photon", map.pages),
        }),
    };
    let map = MethodMap {
        method: "photon",
        map,
    };
    Ok(Some((map, report, maps)))
}

/// The photon-convergence study of a `--method both` bake (stage "photon study"): the
/// photon maps' indirect light against the radiosity map's.
fn photon_study(
    inputs: &BakeInputs,
    maps: &PhotonMaps,
    radiosity: &Lightmap,
    progress: &mut Progress,
) -> Vec<ConvergencePoint> {
    let stage = progress.stage("photon study", 0);
    let reference = LightmapLookup::new(
        radiosity.width,
        radiosity.height,
        radiosity.rgba(Component::Indirect, inputs.atlas_settings.padding),
        inputs.triangle_uvs.clone(),
    );
    let points = compare::photon_convergence(
        inputs.scene,
        maps,
        &photon_settings(inputs.opts, &inputs.quality),
        inputs.quality.gather_rays,
        &reference,
    );
    progress.finish(stage);
    points
}

/// Writes every method's light maps, scene.glb (from the first method's total map, every
/// page of it) and probes.json (stage "output"); returns the .glb's account.
fn write_outputs(
    inputs: &BakeInputs,
    dir: &OutputDir,
    maps: &[MethodMap],
    probes: Option<&ProbeFile>,
    progress: &mut Progress,
) -> Result<GlbReport> {
    let padding = inputs.atlas_settings.padding;
    // Progress in files: per method and page three EXRs, a PNG and the noise EXR (and two
    // directional EXRs); the .glb.
    let files: u64 = maps
        .iter()
        .map(|m| u64::from(m.map.pages) * lightmap_files_per_page(&m.map))
        .sum::<u64>()
        + 1;
    let stage = progress.stage("output", files);
    let written = stage.counter();
    for m in maps {
        write_lightmaps(dir, m.method, &m.map, padding, &written)?;
    }
    let pages = page_images(&maps[0].map, Component::Total, padding);
    let directional = match maps[0].map.directional.is_empty() {
        true => Vec::new(),
        false => directional_files(maps[0].method, maps[0].map.pages),
    };
    let glb_path = dir.join("scene.glb");
    let glb = output::write_lightmapped_glb(
        &inputs.scene.source,
        &inputs.scene_atlas.lightmapped_primitives(inputs.scene),
        &pages,
        &directional,
        inputs.opts.glb_encoding,
        &glb_path,
    )
    .map_err(|e| Error::output(&glb_path, e))?;
    written(1);
    drop(written);
    if let Some(file) = probes {
        let path = dir.join("probes.json");
        output::write_report(&path, file).map_err(|e| Error::output(&path, e))?;
    }
    progress.finish(stage);
    Ok(GlbReport {
        lightmap_intensity: glb.lightmap_intensity,
        encoding: inputs.opts.glb_encoding,
        bytes: glb.byte_length,
    })
}

/// Places and bakes the light probes from the total light map `map` (stages "probe place"
/// and "probes"): the file to write and the report's account.
fn bake_probes(
    inputs: &BakeInputs,
    map: &Lightmap,
    progress: &mut Progress,
) -> (ProbeFile, ProbeReport) {
    let scene = inputs.scene;
    let lookup = LightmapLookup::new(
        map.width,
        map.height,
        map.rgba(Component::Total, inputs.atlas_settings.padding),
        inputs.triangle_uvs.clone(),
    );
    let settings = ProbeSettings {
        max_probes: inputs.opts.max_probes,
        rays: inputs.quality.probe_rays,
    };
    let seed = inputs.opts.seed;
    let stage = progress.stage("probe place", 0);
    let placement = crate::probe::place(scene, &settings, seed);
    progress.finish(stage);
    let stage = progress.stage("probes", placement.positions.len() as u64);
    let counter = stage.counter();
    let baked = crate::probe::bake_probes(
        scene,
        &lookup,
        &placement.positions,
        &settings,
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
    let report = ProbeReport {
        settings,
        count: baked.probes.len(),
        candidates: placement.candidates,
        inside_solids: placement.inside_solids,
        levels: placement.levels,
        rays_per_probe: baked.rays_per_probe,
        rays: baked.rays,
    };
    (ProbeFile::new(&baked), report)
}

/// Writes as black the texels of `map` whose direct or indirect irradiance or noise is not
/// finite, with a warning, so that no output file holds NaN or Inf; returns how many there
/// were. Loading refuses non-finite inputs, so this is the last guard, not the cure.
fn drop_non_finite(map: &mut Lightmap, method: &str, progress: &Progress) -> usize {
    let mut dropped = 0;
    for (i, ((direct, indirect), noise)) in map
        .direct
        .iter_mut()
        .zip(&mut map.indirect)
        .zip(&mut map.noise)
        .enumerate()
    {
        if !(direct.is_finite() && indirect.is_finite() && noise.is_finite()) {
            (*direct, *indirect, *noise) = (Rgb::BLACK, Rgb::BLACK, 0.0);
            if let Some(d) = map.directional.get_mut(i) {
                *d = TexelDirection::NONE;
            }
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

/// The map-quality figures of a baked light map ([`crate::lightmap::quality`]), as the stage
/// "map quality".
fn map_quality(inputs: &BakeInputs, map: &Lightmap, progress: &mut Progress) -> MapQuality {
    let stage = progress.stage("map quality", 0);
    let triangles: Vec<Option<SeamTriangle>> = inputs
        .triangle_uvs
        .iter()
        .copied()
        .zip(&inputs.scene.triangles)
        .map(|(uv, t)| {
            uv.map(|uv| SeamTriangle {
                corners: [t.v0, t.v1, t.v2],
                uv,
            })
        })
        .collect();
    let quality = crate::lightmap::quality::measure(
        map,
        &triangles,
        inputs.atlas_settings.padding,
        inputs.layout.leak_candidates,
    );
    progress.finish(stage);
    quality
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

/// Solves the radiosity system (stage "radiosity") and fills the atlas from the solution
/// ("rad. map"): the map and its report.
fn radiosity_lightmap(
    inputs: &BakeInputs,
    progress: &mut Progress,
) -> Result<Option<(MethodMap, RadiosityReport)>> {
    let (opts, scene, layout) = (inputs.opts, inputs.scene, inputs.layout);
    let settings = RadiositySettings {
        seed: inputs.bake_settings.seed,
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
        .map_err(|e| Error::setting("--solver", format!("cannot solve this scene: {e}")))?;
    progress.finish(stage);
    let estimator = RadiosityEstimator {
        scene,
        solution: &solution,
    };
    let Some((mut map, bake_stats)) =
        bake_method(inputs, "radiosity", &estimator, "rad. map", progress)?
    else {
        return Ok(None);
    };
    let non_finite_texels = drop_non_finite(&mut map, "radiosity", progress);
    let specular = compare::specular_meshes(scene);
    let outside_model = (!specular.is_empty()).then(|| {
        format!(
            "outside radiosity's model: mirror and glass surfaces ({}) are not patches, only \
             occluders; their reflections, refractions and caustics are missing from the \
             radiosity maps",
            specular.join(", ")
        )
    });
    if let Some(note) = &outside_model {
        progress.note(&format!("note: {note}"));
    }
    let report = RadiosityReport {
        texels_per_patch: texels_per_patch(scene, layout, &solution.patches),
        solve: solution.stats,
        outside_model,
        non_finite_texels,
        map_quality: map_quality(inputs, &map, progress),
        bake: bake_stats,
    };
    let map = MethodMap {
        method: "radiosity",
        map,
    };
    Ok(Some((map, report)))
}

/// How many atlas texels each patch covers (those with a sample on its front face), as
/// statistics for the report: texels per patch (min, mean, max) and the patches no texel
/// samples, which the light map cannot show (patches much smaller than texels).
fn texels_per_patch(
    scene: &Scene,
    layout: &TexelLayout,
    patches: &crate::radiosity::PatchSet,
) -> TexelsPerPatch {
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
    TexelsPerPatch {
        min: count.iter().min().copied().unwrap_or(0),
        mean: count.iter().sum::<usize>() as f64 / count.len().max(1) as f64,
        max: count.iter().max().copied().unwrap_or(0),
        patches_without_texels: count.iter().filter(|&&c| c == 0).count(),
    }
}

/// Every page of one component, page after page, as images.
pub fn page_images(map: &Lightmap, c: Component, padding: u32) -> Vec<RgbaImage> {
    (0..map.pages)
        .map(|page| page_image(map, page, c, padding))
        .collect()
}

/// One page of [`page_images`].
fn page_image(map: &Lightmap, page: u32, c: Component, padding: u32) -> RgbaImage {
    RgbaImage {
        width: map.width,
        height: map.height,
        pixels: map.page_rgba(page, c, padding),
    }
}

/// Files [`write_lightmaps`] writes per atlas page of `map`: three EXRs, the PNG preview,
/// noise.exr, and the two directional EXRs of a directional map.
fn lightmap_files_per_page(map: &Lightmap) -> u64 {
    if map.directional.is_empty() {
        5
    } else {
        7
    }
}

/// One kind of image [`write_lightmaps`] writes per page.
#[derive(Clone, Copy, Debug)]
enum PageImage {
    Light(Component),
    Noise,
    Directional(DirectionalPart),
}

/// How an engine lights a surface from the directional light maps (`lightmap::directional`).
pub const DIRECTIONAL_FORMULA: &str =
    "E(n) = L0 * max(0, 1 + dot(L1, n)) per channel, n the unit world-space shading normal; \
     outgoing radiance albedo * E(n) / pi";

/// The file name of page `page` of the image `stem`: `stem.exr`, `stem-<page>.exr` after the
/// first page.
fn page_file(stem: &str, page: u32) -> String {
    if page == 0 {
        format!("{stem}.exr")
    } else {
        format!("{stem}-{page}.exr")
    }
}

/// Each page's directional EXRs in `method`'s folder, relative to the bake folder.
fn directional_files(method: &str, pages: u32) -> Vec<DirectionalFiles> {
    let file = |part: DirectionalPart, page| format!("{method}/{}", page_file(part.name(), page));
    (0..pages)
        .map(|page| DirectionalFiles {
            l0: file(DirectionalPart::L0, page),
            l1: file(DirectionalPart::L1, page),
        })
        .collect()
}

/// `DIR/<method>/{direct,indirect,total}.exr` (with `-<page>` for pages after the first), the
/// tone-mapped `total.png` preview, and `noise.exr`: each texel's relative noise in total
/// light, |A − B|/(A + B) of its two half-bakes, in every channel; for a directional map
/// `directional-l0.exr` and `directional-l1.exr` (`lightmap::directional`). The files are
/// written in parallel; `written` counts them.
fn write_lightmaps(
    dir: &OutputDir,
    method: &str,
    map: &Lightmap,
    padding: u32,
    written: &(dyn Fn(u64) + Sync),
) -> Result<()> {
    let folder = dir.join(method);
    std::fs::create_dir_all(&folder).map_err(|e| Error::io(&folder, e))?;
    let suffix = |page: u32| {
        if page == 0 {
            String::new()
        } else {
            format!("-{page}")
        }
    };
    // One job per file (and page), so that a large first page and a small last one keep both
    // cores busy; each job holds only its own page's image.
    let directional = match map.directional.is_empty() {
        true => &[][..],
        false => &DirectionalPart::ALL[..],
    };
    let images: Vec<PageImage> = Component::ALL
        .into_iter()
        .map(PageImage::Light)
        .chain([PageImage::Noise])
        .chain(directional.iter().copied().map(PageImage::Directional))
        .collect();
    let jobs: Vec<(PageImage, u32)> = images
        .into_iter()
        .flat_map(|image| (0..map.pages).map(move |page| (image, page)))
        .collect();
    jobs.par_iter().try_for_each(|&(image, page)| {
        let c = match image {
            PageImage::Light(c) => c,
            PageImage::Directional(part) => {
                let img = RgbaImage {
                    width: map.width,
                    height: map.height,
                    pixels: map.page_directional(page, part, padding),
                };
                let path = folder.join(page_file(part.name(), page));
                output::write_exr(&path, &img).map_err(|e| Error::output(&path, e))?;
                written(1);
                return Ok(());
            }
            PageImage::Noise => {
                let n = (map.width * map.height) as usize;
                let page_texels = page as usize * n..(page as usize + 1) * n;
                let noise = RgbaImage {
                    width: map.width,
                    height: map.height,
                    pixels: page_texels
                        .map(|i| {
                            let v = map.noise[i];
                            [v, v, v, if map.covered[i] { 1.0 } else { 0.0 }]
                        })
                        .collect(),
                };
                let path = folder.join(page_file("noise", page));
                output::write_exr(&path, &noise).map_err(|e| Error::output(&path, e))?;
                written(1);
                return Ok(());
            }
        };
        let img = page_image(map, page, c, padding);
        let path = folder.join(page_file(c.name(), page));
        output::write_exr(&path, &img).map_err(|e| Error::output(&path, e))?;
        written(1);
        if c == Component::Total {
            let png = folder.join(format!("total{}.png", suffix(page)));
            output::write_png_preview(&png, &img, output::auto_exposure(&img))
                .map_err(|e| Error::output(&png, e))?;
            written(1);
        }
        Ok::<(), Error>(())
    })
}
