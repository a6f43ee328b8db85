//! Memory guards: an estimate of the peak memory of a bake or a render, made before the large
//! allocations and checked against `--max-memory`, so that a bake that cannot fit is refused
//! with the estimate, the limit and the setting to change instead of being killed hours in.
//!
//! An estimate is a list of phases (rasterising the texels, tracing photons, the light map,
//! the radiosity solve, writing the output), each the sum of the parts alive during it; its
//! peak is its largest phase. A part is a count times the size of the type it holds
//! (`std::mem::size_of`, through the constants each module keeps beside its types:
//! [`TexelLayout::bytes_for`], [`bake::BAKE_BYTES_PER_COVERED`], [`PhotonMap::BYTES_PER_PHOTON`],
//! [`HemicubeFormFactors::scratch_bytes`], ...). Counts known only later are predicted first
//! and replaced once known, and each check runs as soon as its part is known:
//!
//! 1. before loading ([`BakeOptions::validate`], [`RenderOptions::validate`]): the photons at
//!    most ([`max_photons`]: [`STORED_PER_EMITTED`] stored photons per emitted one), the
//!    hemicube buffers, a render's image and the atlas its bake's report.json gives;
//! 2. right after loading ([`super::validate_for_scene`]): the scene as loaded, the texels the
//!    surface area gives at the density, the stored photons of a pilot trace
//!    ([`PILOT_PHOTONS`]), the radiosity patches;
//! 3. right after the unwrap ([`atlas_sizes`]), before the texels are rasterised: the atlas's
//!    texels, and the covered texels and samples from its charts' area and edges in texels.
//!
//! The estimate of step 3 is the one report.json (`memory_estimate_mib`) and the bake's
//! summary give. Every stage's end hands the memory freed during it back to the operating
//! system ([`release_free_memory`]), so that the peak is what is alive rather than what the
//! allocator happened to keep (without it the same bake peaked anywhere from 750 to 1000 MiB).

use super::{BakeOptions, Method, PhotonIndirect, RenderIndirect, RenderOptions};
use crate::error::{Error, Result};
use crate::geometry::Triangle;
use crate::lightmap::bake::{self, Lightmap};
use crate::lightmap::lookup::TriangleUv;
use crate::lightmap::texels::{RASTER_BYTES_PER_COVERED, RASTER_BYTES_PER_SAMPLE};
use crate::lightmap::{Atlas, TexelLayout};
use crate::photon::{trace_photons, PhotonMap, PhotonSettings, PrecomputedIrradiance};
use crate::radiosity::{
    FormFactorMethod, HemicubeFormFactors, Irradiance, Patch, PatchSet, RadiositySettings, Solver,
};
use crate::scene::{Instance, Scene};
use glam::{Vec2, Vec3};
use std::collections::HashMap;

/// Resident memory of the process beside its data: code, runtime, the worker threads' stacks
/// and allocator arenas (measured: 9.5 MiB at the end of the Cornell box's load stage).
pub const BASE_BYTES: u64 = 10 << 20;

/// Stored photons per emitted photon the check before loading assumes: a photon stores at
/// every diffuse bounce (the Cornell box stores 1.8 per emitted photon), with room to spare.
pub const STORED_PER_EMITTED: u64 = 4;

/// Photons of the pilot trace that predicts how many a bake stores per emitted photon.
pub const PILOT_PHOTONS: u64 = 16_384;

const MIB: f64 = 1024.0 * 1024.0;

/// A named share of an estimate, in bytes, with the setting that drives its size.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct MemoryPart {
    pub name: String,
    pub bytes: u64,
    /// The flag that makes it smaller (`--texels-per-unit`, `--photons`, ...), or
    /// `--max-memory` for what no setting drives (the scene).
    pub flag: String,
}

/// The parts alive together during one phase of the work.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct MemoryPhase {
    pub name: String,
    pub parts: Vec<MemoryPart>,
}

impl MemoryPhase {
    fn new(name: &str) -> MemoryPhase {
        MemoryPhase {
            name: name.to_string(),
            parts: Vec::new(),
        }
    }

    /// Adds a part (parts of zero bytes are left out).
    fn part(mut self, name: &str, bytes: u64, flag: &str) -> MemoryPhase {
        if bytes > 0 {
            self.parts.push(MemoryPart {
                name: name.to_string(),
                bytes,
                flag: flag.to_string(),
            });
        }
        self
    }

    /// Bytes of all its parts.
    pub fn bytes(&self) -> u64 {
        self.parts.iter().map(|p| p.bytes).sum()
    }
}

/// An estimate of peak memory: its phases, the peak being the largest.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct MemoryEstimate {
    pub phases: Vec<MemoryPhase>,
}

impl MemoryEstimate {
    /// The phase with the most bytes (`None` for an empty estimate).
    pub fn peak_phase(&self) -> Option<&MemoryPhase> {
        self.phases.iter().max_by_key(|p| p.bytes())
    }

    /// Estimated peak resident memory in bytes.
    pub fn peak_bytes(&self) -> u64 {
        self.peak_phase().map_or(0, MemoryPhase::bytes)
    }

    /// Estimated peak in MiB.
    pub fn peak_mib(&self) -> f64 {
        self.peak_bytes() as f64 / MIB
    }

    /// The estimate's peak as one line: `812 MiB at its peak (light map: texel layout 208 MiB,
    /// bake sums 310 MiB, ...)`, its parts largest first.
    pub fn describe(&self) -> String {
        let Some(phase) = self.peak_phase() else {
            return "nothing".to_string();
        };
        // Parts under 0.1 MiB are left out of the line.
        let mut parts: Vec<&MemoryPart> = phase
            .parts
            .iter()
            .filter(|p| p.bytes as f64 >= 0.1 * MIB)
            .collect();
        parts.sort_by_key(|p| std::cmp::Reverse(p.bytes));
        let parts: Vec<String> = parts
            .iter()
            .map(|p| format!("{} {}", p.name, format_bytes(p.bytes)))
            .collect();
        format!(
            "{} at its peak ({}: {})",
            format_bytes(phase.bytes()),
            phase.name,
            parts.join(", ")
        )
    }

    /// Refuses an estimate over `limit`: a setting error naming the part's flag that drives
    /// most of the peak, the estimate, the limit and `--max-memory`.
    pub fn check(&self, what: &str, limit: &MemoryLimit) -> Result<()> {
        if self.peak_bytes() <= limit.bytes {
            return Ok(());
        }
        let phase = self
            .peak_phase()
            .expect("an estimate over the limit has a phase");
        let flag = phase
            .parts
            .iter()
            .filter(|p| p.flag != "--max-memory")
            .max_by_key(|p| p.bytes)
            .map_or("--max-memory", |p| p.flag.as_str());
        let lower = if flag == "--max-memory" {
            String::new()
        } else {
            format!("lower {flag} or ")
        };
        Err(Error::setting(
            "--max-memory",
            format!(
                "is {}, but {what} needs an estimated {}: {lower}raise --max-memory",
                limit.describe(),
                self.describe()
            ),
        ))
    }
}

/// `--max-memory`: the bytes a bake or render may take, and whether the user gave them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryLimit {
    pub bytes: u64,
    /// From `--max-memory` rather than the default share of the machine's memory.
    pub given: bool,
}

impl MemoryLimit {
    /// `--max-memory` if given, else [`memory_limit_bytes`].
    pub fn new(max_memory: Option<u64>) -> MemoryLimit {
        match max_memory {
            Some(bytes) => MemoryLimit { bytes, given: true },
            None => MemoryLimit {
                bytes: memory_limit_bytes(),
                given: false,
            },
        }
    }

    /// `512 MiB` or `11.7 GiB (the default: half the machine's memory)`.
    fn describe(&self) -> String {
        if self.given {
            format_bytes(self.bytes)
        } else {
            format!(
                "{} (the default: half the machine's memory)",
                format_bytes(self.bytes)
            )
        }
    }
}

/// The default memory limit: half the machine's RAM (`MemTotal` in /proc/meminfo), or 16 GiB
/// where that cannot be read.
pub fn memory_limit_bytes() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|info| {
            let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kib * 1024 / 2)
        })
        .unwrap_or(16 << 30)
}

/// Most photons whose maps fit `limit` bytes at [`STORED_PER_EMITTED`] stored photons each,
/// while they are built.
pub fn max_photons(limit: u64) -> u64 {
    limit / (STORED_PER_EMITTED * PhotonMap::BUILD_BYTES_PER_PHOTON as u64)
}

/// A size such as `--max-memory`: bytes, or a number with a unit: `K`, `M`, `G`, `T` (also
/// `KB`, `KiB`, ...; all binary, 1G = 2^30 bytes), case-insensitive: `8G`, `512M`, `1.5GiB`,
/// `1000000`. Zero, negative, non-finite and anything else is refused.
pub fn parse_size(text: &str) -> std::result::Result<u64, String> {
    let t = text.trim();
    let split = t.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(t.len());
    let (number, unit) = (t[..split].trim(), t[split..].trim().to_ascii_lowercase());
    let scale: f64 = match unit.as_str() {
        "" | "b" => 1.0,
        "k" | "kb" | "kib" => 1024.0,
        "m" | "mb" | "mib" => MIB,
        "g" | "gb" | "gib" => 1024.0 * MIB,
        "t" | "tb" | "tib" => 1024.0 * 1024.0 * MIB,
        _ => {
            return Err(format!(
                "unknown unit '{}' (a size is bytes or a number with K, M, G or T: 512M, 1.5G)",
                &t[split..]
            ))
        }
    };
    let not_a_size = || "not a size (bytes, or a number with K, M, G or T: 512M, 1.5G)".to_string();
    if number.is_empty() {
        return Err(not_a_size());
    }
    let value: f64 = number.parse().map_err(|_| not_a_size())?;
    let bytes = value * scale;
    if !(bytes.is_finite() && bytes >= 1.0) {
        return Err("must be a size of at least 1 byte".to_string());
    }
    if bytes > u64::MAX as f64 {
        return Err("is more bytes than a 64-bit count holds".to_string());
    }
    Ok(bytes as u64)
}

/// `bytes` in MiB or GiB, as a message says it.
pub fn format_bytes(bytes: u64) -> String {
    let mib = bytes as f64 / MIB;
    if mib >= 1024.0 {
        format!("{:.2} GiB", mib / 1024.0)
    } else if mib >= 10.0 {
        format!("{mib:.0} MiB")
    } else {
        format!("{mib:.1} MiB")
    }
}

/// Gives the memory freed so far back to the operating system (glibc's `malloc_trim`; a no-op
/// elsewhere). Without it, freed blocks in the middle of an allocator arena stay resident and
/// count towards the peak of later stages.
pub fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn malloc_trim(pad: usize) -> std::ffi::c_int;
        }
        // SAFETY: malloc_trim takes no pointers and only returns free pages of the heap to
        // the system; it is safe to call at any time from any thread.
        unsafe {
            malloc_trim(0);
        }
    }
}

/// Bytes the loaded scene holds: triangles, primitives, instances, textures and the BVH.
pub fn scene_bytes(scene: &Scene) -> u64 {
    let primitives: usize = scene
        .primitives
        .iter()
        .map(|p| {
            p.positions.len() * std::mem::size_of::<Vec3>()
                + p.normals.len() * std::mem::size_of::<Vec3>()
                + p.uv0.len() * std::mem::size_of::<Vec2>()
                + p.indices.len() * std::mem::size_of::<[u32; 3]>()
        })
        .sum();
    let textures: usize = scene
        .textures
        .iter()
        .map(|t| t.texels.len() * std::mem::size_of::<[f32; 4]>())
        .sum();
    (scene.triangles.len() * (std::mem::size_of::<Triangle>() + std::mem::size_of::<u32>())
        + primitives
        + scene.instances.len() * std::mem::size_of::<Instance>()
        + textures
        + scene.bvh.memory_bytes()) as u64
}

/// The counts a bake's estimate is made of, predicted or known.
#[derive(Clone, Copy, Debug, Default)]
pub struct BakeSizes {
    /// [`scene_bytes`].
    pub scene_bytes: u64,
    pub triangles: u64,
    /// The atlas's charts: UVs, vertex references and indices.
    pub chart_bytes: u64,
    /// The light-mapped .glb's vertex and index data: per light-mapped instance, each vertex's
    /// position, normal and both UVs, and the indices.
    pub glb_bytes: u64,
    /// Texels over all pages, and of one page.
    pub atlas_texels: u64,
    pub page_texels: u64,
    pub pages: u64,
    pub covered_texels: u64,
    pub samples: u64,
    /// Photons stored in the global and caustic maps together.
    pub stored_photons: u64,
    /// Of them, in the global map (the precomputed irradiance takes every 4th).
    pub stored_global: u64,
    pub patches: u64,
    /// Worker threads.
    pub threads: u64,
}

/// Samples per covered texel before the unwrap is known (the shipped scenes take 1.01 to
/// 1.12).
const SAMPLES_PER_COVERED: f64 = 1.1;

/// Covered texels per atlas texel before the unwrap is known (the shipped scenes' atlases are
/// 74–98% covered; the city's two fixed 4096² pages 15%: the check after the unwrap knows).
const COVERAGE: f64 = 0.75;

impl BakeSizes {
    /// The counts predicted right after loading, before the unwrap: covered texels from the
    /// surface area at `texels_per_unit`, stored photons from a pilot trace, patches from
    /// the patch size.
    pub fn after_load(opts: &BakeOptions, scene: &Scene, texels_per_unit: f32) -> BakeSizes {
        let area: f64 = scene.triangles.iter().map(|t| t.area() as f64).sum();
        let covered = (area * (texels_per_unit as f64).powi(2)).ceil() as u64;
        let atlas = (covered as f64 / COVERAGE) as u64;
        let pages = atlas
            .div_ceil(opts.max_atlas as u64 * opts.max_atlas as u64)
            .max(1);
        let (stored_photons, stored_global) = if uses_photons(opts.method) {
            let emitted = opts.photons.unwrap_or(opts.quality.settings().photons);
            pilot_stored_photons(scene, emitted, opts.seed)
        } else {
            (0, 0)
        };
        let patches = if uses_radiosity(opts.method) {
            PatchSet::count(scene, opts.patch_size)
        } else {
            0
        };
        BakeSizes {
            scene_bytes: scene_bytes(scene),
            triangles: scene.triangles.len() as u64,
            chart_bytes: 0,
            glb_bytes: 0,
            atlas_texels: atlas,
            page_texels: atlas.div_ceil(pages),
            pages,
            covered_texels: covered,
            samples: (covered as f64 * SAMPLES_PER_COVERED) as u64,
            stored_photons,
            stored_global,
            patches,
            threads: rayon::current_num_threads() as u64,
        }
    }
}

/// Stored photons (global and caustic maps together, and global alone) that emitting
/// `emitted` photons gives, from a pilot trace of [`PILOT_PHOTONS`] photons of the same
/// emission sequence.
fn pilot_stored_photons(scene: &Scene, emitted: u64, seed: u64) -> (u64, u64) {
    let pilot = emitted.min(PILOT_PHOTONS);
    if pilot == 0 {
        return (0, 0);
    }
    let maps = trace_photons(
        scene,
        &PhotonSettings {
            photons: pilot,
            seed,
            ..PhotonSettings::default()
        },
        &|_| {},
    );
    let scale = emitted as f64 / pilot as f64;
    let (global, caustic) = (maps.stats.stored_global, maps.stats.stored_caustic);
    (
        ((global + caustic) as f64 * scale).ceil() as u64,
        (global as f64 * scale).ceil() as u64,
    )
}

/// The counts right after the unwrap: `sizes` with the atlas's texels, and the covered
/// texels and samples its charts give. A chart covers its area in texels plus about half a
/// texel along its boundary (rasterisation is conservative); a texel that a triangle edge
/// crosses takes up to `samples_per_texel` samples instead of one.
pub fn atlas_sizes(sizes: &BakeSizes, atlas: &Atlas, samples_per_texel: u32) -> BakeSizes {
    let (w, h) = (atlas.width as f64, atlas.height as f64);
    let mut area = 0.0f64;
    let mut boundary = 0.0f64;
    let mut inner = 0.0f64;
    let mut chart_bytes = 0u64;
    let mut glb_bytes = 0u64;
    let vertex_bytes = 2 * std::mem::size_of::<Vec3>() + 2 * std::mem::size_of::<Vec2>();
    for mesh in &atlas.meshes {
        chart_bytes += (mesh.xref.len() * std::mem::size_of::<u32>()
            + mesh.indices.len() * std::mem::size_of::<u32>()) as u64;
        glb_bytes += (mesh.instances.len()
            * (mesh.xref.len() * vertex_bytes + mesh.indices.len() * std::mem::size_of::<u32>()))
            as u64;
        // Edges by their vertices: those of one triangle bound a chart (the unwrap splits
        // vertices at seams), those of two lie inside one.
        let mut uses: HashMap<(u32, u32), u32> = HashMap::new();
        for t in mesh.indices.chunks_exact(3) {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *uses.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        for inst in &mesh.instances {
            chart_bytes += (inst.uv.len() * std::mem::size_of::<Vec2>()) as u64;
            let texel = |v: u32| {
                let uv = inst.uv[v as usize];
                (uv.x as f64 * w, uv.y as f64 * h)
            };
            for t in mesh.indices.chunks_exact(3) {
                let [a, b, c] = [texel(t[0]), texel(t[1]), texel(t[2])];
                area += 0.5 * ((b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1)).abs();
            }
            for (&(a, b), &n) in &uses {
                let (pa, pb) = (texel(a), texel(b));
                let length = (pb.0 - pa.0).hypot(pb.1 - pa.1);
                if n == 1 {
                    boundary += length;
                } else {
                    inner += length;
                }
            }
        }
    }
    let covered = (area + 0.5 * boundary).ceil() as u64;
    let grid = (samples_per_texel.max(1) as f64).sqrt().ceil();
    // Texels an edge crosses (about 1.27 per texel of length, 4/π, on a chart's boundary half
    // that, being half covered) take up to grid² samples for the one of an inner texel.
    let crossed = (inner + 0.5 * boundary) * 4.0 / std::f64::consts::PI;
    let samples = covered as f64 + crossed * (grid * grid - 1.0) * 0.5;
    let page_texels = atlas.width as u64 * atlas.height as u64;
    BakeSizes {
        chart_bytes,
        glb_bytes,
        atlas_texels: page_texels * atlas.pages as u64,
        page_texels,
        pages: atlas.pages as u64,
        covered_texels: covered,
        samples: samples.ceil() as u64,
        ..*sizes
    }
}

/// The counts once the texels are rasterised: `sizes` with the layout's own.
pub fn layout_sizes(sizes: &BakeSizes, layout: &TexelLayout) -> BakeSizes {
    BakeSizes {
        covered_texels: layout.covered_count() as u64,
        samples: layout.samples.len() as u64,
        ..*sizes
    }
}

fn uses_photons(method: Method) -> bool {
    matches!(method, Method::Photon | Method::Both)
}

fn uses_radiosity(method: Method) -> bool {
    matches!(method, Method::Radiosity | Method::Both)
}

/// The estimate of a bake with `opts` and the counts `sizes`.
pub fn bake_estimate(opts: &BakeOptions, sizes: &BakeSizes) -> MemoryEstimate {
    let s = sizes;
    const TEXELS: &str = "--texels-per-unit";
    let common = |name: &str| {
        MemoryPhase::new(name)
            .part("process", BASE_BYTES, "--max-memory")
            .part("scene and BVH", s.scene_bytes, "--max-memory")
            .part(
                "atlas charts",
                s.chart_bytes + s.triangles * std::mem::size_of::<Option<TriangleUv>>() as u64,
                TEXELS,
            )
            .part(
                "texel layout",
                TexelLayout::bytes_for(s.atlas_texels, s.samples),
                TEXELS,
            )
    };
    let bake_sums = s.covered_texels * bake::BAKE_BYTES_PER_COVERED as u64
        + s.atlas_texels * bake::BAKE_BYTES_PER_TEXEL as u64;
    let lightmap = s.atlas_texels * Lightmap::BYTES_PER_TEXEL as u64;
    // What `--directional` adds to the photon method's bake and map.
    let (photon_bake_sums, photon_lightmap) = if opts.directional {
        (
            bake_sums + s.covered_texels * bake::DIRECTIONAL_BAKE_BYTES_PER_COVERED as u64,
            lightmap + s.atlas_texels * Lightmap::DIRECTIONAL_BYTES_PER_TEXEL as u64,
        )
    } else {
        (bake_sums, lightmap)
    };
    let precomputed = if opts.indirect == PhotonIndirect::Gather {
        s.stored_global.div_ceil(4) * PrecomputedIrradiance::BYTES_PER_POINT as u64
    } else {
        0
    };
    let photon_maps = s.stored_photons * PhotonMap::BYTES_PER_PHOTON as u64 + precomputed;
    let photons = uses_photons(opts.method);
    let methods = photons as u64 + uses_radiosity(opts.method) as u64;

    let mut phases = vec![common("texels").part(
        "rasterisation",
        s.covered_texels * RASTER_BYTES_PER_COVERED as u64
            + s.samples * RASTER_BYTES_PER_SAMPLE as u64,
        TEXELS,
    )];
    if photons {
        phases.push(common("photons").part(
            "photon maps (building)",
            s.stored_photons * PhotonMap::BUILD_BYTES_PER_PHOTON as u64,
            "--photons",
        ));
        phases.push(
            common("light map")
                .part("photon maps", photon_maps, "--photons")
                .part("bake sums", photon_bake_sums, TEXELS)
                .part("light map", photon_lightmap, TEXELS),
        );
    }
    if uses_radiosity(opts.method) {
        let held = |phase: MemoryPhase| {
            if photons {
                phase.part("photon maps", photon_maps, "--photons").part(
                    "photon light map",
                    photon_lightmap,
                    TEXELS,
                )
            } else {
                phase
            }
        };
        let solution = s.patches
            * (std::mem::size_of::<Patch>() + 2 * std::mem::size_of::<Irradiance>()) as u64;
        phases.push(held(common("radiosity")).part("patches", solution, "--patch-size"));
        for part in radiosity_parts(opts, s) {
            let last = phases.last_mut().expect("the radiosity phase");
            last.parts.push(part);
        }
        phases.push(
            held(common("rad. map"))
                .part("patches", solution, "--patch-size")
                .part("bake sums", bake_sums, TEXELS)
                .part("light map", lightmap, TEXELS),
        );
    }
    // Output: every method's map, and per thread the one page image its file job holds with
    // the encoder's copy of it (measured on the city); then the .glb: the total map's pages,
    // the light-mapped
    // primitives (the charts again) and the file's buffer as it grows and is assembled
    // (about three copies of its data, measured on the city).
    let rgba = std::mem::size_of::<[f32; 4]>() as u64;
    let maps = methods * lightmap + photons as u64 * (photon_lightmap - lightmap);
    phases.push(common("output").part("light maps", maps, TEXELS).part(
        "images",
        2 * (4 * s.pages).min(s.threads) * s.page_texels * rgba,
        TEXELS,
    ));
    phases.push(
        common("scene.glb")
            .part("light maps", maps, TEXELS)
            .part("images", s.atlas_texels * rgba, TEXELS)
            .part("glb data", s.chart_bytes + 3 * s.glb_bytes, "--max-memory"),
    );
    MemoryEstimate { phases }
}

/// The radiosity solver's parts beyond the patches: form-factor rows or matrix, hemicube
/// buffers per thread.
fn radiosity_parts(opts: &BakeOptions, s: &BakeSizes) -> Vec<MemoryPart> {
    let n = s.patches;
    let settings = RadiositySettings::default();
    let f32b = std::mem::size_of::<f32>() as u64;
    let mut parts = Vec::new();
    let mut push = |name: &str, bytes: u64, flag: &str| {
        parts.push(MemoryPart {
            name: name.to_string(),
            bytes,
            flag: flag.to_string(),
        })
    };
    match opts.solver {
        Solver::Shooting => push(
            "form-factor rows",
            // Each shooter's row of receivers (index and factor) and each thread's dense row.
            settings.shooters_per_step as u64 * n * (std::mem::size_of::<(u32, f32)>() as u64)
                + s.threads * n * f32b,
            "--patch-size",
        ),
        Solver::Jacobi | Solver::GaussSeidel => {
            push("form-factor matrix", n * n * f32b, "--patch-size")
        }
    }
    if opts.form_factors == FormFactorMethod::Hemicube {
        push(
            "hemicube buffers",
            HemicubeFormFactors::shared_bytes(opts.hemicube, s.triangles)
                + s.threads * HemicubeFormFactors::scratch_bytes(opts.hemicube, n),
            "--hemicube",
        );
    }
    parts
}

/// The check of a bake before loading: the process and the hemicube buffers (the photons'
/// bound, [`max_photons`], is checked with `--photons`; the pilot trace after loading gives
/// their estimate).
pub fn bake_check_before_load(opts: &BakeOptions, limit: &MemoryLimit) -> Result<()> {
    let threads = rayon::current_num_threads() as u64;
    let mut phase = MemoryPhase::new("before loading").part("process", BASE_BYTES, "--max-memory");
    if uses_radiosity(opts.method) && opts.form_factors == FormFactorMethod::Hemicube {
        phase = phase.part(
            "hemicube buffers",
            threads * HemicubeFormFactors::scratch_bytes(opts.hemicube, 0)
                + HemicubeFormFactors::shared_bytes(opts.hemicube, 0),
            "--hemicube",
        );
    }
    MemoryEstimate {
        phases: vec![phase],
    }
    .check("the bake", limit)
}

/// What a render's estimate is made of beyond its options.
#[derive(Clone, Copy, Debug, Default)]
pub struct RenderSizes {
    /// [`scene_bytes`] (0 before loading).
    pub scene_bytes: u64,
    /// Texels of the baked atlas over all pages and of one page (`--indirect lightmap`).
    pub atlas_texels: u64,
    pub page_texels: u64,
    /// Photons stored for `--indirect gather`, and of them in the global map.
    pub stored_photons: u64,
    pub stored_global: u64,
}

impl RenderSizes {
    /// Before loading: the atlas of the bake in `lightmaps`, from its report.json, when it
    /// holds one (the photons of `--indirect gather` are known after loading).
    pub fn before_load(opts: &RenderOptions, lightmaps: &std::path::Path) -> RenderSizes {
        let mut sizes = RenderSizes::default();
        if opts.indirect == RenderIndirect::Lightmap {
            if let Ok(report) = super::Report::read(lightmaps) {
                let a = &report.atlas;
                sizes.page_texels = a.width as u64 * a.height as u64;
                sizes.atlas_texels = sizes.page_texels * a.pages as u64;
            }
        }
        sizes
    }

    /// After loading `scene`: its bytes, and the stored photons of a pilot trace.
    pub fn after_load(&self, opts: &RenderOptions, scene: &Scene) -> RenderSizes {
        let (stored_photons, stored_global) = if opts.indirect == RenderIndirect::Gather {
            pilot_stored_photons(scene, opts.photons, opts.seed)
        } else {
            (0, 0)
        };
        RenderSizes {
            scene_bytes: scene_bytes(scene),
            stored_photons,
            stored_global,
            ..*self
        }
    }
}

/// The estimate of a render with `opts` and the counts `sizes`.
pub fn render_estimate(opts: &RenderOptions, sizes: &RenderSizes) -> MemoryEstimate {
    let s = sizes;
    let pixels = opts.width as u64 * opts.height as u64;
    let (rgb, rgba) = (
        std::mem::size_of::<crate::math::Rgb>() as u64,
        std::mem::size_of::<[f32; 4]>() as u64,
    );
    let common = |name: &str| {
        MemoryPhase::new(name)
            .part("process", BASE_BYTES, "--max-memory")
            .part("scene and BVH", s.scene_bytes, "--max-memory")
            .part("light-map lookup", s.atlas_texels * rgba, "--max-memory")
            .part(
                "photon maps",
                s.stored_photons * PhotonMap::BYTES_PER_PHOTON as u64
                    + s.stored_global.div_ceil(4) * PrecomputedIrradiance::BYTES_PER_POINT as u64,
                "--photons",
            )
    };
    MemoryEstimate {
        phases: vec![
            common("light maps").part(
                "light-map pages (reading)",
                s.page_texels * rgba,
                "--max-memory",
            ),
            // The tiles' pixels and the image they are copied into.
            common("render").part("image", 2 * pixels * rgb, "--width"),
            // The image, its RGBA copy and the EXR encoder's.
            common("output").part("image", pixels * (rgb + 2 * rgba), "--width"),
        ],
    }
}
