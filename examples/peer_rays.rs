//! kiln's side of the ray comparison with Embree (`benches/peers/rays.py` drives it).
//!
//! `export` loads a glTF scene through kiln's loader, draws camera (coherent) and cosine
//! bounce (incoherent) rays as `benches/rays.rs` does, and writes what the Embree side needs
//! to trace exactly the same rays against exactly the same triangles, with kiln's answers to
//! check Embree's against. All files are little-endian, no header:
//!
//! ```text
//! triangles.f32            n × 9 f32: v0, v1, v2 of each drawn triangle (world space, metres)
//! <set>.rays.f32           m × 6 f32: origin, unit direction          (set: camera, bounce)
//! <set>.closest.i32        m i32: kiln's closest triangle, −1 for a miss
//! <set>.t.f32              m f32: its distance (+∞ for a miss)
//! <set>.occluded.u8        m u8: 1 where kiln's occlusion query hit anything
//! ```
//!
//! `time` loads the scene again, builds kiln's BVH (`kiln::geometry::Bvh`), reads the rays
//! back and times closest-hit and occlusion queries (0 < t < ∞, one `Bvh` call per ray,
//! chunks of 4096 rays spread over a rayon pool) on 1 and 2 threads, best of `--repeats`
//! passes (the build: one pass on each pool). It prints one JSON object per line: `{"what": "trace", "set", "query", "threads",
//! "rays", "hits", "seconds"}` and `{"what": "build", "threads", "triangles", "seconds"}`.
//!
//! ```text
//! cargo run --release --example peer_rays -- export scenes/city.glb /tmp/peers/city
//! cargo run --release --example peer_rays -- time scenes/city.glb /tmp/peers/city
//! ```

#[path = "../tests/suite/geometry_support/mod.rs"]
mod geometry_support;

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use geometry_support::{bounce_rays, camera_rays, trace, Query};
use glam::Vec3;
use kiln::geometry::{Bvh, Ray, Triangle};
use rayon::prelude::*;

/// The two ray sets, by file-name stem.
const RAY_SETS: [&str; 2] = ["camera", "bounce"];
/// Seed of the bounce rays (the ray bench's).
const BOUNCE_SEED: u64 = 7;

#[derive(Parser)]
#[command(about = "kiln's side of the Embree ray comparison")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Writes the scene's triangles, the two ray sets and kiln's hits into DIR.
    Export {
        scene: PathBuf,
        dir: PathBuf,
        /// Rays in each set (the camera set is rounded to whole rows).
        #[arg(long, default_value_t = 1 << 18)]
        rays: usize,
    },
    /// Times kiln's BVH build and queries on the rays in DIR; JSON lines on stdout.
    Time {
        scene: PathBuf,
        dir: PathBuf,
        /// Passes per measurement; the fastest counts.
        #[arg(long, default_value_t = 3)]
        repeats: usize,
    },
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Export { scene, dir, rays } => export(&scene, &dir, rays),
        Command::Time {
            scene,
            dir,
            repeats,
        } => time(&scene, &dir, repeats),
    }
}

/// The scene at `path`, through kiln's loader.
fn load(path: &Path) -> Result<kiln::scene::Scene> {
    kiln::scene::load(path).with_context(|| format!("loading {}", path.display()))
}

fn export(path: &Path, dir: &Path, count: usize) -> Result<()> {
    let scene = load(path)?;
    let Some(camera) = scene.cameras.first() else {
        bail!(
            "{} has no camera to shoot the camera rays from",
            path.display()
        );
    };
    let aspect = camera.aspect.unwrap_or(1.0);
    let height = ((count as f32 / aspect).sqrt() as usize).max(1);
    let width = count / height;
    let sets = [
        camera_rays(
            (camera.position, camera.forward, camera.yfov),
            width,
            height,
        ),
        bounce_rays(&scene.triangles, count, BOUNCE_SEED),
    ];
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let vertices: Vec<Vec3> = scene
        .triangles
        .iter()
        .flat_map(|t| [t.v0, t.v1, t.v2])
        .collect();
    write_f32(&dir.join("triangles.f32"), vec3_floats(&vertices))?;
    let bvh = Bvh::build(&scene.triangles);
    for (name, rays) in RAY_SETS.iter().zip(&sets) {
        let floats = rays
            .iter()
            .flat_map(|r| [r.origin, r.dir])
            .collect::<Vec<_>>();
        write_f32(&dir.join(format!("{name}.rays.f32")), vec3_floats(&floats))?;
        let hits: Vec<_> = rays
            .par_iter()
            .map(|r| bvh.closest_hit(r, f32::INFINITY))
            .collect();
        let ids = hits
            .iter()
            .flat_map(|h| h.map_or(-1, |h| h.triangle as i32).to_le_bytes());
        write(&dir.join(format!("{name}.closest.i32")), ids.collect())?;
        let t = hits.iter().map(|h| h.map_or(f32::INFINITY, |h| h.t));
        write_f32(&dir.join(format!("{name}.t.f32")), t)?;
        let occluded = rays
            .par_iter()
            .map(|r| u8::from(bvh.occluded(r, f32::INFINITY)))
            .collect();
        write(&dir.join(format!("{name}.occluded.u8")), occluded)?;
    }
    eprintln!(
        "{}: {} triangles, {} camera rays ({width} × {height}), {} bounce rays -> {}",
        path.display(),
        scene.triangles.len(),
        sets[0].len(),
        sets[1].len(),
        dir.display()
    );
    Ok(())
}

fn time(path: &Path, dir: &Path, repeats: usize) -> Result<()> {
    let triangles: Vec<Triangle> = load(path)?.triangles;
    let pools = [1, 2].map(|threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("rayon pool")
    });
    let mut bvh = None;
    for pool in &pools {
        let (seconds, built) = best_of(1, || pool.install(|| Bvh::build(&triangles)));
        println!(
            r#"{{"what": "build", "threads": {}, "triangles": {}, "seconds": {seconds}}}"#,
            pool.current_num_threads(),
            triangles.len()
        );
        bvh = Some(built);
    }
    let bvh = bvh.expect("two pools");
    for name in RAY_SETS {
        let rays = read_rays(&dir.join(format!("{name}.rays.f32")))?;
        for query in [Query::Closest, Query::Occluded] {
            for pool in &pools {
                let (seconds, hits) = best_of(repeats, || trace(pool, &bvh, &rays, query));
                println!(
                    r#"{{"what": "trace", "set": "{name}", "query": "{}", "threads": {}, "rays": {}, "hits": {hits}, "seconds": {seconds}}}"#,
                    query.name(),
                    pool.current_num_threads(),
                    rays.len()
                );
            }
        }
    }
    Ok(())
}

/// Runs `f` `repeats` times; the fastest wall time in seconds and the last result.
fn best_of<T>(repeats: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        let out = f();
        best = best.min(start.elapsed().as_secs_f64());
        last = Some(out);
    }
    (best, last.expect("at least one pass"))
}

fn vec3_floats(v: &[Vec3]) -> impl Iterator<Item = f32> + '_ {
    v.iter().flat_map(|p| p.to_array())
}

fn write_f32(path: &Path, values: impl Iterator<Item = f32>) -> Result<()> {
    write(path, values.flat_map(f32::to_le_bytes).collect())
}

fn write(path: &Path, bytes: Vec<u8>) -> Result<()> {
    fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Rays as `export` wrote them: origin and direction, six f32 each.
fn read_rays(path: &Path) -> Result<Vec<Ray>> {
    let bytes = fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if bytes.len() % 24 != 0 {
        bail!(
            "{}: {} bytes is not a whole number of rays",
            path.display(),
            bytes.len()
        );
    }
    let f: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().expect("4 bytes")))
        .collect();
    Ok(f.chunks_exact(6)
        .map(|r| Ray {
            origin: Vec3::new(r[0], r[1], r[2]),
            dir: Vec3::new(r[3], r[4], r[5]),
        })
        .collect())
}
