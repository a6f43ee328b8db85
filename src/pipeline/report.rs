//! `report.json`: what a bake did, as one typed [`Report`] that the bake writes and that
//! `kiln render`, `kiln compare` and report.html read back through the same type.
//!
//! Sections a bake did not run (`photon`, `radiosity`, `photon_convergence`, `probes`) are left
//! out of the file rather than written as null.

use super::compare::ConvergencePoint;
use super::estimators::PhotonIndirect;
use super::memory::MemoryEstimate;
use super::progress::StageTiming;
use super::{Method, Quality, QualitySettings};
use crate::error::{Error, Result};
use crate::lightmap::bake::BakeStats;
use crate::lightmap::lookup::TriangleUv;
use crate::lightmap::quality::MapQuality;
use crate::lightmap::AtlasSettings;
use crate::math::Digest;
use crate::output::{
    self, DirectionalFiles, LightmapEncoding, OutputError, Plot, ReportPage, Series, Table,
};
use crate::photon::TraceStats;
use crate::probe::ProbeSettings;
use crate::radiosity::RadiosityStats;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The file name of the report in a bake folder.
pub const REPORT_FILE: &str = "report.json";

/// Everything report.json holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Report {
    /// The scene's name (the glTF scene's, else the file stem).
    pub scene: String,
    /// The scene file, canonical where it could be resolved.
    pub source: PathBuf,
    pub seed: u64,
    pub method: Method,
    pub quality: Quality,
    /// The numbers the quality preset stands for.
    pub settings: QualitySettings,
    pub atlas: AtlasReport,
    /// Scene triangles drawn (instances counted once each).
    pub triangles: usize,
    /// Warnings the scene's loader gave.
    pub warnings: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub photon: Option<PhotonReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radiosity: Option<RadiosityReport>,
    /// Photon-map indirect light against the radiosity solution at halving photon counts
    /// (`--method both` with final gathering only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub photon_convergence: Option<Vec<ConvergencePoint>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probes: Option<ProbeReport>,
    pub glb: GlbReport,
    pub stages: Vec<StageTiming>,
    /// Wall time of all stages, in seconds.
    pub seconds: f64,
    /// Peak resident memory of the bake, in MiB (Linux; 0 elsewhere).
    pub peak_memory_mib: f64,
    /// The bake's estimated peak memory in MiB, made right after the unwrap, before the texels
    /// were rasterised (0 in reports from before it).
    #[serde(default)]
    pub memory_estimate_mib: f64,
    /// The limit it was checked against (`--max-memory`, or half the machine's memory), in MiB.
    #[serde(default)]
    pub max_memory_mib: f64,
    /// That estimate's phases and their parts, in bytes.
    #[serde(default)]
    pub memory_estimate: MemoryEstimate,
}

/// The light-map atlas: its size, and what render and compare need to rebuild it exactly.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AtlasReport {
    /// Page size in texels.
    pub width: u32,
    pub height: u32,
    pub pages: u32,
    /// Texel density in texels per metre.
    pub texels_per_unit: f32,
    /// Largest page side allowed, in texels (`--max-atlas`).
    pub max_size: u32,
    /// Empty texels around each chart.
    pub padding: u32,
    /// Texels with at least one sample on a surface, over all pages.
    pub covered_texels: u64,
    /// `covered_texels` over all texels of all pages.
    pub coverage: f64,
    /// Sample points of the covered texels.
    pub samples: usize,
    /// A 64-bit digest (16 hex digits) of every triangle's light-map page and UVs: a rebuilt
    /// atlas that differs from the bake's is refused instead of read with the wrong texels.
    pub uv_digest: String,
}

impl AtlasReport {
    /// The settings the atlas was unwrapped with.
    pub fn settings(&self) -> AtlasSettings {
        AtlasSettings {
            texels_per_unit: self.texels_per_unit,
            max_size: self.max_size,
            padding: self.padding,
        }
    }
}

/// The digest [`AtlasReport::uv_digest`] holds, of the atlas place of every scene triangle.
pub fn uv_digest(triangle_uvs: &[Option<TriangleUv>]) -> String {
    let mut d = Digest::new();
    for t in triangle_uvs {
        match t {
            None => d.word(u64::from(u32::MAX)),
            Some(t) => {
                d.word(u64::from(t.page));
                for uv in t.uv {
                    d.f32(uv.x).f32(uv.y);
                }
                &mut d
            }
        };
    }
    format!("{:016x}", d.finish())
}

/// The photon-mapping bake.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PhotonReport {
    pub map_quality: MapQuality,
    pub photons: TraceStats,
    /// Emitted minus absorbed, escaped and dropped flux, per channel, in W: zero up to
    /// rounding.
    pub energy_imbalance: [f64; 3],
    /// Bytes per stored photon.
    pub photon_bytes: usize,
    pub global_map_bytes: usize,
    pub caustic_map_bytes: usize,
    pub bake: BakeStats,
    pub indirect: PhotonIndirect,
    /// Texels written black because their irradiance was not finite.
    pub non_finite_texels: usize,
    /// The directional light maps (`--directional`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub directional: Option<DirectionalReport>,
}

/// The directional light maps of a bake (`--directional`, `lightmap::directional`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DirectionalReport {
    /// How an engine lights a surface of shading normal n from them.
    pub formula: String,
    /// Each atlas page's L0 and L1 EXRs, relative to the bake folder.
    pub pages: Vec<DirectionalFiles>,
}

/// The radiosity bake: the solver's statistics and the light map's.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RadiosityReport {
    #[serde(flatten)]
    pub solve: RadiosityStats,
    pub texels_per_patch: TexelsPerPatch,
    /// Why mirror and glass surfaces are missing from the radiosity maps, when there are any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outside_model: Option<String>,
    pub non_finite_texels: usize,
    pub map_quality: MapQuality,
    pub bake: BakeStats,
}

/// How many atlas texels sample each radiosity patch.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct TexelsPerPatch {
    pub min: usize,
    pub mean: f64,
    pub max: usize,
    /// Patches no texel samples (much smaller than a texel): the map cannot show them.
    pub patches_without_texels: usize,
}

/// The light probes (`--probes`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ProbeReport {
    pub settings: ProbeSettings,
    /// Probes written to probes.json.
    pub count: usize,
    /// Cell centres placed before the validity test.
    pub candidates: usize,
    /// Candidates dropped as inside solids.
    pub inside_solids: usize,
    /// Refinement levels below the base grid.
    pub levels: u32,
    pub rays_per_probe: u32,
    pub rays: u64,
}

/// The light-mapped scene.glb.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct GlbReport {
    /// Irradiance in W/m² that a decoded light-map value of 1 stands for.
    pub lightmap_intensity: f32,
    pub encoding: LightmapEncoding,
    /// Size of the file in bytes.
    pub bytes: usize,
}

impl Report {
    /// `dir/report.json`, parsed; errors name the file.
    pub fn read(dir: &Path) -> Result<Report> {
        let path = dir.join(REPORT_FILE);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| Error::unreadable(&path, OutputError::io(&path, e)))?;
        serde_json::from_str(&text)
            .map_err(|e| Error::input(&path, format!("not a kiln bake report: {e}")))
    }

    /// Writes the report as `dir/report.json`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join(REPORT_FILE);
        output::write_report(&path, self).map_err(|e| Error::output(&path, e))
    }
}

impl Report {
    /// Writes `dir/report.html` for this report and the images in `dir`.
    pub fn write_html(&self, dir: &Path) -> Result<()> {
        let page = ReportPage {
            scene: &self.scene,
            method: self.method.name(),
            quality: self.quality.name(),
            seed: self.seed,
            seconds: self.seconds,
            peak_memory_mib: self.peak_memory_mib,
            source: &self.source,
            warnings: &self.warnings,
            plots: self.plots(),
            tables: self.tables(),
        };
        output::write_report_html(dir, &page)
            .map_err(|e| Error::output(&dir.join("report.html"), e))
    }

    /// The radiosity residual per solver step, and the photon-map error against photon
    /// count, where the bake has them.
    pub fn plots(&self) -> Vec<Plot> {
        let mut plots = Vec::new();
        if let Some(r) = self.radiosity.as_ref() {
            plots.push(Plot {
                name: "radiosity-residual",
                caption: "Radiosity residual per solver step (shooting step or sweep)".into(),
                x_label: "solver step",
                y_label: "residual",
                series: vec![Series {
                    label: "residual",
                    colour: [31, 119, 180],
                    points: (0..)
                        .map(f64::from)
                        .zip(r.solve.residual_history.iter().map(|&v| f64::from(v)))
                        .collect(),
                }],
            });
        }
        if let Some(points) = &self.photon_convergence {
            let series = |label, colour, rms: fn(&ConvergencePoint) -> f64| Series {
                label,
                colour,
                points: points
                    .iter()
                    .map(|p| ((p.photons as f64).log2(), rms(p)))
                    .collect(),
            };
            plots.push(Plot {
                name: "photon-convergence",
                caption: "Photon-map indirect light against radiosity at the points the camera \
                          sees: RMS relative difference against photon count (1/32 of the \
                          bake's photons up to all, doubling)"
                    .into(),
                x_label: "log2 photons",
                y_label: "RMS relative difference",
                series: vec![
                    series("final gather", [31, 119, 180], |p| p.gather_rms),
                    series("density estimate", [255, 127, 14], |p| p.density_rms),
                ],
            });
        }
        plots
    }

    /// The stages, each method's statistics and map quality, then every other field.
    fn tables(&self) -> Vec<Table> {
        let mut tables = vec![Table {
            heading: "Stages".into(),
            value: value(&self.stages),
        }];
        if let Some(p) = &self.photon {
            tables.push(Table {
                heading: "photon: statistics and map quality".into(),
                value: value(p),
            });
        }
        if let Some(r) = &self.radiosity {
            tables.push(Table {
                heading: "radiosity: statistics and map quality".into(),
                value: value(r),
            });
        }
        let mut rest = serde_json::Map::new();
        rest.insert("settings".into(), value(&self.settings));
        rest.insert("atlas".into(), value(&self.atlas));
        rest.insert("triangles".into(), value(&self.triangles));
        rest.insert("glb".into(), value(&self.glb));
        if let Some(probes) = &self.probes {
            rest.insert("probes".into(), value(probes));
        }
        tables.push(Table {
            heading: "Settings and the rest of report.json".into(),
            value: serde_json::Value::Object(rest),
        });
        tables
    }
}

/// `v` as a JSON value, for the page's tables (non-finite numbers become null).
fn value<T: Serialize + ?Sized>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or_default()
}
