//! Form factors F_ij: the fraction of the power leaving patch i (diffusely) that arrives at
//! patch j, with visibility. Both methods compute one *row* at a time — F_ij for every j, from
//! patch i's point of view — which is all that shooting needs (one shooter at a time) and, row
//! by row, what the gathering solvers store as a matrix.
//!
//! Reciprocity A_i F_ij = A_j F_ji holds exactly for the true form factors; how well an
//! estimator keeps it is measured by [`reciprocity`].

use super::patches::PatchSet;
use serde::{Deserialize, Serialize};

/// A form-factor estimator over a fixed patch set.
pub trait FormFactors: Sync {
    /// Per-thread working memory (buffers reused from row to row).
    type Scratch: Send;

    /// Fresh working memory for one thread.
    fn scratch(&self) -> Self::Scratch;

    /// Writes F_ij for every patch j into `row` (dimensionless; `row.len()` = patch count;
    /// F_ii = 0).
    fn row(&self, i: usize, scratch: &mut Self::Scratch, row: &mut [f32]);
}

/// Summary of a set of rows' sums Σ_j F_ij (≤ 1; = 1 in a closed environment).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct RowSumStats {
    /// Number of rows summarised.
    pub rows: usize,
    pub min: f32,
    pub mean: f32,
    pub max: f32,
}

impl RowSumStats {
    /// Statistics of the given row sums.
    pub fn of(sums: impl IntoIterator<Item = f32>) -> RowSumStats {
        let (mut rows, mut min, mut max, mut total) = (0, f32::INFINITY, 0.0f32, 0.0f64);
        for s in sums {
            rows += 1;
            min = min.min(s);
            max = max.max(s);
            total += s as f64;
        }
        if rows == 0 {
            return RowSumStats::default();
        }
        RowSumStats {
            rows,
            min,
            mean: (total / rows as f64) as f32,
            max,
        }
    }
}

/// How far an estimator is from reciprocity, A_i F_ij = A_j F_ji, over pairs where both form
/// factors are compared: relative error |A_i F_ij − A_j F_ji| / max(A_i F_ij, A_j F_ji).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct ReciprocityStats {
    /// Pairs compared (those with max(F_ij, F_ji) ≥ `threshold`).
    pub pairs: usize,
    pub threshold: f32,
    pub mean_relative_error: f32,
    pub max_relative_error: f32,
}

/// Reciprocity over the pairs (i, j) of `rows` (row i given as `(i, F_i·)`, both i and j
/// among the given rows) with max(F_ij, F_ji) ≥ `threshold`.
pub fn reciprocity(
    patches: &PatchSet,
    rows: &[(usize, &[f32])],
    threshold: f32,
) -> ReciprocityStats {
    let mut pairs = 0;
    let (mut sum, mut max) = (0.0f64, 0.0f32);
    for (a, &(i, fi)) in rows.iter().enumerate() {
        for &(j, fj) in &rows[a + 1..] {
            if fi[j].max(fj[i]) < threshold {
                continue;
            }
            let pi = patches.patches[i].area * fi[j];
            let pj = patches.patches[j].area * fj[i];
            let err = (pi - pj).abs() / pi.max(pj);
            pairs += 1;
            sum += err as f64;
            max = max.max(err);
        }
    }
    ReciprocityStats {
        pairs,
        threshold,
        mean_relative_error: if pairs > 0 {
            (sum / pairs as f64) as f32
        } else {
            0.0
        },
        max_relative_error: max,
    }
}
