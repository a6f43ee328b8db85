//! A χ² goodness-of-fit harness for direction samplers (after Mitsuba's and pbrt's): sample
//! many directions, bin them over (cos θ, φ) on the sphere, integrate the claimed pdf over each
//! bin, and test the observed counts against the expected ones; or, for weighted samples, the
//! weight in each bin against the integral of the density the weights estimate.

use glam::Vec3;
use std::f64::consts::PI;

/// Bins of the sphere: `theta_bins` in cos θ (equal solid angle), `phi_bins` in φ.
pub struct Chi2 {
    pub theta_bins: usize,
    pub phi_bins: usize,
}

impl Chi2 {
    fn bin(&self, d: Vec3) -> usize {
        let z = d.z.clamp(-1.0, 1.0) as f64;
        let t = (((1.0 - z) / 2.0) * self.theta_bins as f64) as usize;
        let mut phi = (d.y as f64).atan2(d.x as f64);
        if phi < 0.0 {
            phi += 2.0 * PI;
        }
        let p = ((phi / (2.0 * PI)) * self.phi_bins as f64) as usize;
        t.min(self.theta_bins - 1) * self.phi_bins + p.min(self.phi_bins - 1)
    }

    /// Expected sample fraction per bin from the solid-angle pdf, by a midpoint rule with
    /// `sub`² points per bin.
    fn expected(&self, pdf: &dyn Fn(Vec3) -> f64, sub: usize) -> Vec<f64> {
        let mut out = vec![0.0; self.theta_bins * self.phi_bins];
        let dz = 2.0 / (self.theta_bins * sub) as f64;
        let dphi = 2.0 * PI / (self.phi_bins * sub) as f64;
        for ti in 0..self.theta_bins * sub {
            let z = 1.0 - (ti as f64 + 0.5) * dz;
            let r = (1.0 - z * z).max(0.0).sqrt();
            for pi in 0..self.phi_bins * sub {
                let phi = (pi as f64 + 0.5) * dphi;
                let d = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
                out[(ti / sub) * self.phi_bins + pi / sub] += pdf(d) * dz * dphi;
            }
        }
        out
    }

    /// Runs the test with `n` samples; returns the p-value of the χ² statistic. Bins with an
    /// expected count below 5 are pooled, as the χ² approximation requires.
    pub fn p_value(
        &self,
        n: usize,
        mut sample: impl FnMut(usize) -> Option<Vec3>,
        pdf: &dyn Fn(Vec3) -> f64,
    ) -> f64 {
        self.weighted_p_value(n, |i| sample(i).map(|d| (d, 1.0)), pdf)
    }

    /// The test for weighted samples (a photon's direction and its flux, say) against the
    /// density `f` whose integral their weights estimate: the weight falling in a bin, over
    /// `n`, estimates ∫_bin f dω. Pearson's statistic takes a bin's variance as its expected
    /// weight times the mean weight of the samples in it, which for equal weights is the count
    /// test of [`Chi2::p_value`]; bins expected to hold under 5 samples' worth are pooled.
    pub fn weighted_p_value(
        &self,
        n: usize,
        mut sample: impl FnMut(usize) -> Option<(Vec3, f64)>,
        f: &dyn Fn(Vec3) -> f64,
    ) -> f64 {
        let bins = self.theta_bins * self.phi_bins;
        let (mut weight, mut square) = (vec![0.0f64; bins], vec![0.0f64; bins]);
        let mut count = 0usize;
        for i in 0..n {
            if let Some((d, w)) = sample(i) {
                let b = self.bin(d);
                weight[b] += w;
                square[b] += w * w;
                count += 1;
            }
        }
        // The mean weight of a sample, which makes expected weights into expected counts.
        let unit = weight.iter().sum::<f64>() / count.max(1) as f64;
        let expected: Vec<f64> = self.expected(f, 8).iter().map(|e| e * n as f64).collect();
        let (mut chi2, mut dof) = (0.0, 0usize);
        let (mut pooled_obs, mut pooled_exp, mut pooled_square) = (0.0, 0.0, 0.0);
        for ((o, e), q) in weight.iter().zip(&expected).zip(&square) {
            if *e < 5.0 * unit {
                pooled_obs += o;
                pooled_exp += e;
                pooled_square += q;
                continue;
            }
            let mean_weight = if *o > 0.0 { q / o } else { unit };
            chi2 += (o - e) * (o - e) / (e * mean_weight);
            dof += 1;
        }
        if pooled_exp >= 5.0 * unit {
            let mean_weight = if pooled_obs > 0.0 {
                pooled_square / pooled_obs
            } else {
                unit
            };
            chi2 += (pooled_obs - pooled_exp).powi(2) / (pooled_exp * mean_weight);
            dof += 1;
        } else {
            assert!(
                pooled_obs <= (5.0 + 5.0 * pooled_exp / unit) * unit,
                "samples where the density is ~0: {pooled_obs}"
            );
        }
        chi2_survival(chi2, (dof - 1) as f64)
    }
}

/// P(X ≥ x) for X ~ χ²(k), by the Wilson-Hilferty cube-root normal approximation (accurate
/// for the k ≥ 30 used here).
pub fn chi2_survival(x: f64, k: f64) -> f64 {
    let z = ((x / k).cbrt() - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

/// Complementary error function (Numerical Recipes' erfcc, relative error < 1.2e-7).
fn erfc(x: f64) -> f64 {
    /// The polynomial in t of the exponent, lowest power first.
    const C: [f64; 10] = [
        -1.265_512_23,
        1.000_023_68,
        0.374_091_96,
        0.096_784_18,
        -0.186_288_06,
        0.278_868_07,
        -1.135_203_98,
        1.488_515_87,
        -0.822_152_23,
        0.170_872_77,
    ];
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    // Horner's rule, written as a loop: a nested expression makes rustfmt take seconds.
    let poly = C.iter().rev().fold(0.0, |acc, &c| c + t * acc);
    let r = t * (-z * z + poly).exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}
