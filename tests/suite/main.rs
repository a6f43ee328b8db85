//! kiln's integration tests, one module per stage or concern, built as one test binary: one
//! link instead of one per file, and one harness that keeps both cores busy across modules
//! (CI has two cores and a 20-minute budget).

mod bake_support;
mod common;
mod geometry_support;

mod bake;
mod bvh;
mod caustic;
mod cli_errors;
mod cross_check;
mod directional;
mod fixtures;
mod interrupt;
mod lambert;
mod light;
mod lightmap_atlas;
mod material;
mod memory;
mod output;
mod photon;
mod probes;
mod radiosity;
mod render;
mod resume;
mod sampling;
mod scene;
mod view;
