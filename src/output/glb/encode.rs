//! The light-map pages as 8-bit sRGB PNGs scaled by one intensity k common to all pages (see
//! the module doc of the `glb` module), each embedded with its texture, all sharing one
//! sampler.

use std::path::Path;

use image::ExtendedColorType;
use serde_json::{json, Map};

use super::material::page_label;
use super::rewrite::{push, Rewrite};
use crate::output::png::{encode_png, quantise_u8, srgb_oetf};
use crate::output::{OutputError, RgbaImage};

/// Fraction of covered texels whose brightest channel the PNG encodes without clipping.
const LIGHTMAP_PERCENTILE: f64 = 0.999;
/// Sampler codes: LINEAR filtering, CLAMP_TO_EDGE wrapping.
const LINEAR: u64 = 9729;
const CLAMP_TO_EDGE: u64 = 33071;

impl Rewrite<'_> {
    /// Encodes each light-map page (`lightmaps[page]`) as an embedded PNG with a texture of its
    /// own and one shared sampler; returns the intensity k in W/m² (see the module doc). Writes
    /// nothing when there are no pages.
    pub(super) fn write_lightmaps(
        &mut self,
        lightmaps: &[RgbaImage],
        out: &Path,
    ) -> Result<f32, OutputError> {
        let scale = lightmap_scale(lightmaps);
        self.lightmap_intensity = scale;
        if lightmaps.is_empty() {
            return Ok(scale);
        }
        let sampler = push(
            &mut self.json,
            "samplers",
            json!({ "magFilter": LINEAR, "minFilter": LINEAR, "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE }),
        );
        for (page, lightmap) in (0..).zip(lightmaps) {
            let rgb8: Vec<u8> = lightmap
                .pixels
                .iter()
                .flat_map(|p| [p[0], p[1], p[2]].map(|c| quantise_u8(srgb_oetf(c / scale))))
                .collect();
            let png = encode_png(
                lightmap.width,
                lightmap.height,
                ExtendedColorType::Rgb8,
                &rgb8,
                out,
            )?;
            let view = self.push_view(&png, Map::new());
            let name = format!("kiln light map{}", page_label(page));
            let image = push(
                &mut self.json,
                "images",
                json!({ "name": name, "bufferView": view, "mimeType": "image/png" }),
            );
            let texture = push(
                &mut self.json,
                "textures",
                json!({
                    "name": name,
                    "sampler": sampler,
                    "source": image,
                    "extras": {
                        "kiln": { "transfer": "sRGB", "irradianceScale": scale, "page": page },
                    },
                }),
            );
            self.lightmap_textures.push(texture);
        }
        Ok(scale)
    }
}

/// k: the 99.9th percentile of max(R, G, B) over the covered texels of all pages, or over all
/// texels when none is covered; 1 when that is not positive.
fn lightmap_scale(lightmaps: &[RgbaImage]) -> f32 {
    let brightest = |p: &[f32; 4]| p[0].max(p[1]).max(p[2]);
    let texels = || lightmaps.iter().flat_map(|l| &l.pixels);
    let mut values: Vec<f32> = texels().filter(|p| p[3] > 0.0).map(brightest).collect();
    if values.is_empty() {
        values = texels().map(brightest).collect();
    }
    values.retain(|v| v.is_finite());
    if values.is_empty() {
        return 1.0;
    }
    let rank =
        ((LIGHTMAP_PERCENTILE * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1;
    let (_, &mut k, _) = values.select_nth_unstable_by(rank, f32::total_cmp);
    if k > 0.0 {
        k
    } else {
        1.0
    }
}
