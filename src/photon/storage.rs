//! The stored photon: 32 bytes, position in full precision, everything else packed.

use crate::math::Rgb;
use glam::Vec3;

/// Photon path flag: the photon came straight from a light (first hit, no bounce): L D.
pub const DIRECT: u8 = 1;
/// Photon path flag: the photon reached this diffuse surface after only specular bounces:
/// L S+ D. Such photons are stored in the caustic map as well as the global one.
pub const CAUSTIC: u8 = 2;

/// A photon stored where it arrived at a diffuse surface.
///
/// Layout (32 bytes): position 3×f32, flux as three 16-bit mantissas with a shared exponent,
/// incident direction and surface normal octahedron-packed in 2×u16 each, path flags and the
/// number of bounces before the hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(C)]
pub struct Photon {
    /// World position in metres, as f32 bits (so the struct is `Eq` and hashable).
    position: [u32; 3],
    flux: PackedRgb,
    incident: OctUnit,
    normal: OctUnit,
    flags: u8,
    bounces: u8,
    _pad: [u8; 2],
}

impl Photon {
    /// A photon of `flux` (W) arriving at `position` from direction `incident` (unit, pointing
    /// back towards where the photon came from) on a surface with unit normal `normal` (on the
    /// side the photon arrived at), after `bounces` scattering events, with path `flags`.
    pub fn new(
        position: Vec3,
        flux: Rgb,
        incident: Vec3,
        normal: Vec3,
        bounces: u32,
        flags: u8,
    ) -> Photon {
        Photon {
            position: position.to_array().map(f32::to_bits),
            flux: PackedRgb::pack(flux),
            incident: OctUnit::pack(incident),
            normal: OctUnit::pack(normal),
            flags,
            bounces: bounces.min(u8::MAX as u32) as u8,
            _pad: [0; 2],
        }
    }

    /// World position in metres.
    pub fn position(&self) -> Vec3 {
        Vec3::from_array(self.position.map(f32::from_bits))
    }

    /// Position as the k-d tree's point.
    pub fn point(&self) -> [f32; 3] {
        self.position.map(f32::from_bits)
    }

    /// Flux carried, in W (relative rounding error below 2⁻¹⁶ of the largest channel).
    pub fn flux(&self) -> Rgb {
        self.flux.unpack()
    }

    /// Unit direction the photon came from (pointing away from the surface).
    pub fn incident(&self) -> Vec3 {
        self.incident.unpack()
    }

    /// Unit geometric normal of the surface, on the side the photon arrived at.
    pub fn normal(&self) -> Vec3 {
        self.normal.unpack()
    }

    /// Path flags: [`DIRECT`], [`CAUSTIC`].
    pub fn flags(&self) -> u8 {
        self.flags
    }

    /// Scattering events between the light and this hit (0 for direct photons; saturates at
    /// 255).
    pub fn bounces(&self) -> u32 {
        self.bounces as u32
    }
}

/// Non-negative RGB with 16-bit mantissas and a shared power-of-two exponent (8 bytes):
/// the largest channel keeps 16 significant bits, the range is that of f32.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(C)]
pub struct PackedRgb {
    mantissa: [u16; 3],
    exponent: i16,
}

impl PackedRgb {
    /// Packs `c`; negative and non-finite channels become 0.
    pub fn pack(c: Rgb) -> PackedRgb {
        let c = c.map(|v| if v.is_finite() && v > 0.0 { v } else { 0.0 });
        let max = c.max_component();
        if max <= 0.0 {
            return PackedRgb::default();
        }
        // max = f·2^e with f in [0.5, 1); every f32 is a normal f64, so read e from its bits.
        let e = (((max as f64).to_bits() >> 52) & 0x7ff) as i32 - 1022;
        let scale = pow2(16 - e);
        let m = |v: f32| ((v as f64 * scale).round() as u32).min(u16::MAX as u32) as u16;
        PackedRgb {
            mantissa: [m(c.r), m(c.g), m(c.b)],
            exponent: e as i16,
        }
    }

    pub fn unpack(self) -> Rgb {
        let scale = pow2(self.exponent as i32 - 16);
        let [r, g, b] = self.mantissa.map(|m| (m as f64 * scale) as f32);
        Rgb::new(r, g, b)
    }
}

/// 2^e as an f64 for the exponents f32 values need.
fn pow2(e: i32) -> f64 {
    debug_assert!((-1022..=1023).contains(&e));
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// A unit vector in octahedral coordinates, 16 bits each (Cigolle et al. 2014): the angular
/// error is below 10⁻⁴ rad.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(C)]
pub struct OctUnit {
    u: u16,
    v: u16,
}

impl OctUnit {
    /// Packs the unit vector `d` (a zero vector packs as +z).
    pub fn pack(d: Vec3) -> OctUnit {
        let l1 = d.x.abs() + d.y.abs() + d.z.abs();
        if l1.is_nan() || l1 <= 0.0 {
            return OctUnit::pack(Vec3::Z);
        }
        let (mut x, mut y) = (d.x / l1, d.y / l1);
        if d.z < 0.0 {
            let (ox, oy) = (x, y);
            x = (1.0 - oy.abs()) * sign(ox);
            y = (1.0 - ox.abs()) * sign(oy);
        }
        let q = |v: f32| (((v.clamp(-1.0, 1.0) + 1.0) * 0.5) * 65535.0).round() as u16;
        OctUnit { u: q(x), v: q(y) }
    }

    /// The unit vector.
    pub fn unpack(self) -> Vec3 {
        let x = self.u as f32 / 65535.0 * 2.0 - 1.0;
        let y = self.v as f32 / 65535.0 * 2.0 - 1.0;
        let z = 1.0 - x.abs() - y.abs();
        let t = (-z).max(0.0);
        Vec3::new(x - t * sign(x), y - t * sign(y), z).normalize()
    }
}

/// ±1 with the sign of `v` (+1 for ±0).
fn sign(v: f32) -> f32 {
    if v >= 0.0 {
        1.0
    } else {
        -1.0
    }
}
