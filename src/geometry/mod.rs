//! Geometry: rays, triangles, surface points with floating-point error bounds, and the BVH
//! that answers closest-hit and occlusion queries over a scene's triangles.
//!
//! Data flow: the scene hands `Bvh::build` a slice of world-space [`Triangle`]s; a hit
//! ([`Hit`]) names a triangle by its index in that slice with barycentrics (b1, b2); the
//! caller rebuilds the point with [`Triangle::surface_point`], which also bounds its rounding
//! error, and leaves the surface with [`SurfacePosition::spawn_ray`] or
//! [`SurfacePosition::spawn_segment`], whose origins are offset just past that bound so the
//! new ray cannot hit the surface it starts on. No fixed epsilon appears anywhere, so this
//! holds in any scene units.

mod aabb;
mod bvh;
mod clip;
pub mod lambert;
mod lanes;
mod normals;
mod ray;
mod surface;
mod triangle;

pub use aabb::Aabb;
pub use bvh::{Bvh, Hit};
pub use clip::clip_to_half_space;
pub use normals::vertex_normals;
pub use ray::Ray;
pub use surface::{gamma, SurfacePosition};
pub use triangle::{Triangle, TriangleHit};
