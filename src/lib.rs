//! kiln: a light-map baker and renderer for glTF 2.0 scenes.
//!
//! A bake turns a glTF file into light maps: per texel of an atlas of a second UV set, the
//! irradiance E (W/m², linear RGB) arriving at the surface's front face, split into `direct`
//! (straight from a source) and `indirect` (after one or more bounces). A diffuse surface then
//! shows albedo·E/π, in kiln's renderer as in an engine.
//!
//! ## The data flow, one module per stage
//! Dependencies point one way, down this list:
//!
//! 1. [`math`], [`geometry`]: `Rgb`, frames, counter-based random streams ([`math::Rng`], one
//!    stream per work item, so the same seed gives the same bits on any number of threads) and
//!    sampling warps with their pdfs; rays, triangles and the BVH (built by obvhs).
//! 2. [`material`], [`light`]: glTF materials as three ideal BSDFs (diffuse, mirror, glass with
//!    exact Fresnel); point, spot, directional and emissive-triangle lights with their power and
//!    emission and incident sampling.
//! 3. [`scene`]: a glTF file validated (`scene/validate.rs`, before the `gltf` crate reads
//!    anything) and loaded into world triangles, materials, lights, cameras and a BVH; direct
//!    light by shadow rays.
//! 4. [`photon`] and [`radiosity`], the two ways to fill a light map: photon tracing into k-d
//!    tree maps (kiddo) with precomputed irradiance and final gathering; or patches, hemicube
//!    and ray-cast form factors, and Jacobi, Gauss-Seidel or shooting solvers.
//! 5. [`lightmap`]: the atlas (uvunwrap), texels rasterised to surface samples, and the bake
//!    itself, which asks an irradiance estimator (photon or radiosity, behind one trait) for
//!    each texel through an irradiance cache, and measures the map's noise and seams.
//! 6. [`probe`]: L2 spherical-harmonic light probes lit from the baked maps.
//! 7. [`render`]: camera rays through shadow, reflected and transmitted rays, with indirect
//!    diffuse light read from the light maps (or gathered, or path-traced as a reference).
//! 8. [`output`]: what users open: EXR pages, PNG previews, the light-mapped `.glb`
//!    (`MOZ_lightmap`, one texture per page), `report.json` and `report.html`, each written
//!    into a temporary folder that replaces the output only when complete.
//! 9. [`pipeline`]: the one place the stages are wired together for `kiln bake`, `render`,
//!    `compare` and `diff`, with a progress bar and a timing per stage; [`view`] serves a bake
//!    to the web viewer.
//!
//! Errors below the command line are typed ([`error::Error`]): bad input names its file and
//! exits with code 2. The `kiln` binary (`src/main.rs`) parses flags and `kiln.toml` and calls
//! [`pipeline`].

pub mod error;
pub mod geometry;
pub mod light;
pub mod lightmap;
pub mod material;
pub mod math;
pub mod output;
pub mod photon;
pub mod pipeline;
pub mod probe;
pub mod radiosity;
pub mod render;
pub mod scene;
pub mod view;
