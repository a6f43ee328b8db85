//! Gathering with an explicit form-factor matrix (for small patch counts: it takes 4n² bytes):
//! every patch collects light from all others, B_i = ρ_i E_i with E_i = Σ_j F_ij B_j, solved by
//! Jacobi or Gauss-Seidel through the generic iteration of [`super::linear`].
//!
//! Emitted light is gathered once, E_direct = F·(πLe) + (punctual direct), which is the
//! "direct" part; the reflected radiosity B then solves (I − ρF) B = ρ E_direct, one block of
//! unknowns per colour channel, and the indirect irradiance is F·B.

use super::form_factors::{reciprocity, FormFactors, ReciprocityStats, RowSumStats};
use super::linear::{step, Iteration, LinearSystem};
use super::patches::PatchSet;
use super::SolveOutcome;
use crate::math::Rgb;
use rayon::prelude::*;
use std::time::Instant;

/// The radiosity system (I − ρF), three channel blocks of n unknowns: unknown c·n + i is
/// channel c of patch i's reflected radiosity.
struct RadiositySystem<'a> {
    /// Row-major n × n form factors.
    f: &'a [f32],
    albedo: Vec<[f64; 3]>,
    n: usize,
}

impl LinearSystem for RadiositySystem<'_> {
    fn len(&self) -> usize {
        3 * self.n
    }

    fn diagonal(&self, k: usize) -> f64 {
        let (c, i) = (k / self.n, k % self.n);
        1.0 - self.albedo[i][c] * self.f[i * self.n + i] as f64
    }

    fn off_diagonal_dot(&self, k: usize, x: &[f64]) -> f64 {
        let (c, i) = (k / self.n, k % self.n);
        let row = &self.f[i * self.n..(i + 1) * self.n];
        let block = &x[c * self.n..(c + 1) * self.n];
        let sum: f64 = row
            .iter()
            .zip(block)
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, (&f, &b))| f as f64 * b)
            .sum();
        -self.albedo[i][c] * sum
    }
}

/// Settings of one gathering solve.
pub(crate) struct GatheringInput<'a> {
    pub patches: &'a PatchSet,
    pub punctual: &'a [Rgb],
    pub method: Iteration,
    pub tolerance: f32,
    pub max_sweeps: usize,
    pub reciprocity_threshold: f32,
}

pub(crate) fn gather(
    ff: &impl FormFactors,
    input: &GatheringInput,
    progress: &(dyn Fn(f32) + Sync),
) -> (SolveOutcome, ReciprocityStats) {
    let patches = &input.patches.patches;
    let n = patches.len();
    let started = Instant::now();
    let mut f = vec![0.0f32; n * n];
    if n > 0 {
        f.par_chunks_mut(n)
            .enumerate()
            .for_each_init(|| ff.scratch(), |scratch, (i, row)| ff.row(i, scratch, row));
    }
    let form_factor_seconds = started.elapsed().as_secs_f64();
    let rows: Vec<(usize, &[f32])> = (0..n).map(|i| (i, &f[i * n..(i + 1) * n])).collect();
    let recip = reciprocity(input.patches, &rows, input.reciprocity_threshold);
    let row_sums = RowSumStats::of(rows.iter().map(|(_, r)| r.iter().fold(0.0, |s, f| s + f)));

    // Gathered irradiance F·B of a channel-blocked radiosity vector.
    let gather_vector = |b: &[f64]| -> Vec<[f64; 3]> {
        (0..n)
            .into_par_iter()
            .map(|i| {
                let row = &f[i * n..(i + 1) * n];
                let mut e = [0.0f64; 3];
                for (c, ec) in e.iter_mut().enumerate() {
                    *ec = row
                        .iter()
                        .zip(&b[c * n..(c + 1) * n])
                        .map(|(&fij, &bj)| fij as f64 * bj)
                        .sum();
                }
                e
            })
            .collect()
    };
    let blocked = |v: &dyn Fn(usize) -> [f64; 3]| -> Vec<f64> {
        (0..3)
            .flat_map(|c| (0..n).map(move |i| (c, i)))
            .map(|(c, i)| v(i)[c])
            .collect()
    };
    let to_f64 = |c: Rgb| c.to_array().map(f64::from);
    let emitted = blocked(&|i| to_f64(patches[i].emission));
    let from_emitters = gather_vector(&emitted);
    let direct: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let p = to_f64(input.punctual[i]);
            [0, 1, 2].map(|c| from_emitters[i][c] + p[c])
        })
        .collect();
    let albedo: Vec<[f64; 3]> = patches.iter().map(|p| to_f64(p.albedo)).collect();
    let b = blocked(&|i| [0, 1, 2].map(|c| albedo[i][c] * direct[i][c]));
    let system = RadiositySystem { f: &f, albedo, n };

    // Iterate from the first bounce B = ρE_direct until the relative change is small.
    let area: Vec<f64> = patches.iter().map(|p| p.area as f64).collect();
    let norm = |v: &[f64]| -> f64 {
        v.iter()
            .enumerate()
            .map(|(k, x)| area[k % n.max(1)] * x.abs())
            .sum()
    };
    let mut x = b.clone();
    let mut scratch = vec![0.0; x.len()];
    let mut history = vec![1.0f32];
    let mut residual = if norm(&b) > 0.0 { 1.0 } else { 0.0 };
    let mut sweeps = 0;
    let log_tol = (input.tolerance as f64).ln();
    while residual > input.tolerance as f64 && sweeps < input.max_sweeps {
        let previous = x.clone();
        step(input.method, &system, &b, &mut x, &mut scratch);
        sweeps += 1;
        let change: Vec<f64> = x.iter().zip(&previous).map(|(a, b)| a - b).collect();
        residual = norm(&change) / norm(&x).max(f64::MIN_POSITIVE);
        history.push(residual as f32);
        progress((residual.ln() / log_tol).clamp(0.0, 1.0) as f32);
    }
    let indirect = gather_vector(&x);
    let rgb = |e: [f64; 3]| Rgb::new(e[0] as f32, e[1] as f32, e[2] as f32);
    (
        SolveOutcome {
            direct: direct.into_iter().map(rgb).collect(),
            indirect: indirect.into_iter().map(rgb).collect(),
            iterations: sweeps,
            shots: 0,
            residual: residual as f32,
            residual_history: history,
            row_sums,
            ambient: Rgb::BLACK,
            form_factor_seconds,
        },
        recip,
    )
}
