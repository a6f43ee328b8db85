//! Every setting's range, checked in one place before any work: [`BakeOptions::validate`],
//! [`RenderOptions::validate`] and [`validate_threads`] before the scene is loaded, and
//! [`validate_for_scene`] for the settings whose cost depends on the scene (patch size,
//! texel density) right after loading it, before anything is written.
//!
//! Memory is checked in the same places: each check adds the parts of the estimate
//! ([`super::memory`]) known by then.
//!
//! A bad setting is an [`Error::Setting`] naming the flag as the CLI spells it, on one line:
//! `--patch-size must be a finite number > 0 (got NaN)`.

use super::memory::{self, BakeSizes, MemoryLimit, RenderSizes};
use super::{BakeOptions, Method, RenderIndirect, RenderOptions};
use crate::error::{Error, Result};
use crate::output::{occupant, Occupant};
use crate::radiosity::{PatchSet, RadiositySettings, Solver};
use crate::scene::Scene;
use std::path::Path;

/// Largest hemicube resolution: 3·2048² cells, 8 bytes each per worker thread (depth and item
/// buffers) plus 8 shared (delta form factors), about 100 MB a thread.
pub const MAX_HEMICUBE: usize = 2048;

/// Most radiosity patches (about 200 bytes each with the solver's per-patch state).
pub const MAX_PATCHES: u64 = 1 << 20;

/// Most light-probe candidates (`--max-probes`): 2^20 probes take about 100 MB of JSON.
pub const MAX_PROBES: u64 = 1 << 20;

/// Most light-map texels of surface a `--texels-per-unit` may ask for (4 × the production
/// preset's budget).
pub const MAX_TEXELS: f64 = 64.0e6;

/// Largest atlas page side in texels, and the smallest.
pub const MAX_ATLAS: u32 = 16384;
pub const MIN_ATLAS: u32 = 64;

/// Largest rendered image side, and most pixels (8192², about 1.6 GB of f32 RGBA and radiance).
pub const MAX_IMAGE_SIDE: u32 = 16384;
pub const MAX_IMAGE_PIXELS: u64 = 8192 * 8192;

/// Most samples per pixel.
pub const MAX_SPP: u32 = 1 << 16;

/// Largest exposure compensation in stops, either way.
pub const MAX_EXPOSURE_STOPS: f32 = 64.0;

/// Most worker threads: 4 × the available parallelism, and at least 64.
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (4 * cores).max(64)
}

/// `--threads`: 1 to [`max_threads`].
pub fn validate_threads(threads: Option<usize>) -> Result<()> {
    match threads {
        Some(n) => in_range("--threads", n as u64, 1, max_threads() as u64),
        None => Ok(()),
    }
}

impl BakeOptions {
    /// Checks every setting's range (those that need the scene are in
    /// [`validate_for_scene`]) and that `--out` replaces nothing kiln did not write.
    pub fn validate(&self) -> Result<()> {
        let limit = MemoryLimit::new(self.max_memory);
        if let Some(photons) = self.photons {
            validate_photons(photons, &limit)?;
        }
        if let Some(tpu) = self.texels_per_unit {
            positive("--texels-per-unit", tpu)?;
        }
        in_range(
            "--max-atlas",
            self.max_atlas as u64,
            MIN_ATLAS as u64,
            MAX_ATLAS as u64,
        )?;
        positive("--patch-size", self.patch_size)?;
        if self.directional && self.method == Method::Radiosity {
            return Err(Error::setting(
                "--directional",
                "bakes the photon method's light directions (radiosity's solution has none): \
                 use --method photon or both",
            ));
        }
        in_range("--max-probes", self.max_probes as u64, 1, MAX_PROBES)?;
        if self.hemicube < 2 || self.hemicube > MAX_HEMICUBE || self.hemicube % 2 == 1 {
            return Err(Error::setting(
                "--hemicube",
                format!(
                    "must be an even number of cells from 2 to {MAX_HEMICUBE} (got {})",
                    self.hemicube
                ),
            ));
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(Error::setting(
                "--tolerance",
                format!("must be a number in (0, 1) (got {})", self.tolerance),
            ));
        }
        memory::bake_check_before_load(self, &limit)?;
        let out = self.out_dir();
        if self.force {
            return Ok(());
        }
        let refuse = |what: &str| {
            Error::setting(
                "--out",
                format!(
                    "{} {what} that kiln did not write: refusing to replace it (--force \
                     replaces it)",
                    out.display()
                ),
            )
        };
        match occupant(&out)
            .map_err(|e| Error::setting("--out", format!("{}: {e}", out.display())))?
        {
            Occupant::Nothing | Occupant::KilnBake | Occupant::KilnShard => Ok(()),
            Occupant::File => Err(refuse("is a file")),
            Occupant::ForeignFolder => Err(refuse("is a folder")),
        }
    }
}

/// The settings whose cost depends on the scene, checked right after loading it: the
/// radiosity patch count of `--patch-size` (and the explicit-matrix solvers' limit), the
/// texels of surface at `--texels-per-unit`, and the memory estimate with the counts known
/// now (at `texels_per_unit`, the density the bake will use), which it returns.
pub fn validate_for_scene(
    opts: &BakeOptions,
    scene: &Scene,
    texels_per_unit: f32,
) -> Result<BakeSizes> {
    if let Some(tpu) = opts.texels_per_unit {
        let area: f64 = scene.triangles.iter().map(|t| t.area() as f64).sum();
        let texels = area * (tpu as f64).powi(2);
        if texels > MAX_TEXELS {
            return Err(Error::setting(
                "--texels-per-unit",
                format!(
                    "{tpu} gives {:.0} M texels over the scene's {area:.1} m² (at most {:.0} M: \
                     at most {:.1} texels/m here)",
                    texels / 1e6,
                    MAX_TEXELS / 1e6,
                    (MAX_TEXELS / area).sqrt()
                ),
            ));
        }
    }
    if matches!(opts.method, Method::Radiosity | Method::Both) {
        let patches = PatchSet::count(scene, opts.patch_size);
        if patches > MAX_PATCHES {
            return Err(Error::setting(
                "--patch-size",
                format!(
                    "{} m makes {patches} radiosity patches of this scene (at most {MAX_PATCHES})",
                    opts.patch_size
                ),
            ));
        }
        let limit = RadiositySettings::default().max_matrix_patches as u64;
        if opts.solver != Solver::Shooting && patches > limit {
            return Err(Error::setting(
                "--solver",
                format!(
                    "{} needs a {patches}² form-factor matrix at --patch-size {} (at most \
                     {limit} patches): use --solver shooting or a larger --patch-size",
                    opts.solver.name(),
                    opts.patch_size
                ),
            ));
        }
    }
    let sizes = BakeSizes::after_load(opts, scene, texels_per_unit);
    memory::bake_estimate(opts, &sizes).check("the bake", &MemoryLimit::new(opts.max_memory))?;
    Ok(sizes)
}

impl RenderOptions {
    /// Checks every setting's range and that `--lightmaps` names a bake (an input folder is
    /// never baked into).
    pub fn validate(&self) -> Result<()> {
        in_range("--width", self.width as u64, 1, MAX_IMAGE_SIDE as u64)?;
        in_range("--height", self.height as u64, 1, MAX_IMAGE_SIDE as u64)?;
        let pixels = self.width as u64 * self.height as u64;
        if pixels > MAX_IMAGE_PIXELS {
            return Err(Error::setting(
                "--width",
                format!(
                    "× --height must be at most {MAX_IMAGE_PIXELS} pixels (got {}×{} = {pixels})",
                    self.width, self.height
                ),
            ));
        }
        in_range("--spp", self.spp as u64, 1, MAX_SPP as u64)?;
        let limit = MemoryLimit::new(self.max_memory);
        if self.indirect == RenderIndirect::Gather {
            validate_photons(self.photons, &limit)?;
        }
        if !(-MAX_EXPOSURE_STOPS..=MAX_EXPOSURE_STOPS).contains(&self.exposure_stops) {
            return Err(Error::setting(
                "--exposure",
                format!(
                    "must be a finite number of stops in [-{MAX_EXPOSURE_STOPS}, \
                     {MAX_EXPOSURE_STOPS}] (got {})",
                    self.exposure_stops
                ),
            ));
        }
        if let Some(dir) = &self.lightmaps {
            if self.indirect == RenderIndirect::Lightmap && !holds_bake(dir) {
                return Err(Error::setting(
                    "--lightmaps",
                    format!(
                        "{} holds no bake (no kiln report.json); bake one with `kiln bake {} \
                         --out {}`",
                        dir.display(),
                        self.scene.display(),
                        dir.display()
                    ),
                ));
            }
        }
        let sizes = RenderSizes::before_load(self, &self.lightmaps_dir());
        memory::render_estimate(self, &sizes).check("the render", &limit)?;
        Ok(())
    }
}

/// Whether `dir` is a folder kiln baked.
pub(super) fn holds_bake(dir: &Path) -> bool {
    matches!(occupant(dir), Ok(Occupant::KilnBake))
}

/// `--photons`: 1 to [`memory::max_photons`] of the memory limit.
fn validate_photons(photons: u64, limit: &MemoryLimit) -> Result<()> {
    let max = memory::max_photons(limit.bytes);
    if (1..=max).contains(&photons) {
        return Ok(());
    }
    Err(Error::setting(
        "--photons",
        format!(
            "must be from 1 to {max}: up to {} stored photons of {} bytes each while the maps \
             are built, per emitted photon, within the {} memory limit (--max-memory) \
             (got {photons})",
            memory::STORED_PER_EMITTED,
            crate::photon::PhotonMap::BUILD_BYTES_PER_PHOTON,
            memory::format_bytes(limit.bytes)
        ),
    ))
}

/// A finite number above zero.
fn positive(flag: &'static str, value: f32) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::setting(
            flag,
            format!("must be a finite number > 0 (got {value})"),
        ))
    }
}

/// An integer in `min..=max`.
fn in_range(flag: &'static str, value: u64, min: u64, max: u64) -> Result<()> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(Error::setting(
            flag,
            format!("must be an integer from {min} to {max} (got {value})"),
        ))
    }
}
