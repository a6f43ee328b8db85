//! Light maps seen from the scene's camera, as an engine shows them: one lookup of the map
//! per camera ray at the diffuse surface it sees, no shading.

use super::{framing_camera, select_camera, PinholeCamera};
use crate::lightmap::lookup::LightmapLookup;
use crate::math::Rgb;
use crate::output::RgbaImage;
use crate::scene::{Scene, SurfaceHit};
use glam::Vec2;
use rayon::prelude::*;

/// The camera the comparison views use: the scene's first (or the framing camera), as a
/// pinhole `width` pixels wide with the camera's aspect ratio.
pub fn view_camera(scene: &Scene, width: u32) -> PinholeCamera {
    let camera = select_camera(scene, 0).unwrap_or_else(|_| framing_camera(scene));
    let aspect = camera.aspect.unwrap_or(1.0).max(1e-3);
    let height = ((width as f32 / aspect).round() as u32).max(1);
    PinholeCamera::new(&camera, width, height)
}

/// What the camera ray through `film` sees first, if it is the front face of a purely diffuse
/// surface: where light maps of both methods mean the same thing. Mirrors and glass are
/// outside radiosity's model; back faces carry no light map.
pub fn diffuse_view_hit(scene: &Scene, camera: &PinholeCamera, film: Vec2) -> Option<SurfaceHit> {
    let ray = camera.ray(film);
    let hit = scene.intersect(&ray, f32::INFINITY)?;
    let diffuse_only = scene.surface_material(&hit).diffuse_weight() == 1.0;
    (ray.dir.dot(hit.geometric_normal) < 0.0 && diffuse_only).then_some(hit)
}

/// Camera rays per pixel of a view, on a 2×2 grid.
const VIEW_RAYS: u32 = 4;

/// The scene from its camera ([`view_camera`], `width` pixels wide) with `map`'s irradiance
/// (W/m²) on every diffuse, light-mapped front face: what an engine shows of a light map,
/// before albedo, for comparing two maps in the image the user sees. A pixel is uncovered (alpha 0, left out of the comparison) unless all its rays see
/// such a surface ([`diffuse_view_hit`]).
pub fn lightmap_view(scene: &Scene, map: &LightmapLookup, width: u32) -> RgbaImage {
    let camera = view_camera(scene, width);
    let (w, h) = (camera.width(), camera.height());
    let pixels = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let corner = Vec2::new((i % w) as f32, (i / w) as f32);
            let mut sum = Rgb::BLACK;
            for k in 0..VIEW_RAYS {
                let offset = Vec2::new((k % 2) as f32 + 0.5, (k / 2) as f32 + 0.5) * 0.5;
                let hit = diffuse_view_hit(scene, &camera, corner + offset);
                match hit.and_then(|hit| map.irradiance(hit.triangle, hit.b1, hit.b2)) {
                    Some(e) => sum += e,
                    None => return [0.0; 4],
                }
            }
            let e = sum / VIEW_RAYS as f32;
            [e.r, e.g, e.b, 1.0]
        })
        .collect();
    RgbaImage {
        width: w,
        height: h,
        pixels,
    }
}
