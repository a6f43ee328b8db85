//! Filling the atlas: every covered texel's irradiance from an [`IrradianceEstimator`].
//!
//! The estimator (photon maps or radiosity, wired in `pipeline`) answers three questions at a
//! texel sample: the direct irradiance (shadow rays), a *sharp* indirect part evaluated at
//! every texel (caustics), and a *smooth* indirect part (final gathering) that is expensive and
//! varies slowly, so it is computed at a sparse set of texels and interpolated — an irradiance
//! cache in texel space (Ward et al. 1988, with Tabellion and Lamorlette's weights):
//!
//! 1. seed records on a grid of every `cache_spacing`-th texel;
//! 2. texels that no record covers validly get records of their own, on grids of half the
//!    spacing, then a quarter, down to every texel, each level seeing the records of the
//!    coarser ones; so records concentrate where the indirect light changes fast — near
//!    contacts and corners, where the gather rays' harmonic mean distance is short — and a
//!    chart smaller than the seed grid gets a record or two rather than one per texel;
//! 3. every texel interpolates the valid records around it (weight 1 − ε/a with Ward's error
//!    ε = |p − pᵢ|/Rᵢ + √(1 − n·nᵢ)), which also averages away much of the gather noise.
//!
//! Records interpolate with Ward's weight times a tent over the seed window (zero at its
//! edge), so a record's influence fades out instead of ending at the window's border: without
//! the tent, texels `cache_spacing` apart saw different record sets and the map showed steps
//! every few texels.
//!
//! Every texel is baked twice, as two independent **half-bakes** (their own random streams and
//! irradiance caches; the estimator is given half the rays), and stores their mean: the
//! difference of the halves measures each texel's noise ([`super::quality`]) at no extra cost.
//!
//! Each texel and each record draws from its own random stream, and record placement depends
//! only on the seed grid, so the bake is bit-identical whatever the thread count.

use super::texels::{TexelLayout, TexelSample};
use crate::math::rng::{Domain, Rng};
use crate::math::Rgb;
use glam::Vec3;
use rayon::prelude::*;

/// A smooth indirect estimate and where it may be reused.
#[derive(Clone, Copy, Debug)]
pub struct SmoothIndirect {
    /// Irradiance in W/m².
    pub irradiance: Rgb,
    /// Harmonic mean distance in metres to the surfaces the estimate saw: the estimate may be
    /// interpolated over about this distance (infinite when unknown).
    pub validity: f32,
}

/// What fills a light map. Every method returns irradiance in W/m² at the sample's front
/// face; `rng` is the sample's own stream.
pub trait IrradianceEstimator: Sync {
    /// Light arriving straight from the light sources.
    fn direct(&self, sample: &TexelSample, rng: &mut Rng) -> Rgb;
    /// Indirect light that varies sharply and is evaluated at every texel (caustics).
    fn sharp_indirect(&self, sample: &TexelSample, rng: &mut Rng) -> Rgb;
    /// Indirect light that varies smoothly (diffuse interreflection).
    fn smooth_indirect(&self, sample: &TexelSample, rng: &mut Rng) -> SmoothIndirect;
    /// True when [`Self::smooth_indirect`] is expensive (final gathering): it is then computed
    /// through the irradiance cache instead of at every sample.
    fn cache_smooth(&self) -> bool;
}

/// How the atlas is filled.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct BakeSettings {
    pub seed: u64,
    /// Texels between irradiance-cache seed records (1 = a record at every texel).
    pub cache_spacing: u32,
    /// Ward's accuracy a: a record is used where its error ε < a (smaller = more records).
    pub cache_accuracy: f32,
}

impl Default for BakeSettings {
    fn default() -> Self {
        BakeSettings {
            seed: 1,
            cache_spacing: 4,
            cache_accuracy: 0.5,
        }
    }
}

/// Irradiance per texel of a light-map atlas, split into direct and indirect light.
#[derive(Clone, Debug)]
pub struct Lightmap {
    pub width: u32,
    pub height: u32,
    pub pages: u32,
    /// Irradiance in W/m² arriving straight from the lights, per texel (page-major,
    /// row-major from the top).
    pub direct: Vec<Rgb>,
    /// Irradiance in W/m² after one or more bounces (caustics included), per texel.
    pub indirect: Vec<Rgb>,
    /// Texels that lie on geometry.
    pub covered: Vec<bool>,
    /// Relative noise of each texel's total irradiance: |A − B| / (A + B) in luminance for its
    /// two half-bakes A and B (0 where uncovered or black).
    pub noise: Vec<f32>,
}

/// Which light a light-map image holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    Direct,
    Indirect,
    Total,
}

impl Component {
    pub const ALL: [Component; 3] = [Component::Direct, Component::Indirect, Component::Total];

    /// File stem used for this component ("direct", "indirect", "total").
    pub fn name(self) -> &'static str {
        match self {
            Component::Direct => "direct",
            Component::Indirect => "indirect",
            Component::Total => "total",
        }
    }
}

impl Lightmap {
    /// Bytes per atlas texel: direct and indirect light, the noise, the covered flag.
    pub const BYTES_PER_TEXEL: usize =
        2 * std::mem::size_of::<Rgb>() + std::mem::size_of::<f32>() + std::mem::size_of::<bool>();

    pub fn texel(&self, i: usize, c: Component) -> Rgb {
        match c {
            Component::Direct => self.direct[i],
            Component::Indirect => self.indirect[i],
            Component::Total => self.direct[i] + self.indirect[i],
        }
    }

    /// One component as RGBA pixels (alpha 1 where covered, 0 elsewhere), dilated into the
    /// padding by `dilate_passes` so bilinear filtering never reads empty texels.
    pub fn rgba(&self, c: Component, dilate_passes: u32) -> Vec<[f32; 4]> {
        let mut px: Vec<[f32; 4]> = (0..self.covered.len())
            .map(|i| {
                let v = self.texel(i, c);
                [v.r, v.g, v.b, if self.covered[i] { 1.0 } else { 0.0 }]
            })
            .collect();
        super::dilate(self.width, self.height, &mut px, dilate_passes);
        px
    }
}

/// Counts from one bake, for the report.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct BakeStats {
    pub covered_texels: usize,
    pub samples: usize,
    /// Irradiance-cache records computed (seeds + refinements); 0 when not cached.
    pub cache_records: usize,
}

/// One irradiance-cache record.
#[derive(Clone, Copy, Debug)]
struct Record {
    p: Vec3,
    n: Vec3,
    e: Rgb,
    /// Validity radius in metres (the clamped harmonic mean distance).
    r: f32,
}

/// Number of independent half-bakes a texel's value is the mean of.
const HALVES: u64 = 2;

/// Working bytes of [`bake`] per covered texel: its atlas index, both halves' sums, both
/// halves' smooth light and a share of the cache records (about one per 16 covered texels and
/// half-bake, measured on the shipped scenes; one half's records are held at a time).
pub const BAKE_BYTES_PER_COVERED: usize = std::mem::size_of::<usize>()
    + std::mem::size_of::<[[Rgb; 3]; HALVES as usize]>()
    + HALVES as usize * std::mem::size_of::<Rgb>()
    + std::mem::size_of::<Record>() / 16;

/// Working bytes of [`bake`] per atlas texel: the covered flag and the cache's record slot.
pub const BAKE_BYTES_PER_TEXEL: usize = std::mem::size_of::<bool>() + std::mem::size_of::<u32>();

/// Fills every covered texel of `layout` from `estimator`, as the mean of two half-bakes (see
/// the module notes: `estimator` should carry half the rays wanted in all). `progress` is
/// called with the number of texels finished since the last call (each covered texel once).
///
/// Working memory is per covered texel (a city's atlas can be mostly empty), except for one
/// 4-byte index per atlas texel in the irradiance cache.
pub fn bake(
    layout: &TexelLayout,
    estimator: &dyn IrradianceEstimator,
    settings: &BakeSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> (Lightmap, BakeStats) {
    let n = layout.texel_count();
    let covered: Vec<bool> = (0..n).map(|i| layout.is_covered(i)).collect();
    let texels: Vec<usize> = (0..n).filter(|&i| covered[i]).collect();
    let stream = |texel: usize, half: u64, k: u64| {
        Rng::new(
            settings.seed,
            Domain::Texel,
            (texel as u64) << 9 | half << 8 | k,
        )
    };

    let cached = estimator.cache_smooth();
    // Direct and sharp indirect light at every sample, and the smooth part where it is cheap,
    // for each half; one entry per covered texel.
    let per_texel: Vec<[[Rgb; 3]; HALVES as usize]> = texels
        .par_iter()
        .map(|&i| {
            let mut sum = [[Rgb::BLACK; 3]; HALVES as usize];
            for (half, sum) in sum.iter_mut().enumerate() {
                for (k, s) in layout.texel_samples(i).iter().enumerate() {
                    let mut rng = stream(i, half as u64, k as u64);
                    sum[0] += estimator.direct(s, &mut rng) * s.weight;
                    sum[1] += estimator.sharp_indirect(s, &mut rng) * s.weight;
                    if !cached {
                        sum[2] += estimator.smooth_indirect(s, &mut rng).irradiance * s.weight;
                    }
                }
            }
            if !cached {
                progress(1);
            }
            sum
        })
        .collect();
    let mut cache_records = 0;
    let smooth: [Vec<Rgb>; HALVES as usize] = std::array::from_fn(|half| {
        if cached {
            let (smooth, records) =
                irradiance_cache(layout, estimator, settings, half as u64, &texels, progress);
            cache_records += records;
            smooth
        } else {
            per_texel.iter().map(|t| t[half][2]).collect()
        }
    });

    // Covered texel j (atlas texel texels[j]): the halves' direct and indirect light.
    let direct = |j: usize, h: usize| per_texel[j][h][0];
    let indirect = |j: usize, h: usize| per_texel[j][h][1] + smooth[h][j];
    let mut lightmap = Lightmap {
        width: layout.width,
        height: layout.height,
        pages: layout.pages,
        direct: vec![Rgb::BLACK; n],
        indirect: vec![Rgb::BLACK; n],
        noise: vec![0.0; n],
        covered,
    };
    for (j, &i) in texels.iter().enumerate() {
        lightmap.direct[i] = direct(j, 0) * 0.5 + direct(j, 1) * 0.5;
        lightmap.indirect[i] = indirect(j, 0) * 0.5 + indirect(j, 1) * 0.5;
        let half_total = |h: usize| per_texel[j][h][0] + per_texel[j][h][1] + smooth[h][j];
        let (a, b) = (half_total(0).luminance(), half_total(1).luminance());
        if a + b > 0.0 {
            lightmap.noise[i] = (a - b).abs() / (a + b);
        }
    }
    let stats = BakeStats {
        covered_texels: texels.len(),
        samples: layout.samples.len(),
        cache_records,
    };
    (lightmap, stats)
}

/// The sample standing for a texel in the cache: its heaviest.
fn representative(samples: &[TexelSample]) -> &TexelSample {
    samples
        .iter()
        .max_by(|a, b| a.weight.total_cmp(&b.weight))
        .expect("covered texel has samples")
}

/// Smooth indirect irradiance at every covered texel (`texels`, atlas indices) through the
/// texel-space irradiance cache, in the order of `texels`; returns it with the number of
/// records computed.
fn irradiance_cache(
    layout: &TexelLayout,
    estimator: &dyn IrradianceEstimator,
    settings: &BakeSettings,
    half: u64,
    texels: &[usize],
    progress: &(dyn Fn(u64) + Sync),
) -> (Vec<Rgb>, usize) {
    let (w, h) = (layout.width as usize, layout.height as usize);
    let s = settings.cache_spacing.max(1) as usize;
    let a = settings.cache_accuracy;
    let record_at = |i: usize| -> Record {
        let sample = representative(layout.texel_samples(i));
        let mut rng = Rng::new(
            settings.seed,
            Domain::Texel,
            (i as u64) << 9 | half << 8 | 0xff,
        );
        let est = estimator.smooth_indirect(sample, &mut rng);
        // Clamp the validity radius: never below the record spacing's footprint (records at
        // every texel would be no cache), never above the seed grid's reach.
        let foot = layout.footprints[i].max(1e-6);
        let r = est.validity.clamp(1.5 * foot, 4.0 * s as f32 * foot / a);
        Record {
            p: sample.position,
            n: sample.normal,
            e: est.irradiance,
            r,
        }
    };
    let error = |rec: &Record, p: Vec3, n: Vec3| -> f32 {
        (p - rec.p).length() / rec.r + (1.0 - n.dot(rec.n)).max(0.0).sqrt()
    };
    // The records around texel i within the seed window, with their interpolation weights:
    // Ward's, times a tent that falls to zero at the window's edge.
    let neighbours = |records: &Records, i: usize, f: &mut dyn FnMut(&Record, f32)| {
        let sample = representative(layout.texel_samples(i));
        let page = i / (w * h);
        let (x, y) = (i % w, (i / w) % h);
        for yy in y.saturating_sub(s)..(y + s + 1).min(h) {
            for xx in x.saturating_sub(s)..(x + s + 1).min(w) {
                if let Some(rec) = records.at((page * h + yy) * w + xx) {
                    let eps = error(rec, sample.position, sample.normal);
                    let tent = |d: usize| 1.0 - d as f32 / (s + 1) as f32;
                    if eps < a {
                        f(
                            rec,
                            (1.0 - eps / a) * tent(xx.abs_diff(x)) * tent(yy.abs_diff(y)),
                        );
                    }
                }
            }
        }
    };

    // 1. Seeds on the grid. 2. Texels that no record covers validly get their own, level by
    // level on grids of half the spacing down to every texel, each level seeing the records
    // of the coarser ones: a chart smaller than the seed grid then gets a record or two,
    // not one per texel.
    let on_grid = |i: usize, spacing: usize| {
        (i % w).is_multiple_of(spacing) && ((i / w) % h).is_multiple_of(spacing)
    };
    let mut records = Records::new(layout.texel_count());
    let mut spacing = s;
    loop {
        let level: Vec<(usize, Record)> = texels
            .par_iter()
            .filter_map(|&i| {
                if !on_grid(i, spacing) || records.at(i).is_some() {
                    return None;
                }
                let mut valid = false;
                neighbours(&records, i, &mut |_, _| valid = true);
                (!valid).then(|| (i, record_at(i)))
            })
            .collect();
        records.extend(level);
        if spacing == 1 {
            break;
        }
        spacing /= 2;
    }
    let count = records.len();
    // 3. Interpolation.
    let smooth = texels
        .par_iter()
        .map(|&i| {
            if half + 1 == HALVES {
                progress(1);
            }
            let (mut sum, mut wsum) = (Rgb::BLACK, 0.0f32);
            neighbours(&records, i, &mut |rec, wgt| {
                sum += rec.e * wgt;
                wsum += wgt;
            });
            if wsum > 0.0 {
                sum / wsum
            } else {
                records.at(i).map_or(Rgb::BLACK, |r| r.e)
            }
        })
        .collect();
    (smooth, count)
}

/// Irradiance-cache records by atlas texel: a 4-byte slot per texel, the records packed.
struct Records {
    /// Index into `records` for each atlas texel, [`Records::NONE`] where it has none.
    slot: Vec<u32>,
    records: Vec<Record>,
}

impl Records {
    const NONE: u32 = u32::MAX;

    fn new(texels: usize) -> Records {
        Records {
            slot: vec![Records::NONE; texels],
            records: Vec::new(),
        }
    }

    fn at(&self, texel: usize) -> Option<&Record> {
        match self.slot[texel] {
            Records::NONE => None,
            k => Some(&self.records[k as usize]),
        }
    }

    fn len(&self) -> usize {
        self.records.len()
    }

    /// Adds a record at each texel (texels without one so far).
    fn extend(&mut self, records: Vec<(usize, Record)>) {
        for (texel, record) in records {
            self.slot[texel] = u32::try_from(self.records.len()).expect("under 2^32 records");
            self.records.push(record);
        }
    }
}
