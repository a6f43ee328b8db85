//! Filling the atlas: every covered texel's irradiance from an [`IrradianceEstimator`].
//!
//! The estimator (photon maps or radiosity, wired in `pipeline`) answers three questions at a
//! texel sample: the direct irradiance (shadow rays), a *sharp* indirect part evaluated at
//! every texel (caustics), and a *smooth* indirect part (final gathering) that is expensive and
//! varies slowly, so it is computed at a sparse set of texels and interpolated through the
//! irradiance cache in texel space ([`super::cache`]).
//!
//! Every texel is baked twice, as two independent **half-bakes** (their own random streams and
//! irradiance caches; the estimator is given half the rays), and stores their mean: the
//! difference of the halves measures each texel's noise ([`super::quality`]) at no extra cost.
//!
//! The atlas is baked in [`tiles`](super::tiles), a band of tiles at a time. Each texel and
//! each record draws from its own random stream, and record placement depends only on the
//! seed grid and the records within a few rows, so the bake is bit-identical whatever the
//! thread count, and whichever tiles are baked together ([`bake_tiles`]): a bake can be
//! resumed from finished tiles or shared out among machines.

use super::cache::{self, Region, SmoothLight};
use super::directional::TexelDirection;
use super::texels::{TexelLayout, TexelSample};
use super::tiles::{HalfBakes, TileBake, TileGrid, TILE_ROWS};
use crate::math::rng::{Domain, Rng};
use crate::math::{IncidentL1, Rgb};
use glam::Vec3;
use rayon::prelude::*;
use std::ops::Range;

/// Light arriving at a texel sample.
#[derive(Clone, Copy, Debug, Default)]
pub struct Incident {
    /// Irradiance in W/m².
    pub irradiance: Rgb,
    /// Its L0/L1 moments where the estimator is [directional](IrradianceEstimator::directional),
    /// else zero.
    pub l1: IncidentL1,
}

/// A smooth indirect estimate and where it may be reused.
#[derive(Clone, Copy, Debug)]
pub struct SmoothIndirect {
    /// Irradiance in W/m², with its L0/L1 moments (see [`Incident`]).
    pub light: Incident,
    /// Harmonic mean distance in metres to the surfaces the estimate saw: the estimate may be
    /// interpolated over about this distance (infinite when unknown).
    pub validity: f32,
}

/// What fills a light map. Every method returns irradiance in W/m² at the sample's front
/// face; `rng` is the sample's own stream.
pub trait IrradianceEstimator: Sync {
    /// Light arriving straight from the light sources.
    fn direct(&self, sample: &TexelSample, rng: &mut Rng) -> Incident;
    /// Indirect light that varies sharply and is evaluated at every texel (caustics).
    fn sharp_indirect(&self, sample: &TexelSample, rng: &mut Rng) -> Incident;
    /// Indirect light that varies smoothly (diffuse interreflection).
    fn smooth_indirect(&self, sample: &TexelSample, rng: &mut Rng) -> SmoothIndirect;
    /// True when [`Self::smooth_indirect`] is expensive (final gathering): it is then computed
    /// through the irradiance cache instead of at every sample.
    fn cache_smooth(&self) -> bool;
    /// True when the estimates carry the light's L0/L1 moments (`kiln bake --directional`):
    /// the bake then keeps them per texel, and the map gets each texel's
    /// [direction](super::directional).
    fn directional(&self) -> bool;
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
    /// With `--directional`, each texel's directional light ([`super::directional`];
    /// [`TexelDirection::NONE`] where uncovered); empty otherwise.
    pub directional: Vec<TexelDirection>,
}

/// Which image of a directional light map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DirectionalPart {
    /// L0 = E / (1 + L1·n₀), linear RGB in W/m².
    L0,
    /// The L1 vector, dimensionless, world-space x, y, z in R, G, B.
    L1,
}

impl DirectionalPart {
    pub const ALL: [DirectionalPart; 2] = [DirectionalPart::L0, DirectionalPart::L1];

    /// File stem used for this image ("directional-l0", "directional-l1").
    pub fn name(self) -> &'static str {
        match self {
            DirectionalPart::L0 => "directional-l0",
            DirectionalPart::L1 => "directional-l1",
        }
    }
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
    /// Bytes per atlas texel that `--directional` adds.
    pub const DIRECTIONAL_BYTES_PER_TEXEL: usize = std::mem::size_of::<TexelDirection>();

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
        (0..self.pages)
            .flat_map(|page| self.page_rgba(page, c, dilate_passes))
            .collect()
    }

    /// [`Self::rgba`] of one page (pages never bleed into each other).
    pub fn page_rgba(&self, page: u32, c: Component, dilate_passes: u32) -> Vec<[f32; 4]> {
        self.page_pixels(page, dilate_passes, |i| self.texel(i, c).to_array())
    }

    /// One image of the directional light map of one page, as [`Self::page_rgba`].
    ///
    /// # Panics
    /// If the map is not directional.
    pub fn page_directional(
        &self,
        page: u32,
        part: DirectionalPart,
        dilate_passes: u32,
    ) -> Vec<[f32; 4]> {
        assert!(!self.directional.is_empty(), "a directional light map");
        self.page_pixels(page, dilate_passes, |i| {
            let d = &self.directional[i];
            match part {
                DirectionalPart::L0 => d.l0(self.texel(i, Component::Total)).to_array(),
                DirectionalPart::L1 => d.l1.to_array(),
            }
        })
    }

    /// The pixels `value` gives each texel of `page` (alpha 1 where covered), dilated.
    fn page_pixels(
        &self,
        page: u32,
        dilate_passes: u32,
        value: impl Fn(usize) -> [f32; 3],
    ) -> Vec<[f32; 4]> {
        let n = self.width as usize * self.height as usize;
        let mut px: Vec<[f32; 4]> = (page as usize * n..(page as usize + 1) * n)
            .map(|i| {
                let [r, g, b] = value(i);
                [r, g, b, if self.covered[i] { 1.0 } else { 0.0 }]
            })
            .collect();
        super::dilate(self.width, self.height, &mut px, dilate_passes);
        px
    }
}

impl Lightmap {
    /// The light map of `layout` from every one of its tiles (in any order): each texel the
    /// mean of its half-bakes, with their difference as its noise, and when `directional` the
    /// direction of their mean moments at the texel's mean shading normal; and the bake's
    /// counts.
    ///
    /// # Panics
    /// If a tile is missing or does not match the layout, or `directional` and a tile lacks
    /// moments.
    pub fn from_tiles(
        layout: &TexelLayout,
        tiles: &[TileBake],
        directional: bool,
    ) -> (Lightmap, BakeStats) {
        let n = layout.texel_count();
        let grid = TileGrid::new(layout);
        let mut map = Lightmap {
            width: layout.width,
            height: layout.height,
            pages: layout.pages,
            direct: vec![Rgb::BLACK; n],
            indirect: vec![Rgb::BLACK; n],
            noise: vec![0.0; n],
            covered: (0..n).map(|i| layout.is_covered(i)).collect(),
            directional: Vec::new(),
        };
        if directional {
            map.directional = vec![TexelDirection::NONE; n];
        }
        let mut seen = vec![false; grid.count() as usize];
        let mut cache_records = 0;
        for tile in tiles {
            seen[tile.tile as usize] = true;
            cache_records += tile.cache_records as usize;
            let covered = grid.texels(tile.tile).filter(|&i| map.covered[i]);
            let mut count = 0;
            for (i, t) in covered.zip(&tile.texels) {
                count += 1;
                map.direct[i] = t.direct[0] * 0.5 + t.direct[1] * 0.5;
                map.indirect[i] = t.indirect[0] * 0.5 + t.indirect[1] * 0.5;
                let half_total = |h: usize| (t.direct[h] + t.indirect[h]).luminance();
                let (a, b) = (half_total(0), half_total(1));
                if a + b > 0.0 {
                    map.noise[i] = (a - b).abs() / (a + b);
                }
            }
            assert_eq!(count, tile.texels.len(), "tile {} does not fit", tile.tile);
            if directional {
                assert_eq!(
                    tile.directional.len(),
                    count,
                    "tile {} is not directional",
                    tile.tile
                );
                let covered = grid.texels(tile.tile).filter(|&i| map.covered[i]);
                for (i, [a, b]) in covered.zip(&tile.directional) {
                    let normal: Vec3 = layout
                        .texel_samples(i)
                        .iter()
                        .map(|s| s.normal * s.weight)
                        .sum();
                    map.directional[i] =
                        TexelDirection::new((*a + *b) * 0.5, normal.normalize_or_zero());
                }
            }
        }
        assert!(seen.iter().all(|&s| s), "a tile is missing");
        let stats = BakeStats {
            covered_texels: map.covered.iter().filter(|&&c| c).count(),
            samples: layout.samples.len(),
            cache_records,
            tiles_read: 0,
        };
        (map, stats)
    }
}

/// Counts from one bake, for the report.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct BakeStats {
    pub covered_texels: usize,
    pub samples: usize,
    /// Irradiance-cache records computed (seeds + refinements); 0 when not cached.
    pub cache_records: usize,
    /// Tiles read from a checkpoint (`--resume`) or from shards (`kiln merge`) instead of
    /// baked.
    #[serde(default)]
    pub tiles_read: usize,
}

/// Number of independent half-bakes a texel's value is the mean of.
const HALVES: usize = 2;

/// Most tiles baked together: a band's cache also places records in [`cache::halo_rows`] rows
/// on either side, so longer bands waste less; shorter ones lose less to an interrupt.
const BAND_TILES: u32 = 32;

/// Working bytes of [`bake_tiles`] per covered texel: its finished half-bakes (kept for every
/// tile until the map is assembled) and, in the band being baked, its atlas index, both
/// halves' sums and smooth light, whether each half placed a record there, and a share of the
/// cache records (about
/// one per 16 covered texels and half-bake, measured on the shipped scenes).
pub const BAKE_BYTES_PER_COVERED: usize = std::mem::size_of::<HalfBakes>()
    + std::mem::size_of::<usize>()
    + std::mem::size_of::<[[Rgb; 3]; HALVES]>()
    + HALVES * (std::mem::size_of::<Rgb>() + std::mem::size_of::<bool>())
    + cache::RECORD_BYTES / 16;

/// Working bytes that a directional estimator adds to [`BAKE_BYTES_PER_COVERED`]: the
/// finished half-bakes' moments and, in the band being baked, both halves' moment sums and
/// smooth moments, and the cache records' moments.
pub const DIRECTIONAL_BAKE_BYTES_PER_COVERED: usize =
    3 * std::mem::size_of::<[IncidentL1; HALVES]>() + std::mem::size_of::<IncidentL1>() / 16;

/// Working bytes of [`bake_tiles`] per atlas texel: the covered flag and the cache's record
/// slot.
pub const BAKE_BYTES_PER_TEXEL: usize = std::mem::size_of::<bool>() + std::mem::size_of::<u32>();

/// Bakes `tiles` (indices into the layout's [`TileGrid`], ascending) from `estimator`, each
/// covered texel as two half-bakes (see the module notes: `estimator` should carry half the
/// rays wanted in all), and hands each finished tile to `done`, band by band; stops at the
/// first error `done` returns. `progress` is called with the number of texels finished since
/// the last call (each covered texel of `tiles` once).
///
/// Working memory is per covered texel of a band (a city's atlas can be mostly empty), plus a
/// 4-byte slot per atlas texel of the band's cache region.
pub fn bake_tiles<E>(
    layout: &TexelLayout,
    estimator: &dyn IrradianceEstimator,
    settings: &BakeSettings,
    tiles: &[u32],
    progress: &(dyn Fn(u64) + Sync),
    mut done: impl FnMut(TileBake) -> Result<(), E>,
) -> Result<(), E> {
    let grid = TileGrid::new(layout);
    for band in bands(&grid, tiles) {
        for tile in bake_band(layout, estimator, settings, &grid, band, progress) {
            done(tile)?;
        }
    }
    Ok(())
}

/// `tiles` cut into runs of consecutive tiles on one page, at most [`BAND_TILES`] long.
fn bands(grid: &TileGrid, tiles: &[u32]) -> Vec<Range<u32>> {
    let mut bands: Vec<Range<u32>> = Vec::new();
    for &t in tiles {
        match bands.last_mut() {
            Some(b)
                if b.end == t
                    && b.len() < BAND_TILES as usize
                    && grid.tile(b.start).page == grid.tile(t).page =>
            {
                b.end += 1
            }
            _ => bands.push(t..t + 1),
        }
    }
    bands
}

/// Bakes the consecutive tiles `band` of one page.
fn bake_band(
    layout: &TexelLayout,
    estimator: &dyn IrradianceEstimator,
    settings: &BakeSettings,
    grid: &TileGrid,
    band: Range<u32>,
    progress: &(dyn Fn(u64) + Sync),
) -> Vec<TileBake> {
    let atlas = grid.texels(band.start).start..grid.texels(band.end - 1).end;
    let covered =
        |range: Range<usize>| -> Vec<usize> { range.filter(|&i| layout.is_covered(i)).collect() };
    let texels = covered(atlas.clone());
    let stream = |texel: usize, half: usize, k: usize| {
        Rng::new(
            settings.seed,
            Domain::Texel,
            (texel as u64) << 9 | (half as u64) << 8 | k as u64,
        )
    };

    let cached = estimator.cache_smooth();
    let directional = estimator.directional();
    // Direct and sharp indirect light at every sample, and the smooth part where it is cheap,
    // for each half, and the moments of all of it; one entry per covered texel.
    let sums = |i: usize| -> ([[Rgb; 3]; HALVES], [IncidentL1; HALVES]) {
        let mut sum = [[Rgb::BLACK; 3]; HALVES];
        let mut l1 = [IncidentL1::ZERO; HALVES];
        for (half, (sum, l1)) in sum.iter_mut().zip(&mut l1).enumerate() {
            for (k, s) in layout.texel_samples(i).iter().enumerate() {
                let mut rng = stream(i, half, k);
                let direct = estimator.direct(s, &mut rng);
                let sharp = estimator.sharp_indirect(s, &mut rng);
                sum[0] += direct.irradiance * s.weight;
                sum[1] += sharp.irradiance * s.weight;
                *l1 += (direct.l1 + sharp.l1) * s.weight;
                if !cached {
                    let smooth = estimator.smooth_indirect(s, &mut rng).light;
                    sum[2] += smooth.irradiance * s.weight;
                    *l1 += smooth.l1 * s.weight;
                }
            }
        }
        if !cached {
            progress(1);
        }
        (sum, l1)
    };
    let (per_texel, per_texel_l1): (Vec<_>, Vec<_>) = if directional {
        texels.par_iter().map(|&i| sums(i)).unzip()
    } else {
        (texels.par_iter().map(|&i| sums(i).0).collect(), Vec::new())
    };
    // The cache's region: the band and its halo, on this page.
    let region = cached.then(|| {
        let page = grid.tile(band.start).page as usize;
        let (w, h) = (grid.width as usize, grid.height as usize);
        let halo = cache::halo_rows(settings) as usize * w;
        let page_texels = page * w * h..(page + 1) * w * h;
        let atlas = atlas.start.saturating_sub(halo).max(page_texels.start)
            ..(atlas.end + halo).min(page_texels.end);
        Region {
            texels: covered(atlas.clone()),
            atlas,
        }
    });
    // Each half-bake's smooth light, and whether each texel holds one of its records.
    let smooth_half = |half: usize, progress: &(dyn Fn(u64) + Sync)| -> SmoothLight {
        match &region {
            None => SmoothLight {
                irradiance: per_texel.iter().map(|t| t[half][2]).collect(),
                l1: Vec::new(),
                placed: Vec::new(),
            },
            Some(region) => cache::smooth_indirect(
                layout,
                estimator,
                settings,
                half as u64,
                region,
                &texels,
                progress,
            ),
        }
    };
    // The two half-bakes' caches are independent: built side by side, so that neither
    // waits at the other's level barriers. Progress counts the second.
    let smooth: [SmoothLight; HALVES] = {
        let (a, b) = rayon::join(|| smooth_half(0, &|_| {}), || smooth_half(1, progress));
        [a, b]
    };
    let placed = |j: usize| {
        let at = |s: &SmoothLight| u32::from(s.placed.get(j).copied().unwrap_or(false));
        smooth.iter().map(at).sum::<u32>()
    };

    let mut tiles: Vec<TileBake> = band
        .clone()
        .map(|tile| TileBake {
            tile,
            texels: Vec::new(),
            directional: Vec::new(),
            cache_records: 0,
        })
        .collect();
    let rows_per_tile = TILE_ROWS as usize * grid.width as usize;
    for (j, &i) in texels.iter().enumerate() {
        let tile = &mut tiles[(i - atlas.start) / rows_per_tile];
        tile.texels.push(HalfBakes {
            direct: std::array::from_fn(|h| per_texel[j][h][0]),
            indirect: std::array::from_fn(|h| per_texel[j][h][1] + smooth[h].irradiance[j]),
        });
        if directional {
            // The cache's moments (the uncached smooth light's are in the texel's sums).
            tile.directional.push(std::array::from_fn(|h| {
                per_texel_l1[j][h] + smooth[h].l1.get(j).copied().unwrap_or_default()
            }));
        }
        tile.cache_records += placed(j);
    }
    tiles
}
