//! The light-mapped glTF: the source asset rewritten as one self-contained .glb whose
//! light-mapped primitives carry TEXCOORD_1 and whose materials point, through `MOZ_lightmap`,
//! at the baked light map of their atlas page: one embedded texture per page.
//!
//! The rewrite works on the source's JSON as a `serde_json::Value`, so everything it does not
//! touch (cameras, lights, scenes, skins, animations, unknown extensions and extras) passes
//! through as written. What changes:
//! - **meshes**: every node with light-mapped primitives gets a mesh of its own (a mesh drawn by
//!   several nodes is duplicated, since each instance has its own atlas region); its listed
//!   primitives are rebuilt, its others copied. Source meshes that no other node draws are
//!   dropped; the rest keep their order, followed by the per-node meshes.
//! - **rebuilt primitives**: every source attribute (and morph target) is re-gathered through
//!   `xref`, keeping its component type; TEXCOORD_1 is the light-map UV set (replacing any
//!   source TEXCOORD_1); a primitive without TEXCOORD_0 gets TEXCOORD_0 pointing at the same
//!   accessor, since the Khronos validator rejects TEXCOORD_1 without TEXCOORD_0; indices are
//!   u16 when fewer than 65 536 vertices, else u32; the mode is triangles. POSITION accessors
//!   get exact min/max.
//! - **materials**: a material drawn by light-mapped primitives gets `MOZ_lightmap` with the
//!   texture of their page, one material per (material, page): a material no plain primitive
//!   draws is changed in place for its lowest page and copied for each further page ("name
//!   (light-mapped, page p)"); if plain primitives draw it too, the light-mapped ones get a
//!   copy per page ("name (light-mapped)" for page 0). Light-mapped primitives without a
//!   material get a new default material per page. An instanced mesh's nodes, each with its
//!   own mesh, thus sample their own pages.
//! - **buffers**: one buffer, the GLB binary chunk, holding the source buffer views still used,
//!   the source images that were external files or data URIs, the new geometry and the light
//!   maps. Accessors and buffer views only the replaced primitives used are dropped.
//!
//! ## Data flow
//! [`write_lightmapped_glb`] runs the stages in this order, one file each:
//! 1. `SourceGltf::load`: the source's JSON and the bytes of its buffers;
//! 2. `plan`: checks every [`LightmappedPrimitive`] against the source and decides, before
//!    anything is written, which meshes are kept, which nodes get their own mesh, which
//!    materials are light-mapped and which source accessors stay live;
//! 3. `rewrite`: copies the live buffer views and accessors into the new binary chunk and
//!    embeds the source images (`copy_source_data`);
//! 4. `mesh`: writes the output meshes, rebuilding the listed primitives over their new
//!    vertices with TEXCOORD_1;
//! 5. `encode`: encodes each light-map page as a PNG with its texture (one sampler for all),
//!    and the intensity k;
//! 6. `material`: adds `MOZ_lightmap` to the light-mapped materials, one per page;
//! 7. `rewrite` again (`remap_references`): nodes, skins, animations and instancing point at
//!    the output meshes and accessors;
//! 8. `container`: the JSON and the binary chunk as one GLB file.
//!
//! ## Light-map encoding
//! An 8-bit PNG cannot hold HDR irradiance, so each light-map page is stored scaled by one
//! irradiance k (W/m²) for all pages, gutters included (they matter to bilinear filtering), in
//! one of two encodings ([`LightmapEncoding`], `--glb-encoding`):
//! - **sRGB8** (default; every engine reads it): RGB, PNG value = sRGB_OETF(clamp(E / k, 0, 1))
//!   per channel with triangular dither of ±1 code, k the 99.9th percentile of max(R, G, B)
//!   over the covered texels (alpha > 0) of all pages, so the 0.1 % brightest texels clip. A
//!   loader that decodes the texture as sRGB (three.js: `colorSpace = SRGBColorSpace`) and
//!   multiplies by the intensity gets E in W/m², three.js's `lightMap` convention (outgoing
//!   radiance = albedo · E / π). 8-bit sRGB steps are relative: 0.9 % of the value near k, 6 %
//!   at k/100; the dither turns those steps into noise whose local mean is exact, so a dark
//!   gradient shows no bands.
//! - **RGBM**: RGBA, E = sRGB_EOTF(RGB) · (A / 255) · k, k the brightest covered texel (nothing
//!   clips), A = ⌈255 · max(R, G, B) / k⌉: every texel down to k/255 keeps 8 bits of precision.
//!   It needs a decoder that multiplies by alpha (`viewer/moz-lightmap.js` does; a stock
//!   three.js would read RGB alone). Bilinear filtering of RGBM texels is exact only where
//!   neighbours share A; across a jump in A it errs by up to the jump.
//!
//! One k for all pages, so the per-page materials differ only in their texture, a PNG value
//! means the same irradiance on every page, and `LightmappedGlb::lightmap_intensity` is one
//! number. `MOZ_lightmap.intensity` = k. The texture's `extras.kiln` repeats the encoding and
//! names the page: `{"transfer": "sRGB" | "RGBM", "irradianceScale": k, "page": p}` (the
//! viewer finds page p's EXR light maps by it); a `--directional` bake adds
//! `"directional": {"l0": "photon/directional-l0.exr", "l1": "photon/directional-l1.exr"}`
//! (page p's files, relative to the .glb; see `lightmap::directional` for the formula). Page p's image and texture are named
//! "kiln light map, page p" ("kiln light map" for page 0). Their one sampler is bilinear
//! without mipmaps and clamps to the edge: the atlas packs charts 4 texels apart (2 texels of
//! padding each), so from mip level 2 on (4 × 4 texels per mip texel) a texel would average
//! neighbouring charts and light would bleed across them.
//!
//! Not supported: Draco- or meshopt-compressed sources (refused: decompress first); extensions
//! that reference accessors or buffer views, other than EXT_mesh_gpu_instancing; and references
//! to mesh or material indices inside extensions (KHR_materials_variants mappings,
//! KHR_animation_pointer paths), which keep their source indices.

mod container;
mod encode;
mod material;
mod mesh;
mod plan;
mod rewrite;

use std::path::Path;

use super::png::write_file;
use super::source::SourceGltf;
use super::{OutputError, RgbaImage};
pub use encode::LightmapEncoding;
use plan::Plan;
use rewrite::Rewrite;

/// How one drawn primitive (a node's mesh primitive) gets its light-map UVs. Atlas unwrapping
/// duplicates vertices on chart seams, so the primitive is rebuilt over new vertices.
#[derive(Clone, Debug, PartialEq)]
pub struct LightmappedPrimitive {
    /// Index of the node in the source asset; it must draw `mesh`.
    pub node: usize,
    /// Index of the node's mesh in the source asset.
    pub mesh: usize,
    /// Index of the primitive in the mesh.
    pub primitive: usize,
    /// For each new vertex, the index of the source vertex (in the primitive's own attribute
    /// accessors) it copies.
    pub xref: Vec<u32>,
    /// Light-map UV (TEXCOORD_1) per new vertex, in [0, 1], v = 0 at the image's top row.
    pub uv1: Vec<[f32; 2]>,
    /// Triangle list into the new vertices (same winding as the source primitive's).
    pub indices: Vec<u32>,
    /// The atlas page `uv1` lies on: the index of its light map in the pages given to
    /// [`write_lightmapped_glb`].
    pub page: u32,
}

/// Where one atlas page's directional light map lies (`kiln bake --directional`): URIs of its
/// EXRs relative to the .glb, written into the page texture's `extras.kiln.directional`.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct DirectionalFiles {
    /// L0, linear RGB in W/m².
    pub l0: String,
    /// The L1 vector, world-space x, y, z in R, G, B.
    pub l1: String,
}

/// What [`write_lightmapped_glb`] wrote.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightmappedGlb {
    /// Irradiance in W/m² that a light-map PNG value of 1 (after sRGB decoding) stands for:
    /// the `MOZ_lightmap` intensity, the same for every page.
    pub lightmap_intensity: f32,
    /// Size of the .glb in bytes.
    pub byte_length: usize,
}

/// Writes `source` (.gltf with external or data-URI buffers, or .glb) as a self-contained .glb
/// at `out` in which `primitives` are light-mapped with `lightmaps`, the irradiance of each
/// atlas page in W/m² (`lightmaps[p]` is page p; see the module doc for what changes and for
/// the PNG encodings). Every page becomes a texture of its own, encoded as `encoding`.
///
/// Fails with a typed error naming the input when the source cannot be read or is invalid, or
/// when an entry of `primitives` does not fit the source (wrong node, mesh or primitive,
/// `xref` / `uv1` length mismatch, out-of-range indices, the same primitive listed twice, a
/// page with no light map).
///
/// `directional` is empty, or names each page's directional light map (`directional[p]` is
/// page p's).
///
/// # Panics
/// If `directional` is neither empty nor one entry per page.
pub fn write_lightmapped_glb(
    source: &Path,
    primitives: &[LightmappedPrimitive],
    lightmaps: &[RgbaImage],
    directional: &[DirectionalFiles],
    encoding: LightmapEncoding,
    out: &Path,
) -> Result<LightmappedGlb, OutputError> {
    assert!(
        directional.is_empty() || directional.len() == lightmaps.len(),
        "directional light maps for every page or none"
    );
    for lightmap in lightmaps {
        lightmap.check_size()?;
    }
    let source = SourceGltf::load(source)?;
    let plan = Plan::new(&source, primitives, lightmaps.len())?;
    let mut rewrite = Rewrite::new(&source, &plan);
    rewrite.copy_source_data()?;
    rewrite.write_meshes()?;
    let lightmap_intensity = rewrite.write_lightmaps(lightmaps, directional, encoding, out)?;
    rewrite.write_materials();
    rewrite.remap_references();
    let glb = rewrite.into_glb()?;
    write_file(out, &glb)?;
    Ok(LightmappedGlb {
        lightmap_intensity,
        byte_length: glb.len(),
    })
}
