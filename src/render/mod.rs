//! Step 2 of bidirectional ray tracing: ray trace the scene from the camera, treating the most
//! important directions of the hemisphere explicitly and taking the rest from precomputed
//! light maps.
//!
//! # Data flow
//!
//! [`render`] splits the image into 16×16 tiles and renders them in parallel with rayon. Each
//! pixel sample opens its own random stream ([`Rng`] with [`Domain::Pixel`]), so the image is
//! bit-identical whatever the thread count. The sample's position in the pixel is a point of
//! the R2 sequence shifted per pixel; [`PinholeCamera`] turns it into a camera ray, and
//! [`Integrator::radiance`] returns the radiance arriving along it. The area-light samples of
//! the hits the camera ray reaches (directly or through mirrors and glass) are stratified the
//! same way, by the pixel's R3 points, shifted and permuted: a penumbra's visibility is then
//! sampled evenly over a pixel's samples. Pixels are the mean of their samples: linear
//! radiance in W/(m²·sr), for the output stage to tone map.
//!
//! At every surface hit the integrator ([`integrator`]) adds the emitted radiance and then
//! scatters by the material's lobes (diffuse, mirror, dielectric), each with its weight:
//!
//! - **diffuse**: direct light by *shadow rays*, from the bake's own routine
//!   ([`Scene::direct_irradiance`]: punctual lights exactly, area lights as their analytic
//!   unshadowed irradiance times a visible fraction estimated from one shadow ray, so a fully
//!   lit or fully shadowed hit carries no noise), plus the indirect diffuse light, which depends on
//!   the [`IndirectMode`]: read from a light map or a photon final gather through
//!   [`IndirectIrradiance`] (outgoing radiance albedo·E/π, and the path ends there), traced by
//!   a further diffuse bounce (the path tracer, [`IndirectMode::Path`], and the fallback where
//!   no light map covers the surface), or left out ([`IndirectMode::None`]);
//! - **mirror**: the *reflected ray*, recursively;
//! - **dielectric**: the Fresnel-weighted *reflected and transmitted rays*, both traced at the
//!   first few levels and one of them chosen by its Fresnel weight deeper down.
//!
//! Where a diffuse bounce is traced, the emission it finds is not counted: the hit's shadow
//! rays already hold all the light arriving straight from the lights, so every light path is
//! counted once, and the path tracer is the reference the light-mapped renders are compared
//! with. (It shares the direct light's estimator with the bake: consistent, with the ratio
//! estimator's bias confined to penumbrae, see [`crate::scene`]'s direct-light notes.) All four
//! modes share the code for camera rays, shadow rays and specular rays; they differ only in
//! what a diffuse hit does after its shadow rays.
//!
//! Caustics (light reaching a diffuse surface through mirrors or glass) are part of the baked
//! indirect irradiance. The explicit rays cannot count them a second time: glass blocks shadow
//! rays, and a diffuse hit that reads the light map traces no further rays.

mod camera;
mod integrator;
mod lightmap_view;

pub use camera::{framing_camera, PinholeCamera};
pub use integrator::Integrator;
pub use lightmap_view::{diffuse_view_hit, lightmap_view, view_camera};

use crate::error::{Error, Result};
use crate::math::rng::Domain;
use crate::math::{sampling, Rgb, Rng};
use crate::scene::{Camera, Scene, SurfaceHit};
use glam::Vec2;
use rayon::prelude::*;
use std::time::Instant;

/// Indirect irradiance at a diffuse surface point, from precomputed data (a baked light map, or
/// a photon map's final gather).
pub trait IndirectIrradiance: Sync {
    /// E_indirect in W/m²: all light arriving at the hit after at least one bounce, caustics
    /// included, on the side of `hit.geometric_normal` (the renderer asks at front faces; at
    /// the back face of a double-sided material it passes the hit with both normals flipped).
    /// `None` where the surface has no light map: the renderer then traces the indirect light
    /// itself, as the path tracer does.
    fn indirect_irradiance(&self, hit: &SurfaceHit, rng: &mut Rng) -> Option<Rgb>;
}

/// Where a diffuse hit's indirect light comes from.
#[derive(Clone, Copy)]
pub enum IndirectMode<'a> {
    /// Read from baked light maps (albedo·E/π); no further diffuse bounce.
    Lightmap(&'a dyn IndirectIrradiance),
    /// A photon final gather at render time, through the same trait; no further diffuse bounce.
    Gather(&'a dyn IndirectIrradiance),
    /// Traced: a path tracer with the bake's direct light at every diffuse hit and Russian
    /// roulette.
    Path,
    /// Left out: direct light and specular paths only (Whitted-style ray tracing).
    None,
}

impl IndirectMode<'_> {
    /// Short name for reports: "lightmap", "gather", "path" or "none".
    pub fn name(&self) -> &'static str {
        match self {
            IndirectMode::Lightmap(_) => "lightmap",
            IndirectMode::Gather(_) => "gather",
            IndirectMode::Path => "path",
            IndirectMode::None => "none",
        }
    }
}

/// What to render and how.
#[derive(Clone, Copy)]
pub struct RenderSettings<'a> {
    /// Index into [`Scene::cameras`]; ignored for a scene without cameras, which is seen
    /// through [`framing_camera`].
    pub camera: usize,
    /// Image size in pixels.
    pub width: u32,
    pub height: u32,
    /// Samples per pixel (camera rays), 1 ≤ spp < 2²⁴.
    pub spp: u32,
    /// Seed of every random stream: the same seed gives the same image.
    pub seed: u64,
    /// The most scattering events on a path: a hit at this depth shows only its emission (0
    /// renders the emitters alone, 1 adds direct light, ...).
    pub max_depth: u32,
    pub indirect: IndirectMode<'a>,
}

/// Work done by a render.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct RenderStats {
    /// Wall-clock time of the render in seconds.
    pub seconds: f64,
    /// Rays traced: camera, shadow, specular and diffuse-bounce rays.
    pub rays: u64,
    pub rays_per_second: f64,
}

/// A rendered image: linear radiance in W/(m²·sr) per pixel.
#[derive(Clone, Debug)]
pub struct RenderedImage {
    pub width: u32,
    pub height: u32,
    /// Row-major from the top-left pixel, `width × height` of them.
    pub pixels: Vec<Rgb>,
    pub stats: RenderStats,
}

/// Tile edge in pixels: the unit of parallel work and of progress.
const TILE: u32 = 16;

/// Random stream index of sample `s` of pixel `pixel`; the last index of each pixel (2²⁴ − 1)
/// draws the pixel's R2 shift.
fn sample_stream(pixel: u64, s: u32) -> u64 {
    (pixel << 24) | s as u64
}
const SHIFT_STREAM: u32 = (1 << 24) - 1;

/// The camera `settings.camera` of `scene`, or the framing camera for a scene without cameras.
///
/// An index past the scene's cameras is bad input: the error names the scene file.
pub fn select_camera(scene: &Scene, index: usize) -> Result<Camera> {
    if scene.cameras.is_empty() {
        return Ok(framing_camera(scene));
    }
    scene.cameras.get(index).cloned().ok_or_else(|| {
        Error::input(
            &scene.source,
            format!(
                "camera {index} does not exist: the scene has {} camera(s)",
                scene.cameras.len()
            ),
        )
    })
}

/// Renders `scene` as `settings` say. `progress` is called once per finished tile with the
/// number of pixels in it (they add up to width × height), from the worker threads.
///
/// Errors: a camera index the scene does not have, an empty image, or spp outside 1..2²⁴.
pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<RenderedImage> {
    let camera = select_camera(scene, settings.camera)?;
    if settings.width == 0 || settings.height == 0 {
        return Err(Error::input(
            &scene.source,
            format!(
                "cannot render an empty image ({}×{})",
                settings.width, settings.height
            ),
        ));
    }
    if settings.spp == 0 || settings.spp >= SHIFT_STREAM {
        return Err(Error::input(
            &scene.source,
            format!(
                "samples per pixel must be in 1..{SHIFT_STREAM}, not {}",
                settings.spp
            ),
        ));
    }
    let start = Instant::now();
    let camera = PinholeCamera::new(&camera, settings.width, settings.height);
    let integrator = Integrator::new(scene, settings.indirect, settings.max_depth);
    let (w, h) = (settings.width, settings.height);
    let tiles: Vec<(u32, u32)> = (0..h.div_ceil(TILE))
        .flat_map(|ty| (0..w.div_ceil(TILE)).map(move |tx| (tx * TILE, ty * TILE)))
        .collect();
    let rendered: Vec<(Vec<Rgb>, u64)> = tiles
        .par_iter()
        .map(|&(x0, y0)| {
            let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
            let mut rays = 0u64;
            let mut pixels = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
            for y in y0..y1 {
                for x in x0..x1 {
                    let pixel = y as u64 * w as u64 + x as u64;
                    pixels.push(render_pixel(
                        &integrator,
                        &camera,
                        settings,
                        (x, y),
                        pixel,
                        &mut rays,
                    ));
                }
            }
            progress(pixels.len() as u64);
            (pixels, rays)
        })
        .collect();

    // Scatter the tiles into the row-major image.
    let mut pixels = vec![Rgb::BLACK; (w as usize) * (h as usize)];
    let mut rays = 0;
    for (&(x0, y0), (tile, tile_rays)) in tiles.iter().zip(&rendered) {
        let tw = ((x0 + TILE).min(w) - x0) as usize;
        for (row, chunk) in tile.chunks(tw).enumerate() {
            let at = (y0 as usize + row) * w as usize + x0 as usize;
            pixels[at..at + tw].copy_from_slice(chunk);
        }
        rays += tile_rays;
    }
    let seconds = start.elapsed().as_secs_f64();
    Ok(RenderedImage {
        width: w,
        height: h,
        pixels,
        stats: RenderStats {
            seconds,
            rays,
            rays_per_second: if seconds > 0.0 {
                rays as f64 / seconds
            } else {
                0.0
            },
        },
    })
}

/// The mean radiance of `settings.spp` camera rays through pixel (x, y).
fn render_pixel(
    integrator: &Integrator,
    camera: &PinholeCamera,
    settings: &RenderSettings,
    (x, y): (u32, u32),
    pixel: u64,
    rays: &mut u64,
) -> Rgb {
    let mut shifts = Rng::new(
        settings.seed,
        Domain::Pixel,
        sample_stream(pixel, SHIFT_STREAM),
    );
    let film_shift = shifts.next_vec2();
    let light_shift = shifts.next_f32x3();
    let light_order = shifts.next_u64() as u32;
    let mut sum = Rgb::BLACK;
    for s in 0..settings.spp {
        let mut rng = Rng::new(settings.seed, Domain::Pixel, sample_stream(pixel, s));
        let film = Vec2::new(x as f32, y as f32) + sampling::r2(s, film_shift);
        // The pixel's light samples are R3 points in another order than the film's, so that
        // they cover the lights evenly without following the film positions.
        let light = sampling::r3(sampling::permute(s, settings.spp, light_order), light_shift);
        let l = integrator.radiance(&camera.ray(film), light, &mut rng, rays);
        debug_assert!(
            l.is_finite(),
            "non-finite radiance {l:?} at pixel ({x}, {y})"
        );
        sum += l;
    }
    sum / settings.spp as f32
}

/// A baked light map as the renderer's indirect light: bilinear at the hit's light-map UV.
impl IndirectIrradiance for crate::lightmap::lookup::LightmapLookup {
    fn indirect_irradiance(&self, hit: &SurfaceHit, _rng: &mut Rng) -> Option<Rgb> {
        self.irradiance(hit.triangle, hit.b1, hit.b2)
    }
}
