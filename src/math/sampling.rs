//! Sampling warps from the unit square, each paired with its density, and low-discrepancy
//! sequences. Directions are in a local frame whose z axis is the surface normal.

use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Concentric (Shirley-Chiu) map of [0,1)² onto the unit disc; uniform in area.
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, (PI / 4.0) * (o.y / o.x))
    } else {
        (o.y, PI / 2.0 - (PI / 4.0) * (o.x / o.y))
    };
    r * Vec2::new(theta.cos(), theta.sin())
}

/// Cosine-weighted direction on the hemisphere around +z (Malley's method).
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Uniform direction on the unit sphere.
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Solid-angle density of [`uniform_sphere`]: 1 / 4π.
pub const UNIFORM_SPHERE_PDF: f32 = 1.0 / (4.0 * PI);

/// Uniform direction in the cone of half-angle acos(`cos_max`) around +z.
pub fn uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let cos_t = 1.0 - u.x * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
}

/// Solid-angle density of [`uniform_cone`]: 1 / (2π(1 − cos_max)).
pub fn uniform_cone_pdf(cos_max: f32) -> f32 {
    1.0 / (2.0 * PI * (1.0 - cos_max))
}

/// Uniform barycentrics (b1, b2) on a triangle (Heitz's low-distortion square-to-triangle map),
/// so stratified or low-discrepancy inputs stay well spread over the triangle.
pub fn uniform_triangle(u: Vec2) -> (f32, f32) {
    let (b0, b1) = if u.x < u.y {
        let b0 = u.x / 2.0;
        (b0, u.y - b0)
    } else {
        let b1 = u.y / 2.0;
        (u.x - b1, b1)
    };
    // Heitz maps to (b0, b1); kiln's barycentrics are the weights of v1 and v2.
    (b1, 1.0 - b0 - b1)
}

/// A direction uniform in solid angle over the spherical triangle that the triangle
/// `v` subtends at `p` (Arvo 1995, as in pbrt-v4's `SampleSphericalTriangle`): returns the
/// barycentrics (b1, b2) of the triangle point it reaches and the solid angle Ω in sr (the
/// pdf is 1/Ω). `None` when the triangle subtends no solid angle (`p` in its plane).
pub fn spherical_triangle(v: [Vec3; 3], p: Vec3, u: Vec2) -> Option<((f32, f32), f32)> {
    use glam::DVec3;
    let p = p.as_dvec3();
    let [v0, v1, v2] = v.map(|x| x.as_dvec3());
    let (a, b, c) = (
        (v0 - p).try_normalize()?,
        (v1 - p).try_normalize()?,
        (v2 - p).try_normalize()?,
    );
    let (n_ab, n_bc, n_ca) = (
        a.cross(b).try_normalize()?,
        b.cross(c).try_normalize()?,
        c.cross(a).try_normalize()?,
    );
    // The angle between unit vectors, accurate near 0 and π.
    let angle = |x: DVec3, y: DVec3| {
        if x.dot(y) < 0.0 {
            std::f64::consts::PI - 2.0 * ((x + y).length() / 2.0).min(1.0).asin()
        } else {
            2.0 * ((y - x).length() / 2.0).min(1.0).asin()
        }
    };
    // The spherical triangle's angles; its area is their excess over π.
    let alpha = angle(n_ab, -n_ca);
    let beta = angle(n_bc, -n_ab);
    let gamma = angle(n_ca, -n_bc);
    let a_pi = alpha + beta + gamma;
    let solid_angle = a_pi - std::f64::consts::PI;
    if solid_angle <= 0.0 {
        return None;
    }
    // The sub-triangle of area u.x·Ω: where its third vertex c' lies on the arc from a to c.
    let ap_pi = std::f64::consts::PI + u.x as f64 * solid_angle;
    let (sin_alpha, cos_alpha) = alpha.sin_cos();
    let sin_phi = ap_pi.sin() * cos_alpha - ap_pi.cos() * sin_alpha;
    let cos_phi = ap_pi.cos() * cos_alpha + ap_pi.sin() * sin_alpha;
    let k1 = cos_phi + cos_alpha;
    let k2 = sin_phi - sin_alpha * a.dot(b);
    let cos_bp = ((k2 + (k2 * cos_phi - k1 * sin_phi) * cos_alpha)
        / ((k2 * sin_phi + k1 * cos_phi) * sin_alpha))
        .clamp(-1.0, 1.0);
    let sin_bp = (1.0 - cos_bp * cos_bp).max(0.0).sqrt();
    let cp = cos_bp * a + sin_bp * (c - c.dot(a) * a).try_normalize()?;
    // A direction on the arc from b to c', uniform in the sub-triangle's area.
    let cos_theta = 1.0 - u.y as f64 * (1.0 - cp.dot(b));
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let w = cos_theta * b + sin_theta * (cp - cp.dot(b) * b).try_normalize()?;
    // Where the direction meets the triangle (Möller–Trumbore from p along w).
    let (e1, e2) = (v1 - v0, v2 - v0);
    let s1 = w.cross(e2);
    let divisor = s1.dot(e1);
    if divisor == 0.0 {
        return None;
    }
    let s = p - v0;
    let b1 = (s.dot(s1) / divisor).clamp(0.0, 1.0);
    let b2 = (w.dot(s.cross(e1)) / divisor).clamp(0.0, 1.0);
    let sum = b1 + b2;
    let (b1, b2) = if sum > 1.0 {
        (b1 / sum, b2 / sum)
    } else {
        (b1, b2)
    };
    Some(((b1 as f32, b2 as f32), solid_angle as f32))
}

/// The `index`-th point of Roberts' R2 sequence, a 2-D low-discrepancy sequence, rotated
/// toroidally by `shift` (Cranley-Patterson) so that independent streams stay unbiased.
pub fn r2(index: u32, shift: Vec2) -> Vec2 {
    const G: f64 = 1.324_717_957_244_746; // plastic number
    let a1 = 1.0 / G;
    let a2 = 1.0 / (G * G);
    let x = fract64(0.5 + a1 * index as f64) as f32;
    let y = fract64(0.5 + a2 * index as f64) as f32;
    Vec2::new(fract32(x + shift.x), fract32(y + shift.y))
}

/// The digits of `i` in base `base` mirrored about the radix point: Σ dₖ·base^−(k+1).
pub fn radical_inverse(base: u64, mut i: u64) -> f64 {
    let inv = 1.0 / base as f64;
    let (mut reversed, mut scale) = (0.0f64, inv);
    while i > 0 {
        reversed += (i % base) as f64 * scale;
        i /= base;
        scale *= inv;
    }
    reversed
}

/// `x.fract()` for −1 < x < 2⁶⁴, bit for bit, without the libm `trunc` call that baseline
/// x86-64 (no SSE4.1) makes for it: the sequences below call it on every sample.
pub fn fract64(x: f64) -> f64 {
    x - (x as u64) as f64
}

/// `x.fract()` for −1 < x < 2³², bit for bit, without a libm call (see [`fract64`]).
pub fn fract32(x: f32) -> f32 {
    x - (x as u32) as f32
}

/// Point `index` of Roberts' R3 sequence (the 3D generalisation of [`r2`], from the root
/// g ≈ 1.2207 of x⁴ = x + 1), toroidally shifted by `shift` (Cranley–Patterson rotation): a
/// progressive low-discrepancy sequence in [0,1)³, so any prefix is well stratified.
pub fn r3(index: u32, shift: [f32; 3]) -> [f32; 3] {
    const G: f64 = 1.220_744_084_605_759_5;
    let a = [1.0 / G, 1.0 / (G * G), 1.0 / (G * G * G)];
    [0, 1, 2].map(|d| {
        let x = fract64(0.5 + a[d] * index as f64) as f32;
        fract32(x + shift[d]).min(ONE_MINUS_EPSILON)
    })
}

/// Element `index` of a pseudo-random permutation of 0..n chosen by `seed` (Kensler's hashed
/// permutation, "Correlated Multi-Jittered Sampling", 2013). Reordering the points of one
/// low-discrepancy sequence by permutations with different seeds gives sample dimensions that
/// are each well stratified over the n samples but not correlated with each other.
///
/// # Panics
/// If `index >= n`.
pub fn permute(index: u32, n: u32, seed: u32) -> u32 {
    assert!(index < n, "index {index} outside 0..{n}");
    // Mask of the bits below n's highest; the hash permutes 0..=mask and cycle-walks into 0..n.
    let mut mask = n - 1;
    mask |= mask >> 1;
    mask |= mask >> 2;
    mask |= mask >> 4;
    mask |= mask >> 8;
    mask |= mask >> 16;
    let p = seed;
    let mut i = index;
    loop {
        i ^= p;
        i = i.wrapping_mul(0xe170_893d);
        i ^= p >> 16;
        i ^= (i & mask) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= p >> 23;
        i ^= (i & mask) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & mask) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & mask) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & mask) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= mask;
        i ^= i >> 5;
        if i < n {
            break;
        }
    }
    ((i as u64 + p as u64) % n as u64) as u32
}

/// Stratum `index` of an n×n jittered grid over [0,1)², jittered by `jitter` in [0,1)².
pub fn stratified(index: u32, n: u32, jitter: Vec2) -> Vec2 {
    let (i, j) = (index % n, (index / n) % n);
    Vec2::new(
        ((i as f32 + jitter.x) / n as f32).min(ONE_MINUS_EPSILON),
        ((j as f32 + jitter.y) / n as f32).min(ONE_MINUS_EPSILON),
    )
}

/// The largest f32 below 1, so warps fed a "uniform in [0,1)" never see 1.
pub const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// A discrete distribution over items with non-negative weights, sampled by inverting its CDF.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    /// Cumulative weights normalised to end at 1; `cdf[i]` is the probability of items `< i+1`.
    cdf: Vec<f32>,
    /// Sum of the weights before normalising.
    total: f64,
}

impl Distribution1D {
    /// `None` when there are no items or every weight is 0.
    pub fn new(weights: &[f32]) -> Option<Distribution1D> {
        let total: f64 = weights.iter().map(|&w| w.max(0.0) as f64).sum();
        if total <= 0.0 || !total.is_finite() {
            return None;
        }
        let mut running = 0.0f64;
        let cdf = weights
            .iter()
            .map(|&w| {
                running += w.max(0.0) as f64;
                (running / total) as f32
            })
            .collect();
        Some(Distribution1D { cdf, total })
    }

    /// Sum of the weights.
    pub fn total(&self) -> f64 {
        self.total
    }

    pub fn len(&self) -> usize {
        self.cdf.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cdf.is_empty()
    }

    /// Probability of choosing item `i`.
    pub fn pmf(&self, i: usize) -> f32 {
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        self.cdf[i] - lo
    }

    /// Chooses an item for `u` in [0,1); returns it with `u` remapped to [0,1) within the item,
    /// so the same number can be reused for a further choice.
    pub fn sample(&self, u: f32) -> (usize, f32) {
        let i = self
            .cdf
            .partition_point(|&c| c <= u)
            .min(self.cdf.len() - 1);
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let p = self.cdf[i] - lo;
        let remapped = if p > 0.0 {
            ((u - lo) / p).clamp(0.0, ONE_MINUS_EPSILON)
        } else {
            0.0
        };
        (i, remapped)
    }
}
