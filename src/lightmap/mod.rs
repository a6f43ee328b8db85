//! Light maps: where each surface point's baked irradiance is stored.
//!
//! The data flow, in three steps that take plain inputs (glam types, slices and
//! closures) so that this module knows nothing of the scene, the BVH or the
//! estimators:
//!
//! 1. [`atlas`]: [`build_atlas`] unwraps a second UV set over every
//!    light-mapped mesh at a fixed texel density ([`DEFAULT_TEXELS_PER_UNIT`])
//!    and packs all charts into one shared atlas, on several pages only when one
//!    would exceed [`AtlasSettings::max_size`]. A mesh drawn several times is
//!    unwrapped once and gets one region per instance.
//! 2. [`texels`]: [`rasterize`] turns every texel a chart touches into
//!    world-space [`TexelSample`]s (position, shading and geometric normal,
//!    triangle, weight) plus the texel's world footprint, moving samples out of
//!    geometry that lies behind them through a ray-probe closure. An estimator
//!    (photon map or radiosity) then gives each sample its irradiance, and a
//!    texel's value is the weighted sum.
//! 3. [`bake`](bake::bake_tiles) fills every texel from an estimator, as the mean of two
//!    half-bakes, a [tile](tiles) of rows at a time (smooth indirect light through the
//!    irradiance [`cache`]), and [`quality`] measures the result as an engine would show it (noise,
//!    chart-edge rows, seams, leak candidates).
//! 4. [`dilate`]: [`dilate()`](dilate::dilate) fills the gutter around charts
//!    from covered texels so bilinear lookups at chart edges stay clean.
//!
//! With `--directional` the estimates also carry the L0/L1 moments of the light, and the map
//! gets each texel's [`directional`] light (MonoSH: L0 and one L1 vector) beside its
//! irradiance.
//!
//! UVs follow glTF: `v = 0` is the image's top row, texel `(x, y)` covers
//! `[x/W, (x+1)/W] × [y/H, (y+1)/H]`, and texels are numbered page-major, then
//! row-major from the top.

pub mod atlas;
pub mod bake;
pub mod cache;
pub mod dilate;
pub mod directional;
pub mod lookup;
pub mod quality;
pub mod texels;
pub mod tiles;

pub use atlas::{
    build_atlas, Atlas, AtlasError, AtlasInstance, AtlasMesh, AtlasMeshInput, AtlasSettings,
    DEFAULT_MAX_SIZE, DEFAULT_PADDING, DEFAULT_TEXELS_PER_UNIT,
};
pub use dilate::dilate;
pub use texels::{rasterize, InstanceGeometry, RayProbe, RayProbeFn, TexelLayout, TexelSample};
