//! Reading a finished bake back: its atlas and its light maps, for `kiln render` and
//! `kiln compare`. The atlas is unwrapped again with the settings the report records (the
//! unwrap is deterministic), and refused unless every triangle lands where the bake put it
//! (the report's UV digest).

use super::report::{uv_digest, Report, REPORT_FILE};
use super::{unwrap, SceneAtlas};
use crate::error::{Error, Result};
use crate::lightmap::bake::Component;
use crate::lightmap::lookup::{LightmapLookup, TriangleUv};
use crate::output;
use crate::scene::Scene;
use std::path::{Path, PathBuf};

/// A bake's atlas for its scene, and where its light maps lie.
pub(super) struct BakedAtlas {
    dir: PathBuf,
    pub scene_atlas: SceneAtlas,
    /// Per scene triangle, where it lies in the atlas.
    triangle_uvs: Vec<Option<TriangleUv>>,
}

impl BakedAtlas {
    /// The atlas of the bake in `dir` (whose report is `report`) for `scene`. Errors name
    /// the report when the scene's atlas is not the bake's (the scene, or kiln's unwrapper,
    /// changed since the bake).
    pub fn new(scene: &Scene, dir: &Path, report: &Report) -> Result<BakedAtlas> {
        let scene_atlas = unwrap(scene, &report.atlas.settings())?;
        let triangle_uvs = scene_atlas.triangle_uvs(scene);
        if uv_digest(&triangle_uvs) != report.atlas.uv_digest {
            return Err(Error::input(
                &dir.join(REPORT_FILE),
                "the scene's light-map atlas is not the one this bake used (the scene or kiln \
                 changed since): bake again",
            ));
        }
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
            let img = output::read_exr(&path).map_err(|e| Error::unreadable(&path, e))?;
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
    let atlas = BakedAtlas::new(scene, dir, &Report::read(dir)?)?;
    let method = method.unwrap_or(if dir.join("photon").is_dir() {
        "photon"
    } else {
        "radiosity"
    });
    Ok(atlas.lookup(atlas.read(method, component)?))
}
