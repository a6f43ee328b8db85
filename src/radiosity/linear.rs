//! Jacobi and Gauss-Seidel iteration for A x = b, one code path for every system: the
//! lecture's 2 × 2 example ([`DenseMatrix`]) and the radiosity system (I − ρF) B = ρE.
//!
//! - Jacobi solves every equation with the previous iterate: x_i' = (b_i − Σ_{j≠i} a_ij x_j)/a_ii.
//! - Gauss-Seidel uses the most up-to-date values, updating x in place in index order.
//!
//! Both converge for diagonally dominant systems, which (I − ρF) is when ρ < 1 and the row
//! sums of F are ≤ 1.

use rayon::prelude::*;

/// A square linear system's matrix, as the iterations need it.
pub trait LinearSystem: Sync {
    /// Number of unknowns.
    fn len(&self) -> usize;

    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The diagonal entry a_ii (non-zero).
    fn diagonal(&self, i: usize) -> f64;

    /// Σ_{j≠i} a_ij x_j.
    fn off_diagonal_dot(&self, i: usize, x: &[f64]) -> f64;
}

/// A dense row-major matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseMatrix {
    n: usize,
    entries: Vec<f64>,
}

impl DenseMatrix {
    /// The matrix with the given rows.
    ///
    /// # Panics
    /// When the rows are not all as long as there are rows.
    pub fn from_rows(rows: &[&[f64]]) -> DenseMatrix {
        let n = rows.len();
        assert!(rows.iter().all(|r| r.len() == n), "matrix must be square");
        DenseMatrix {
            n,
            entries: rows.iter().flat_map(|r| r.iter().copied()).collect(),
        }
    }

    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.entries[i * self.n + j]
    }
}

impl LinearSystem for DenseMatrix {
    fn len(&self) -> usize {
        self.n
    }

    fn diagonal(&self, i: usize) -> f64 {
        self.get(i, i)
    }

    fn off_diagonal_dot(&self, i: usize, x: &[f64]) -> f64 {
        let row = &self.entries[i * self.n..(i + 1) * self.n];
        row.iter()
            .zip(x)
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, (a, x))| a * x)
            .sum()
    }
}

/// One Jacobi sweep: `next` = the iterate after `x` (rows in parallel; each row's sum is
/// sequential, so the result does not depend on the thread count).
pub fn jacobi_step(a: &impl LinearSystem, b: &[f64], x: &[f64], next: &mut [f64]) {
    debug_assert!(b.len() == a.len() && x.len() == a.len() && next.len() == a.len());
    next.par_iter_mut().enumerate().for_each(|(i, xi)| {
        *xi = (b[i] - a.off_diagonal_dot(i, x)) / a.diagonal(i);
    });
}

/// One Gauss-Seidel sweep over `x` in place, in index order.
pub fn gauss_seidel_step(a: &impl LinearSystem, b: &[f64], x: &mut [f64]) {
    debug_assert!(b.len() == a.len() && x.len() == a.len());
    for i in 0..a.len() {
        x[i] = (b[i] - a.off_diagonal_dot(i, x)) / a.diagonal(i);
    }
}

/// Which stationary iteration to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Iteration {
    Jacobi,
    GaussSeidel,
}

/// The iterates of `method` on A x = b from `x0`: element 0 is `x0` (the lecture's
/// "iteration 1"), then one element per sweep, `sweeps` in all.
pub fn iterates(
    method: Iteration,
    a: &impl LinearSystem,
    b: &[f64],
    x0: &[f64],
    sweeps: usize,
) -> Vec<Vec<f64>> {
    let mut out = vec![x0.to_vec()];
    let mut x = x0.to_vec();
    let mut next = vec![0.0; x.len()];
    for _ in 0..sweeps {
        step(method, a, b, &mut x, &mut next);
        out.push(x.clone());
    }
    out
}

/// One sweep of `method`, leaving the new iterate in `x` (`scratch` is working memory of the
/// same length).
pub fn step(
    method: Iteration,
    a: &impl LinearSystem,
    b: &[f64],
    x: &mut Vec<f64>,
    scratch: &mut Vec<f64>,
) {
    match method {
        Iteration::Jacobi => {
            jacobi_step(a, b, x, scratch);
            std::mem::swap(x, scratch);
        }
        Iteration::GaussSeidel => gauss_seidel_step(a, b, x),
    }
}
