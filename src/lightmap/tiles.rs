//! Tiles: bands of atlas rows, the unit a bake is split into, checkpointed by and shared out
//! among machines.
//!
//! A tile is [`TILE_ROWS`] full-width rows of one page, so its texels are one contiguous range
//! of atlas indices. Every texel's value depends only on the seed, its own random streams and
//! the irradiance-cache records within a few rows of it ([`super::bake`] bakes a tile's
//! neighbourhood with it), so a tile's bits are the same whichever tiles are baked together,
//! on however many threads or machines.

use super::texels::TexelLayout;
use crate::math::{Digest, IncidentL1, Rgb};
use glam::Vec3;
use std::ops::Range;

/// Atlas rows per tile.
pub const TILE_ROWS: u32 = 64;

/// The tiles of an atlas: each page cut into bands of [`TILE_ROWS`] rows (the last band of a
/// page may be shorter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileGrid {
    /// Page width and height in texels.
    pub width: u32,
    pub height: u32,
    pub pages: u32,
}

/// One tile: rows `rows` of page `page`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tile {
    pub page: u32,
    pub rows: Range<u32>,
}

impl TileGrid {
    pub fn new(layout: &TexelLayout) -> TileGrid {
        TileGrid {
            width: layout.width,
            height: layout.height,
            pages: layout.pages,
        }
    }

    /// Tiles per page.
    pub fn per_page(&self) -> u32 {
        self.height.div_ceil(TILE_ROWS)
    }

    /// Tiles in all.
    pub fn count(&self) -> u32 {
        self.per_page() * self.pages
    }

    pub fn tile(&self, tile: u32) -> Tile {
        let (page, band) = (tile / self.per_page(), tile % self.per_page());
        let start = band * TILE_ROWS;
        Tile {
            page,
            rows: start..(start + TILE_ROWS).min(self.height),
        }
    }

    /// The atlas indices of `tile`'s texels (page-major, row-major).
    pub fn texels(&self, tile: u32) -> Range<usize> {
        let t = self.tile(tile);
        let row =
            |y: u32| (t.page as usize * self.height as usize + y as usize) * self.width as usize;
        row(t.rows.start)..row(t.rows.end)
    }

    /// How many of `tile`'s texels are covered.
    pub fn covered(&self, layout: &TexelLayout, tile: u32) -> u64 {
        self.texels(tile).filter(|&i| layout.is_covered(i)).count() as u64
    }

    /// Shard `index` of `count`: a contiguous run of tiles holding about `1/count` of the
    /// covered texels (tiles are dealt by their covered texels, not their number, so that no
    /// shard gets all the empty atlas).
    pub fn shard(&self, layout: &TexelLayout, shard: Shard) -> Range<u32> {
        let covered: Vec<u64> = (0..self.count()).map(|t| self.covered(layout, t)).collect();
        let total: u64 = covered.iter().sum();
        // Tile t belongs to the shard whose share holds the covered texels before it.
        let owner = |before: u64| -> u32 {
            if total == 0 {
                return 0;
            }
            ((before as u128 * shard.count as u128) / total as u128) as u32
        };
        let mut before = 0u64;
        let mut start = None;
        let mut end = 0;
        for (t, c) in covered.iter().enumerate() {
            let o = owner(before).min(shard.count - 1);
            if o == shard.index {
                start.get_or_insert(t as u32);
                end = t as u32 + 1;
            }
            before += c;
        }
        match start {
            Some(s) => s..end,
            None => 0..0,
        }
    }
}

/// One share of a bake split over several machines: `index` in `0..count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

/// One covered texel's two half-bakes (the bake stores their mean, and their difference as
/// its noise): irradiance in W/m².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfBakes {
    pub direct: [Rgb; 2],
    /// Indirect light: sharp (caustics) plus smooth (final gathering or radiosity).
    pub indirect: [Rgb; 2],
}

/// A baked tile.
#[derive(Clone, Debug, PartialEq)]
pub struct TileBake {
    pub tile: u32,
    /// Each covered texel of the tile, in atlas order.
    pub texels: Vec<HalfBakes>,
    /// With `--directional`, each covered texel's half-bakes' L0/L1 moments of its total
    /// light, in the same order; empty otherwise.
    pub directional: Vec<[IncidentL1; 2]>,
    /// Irradiance-cache records placed at the tile's texels (both half-bakes).
    pub cache_records: u32,
}

/// Why bytes are not a tile of the bake asked for.
#[derive(Debug, thiserror::Error)]
pub enum TileFormatError {
    #[error("not a kiln tile (bad header)")]
    Header,
    #[error("a tile of another bake (its key differs)")]
    OtherBake,
    #[error("holds tile {found}, not tile {wanted}")]
    OtherTile { found: u32, wanted: u32 },
    #[error("truncated or damaged (its length or digest is wrong)")]
    Damaged,
}

/// The first bytes of a tile file, with the format's version.
const MAGIC: &[u8; 8] = b"KILNTIL1";
/// The first bytes of a directional tile's file (`--directional`).
const MAGIC_DIRECTIONAL: &[u8; 8] = b"KILNTLD1";
/// Header bytes: magic, key, tile, texel count, cache records.
const HEADER: usize = 8 + 8 + 4 + 4 + 4;
/// Bytes per texel: its half-bakes' direct and indirect RGB as f32.
const TEXEL_BYTES: usize = 12 * 4;
/// Bytes per texel of a directional tile, after all the texels: its half-bakes' moments,
/// scalar and vector, as f32.
const DIRECTIONAL_BYTES: usize = 8 * 4;

impl TileBake {
    /// The tile as a file: a header with `key` (what bake it belongs to), every texel's
    /// half-bakes as little-endian f32, then (directional tiles) every texel's moments, and a
    /// digest of all of it.
    ///
    /// # Panics
    /// If the tile is directional but does not hold moments for every texel.
    pub fn to_bytes(&self, key: u64) -> Vec<u8> {
        assert!(
            self.directional.is_empty() || self.directional.len() == self.texels.len(),
            "a directional tile has moments for every texel"
        );
        let per_texel = TEXEL_BYTES + self.directional_bytes();
        let mut out = Vec::with_capacity(HEADER + self.texels.len() * per_texel + 8);
        out.extend_from_slice(match self.directional.is_empty() {
            true => MAGIC,
            false => MAGIC_DIRECTIONAL,
        });
        out.extend_from_slice(&key.to_le_bytes());
        out.extend_from_slice(&self.tile.to_le_bytes());
        out.extend_from_slice(&(self.texels.len() as u32).to_le_bytes());
        out.extend_from_slice(&self.cache_records.to_le_bytes());
        for t in &self.texels {
            for c in t.direct.iter().chain(&t.indirect) {
                for v in [c.r, c.g, c.b] {
                    out.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        for m in self.directional.iter().flatten() {
            for v in [m.scalar, m.vector.x, m.vector.y, m.vector.z] {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        let digest = Digest::new().bytes(&out).finish();
        out.extend_from_slice(&digest.to_le_bytes());
        out
    }

    /// Bytes per texel its moments take in the file.
    fn directional_bytes(&self) -> usize {
        if self.directional.is_empty() {
            0
        } else {
            DIRECTIONAL_BYTES
        }
    }

    /// Reads what [`Self::to_bytes`] wrote, refusing a tile of another bake (`key`), another
    /// tile than `tile`, or damaged bytes. Its magic says whether it is directional (and the
    /// key tells a `--directional` bake from a plain one).
    pub fn from_bytes(bytes: &[u8], key: u64, tile: u32) -> Result<TileBake, TileFormatError> {
        let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
        let long = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
        if bytes.len() < HEADER + 8 || (&bytes[..8] != MAGIC && &bytes[..8] != MAGIC_DIRECTIONAL) {
            return Err(TileFormatError::Header);
        }
        let directional = &bytes[..8] == MAGIC_DIRECTIONAL;
        if long(8) != key {
            return Err(TileFormatError::OtherBake);
        }
        if word(16) != tile {
            return Err(TileFormatError::OtherTile {
                found: word(16),
                wanted: tile,
            });
        }
        let count = word(20) as usize;
        let body = bytes.len() - 8;
        let plain = HEADER + count * TEXEL_BYTES;
        let moments = if directional {
            count * DIRECTIONAL_BYTES
        } else {
            0
        };
        if body != plain + moments || Digest::new().bytes(&bytes[..body]).finish() != long(body) {
            return Err(TileFormatError::Damaged);
        }
        let f = |at: usize| f32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
        let rgb = |at: usize| Rgb::new(f(at), f(at + 4), f(at + 8));
        let texels = (0..count)
            .map(|k| {
                let at = HEADER + k * TEXEL_BYTES;
                HalfBakes {
                    direct: [rgb(at), rgb(at + 12)],
                    indirect: [rgb(at + 24), rgb(at + 36)],
                }
            })
            .collect();
        let l1 = |at: usize| IncidentL1 {
            scalar: f(at),
            vector: Vec3::new(f(at + 4), f(at + 8), f(at + 12)),
        };
        let directional = match directional {
            true => (0..count)
                .map(|k| {
                    let at = plain + k * DIRECTIONAL_BYTES;
                    [l1(at), l1(at + 16)]
                })
                .collect(),
            false => Vec::new(),
        };
        Ok(TileBake {
            tile,
            texels,
            directional,
            cache_records: word(24),
        })
    }
}
