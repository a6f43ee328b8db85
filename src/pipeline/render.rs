//! `kiln render`: the scene from a camera, with indirect diffuse light from the baked maps
//! (or photon gathering, or path tracing, or none), written as linear EXR and tone-mapped PNG.

use super::report::Report;
use super::{default_out_dir, load_lightmap, BakeOptions, Progress};
use crate::error::{Error, Result};
use crate::lightmap::bake::Component;
use crate::math::{Rgb, Rng};
use crate::output::{self, RgbaImage};
use crate::photon::{trace_photons, PhotonMaps, PhotonSettings};
use crate::render::{render, IndirectIrradiance, IndirectMode, RenderSettings, RenderStats};
use crate::scene::{Scene, SurfaceHit};
use std::path::{Path, PathBuf};

/// Where the renderer takes indirect diffuse light from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RenderIndirect {
    /// The baked light maps (bilinear at TEXCOORD_1).
    Lightmap,
    /// Photon-map final gathering at render time, no light map.
    Gather,
    /// Path tracing (the reference).
    Path,
    /// Direct and specular light only.
    None,
}

/// Which of the scene's cameras to render from (`--camera NAME|INDEX`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CameraChoice {
    /// Index among the glTF file's cameras, in node order.
    Index(usize),
    /// The camera node's (or camera's) name.
    Name(String),
}

impl std::str::FromStr for CameraChoice {
    type Err = std::convert::Infallible;

    /// A number is an index, anything else a name.
    fn from_str(s: &str) -> std::result::Result<CameraChoice, Self::Err> {
        Ok(s.parse()
            .map(CameraChoice::Index)
            .unwrap_or_else(|_| CameraChoice::Name(s.to_string())))
    }
}

impl CameraChoice {
    /// The index in `scene.cameras`; a name the scene does not have is bad input, and the
    /// error lists the names it has. (An index past the cameras is reported by the renderer.)
    fn resolve(&self, scene: &Scene) -> Result<usize> {
        match self {
            CameraChoice::Index(i) => Ok(*i),
            CameraChoice::Name(name) => scene
                .cameras
                .iter()
                .position(|c| &c.name == name)
                .ok_or_else(|| {
                    let names: Vec<String> = scene
                        .cameras
                        .iter()
                        .map(|c| format!("\"{}\"", c.name))
                        .collect();
                    Error::input(
                        &scene.source,
                        format!(
                            "no camera named \"{name}\" (the scene's cameras: {})",
                            if names.is_empty() {
                                "none".to_string()
                            } else {
                                names.join(", ")
                            }
                        ),
                    )
                }),
        }
    }
}

/// Everything `kiln render` is asked to do.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    pub scene: PathBuf,
    /// Baked folder with `report.json` and `photon/indirect.exr` (or `radiosity/`);
    /// `baked/<scene>/` when `None`.
    pub lightmaps: Option<PathBuf>,
    pub camera: CameraChoice,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    /// Output image (.exr or .png; both are written); `baked/<scene>/render.png` when `None`.
    pub out: Option<PathBuf>,
    pub indirect: RenderIndirect,
    pub seed: u64,
    /// Photons for `--indirect gather`.
    pub photons: u64,
    /// Exposure compensation of the PNG in stops (EV) over the automatic exposure, which maps
    /// the image's log-average luminance to middle grey.
    pub exposure_stops: f32,
    /// Most bytes the render may take (`--max-memory`); `None`: half the machine's memory.
    pub max_memory: Option<u64>,
}

impl RenderOptions {
    /// The bake whose light maps are read: `lightmaps`, or `baked/<scene>/`.
    pub fn lightmaps_dir(&self) -> PathBuf {
        self.lightmaps
            .clone()
            .unwrap_or_else(|| default_out_dir(&self.scene))
    }
}

/// Photon-map final gathering at render time.
struct GatheredIndirect<'a> {
    scene: &'a Scene,
    maps: PhotonMaps,
    rays: u32,
}

impl IndirectIrradiance for GatheredIndirect<'_> {
    fn indirect_irradiance(&self, hit: &SurfaceHit, rng: &mut Rng) -> Option<Rgb> {
        let (ng, ns) = (hit.geometric_normal, hit.shading_normal);
        let g = self
            .maps
            .gather_indirect(self.scene, &hit.position, ng, ns, self.rays, rng);
        Some(g.irradiance + self.maps.caustic_irradiance(hit.position.p, ng))
    }
}

/// The render's account, written beside the image as `<image>.json`.
#[derive(serde::Serialize)]
struct RenderReport<'a> {
    scene: &'a str,
    indirect: RenderIndirect,
    width: u32,
    height: u32,
    spp: u32,
    seed: u64,
    /// The factor the PNG preview's linear values were scaled by.
    png_exposure: f32,
    /// `--exposure`, in stops on top of the automatic exposure.
    png_exposure_stops: f32,
    /// Pixels written black because their radiance was not finite.
    non_finite_pixels: usize,
    stats: RenderStats,
}

/// Runs `kiln render`; returns the paths written.
///
/// Checks the settings first ([`RenderOptions::validate`]): a `--lightmaps` folder without a
/// bake is refused, never baked into; only the default folder `baked/<scene>/` is baked into
/// when it holds no bake.
pub fn run_render(opts: &RenderOptions, progress: &mut Progress) -> Result<Vec<PathBuf>> {
    opts.validate()?;
    let baked = opts.lightmaps_dir();
    if opts.indirect == RenderIndirect::Lightmap && !super::settings::holds_bake(&baked) {
        progress.note(&format!(
            "no light maps in {}: baking them first",
            baked.display()
        ));
        let bake = BakeOptions {
            out: Some(baked.clone()),
            seed: opts.seed,
            max_memory: opts.max_memory,
            ..BakeOptions::new(opts.scene.clone())
        };
        super::run_bake(&bake, progress)?;
    }
    let stage = progress.stage("load", 0);
    let scene = crate::scene::load(&opts.scene)?;
    super::memory::render_estimate(
        opts,
        &super::memory::RenderSizes::before_load(opts, &baked).after_load(opts, &scene),
    )
    .check("the render", &super::MemoryLimit::new(opts.max_memory))?;
    progress.finish(stage);
    let camera = opts.camera.resolve(&scene)?;

    let lookup;
    let gathered;
    let indirect = match opts.indirect {
        RenderIndirect::Lightmap => {
            let stage = progress.stage("light maps", 0);
            lookup = load_lightmap(&scene, &baked, None, Component::Indirect)?;
            progress.finish(stage);
            IndirectMode::Lightmap(&lookup)
        }
        RenderIndirect::Gather => {
            let stage = progress.stage("photons", opts.photons);
            let counter = stage.counter();
            let mut maps = trace_photons(
                &scene,
                &PhotonSettings {
                    photons: opts.photons,
                    seed: opts.seed,
                    ..PhotonSettings::default()
                },
                &counter,
            );
            drop(counter);
            maps.precompute_irradiance(&scene, 4, &|_| {});
            progress.finish(stage);
            gathered = GatheredIndirect {
                scene: &scene,
                maps,
                rays: 64,
            };
            IndirectMode::Gather(&gathered)
        }
        RenderIndirect::Path => IndirectMode::Path,
        RenderIndirect::None => IndirectMode::None,
    };
    let settings = RenderSettings {
        camera,
        width: opts.width,
        height: opts.height,
        spp: opts.spp,
        seed: opts.seed,
        max_depth: 16,
        indirect,
    };
    let stage = progress.stage("render", opts.width as u64 * opts.height as u64);
    let counter = stage.counter();
    let image = render(&scene, &settings, &counter)?;
    drop(counter);
    progress.finish(stage);
    progress.note(&format!(
        "{} rays, {:.2} Mrays/s",
        image.stats.rays,
        image.stats.rays_per_second / 1e6
    ));

    let out = opts.out.clone().unwrap_or_else(|| baked.join("render.png"));
    let (exr, png) = (out.with_extension("exr"), out.with_extension("png"));
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    // The last guard, as for the light maps: no output file holds NaN or Inf.
    let non_finite_pixels = image.pixels.iter().filter(|c| !c.is_finite()).count();
    if non_finite_pixels > 0 {
        progress.note(&format!(
            "warning: {non_finite_pixels} pixels had non-finite radiance; written as black"
        ));
    }
    let rgba = RgbaImage {
        width: image.width,
        height: image.height,
        pixels: image
            .pixels
            .iter()
            .map(|c| {
                if c.is_finite() {
                    [c.r, c.g, c.b, 1.0]
                } else {
                    [0.0, 0.0, 0.0, 1.0]
                }
            })
            .collect(),
    };
    output::write_exr(&exr, &rgba).map_err(|e| Error::output(&exr, e))?;
    let exposure = output::auto_exposure(&rgba) * opts.exposure_stops.exp2();
    output::write_png_preview(&png, &rgba, exposure).map_err(|e| Error::output(&png, e))?;
    let report = exr.with_extension("json");
    let account = RenderReport {
        scene: &scene.name,
        indirect: opts.indirect,
        width: opts.width,
        height: opts.height,
        spp: opts.spp,
        seed: opts.seed,
        png_exposure: exposure,
        png_exposure_stops: opts.exposure_stops,
        non_finite_pixels,
        stats: image.stats,
    };
    output::write_report(&report, &account).map_err(|e| Error::output(&report, e))?;
    if opts.out.is_none() && super::settings::holds_bake(&baked) {
        // The render landed in the bake folder: its report page shows it.
        Report::read(&baked)?.write_html(&baked)?;
    }
    Ok(vec![exr, png, report])
}

/// `kiln compare-images`: a false-colour relative-difference PNG of two EXRs and its mean and
/// RMS relative difference.
pub fn compare_images(a: &Path, b: &Path, out: &Path) -> Result<crate::output::DifferenceStats> {
    let ia = output::read_exr(a).map_err(|e| Error::unreadable(a, e))?;
    let ib = output::read_exr(b).map_err(|e| Error::unreadable(b, e))?;
    let diff = output::false_colour_relative_difference(&ia, &ib)
        .map_err(|e| Error::input(a, e.to_string()))?;
    output::encode_png_srgb8(out, &diff.image).map_err(|e| Error::output(out, e))?;
    Ok(diff.stats)
}
