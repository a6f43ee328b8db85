//! kiln: a light-map baker and renderer.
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
