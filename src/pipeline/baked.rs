//! Reading a finished bake back: its `report.json`, its atlas (re-derived from the report's
//! settings: the unwrap is deterministic) and its light maps, for `kiln render` and
//! `kiln compare`.

use super::{unwrap, SceneAtlas};
use crate::error::{Error, Result};
use crate::lightmap::bake::Component;
use crate::lightmap::lookup::{LightmapLookup, TriangleUv};
use crate::lightmap::AtlasSettings;
use crate::output;
use crate::scene::Scene;
use std::path::{Path, PathBuf};

/// `dir/report.json`, parsed; errors name the file.
pub(super) fn read_report(dir: &Path) -> Result<serde_json::Value> {
    let path = dir.join("report.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| Error::input(&path, format!("cannot read: {e}")))?;
    serde_json::from_str(&text).map_err(|e| Error::input(&path, format!("invalid report: {e}")))
}

/// A bake's atlas for its scene, and where its light maps lie.
pub(super) struct BakedAtlas {
    dir: PathBuf,
    pub scene_atlas: SceneAtlas,
    /// Per scene triangle, where it lies in the atlas.
    triangle_uvs: Vec<Option<TriangleUv>>,
}

impl BakedAtlas {
    /// The atlas of the bake in `dir` (whose parsed report is `report`) for `scene`.
    pub fn new(scene: &Scene, dir: &Path, report: &serde_json::Value) -> Result<BakedAtlas> {
        let report_path = dir.join("report.json");
        let tpu = report["atlas"]["texels_per_unit"]
            .as_f64()
            .ok_or_else(|| Error::input(&report_path, "no atlas.texels_per_unit"))?;
        let max_size = report["atlas"]["max_size"].as_u64().unwrap_or(4096) as u32;
        let scene_atlas = unwrap(
            scene,
            &AtlasSettings {
                texels_per_unit: tpu as f32,
                max_size,
                ..AtlasSettings::default()
            },
        )?;
        let triangle_uvs = scene_atlas.triangle_uvs(scene);
        Ok(BakedAtlas {
            dir: dir.to_path_buf(),
            scene_atlas,
            triangle_uvs,
        })
    }

    /// Texels of one atlas page.
    pub fn page_texels(&self) -> usize {
        (self.scene_atlas.atlas.width * self.scene_atlas.atlas.height) as usize
    }

    /// Every page of light map `component` of `method` ("photon" or "radiosity"), page after
    /// page. Errors name the file: unreadable, or not the size of the scene's atlas (the scene
    /// changed since the bake).
    pub fn read(&self, method: &str, component: Component) -> Result<Vec<[f32; 4]>> {
        let atlas = &self.scene_atlas.atlas;
        let mut pixels = Vec::with_capacity(self.page_texels() * atlas.pages as usize);
        for page in 0..atlas.pages {
            let suffix = if page == 0 {
                String::new()
            } else {
                format!("-{page}")
            };
            let path = self
                .dir
                .join(method)
                .join(format!("{}{suffix}.exr", component.name()));
            let img = output::read_exr(&path).map_err(|e| Error::input(&path, e.to_string()))?;
            if (img.width, img.height) != (atlas.width, atlas.height) {
                return Err(Error::input(
                    &path,
                    format!(
                        "light map is {}×{} but the scene's atlas is {}×{}: bake again",
                        img.width, img.height, atlas.width, atlas.height
                    ),
                ));
            }
            pixels.extend(img.pixels);
        }
        Ok(pixels)
    }

    /// A light map's pixels (as [`Self::read`] returns them) as a lookup at surface points.
    pub fn lookup(&self, pixels: Vec<[f32; 4]>) -> LightmapLookup {
        let atlas = &self.scene_atlas.atlas;
        LightmapLookup::new(atlas.width, atlas.height, pixels, self.triangle_uvs.clone())
    }
}

/// Reads light map `component` of a bake in `dir` for `scene`. `method` is the subfolder,
/// "photon" or "radiosity"; `None` takes the photon maps where the bake has them, else the
/// radiosity maps.
///
/// Errors name the file: a missing or unreadable report or map, or a map whose size is not the
/// scene's atlas (the scene changed since the bake).
pub fn load_lightmap(
    scene: &Scene,
    dir: &Path,
    method: Option<&str>,
    component: Component,
) -> Result<LightmapLookup> {
    let atlas = BakedAtlas::new(scene, dir, &read_report(dir)?)?;
    let method = method.unwrap_or(if dir.join("photon").is_dir() {
        "photon"
    } else {
        "radiosity"
    });
    Ok(atlas.lookup(atlas.read(method, component)?))
}
