//! Helpers for the `kiln bake` integration tests: bakes into temporary folders, the texel
//! layout a bake used (rebuilt through the same public API), closed forms and the variance of
//! the direct-light estimator.
#![allow(dead_code)]

use kiln::lightmap::{AtlasSettings, TexelLayout, TexelSample};
use kiln::output::{read_exr, RgbaImage};
use kiln::pipeline::{run_bake, unwrap, BakeOptions, Progress, Quality};
use kiln::scene::Scene;
use kiln_fixtures::SceneBuilder;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A fresh folder under the system temporary folder, removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(name: &str) -> TempDir {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "kiln-bake-test-{}-{}-{name}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temporary folder");
        TempDir(dir)
    }

    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Writes a fixture scene as `<dir>/<name>.gltf` (buffer inlined) and returns its path.
pub fn write_scene(dir: &TempDir, name: &str, b: &SceneBuilder) -> PathBuf {
    let path = dir.join(&format!("{name}.gltf"));
    b.write(&path).expect("write fixture scene");
    path
}

/// The three light maps of one bake, read back from its EXRs, with the texels they hold.
pub struct Baked {
    pub scene: Scene,
    pub layout: TexelLayout,
    pub direct: RgbaImage,
    pub indirect: RgbaImage,
    pub total: RgbaImage,
    pub report: kiln::pipeline::Report,
    pub out: PathBuf,
}

/// The options every test starts from: `photons` photons, `texels_per_unit`, seed, quality.
pub fn options(
    scene: &Path,
    out: PathBuf,
    photons: u64,
    texels_per_unit: f32,
    quality: Quality,
) -> BakeOptions {
    let mut opts = BakeOptions::new(scene.to_path_buf());
    opts.out = Some(out);
    opts.photons = Some(photons);
    opts.texels_per_unit = Some(texels_per_unit);
    opts.quality = quality;
    opts.seed = 7;
    opts
}

/// Runs `kiln bake` with `opts`, reads its photon EXRs back and rebuilds the texel layout the
/// bake used (the atlas and texels are deterministic functions of the scene and settings).
pub fn bake(opts: &BakeOptions) -> Baked {
    let baked = run_bake(opts, &mut Progress::new(true)).expect("bake succeeds");
    assert_eq!(baked.report().unwrap().atlas.pages, 1, "one atlas page");
    let read = |c: &str| read_exr(&baked.out.join("photon").join(format!("{c}.exr"))).unwrap();
    let (direct, indirect, total) = (read("direct"), read("indirect"), read("total"));
    for f in ["photon/total.png", "scene.glb", "report.json"] {
        assert!(baked.out.join(f).is_file(), "{f} written");
    }
    let scene = kiln::scene::load(&opts.scene).unwrap();
    let atlas = unwrap(
        &scene,
        &AtlasSettings {
            texels_per_unit: opts.texels_per_unit.expect("the tests set a density"),
            max_size: opts.max_atlas,
            ..AtlasSettings::default()
        },
    )
    .unwrap();
    let layout = atlas.texels(&scene, opts.quality.settings().samples_per_texel, &|_| {});
    assert_eq!((direct.width, direct.height), (layout.width, layout.height));
    // Alpha is the coverage of the layout, in all three images.
    for img in [&direct, &indirect, &total] {
        for (i, px) in img.pixels.iter().enumerate() {
            assert_eq!(px[3] == 1.0, layout.is_covered(i), "alpha of texel {i}");
        }
    }
    Baked {
        scene,
        layout,
        direct,
        indirect,
        total,
        report: baked.report().unwrap().clone(),
        out: baked.out,
    }
}

impl Baked {
    /// Covered texels with their samples.
    pub fn covered(&self) -> impl Iterator<Item = (usize, &[TexelSample])> + '_ {
        (0..self.layout.texel_count())
            .filter(|&i| self.layout.is_covered(i))
            .map(|i| (i, self.layout.texel_samples(i)))
    }

    /// The glTF mesh name of the surface a sample lies on ("floor", "ceiling"; the scene's
    /// primitive label, e.g. "mesh #0", for unnamed meshes).
    pub fn surface_of(&self, s: &TexelSample) -> &str {
        let inst =
            &self.scene.instances[self.scene.triangle_instance[s.triangle as usize] as usize];
        let label = &self.scene.primitives[inst.primitive as usize].name;
        // Labels read `mesh "<name>"` for named meshes.
        label.split('"').nth(1).unwrap_or(label)
    }

    /// Whether a covered texel lies within `reach` texels of an uncovered one (a chart border).
    pub fn near_border(&self, i: usize, reach: i64) -> bool {
        let (w, h) = (self.layout.width as i64, self.layout.height as i64);
        let (x, y) = ((i as i64) % w, (i as i64) / w);
        (-reach..=reach).any(|dy| {
            (-reach..=reach).any(|dx| {
                let (xx, yy) = (x + dx, y + dy);
                xx < 0
                    || yy < 0
                    || xx >= w
                    || yy >= h
                    || !self.layout.is_covered((yy * w + xx) as usize)
            })
        })
    }
}

/// The red channel (every scene here is grey) of texel `i`.
pub fn red(img: &RgbaImage, i: usize) -> f64 {
    img.pixels[i][0] as f64
}

/// Largest relative deviation of the three channels of texel `i` from `expected`.
pub fn rel_err(img: &RgbaImage, i: usize, expected: f64) -> f64 {
    img.pixels[i][..3]
        .iter()
        .map(|&c| (c as f64 - expected) / expected)
        .fold(0.0, |m: f64, e| if e.abs() > m.abs() { e } else { m })
}

/// Form factor from a differential area to the parallel rectangle [0, X]×[0, Y] (extents in
/// units of the distance, signed) with the area element below the corner (Howell B-3):
/// F = 1/(2π)·[X/√(1+X²)·atan(Y/√(1+X²)) + Y/√(1+Y²)·atan(X/√(1+Y²))]; odd in X and in Y.
pub fn corner_form_factor(x: f64, y: f64) -> f64 {
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * std::f64::consts::PI)
}

/// Irradiance at a point under the parallel Lambertian rectangle [x0,x1]×[z0,z1] of radiance
/// L, h above it (rectangle coordinates relative to the point): E = π·L·ΣF over the four
/// corner sub-rectangles.
pub fn rectangle_irradiance(radiance: f64, h: f64, x0: f64, x1: f64, z0: f64, z1: f64) -> f64 {
    let g = |x: f64, z: f64| corner_form_factor(x / h, z / h);
    std::f64::consts::PI * radiance * (g(x1, z1) - g(x0, z1) - g(x1, z0) + g(x0, z0))
}

/// Whether `p` (x, z) lies inside the convex polygon `poly` (either winding).
pub fn inside_convex(poly: &[(f64, f64)], p: (f64, f64)) -> bool {
    let sides: Vec<f64> = (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0)
        })
        .collect();
    sides.iter().all(|&s| s > 0.0) || sides.iter().all(|&s| s < 0.0)
}

/// Median of `v` (sorted in place).
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
