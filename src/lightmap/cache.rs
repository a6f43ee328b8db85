//! The irradiance cache in texel space (Ward et al. 1988, with Tabellion and Lamorlette's
//! weights): the smooth indirect light is computed at a sparse set of texels and interpolated.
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
//! A record depends only on its texel's own random stream, and whether a level places one
//! only on the records within one seed window of it, so a band of rows gets exactly the
//! values a whole-atlas cache gives when the cache is built over the band plus
//! [`halo_rows`] on either side: each level's decisions are exact one window further in.

use super::bake::{BakeSettings, IrradianceEstimator};
use super::texels::{TexelLayout, TexelSample};
use crate::math::rng::{Domain, Rng};
use crate::math::{IncidentL1, Rgb};
use glam::Vec3;
use rayon::prelude::*;
use std::ops::Range;

/// One irradiance-cache record.
#[derive(Clone, Copy, Debug)]
struct Record {
    p: Vec3,
    n: Vec3,
    e: Rgb,
    /// Validity radius in metres (the clamped harmonic mean distance).
    r: f32,
}

/// Bytes of one record.
pub const RECORD_BYTES: usize = std::mem::size_of::<Record>();

/// The grid spacings of the placement levels: the seed spacing, halved down to 1.
fn level_spacings(settings: &BakeSettings) -> Vec<usize> {
    let mut spacing = settings.cache_spacing.max(1) as usize;
    let mut levels = vec![spacing];
    while spacing > 1 {
        spacing /= 2;
        levels.push(spacing);
    }
    levels
}

/// Rows beyond a band that its cache must see for the band's values to be exact: one seed
/// window per placement level.
pub fn halo_rows(settings: &BakeSettings) -> u32 {
    settings.cache_spacing.max(1) * level_spacings(settings).len() as u32
}

/// The smooth indirect light of one half-bake at the texels of a band, in their order.
pub struct SmoothLight {
    /// Irradiance in W/m².
    pub irradiance: Vec<Rgb>,
    /// Its L0/L1 moments, interpolated with the same weights, when the estimator is
    /// directional; empty otherwise.
    pub l1: Vec<IncidentL1>,
    /// Whether each texel holds a record.
    pub placed: Vec<bool>,
}

/// The smooth indirect light of one half-bake at `texels` (atlas indices of covered texels of
/// a band of rows), in their order, and whether each holds a record.
///
/// `region` (a superset of `texels` on the same page) is where records may be placed: the
/// band's rows and [`halo_rows`] around them. `progress` is told of each texel interpolated.
pub fn smooth_indirect(
    layout: &TexelLayout,
    estimator: &dyn IrradianceEstimator,
    settings: &BakeSettings,
    half: u64,
    region: &Region,
    texels: &[usize],
    progress: &(dyn Fn(u64) + Sync),
) -> SmoothLight {
    let directional = estimator.directional();
    let (w, h) = (layout.width as usize, layout.height as usize);
    let s = settings.cache_spacing.max(1) as usize;
    let a = settings.cache_accuracy;
    let record_at = |i: usize| -> (Record, IncidentL1) {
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
        let record = Record {
            p: sample.position,
            n: sample.normal,
            e: est.light.irradiance,
            r,
        };
        (record, est.light.l1)
    };
    let error = |rec: &Record, p: Vec3, n: Vec3| -> f32 {
        (p - rec.p).length() / rec.r + (1.0 - n.dot(rec.n)).max(0.0).sqrt()
    };
    // The records around texel i within the seed window, with their interpolation weights:
    // Ward's, times a tent that falls to zero at the window's edge.
    let neighbours = |records: &Records, i: usize, f: &mut dyn FnMut(usize, &Record, f32)| {
        let sample = representative(layout.texel_samples(i));
        let page = i / (w * h);
        let (x, y) = (i % w, (i / w) % h);
        for yy in y.saturating_sub(s)..(y + s + 1).min(h) {
            for xx in x.saturating_sub(s)..(x + s + 1).min(w) {
                if let Some((k, rec)) = records.at((page * h + yy) * w + xx) {
                    let eps = error(rec, sample.position, sample.normal);
                    let tent = |d: usize| 1.0 - d as f32 / (s + 1) as f32;
                    if eps < a {
                        f(
                            k,
                            rec,
                            (1.0 - eps / a) * tent(xx.abs_diff(x)) * tent(yy.abs_diff(y)),
                        );
                    }
                }
            }
        }
    };

    // Placement, level by level, each level seeing the records of the coarser ones.
    let on_grid = |i: usize, spacing: usize| {
        (i % w).is_multiple_of(spacing) && ((i / w) % h).is_multiple_of(spacing)
    };
    let mut records = Records::new(region.atlas.clone());
    for spacing in level_spacings(settings) {
        let level: Vec<(usize, (Record, IncidentL1))> = region
            .texels
            .par_iter()
            .filter_map(|&i| {
                if !on_grid(i, spacing) || records.at(i).is_some() {
                    return None;
                }
                let mut valid = false;
                neighbours(&records, i, &mut |_, _, _| valid = true);
                (!valid).then(|| (i, record_at(i)))
            })
            .collect();
        records.extend(level, directional);
    }
    // Interpolation.
    let interpolate = |i: usize| {
        progress(1);
        let (mut sum, mut wsum) = (Rgb::BLACK, 0.0f32);
        let mut l1 = IncidentL1::ZERO;
        neighbours(&records, i, &mut |k, rec, wgt| {
            sum += rec.e * wgt;
            wsum += wgt;
            if directional {
                l1 += records.l1[k] * wgt;
            }
        });
        if wsum > 0.0 {
            (sum / wsum, l1 * (1.0 / wsum))
        } else {
            records
                .at(i)
                .map_or((Rgb::BLACK, IncidentL1::ZERO), |(k, r)| {
                    (r.e, records.l1.get(k).copied().unwrap_or_default())
                })
        }
    };
    let (irradiance, l1) = if directional {
        texels.par_iter().map(|&i| interpolate(i)).unzip()
    } else {
        let irradiance = texels.par_iter().map(|&i| interpolate(i).0).collect();
        (irradiance, Vec::new())
    };
    let placed = texels.iter().map(|&i| records.at(i).is_some()).collect();
    SmoothLight {
        irradiance,
        l1,
        placed,
    }
}

/// Where a band's cache may place records.
pub struct Region {
    /// The atlas indices the region spans (whole rows of one page).
    pub atlas: Range<usize>,
    /// Its covered texels, ascending.
    pub texels: Vec<usize>,
}

/// The sample standing for a texel in the cache: its heaviest.
fn representative(samples: &[TexelSample]) -> &TexelSample {
    samples
        .iter()
        .max_by(|a, b| a.weight.total_cmp(&b.weight))
        .expect("covered texel has samples")
}

/// Irradiance-cache records by atlas texel of a region: a 4-byte slot per texel, the records
/// packed.
struct Records {
    /// The atlas indices the slots stand for.
    atlas: Range<usize>,
    /// Index into `records` for each texel, [`Records::NONE`] where it has none.
    slot: Vec<u32>,
    records: Vec<Record>,
    /// Each record's L0/L1 moments when the estimator is directional; empty otherwise.
    l1: Vec<IncidentL1>,
}

impl Records {
    const NONE: u32 = u32::MAX;

    fn new(atlas: Range<usize>) -> Records {
        Records {
            slot: vec![Records::NONE; atlas.len()],
            atlas,
            records: Vec::new(),
            l1: Vec::new(),
        }
    }

    /// The record at atlas texel `texel` with its index; none outside the region.
    fn at(&self, texel: usize) -> Option<(usize, &Record)> {
        if !self.atlas.contains(&texel) {
            return None;
        }
        match self.slot[texel - self.atlas.start] {
            Records::NONE => None,
            k => Some((k as usize, &self.records[k as usize])),
        }
    }

    /// Adds a record at each texel (texels without one so far), with its moments when
    /// `directional`.
    fn extend(&mut self, records: Vec<(usize, (Record, IncidentL1))>, directional: bool) {
        for (texel, (record, l1)) in records {
            self.slot[texel - self.atlas.start] =
                u32::try_from(self.records.len()).expect("under 2^32 records");
            self.records.push(record);
            if directional {
                self.l1.push(l1);
            }
        }
    }
}
