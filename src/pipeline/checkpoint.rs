//! Finished light-map tiles on disk, so that no finished work is lost and a bake can be shared
//! out among machines:
//!
//! - every bake writes each tile as it finishes into a **checkpoint** folder beside its output
//!   (`baked/.cornell-box.checkpoint/`), kept when the bake is interrupted or fails and removed
//!   once the output is in place; `kiln bake --resume` reads the tiles it holds instead of
//!   baking them again;
//! - `kiln bake --shard I/N --out DIR` bakes only the I-th share of the tiles and writes them
//!   into DIR with a [`ShardManifest`] (`shard.json`), skipping the outputs;
//! - `kiln merge DIR...` bakes the rest of the pipeline with every tile read from the shards.
//!
//! A tile's bits do not depend on which tiles were baked with it
//! ([`crate::lightmap::tiles`]), so a resumed bake and merged shards give exactly the bits of
//! one uninterrupted bake. Every tile file carries the bake's key ([`bake_key`]): a digest of
//! kiln's version, the scene's content, every setting that changes a texel, and the atlas;
//! tiles of any other bake are never read.

use super::{BakeInputs, BakeOptions};
use crate::error::{Error, Result};
use crate::lightmap::tiles::{Shard, TileBake};
use crate::math::Digest;
use crate::output::OutputError;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::{Path, PathBuf};

/// The file that marks a checkpoint folder as kiln's, with the key of its bake.
const CHECKPOINT_FILE: &str = "checkpoint.json";
/// The file that marks a shard's folder.
pub const SHARD_FILE: &str = "shard.json";
/// The folder of a shard's tiles inside its output folder.
const SHARD_TILES: &str = "tiles";

/// What a checkpoint folder's [`CHECKPOINT_FILE`] says.
#[derive(Serialize, Deserialize)]
struct CheckpointMark {
    kiln: String,
    /// [`settings_digest`] in hex: checked before the scene is loaded.
    settings: String,
    /// [`bake_key`] in hex.
    key: String,
}

/// What `kiln bake --shard` writes beside its tiles, for `kiln merge`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShardManifest {
    /// kiln's version: shards of another version are not merged.
    pub kiln: String,
    /// [`bake_key`] in hex: every shard of one bake has the same.
    pub key: String,
    pub shard: Shard,
    /// The bake's options (the scene as an absolute path), which the merge bakes with.
    pub options: BakeOptions,
    /// Tiles of each method this shard holds.
    pub tiles: u32,
    /// Seconds the shard's stages took.
    pub seconds: f64,
}

/// A folder of tile files, `<folder>/<method>/<tile>.tile`, all of one bake (`key`).
#[derive(Clone, Debug)]
pub struct TileStore {
    folder: PathBuf,
    key: u64,
}

impl TileStore {
    /// The bake's key in hex, as the manifests write it.
    pub fn key_hex(&self) -> String {
        hex(self.key)
    }

    fn file(&self, method: &str, tile: u32) -> PathBuf {
        self.folder.join(method).join(format!("{tile:06}.tile"))
    }

    /// Tile `tile` of `method`, if the store holds it: `Ok(None)` when it does not, an error
    /// when the file is there but cannot be read or is not this bake's tile.
    pub fn read(&self, method: &str, tile: u32) -> Result<Option<TileBake>> {
        let file = self.file(method, tile);
        let bytes = match fs::read(&file) {
            Ok(bytes) => bytes,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(Error::unreadable(&file, OutputError::io(&file, e))),
        };
        TileBake::from_bytes(&bytes, self.key, tile)
            .map(Some)
            .map_err(|e| Error::input(&file, e.to_string()))
    }

    /// Writes a finished tile: into a temporary file, then renamed into place, so a tile file
    /// is whole or absent whenever the bake stops.
    pub fn write(&self, method: &str, tile: &TileBake) -> Result<()> {
        let file = self.file(method, tile.tile);
        let folder = file.parent().expect("tile files lie in a method folder");
        fs::create_dir_all(folder).map_err(|e| Error::io(folder, e))?;
        let partial = file.with_extension("partial");
        fs::write(&partial, tile.to_bytes(self.key)).map_err(|e| Error::io(&partial, e))?;
        fs::rename(&partial, &file).map_err(|e| Error::io(&file, e))
    }
}

/// Where a bake's light-map stages take finished tiles from, and put the ones they bake.
pub struct Tiles {
    /// Read first (the checkpoint with `--resume`; the shards for a merge).
    pub from: Vec<TileStore>,
    /// Where each tile baked is written (the checkpoint); `None` for a merge, which bakes none.
    pub to: Option<TileStore>,
}

/// The checkpoint folder of a bake into `out`: `.<name>.checkpoint` beside it.
pub fn checkpoint_folder(out: &Path) -> PathBuf {
    let name = out.file_name().unwrap_or_default().to_string_lossy();
    out.with_file_name(format!(".{name}.checkpoint"))
}

/// Refuses, before anything is loaded, a bake whose checkpoint folder holds something that is
/// not a kiln checkpoint, and a `--resume` whose checkpoint is of other settings (one of
/// another scene's content is found once the scene is loaded, by [`open_checkpoint`]).
pub fn check_checkpoint(opts: &BakeOptions) -> Result<()> {
    let folder = checkpoint_folder(&opts.out_dir());
    if !folder.exists() {
        return Ok(());
    }
    let Some(mark) = read_mark(&folder) else {
        return Err(not_a_checkpoint(&folder));
    };
    if opts.resume && mark.settings != hex(settings_digest(opts)) {
        return Err(other_checkpoint(&folder));
    }
    Ok(())
}

fn read_mark(folder: &Path) -> Option<CheckpointMark> {
    fs::read_to_string(folder.join(CHECKPOINT_FILE))
        .ok()
        .and_then(|text| serde_json::from_str(&text).ok())
}

fn not_a_checkpoint(folder: &Path) -> Error {
    Error::setting(
        "--out",
        format!(
            "{} is where this bake keeps its checkpoint, but it is not a kiln checkpoint: \
             refusing to replace it",
            folder.display()
        ),
    )
}

fn other_checkpoint(folder: &Path) -> Error {
    Error::setting(
        "--resume",
        format!(
            "the checkpoint {} is of another scene, other settings or another kiln version; \
             bake without --resume to start over",
            folder.display()
        ),
    )
}

/// Opens the checkpoint of a bake into `out` with key `key`: with `resume`, the one an earlier
/// bake of the same key left (a fresh one if there is none); without, a fresh one, replacing
/// the checkpoint of an earlier bake. Never removes a folder that is not a kiln checkpoint.
/// Returns the store and how many tiles it holds already.
pub fn open_checkpoint(opts: &BakeOptions, key: u64) -> Result<(TileStore, usize)> {
    let (out, resume) = (opts.out_dir(), opts.resume);
    let folder = checkpoint_folder(&out);
    let store = TileStore {
        folder: folder.clone(),
        key,
    };
    if folder.exists() {
        let Some(mark) = read_mark(&folder) else {
            return Err(not_a_checkpoint(&folder));
        };
        if resume && mark.key == hex(key) {
            let held = tile_files(&folder);
            return Ok((store, held));
        }
        if resume {
            return Err(other_checkpoint(&folder));
        }
        fs::remove_dir_all(&folder).map_err(|e| Error::io(&folder, e))?;
    }
    fs::create_dir_all(&folder).map_err(|e| Error::io(&folder, e))?;
    let mark = CheckpointMark {
        kiln: env!("CARGO_PKG_VERSION").to_string(),
        settings: hex(settings_digest(opts)),
        key: hex(key),
    };
    let file = folder.join(CHECKPOINT_FILE);
    let text = serde_json::to_string_pretty(&mark).expect("a mark serialises");
    fs::write(&file, text).map_err(|e| Error::io(&file, e))?;
    Ok((store, 0))
}

/// Removes a finished bake's checkpoint (best effort: the output is already in place).
pub fn remove_checkpoint(out: &Path) {
    let _ = fs::remove_dir_all(checkpoint_folder(out));
}

/// Tile files under `folder`, in every method's folder.
fn tile_files(folder: &Path) -> usize {
    fs::read_dir(folder)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|method| fs::read_dir(method.path()).ok())
        .flat_map(|files| files.flatten())
        .filter(|f| f.path().extension().is_some_and(|e| e == "tile"))
        .count()
}

/// Moves a shard's tiles from its checkpoint into its output folder `dir` and writes its
/// manifest there.
pub fn finish_shard(checkpoint: &TileStore, dir: &Path, manifest: &ShardManifest) -> Result<()> {
    let tiles = dir.join(SHARD_TILES);
    fs::create_dir_all(&tiles).map_err(|e| Error::io(&tiles, e))?;
    for entry in fs::read_dir(&checkpoint.folder)
        .map_err(|e| Error::io(&checkpoint.folder, e))?
        .flatten()
    {
        if entry.path().is_dir() {
            let to = tiles.join(entry.file_name());
            fs::rename(entry.path(), &to).map_err(|e| Error::io(&to, e))?;
        }
    }
    let file = dir.join(SHARD_FILE);
    let text = serde_json::to_string_pretty(manifest).expect("a manifest serialises");
    fs::write(&file, text).map_err(|e| Error::io(&file, e))
}

/// The shards of one bake, as `kiln merge` reads them.
pub struct Shards {
    /// The options the shards were baked with.
    pub options: BakeOptions,
    /// Their [`bake_key`].
    pub key: u64,
    /// Their tiles.
    pub stores: Vec<TileStore>,
}

/// The shards of one bake, read and checked for `kiln merge`: every share from 0 to N − 1
/// once, all of one key and of this kiln.
pub fn read_shards(dirs: &[PathBuf]) -> Result<Shards> {
    let mut manifests: Vec<(PathBuf, ShardManifest)> = Vec::new();
    for dir in dirs {
        let file = dir.join(SHARD_FILE);
        let text = fs::read_to_string(&file).map_err(|e| {
            Error::input(
                dir,
                format!("not a shard of a bake (no readable {SHARD_FILE}: {e})"),
            )
        })?;
        let manifest: ShardManifest = serde_json::from_str(&text)
            .map_err(|e| Error::input(&file, format!("not a kiln shard manifest: {e}")))?;
        if manifest.kiln != env!("CARGO_PKG_VERSION") {
            return Err(Error::input(
                &file,
                format!(
                    "baked by kiln {}, not this kiln {}: bake the shards again",
                    manifest.kiln,
                    env!("CARGO_PKG_VERSION")
                ),
            ));
        }
        manifests.push((file, manifest));
    }
    let Some((first_file, first)) = manifests.first() else {
        return Err(Error::setting("merge", "needs the shards' folders"));
    };
    let count = first.shard.count;
    let mut seen = vec![None::<&Path>; count as usize];
    for (file, m) in &manifests {
        if m.key != first.key || m.shard.count != count {
            return Err(Error::input(
                file,
                format!(
                    "a shard of another bake than {} (another scene, settings or shard count)",
                    first_file.display()
                ),
            ));
        }
        let slot = seen
            .get_mut(m.shard.index as usize)
            .ok_or_else(|| Error::input(file, "its shard index is not below its count"))?;
        if let Some(other) = slot {
            return Err(Error::input(
                file,
                format!(
                    "shard {}/{count} is also in {}",
                    m.shard.index,
                    other.display()
                ),
            ));
        }
        *slot = Some(file);
    }
    if let Some(missing) = seen.iter().position(Option::is_none) {
        return Err(Error::setting(
            "merge",
            format!("shard {missing}/{count} is missing: give the folders of all {count} shards"),
        ));
    }
    let key = u64::from_str_radix(&first.key, 16)
        .map_err(|_| Error::input(first_file, "its key is not a hex number"))?;
    let stores = dirs
        .iter()
        .map(|dir| TileStore {
            folder: dir.join(SHARD_TILES),
            key,
        })
        .collect();
    Ok(Shards {
        options: first.options.clone(),
        key,
        stores,
    })
}

/// The key of a bake's tiles: kiln's version and every setting that changes a texel
/// ([`settings_digest`]), the texel density the bake took, the scene's content (geometry,
/// materials, textures, lights) and the atlas's place of every triangle.
pub fn bake_key(inputs: &BakeInputs) -> u64 {
    let mut d = Digest::new();
    d.word(settings_digest(inputs.opts))
        .f32(inputs.atlas_settings.texels_per_unit)
        .word(scene_digest(inputs.scene))
        .bytes(super::uv_digest(&inputs.triangle_uvs).as_bytes());
    d.finish()
}

/// A digest of kiln's version and the settings that change a texel, as given (not the
/// output's: folder, .glb encoding, probes).
fn settings_digest(opts: &BakeOptions) -> u64 {
    let settings = KeyedSettings {
        kiln: env!("CARGO_PKG_VERSION"),
        method: opts.method,
        quality: opts.quality,
        photons: opts.photons,
        texels_per_unit: opts.texels_per_unit,
        max_atlas: opts.max_atlas,
        seed: opts.seed,
        indirect: opts.indirect,
        patch_size: opts.patch_size,
        hemicube: opts.hemicube,
        form_factors: opts.form_factors,
        solver: opts.solver,
        tolerance: opts.tolerance,
        ambient: opts.ambient,
        directional: opts.directional,
    };
    let json = serde_json::to_string(&settings).expect("settings serialise");
    Digest::new().bytes(json.as_bytes()).finish()
}

/// The settings [`settings_digest`] covers.
#[derive(Serialize)]
struct KeyedSettings {
    kiln: &'static str,
    method: super::Method,
    quality: super::Quality,
    photons: Option<u64>,
    texels_per_unit: Option<f32>,
    max_atlas: u32,
    seed: u64,
    indirect: super::PhotonIndirect,
    patch_size: f32,
    hemicube: usize,
    form_factors: crate::radiosity::FormFactorMethod,
    solver: crate::radiosity::Solver,
    tolerance: f32,
    ambient: bool,
    /// Left out when false, so that a plain bake keeps the key it had before the flag.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    directional: bool,
}

/// A digest of everything in `scene` that light depends on.
fn scene_digest(scene: &Scene) -> u64 {
    let mut d = Digest::new();
    for t in &scene.triangles {
        for v in [t.v0, t.v1, t.v2] {
            d.f32(v.x).f32(v.y).f32(v.z);
        }
    }
    for p in &scene.primitives {
        d.word(u64::from(p.material));
        for n in &p.normals {
            d.f32(n.x).f32(n.y).f32(n.z);
        }
        for uv in &p.uv0 {
            d.f32(uv.x).f32(uv.y);
        }
    }
    for i in &scene.instances {
        d.word(u64::from(i.primitive))
            .word(u64::from(i.first_triangle));
    }
    for t in &scene.textures {
        d.word(u64::from(t.width)).word(u64::from(t.height));
        for texel in &t.texels {
            for c in texel {
                d.f32(*c);
            }
        }
    }
    // Materials and lights by their Debug form, which prints every f32 exactly.
    d.bytes(format!("{:?}{:?}", scene.materials, scene.lights).as_bytes());
    d.finish()
}

fn hex(key: u64) -> String {
    format!("{key:016x}")
}
