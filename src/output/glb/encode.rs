//! The light-map pages as 8-bit PNGs scaled by one intensity k common to all pages, in one of
//! two encodings (see the module doc of the `glb` module), each embedded with its texture, all
//! sharing one sampler.

use std::path::Path;

use image::ExtendedColorType;
use serde_json::{json, Map};

use super::material::page_label;
use super::rewrite::{push, Rewrite};
use super::DirectionalFiles;
use crate::math::rng::mix64;
use crate::output::png::{encode_png, quantise_u8, srgb_oetf};
use crate::output::{OutputError, RgbaImage};

/// How the light-map pages are stored in the .glb's PNGs (`kiln bake --glb-encoding`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightmapEncoding {
    /// RGB, 8 bits: sRGB_OETF(E / k), dithered, with k the 99.9th percentile of the covered
    /// texels (the brightest 0.1 % clip). Every engine reads it: decode as sRGB, multiply by
    /// k (`MOZ_lightmap.intensity`).
    #[default]
    Srgb8,
    /// RGBM, 8 bits per channel: E = sRGB_EOTF(RGB) · A · k, with k the brightest covered
    /// texel (nothing clips). A scale per texel in alpha keeps 8 bits of precision down to
    /// k/255, where sRGB8 has only a few codes; it needs a decoder that multiplies by alpha
    /// (`viewer/moz-lightmap.js` does).
    Rgbm,
}

impl LightmapEncoding {
    /// The name written to the texture's `extras.kiln.transfer`.
    fn transfer(self) -> &'static str {
        match self {
            LightmapEncoding::Srgb8 => "sRGB",
            LightmapEncoding::Rgbm => "RGBM",
        }
    }
}

/// Fraction of covered texels whose brightest channel the sRGB8 encoding keeps unclipped.
const LIGHTMAP_PERCENTILE: f64 = 0.999;
/// Sampler codes: LINEAR filtering, CLAMP_TO_EDGE wrapping.
const LINEAR: u64 = 9729;
const CLAMP_TO_EDGE: u64 = 33071;

impl Rewrite<'_> {
    /// Encodes each light-map page (`lightmaps[page]`) as an embedded PNG in `encoding`, with
    /// a texture of its own and one shared sampler; returns the intensity k in W/m² (see the
    /// module doc), naming page p's directional light map `directional[p]` where given. Writes
    /// nothing when there are no pages.
    pub(super) fn write_lightmaps(
        &mut self,
        lightmaps: &[RgbaImage],
        directional: &[DirectionalFiles],
        encoding: LightmapEncoding,
        out: &Path,
    ) -> Result<f32, OutputError> {
        let percentile = match encoding {
            LightmapEncoding::Srgb8 => LIGHTMAP_PERCENTILE,
            LightmapEncoding::Rgbm => 1.0,
        };
        let scale = lightmap_scale(lightmaps, percentile);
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
            let (color, bytes) = match encoding {
                LightmapEncoding::Srgb8 => (ExtendedColorType::Rgb8, srgb8(lightmap, scale, page)),
                LightmapEncoding::Rgbm => (ExtendedColorType::Rgba8, rgbm(lightmap, scale)),
            };
            let png = encode_png(lightmap.width, lightmap.height, color, &bytes, out)?;
            let view = self.push_view(&png, Map::new());
            let name = format!("kiln light map{}", page_label(page));
            let image = push(
                &mut self.json,
                "images",
                json!({ "name": name, "bufferView": view, "mimeType": "image/png" }),
            );
            let mut kiln = json!({
                "transfer": encoding.transfer(),
                "irradianceScale": scale,
                "page": page,
            });
            if let Some(files) = directional.get(page as usize) {
                kiln["directional"] = json!({ "l0": files.l0, "l1": files.l1 });
            }
            let texture = push(
                &mut self.json,
                "textures",
                json!({
                    "name": name,
                    "sampler": sampler,
                    "source": image,
                    "extras": { "kiln": kiln },
                }),
            );
            self.lightmap_textures.push(texture);
        }
        Ok(scale)
    }
}

/// Page `page` as sRGB8: per channel sRGB_OETF(E / `scale`) plus triangular dither of ±1 code
/// (the sum of two uniform variates, from a hash of page, texel and channel, so the bytes are
/// the same on every run), rounded. Dither turns the steps of a slow gradient into fine noise
/// whose mean is the encoded value (no banding in dark regions); values at 0 or at or above 1
/// are not dithered, so black stays black and clipped stays clipped.
fn srgb8(lightmap: &RgbaImage, scale: f32, page: u32) -> Vec<u8> {
    let key = mix64(0x6c69_6768_746d_6170 ^ u64::from(page));
    let mut bytes = Vec::with_capacity(lightmap.pixels.len() * 3);
    for (i, p) in (0u64..).zip(&lightmap.pixels) {
        for (c, &value) in (0u64..).zip(&p[..3]) {
            let scaled = value / scale;
            let encoded = srgb_oetf(scaled);
            if !(scaled > 0.0 && scaled < 1.0) {
                bytes.push(quantise_u8(encoded));
                continue;
            }
            let bits = mix64(key ^ (i << 2 | c));
            let unit = |b: u64| (b & 0xff_ffff) as f32 / (1u32 << 24) as f32;
            let dither = unit(bits) + unit(bits >> 32) - 1.0;
            bytes.push((encoded * 255.0 + dither + 0.5).clamp(0.0, 255.0) as u8);
        }
    }
    bytes
}

/// Page `lightmap` as RGBM: per texel the multiplier A = ⌈255 · max(R, G, B) / `scale`⌉ / 255
/// and RGB = sRGB_OETF(E / (A · `scale`)), so E = sRGB_EOTF(RGB) · A · scale; black where
/// max(R, G, B) is not positive.
fn rgbm(lightmap: &RgbaImage, scale: f32) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(lightmap.pixels.len() * 4);
    for p in &lightmap.pixels {
        let brightest = p[0].max(p[1]).max(p[2]);
        let m = if brightest > 0.0 {
            (brightest / scale * 255.0).ceil().clamp(1.0, 255.0)
        } else {
            0.0
        };
        if m == 0.0 {
            bytes.extend([0; 4]);
            continue;
        }
        let range = m / 255.0 * scale;
        bytes.extend(p[..3].iter().map(|&c| quantise_u8(srgb_oetf(c / range))));
        bytes.push(m as u8);
    }
    bytes
}

/// k: the `percentile` (in (0, 1]) of max(R, G, B) over the covered texels of all pages, or
/// over all texels when none is covered; 1 when that is not positive.
fn lightmap_scale(lightmaps: &[RgbaImage], percentile: f64) -> f32 {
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
    let rank = ((percentile * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1;
    let (_, &mut k, _) = values.select_nth_unstable_by(rank, f32::total_cmp);
    if k > 0.0 {
        k
    } else {
        1.0
    }
}
