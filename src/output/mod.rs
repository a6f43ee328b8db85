//! Writing the files users open: light maps as OpenEXR, tone-mapped PNG previews, false-colour
//! difference images, the light-mapped glTF (.glb), `report.json`, and the folder that holds
//! them.
//!
//! ## Data flow
//! The bake hands this module plain data: an [`RgbaImage`] per atlas page of irradiance E
//! (W/m², linear RGB, not multiplied by albedo; alpha = 1 where a chart covers the texel; row 0
//! at the top, which is where glTF's v = 0 lies) and, per light-mapped primitive, a
//! [`LightmappedPrimitive`] (the atlas unwrap's vertex cross-reference, light-map UVs,
//! triangles and page). Nothing here depends on another kiln module but `math`.
//!
//! A run writes into an [`OutputDir`], a hidden temporary sibling of the final folder:
//! - `lightmap.exr` by [`write_exr`]: the exact f32 values, ZIP-compressed; [`read_exr`] reads
//!   them back for `compare` and `render`;
//! - `lightmap.png` by [`write_png_preview`]: exposure, the ACES filmic curve (Narkowicz), the
//!   sRGB OETF; uncovered texels as a checker;
//! - difference images by [`false_colour_relative_difference`] and [`encode_png_srgb8`], with
//!   [`DifferenceStats`];
//! - `<scene>.glb` by [`write_lightmapped_glb`]: the source scene with TEXCOORD_1, each atlas
//!   page's light map embedded as an 8-bit PNG of its own (dithered sRGB or RGBM), scaled by
//!   the `MOZ_lightmap` intensity k common to all pages, each light-mapped material pointing
//!   at its primitives' page (see [`glb`] for the details);
//! - `report.json` by [`write_report`], and `report.html` by [`write_report_html`], the same
//!   report as a page with the previews and plots;
//!
//! and [`OutputDir::commit`] renames the folder into place, so a failed run leaves the previous
//! output as it was.

mod accessor;
mod difference;
mod dir;
mod exr;
pub mod glb;
mod image;
mod plot;
mod png;
mod report;
mod report_html;
mod source;

use std::path::{Path, PathBuf};

pub use self::exr::{read_exr, write_exr};
pub use self::image::RgbaImage;
pub use self::png::{
    aces_filmic, auto_exposure, encode_png_srgb8, srgb_oetf, tone_map_srgb8, write_png_preview,
};
pub use difference::{
    false_colour, false_colour_relative_difference, symmetric_relative_difference, DifferenceStats,
    RelativeDifference, FALSE_COLOUR_FULL_SCALE, ZERO_FRACTION,
};
pub use dir::{occupant, remove_unfinished, Occupant, OutputDir};
pub use glb::{
    write_lightmapped_glb, DirectionalFiles, LightmapEncoding, LightmappedGlb, LightmappedPrimitive,
};
pub use plot::{write_plot, Plot, Series};
pub use report::write_report;
pub use report_html::{write_report_html, ReportPage, Table};

/// Why an output file could not be written or an input file read.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file or folder operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// An OpenEXR file could not be written or read.
    #[error("{path}: OpenEXR: {source}")]
    Exr {
        /// The file.
        path: PathBuf,
        /// What the `exr` crate said.
        source: ::exr::error::Error,
    },
    /// A PNG could not be encoded.
    #[error("{path}: PNG: {source}")]
    Png {
        /// The file being written.
        path: PathBuf,
        /// What the `image` crate said.
        source: ::image::ImageError,
    },
    /// JSON could not be parsed or written.
    #[error("{path}: JSON: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What `serde_json` said.
        source: serde_json::Error,
    },
    /// The source glTF is not valid glTF 2.0, as the `gltf` crate checks it.
    #[error("{path}: invalid glTF: {source}")]
    Gltf {
        /// The source file.
        path: PathBuf,
        /// What the `gltf` crate said.
        source: gltf::Error,
    },
    /// The source glTF is valid but cannot be rewritten as it is.
    #[error("{path}: {what}")]
    InvalidGltf {
        /// The source file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// A [`LightmappedPrimitive`] does not fit the source glTF.
    #[error("{path}: light-mapped node {node}, mesh {mesh}, primitive {primitive}: {what}")]
    InvalidPrimitive {
        /// The source file.
        path: PathBuf,
        /// The entry's node index.
        node: usize,
        /// The entry's mesh index.
        mesh: usize,
        /// The entry's primitive index.
        primitive: usize,
        /// What is wrong.
        what: String,
    },
    /// An image's pixel count is not width × height.
    #[error("image is {width}×{height} but has {len} pixels")]
    ImageSize {
        /// Width in texels.
        width: u32,
        /// Height in texels.
        height: u32,
        /// Number of pixels held.
        len: usize,
    },
    /// A plot could not be drawn.
    #[error("plot: {what}")]
    Plot {
        /// What `plotters` said.
        what: String,
    },
    /// Two images compared have different sizes.
    #[error("images differ in size: {}×{} and {}×{}", a.0, a.1, b.0, b.1)]
    SizeMismatch {
        /// Width and height of the first.
        a: (u32, u32),
        /// Width and height of the second.
        b: (u32, u32),
    },
}

impl OutputError {
    /// A file or folder operation on `path` failed.
    pub fn io(path: &Path, source: std::io::Error) -> OutputError {
        OutputError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// Why, without the path of the file being written (the caller names that file once, as
    /// the user will find it); paths of other files (the source glTF) stay.
    pub fn reason(&self) -> String {
        match self {
            OutputError::Io { source, .. } => source.to_string(),
            OutputError::Exr { source, .. } => format!("OpenEXR: {source}"),
            OutputError::Png { source, .. } => format!("PNG: {source}"),
            OutputError::Json { source, .. } => format!("JSON: {source}"),
            other => other.to_string(),
        }
    }
}
