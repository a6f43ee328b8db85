//! Radiosity: the lecture's second global-illumination method, computed as a cross-check
//! against photon mapping. It assumes every surface is Lambertian and solves, for flat patches
//! i with area A_i, albedo ρ_i and emitted exitance E_i = πLe,
//!
//! B_i = E_i + ρ_i Σ_j F_ij B_j,
//!
//! where B is radiosity (W/m² leaving a patch) and F_ij the form factor, the fraction of the
//! light leaving patch i that reaches patch j, i.e. also the weight of B_j in the irradiance
//! that i receives. The data flow:
//!
//! 1. [`patches`]: diffuse (and emissive) triangles are cut into patches of about
//!    `patch_size` metres; specular triangles are no patches, only occluders (counted in the
//!    stats).
//! 2. [`form_factors`]: one row F_i· at a time, by the [`hemicube`] (the lecture's method: item
//!    buffer with depth test, five faces) or by [`raycast`] (Lambert's closed form times a
//!    ray-traced visibility).
//! 3. Punctual and directional lights deliver direct irradiance by shadow rays ([`direct`]).
//! 4. A solver: [`gathering`] with an explicit matrix (Jacobi or Gauss-Seidel over the generic
//!    iterations of [`linear`]), or matrix-free progressive refinement ([`shooting`]).
//! 5. [`RadiositySolution`]: per-patch irradiance and [`RadiositySolution::irradiance_at`],
//!    smooth across patches, for the light-map atlas.
//!
//! # Units and what is reported
//! Everything is radiometric linear RGB. The solution reports *irradiance E (W/m²) arriving at
//! each point's front face*, not multiplied by albedo (the light map's convention: outgoing
//! radiance is ρE/π + Le). `direct` arrived straight from a light, `indirect` after one or more
//! bounces. Emissive surfaces report what they receive, not what they emit.
//!
//! # Direct light is counted once
//! Emissive patches start with unshot exitance πLe; their *first* shot (shooting) or the single
//! product F·(πLe) (gathering) is the direct irradiance of every other patch — no shadow rays
//! are traced to emissive triangles, so nothing is counted twice. Punctual and directional
//! lights, which have no patches, deliver direct irradiance E_p by shadow rays averaged over
//! `direct_samples` points per patch; that patch then starts with unshot reflected radiosity
//! ρE_p. Everything shot afterwards (ρ times what arrived) is indirect.
//!
//! # Determinism
//! Random numbers come from counter-based streams (domain Patch: stream 2i for patch i's
//! ray-cast points, 2i + 1 for its direct-light points), rows are computed independently and
//! applied in a fixed order: results are bit-identical whatever the thread count.

pub mod direct;
pub mod form_factors;
mod gathering;
pub mod hemicube;
pub mod linear;
pub mod patches;
pub mod raycast;
mod shooting;
mod solution;

pub use form_factors::{FormFactors, ReciprocityStats, RowSumStats};
pub use hemicube::{Hemicube, HemicubeFormFactors};
pub use patches::{Patch, PatchSet, Side};
pub use raycast::RayCastFormFactors;
pub use solution::{Irradiance, RadiositySolution};

use crate::math::Rgb;
use crate::scene::Scene;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// How form factors are computed (written to reports as "hemicube", "ray-cast").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FormFactorMethod {
    /// The lecture's hemicube at each shooter's centroid (`hemicube_resolution` cells).
    Hemicube,
    /// Lambert's point-to-polygon formula at `raycast_samples` points of the shooter, times
    /// ray-traced visibility.
    RayCast,
}

/// How the radiosity system is solved (written to reports as "jacobi", "gauss-seidel",
/// "shooting", the command line's spellings).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Solver {
    /// Gathering with an explicit matrix, Jacobi sweeps.
    Jacobi,
    /// Gathering with an explicit matrix, Gauss-Seidel sweeps.
    GaussSeidel,
    /// Progressive refinement ("sorting and shooting"), matrix-free.
    Shooting,
}

impl Solver {
    /// The solver's name as `--solver` and the report spell it.
    pub fn name(self) -> &'static str {
        match self {
            Solver::Jacobi => "jacobi",
            Solver::GaussSeidel => "gauss-seidel",
            Solver::Shooting => "shooting",
        }
    }
}

/// Radiosity settings. Lengths in metres.
#[derive(Clone, Debug, Serialize)]
pub struct RadiositySettings {
    /// Target patch edge length in metres: a triangle's edges are cut into
    /// ceil(longest edge / patch_size) parts. Default 0.05 (about 3 600 patches in the
    /// 0.55 m Cornell box).
    pub patch_size: f32,
    /// Cells along the hemicube's top face (even). Default 128.
    pub hemicube_resolution: usize,
    /// Default [`FormFactorMethod::Hemicube`].
    pub form_factors: FormFactorMethod,
    /// Default [`Solver::Shooting`].
    pub solver: Solver,
    /// Stop when the residual drops to this: the (absolute) unshot power relative to the
    /// initial unshot power (shooting), or the relative change of B per sweep (Jacobi,
    /// Gauss-Seidel). Default 1e-3.
    pub tolerance: f32,
    /// Most steps: sweeps (Jacobi, Gauss-Seidel) or steps of `shooters_per_step` shots.
    /// Default 100 000.
    pub max_iterations: usize,
    /// Patches shot together (rows computed in parallel) per shooting step; a fixed number,
    /// so results do not depend on the thread count. Default 16.
    pub shooters_per_step: usize,
    /// Shooting's overshooting factor ω ≥ 0 (dimensionless): each shooter also shoots ω times
    /// the reflected light it would gather from the unshot light it sees; 0 is plain
    /// shooting, 1 the one-bounce estimate. Default 1.5 (about half the shots of plain
    /// shooting in the Cornell box).
    pub overshoot: f32,
    /// Points per patch for punctual/directional direct light. Default 16.
    pub direct_samples: u32,
    /// Point pairs per patch pair for ray-cast form factors. Default 16.
    pub raycast_samples: u32,
    /// Add the ambient term (estimated light of the still-unshot radiosity) to the indirect
    /// irradiance of a shooting solution: for previews stopped early. Default false.
    pub ambient: bool,
    /// Rows sampled for the reciprocity statistics of a shooting solve (each with its strongest
    /// partners); 0 skips them. Gathering uses the whole matrix. Default 32.
    pub reciprocity_rows: usize,
    /// Form factors below this are left out of the reciprocity statistics. Default 1e-3.
    pub reciprocity_threshold: f32,
    /// Most patches for the explicit-matrix solvers (the matrix takes 4n² bytes).
    /// Default 16 384 (1 GiB).
    pub max_matrix_patches: usize,
    pub seed: u64,
}

impl Default for RadiositySettings {
    fn default() -> Self {
        RadiositySettings {
            patch_size: 0.05,
            hemicube_resolution: 128,
            form_factors: FormFactorMethod::Hemicube,
            solver: Solver::Shooting,
            tolerance: 1e-3,
            max_iterations: 100_000,
            shooters_per_step: 16,
            overshoot: 1.5,
            direct_samples: 16,
            raycast_samples: 16,
            ambient: false,
            reciprocity_rows: 32,
            reciprocity_threshold: 1e-3,
            max_matrix_patches: 16_384,
            seed: 0,
        }
    }
}

/// Settings that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RadiosityError {
    #[error(
        "{patches} patches is too many for the explicit-matrix {} solver (at most {limit}: the \
         matrix takes 4n² bytes); use the shooting solver or a larger patch size",
        solver.name()
    )]
    MatrixTooLarge {
        patches: usize,
        limit: usize,
        solver: Solver,
    },
}

/// Statistics of a solve, for report.json.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RadiosityStats {
    pub patches: usize,
    /// Scene triangles left out of radiosity (no diffuse lobe): they only occlude.
    pub specular_triangles_skipped: usize,
    pub form_factors: FormFactorMethod,
    pub solver: Solver,
    pub hemicube_resolution: usize,
    pub patch_seconds: f64,
    pub direct_seconds: f64,
    /// Time spent computing form-factor rows (also inside the shooting loop).
    pub form_factor_seconds: f64,
    /// Wall time of the solver, form factors included.
    pub solve_seconds: f64,
    /// Sweeps (Jacobi, Gauss-Seidel) or shooting steps.
    pub iterations: usize,
    /// Patches shot (shooting).
    pub shots: usize,
    /// Final residual.
    pub residual: f32,
    /// Residual before the first and after every iteration.
    pub residual_history: Vec<f32>,
    pub row_sums: RowSumStats,
    pub reciprocity: ReciprocityStats,
    /// The ambient term at the end (W/m² of irradiance; shooting), whether added or not.
    pub ambient: Rgb,
}

/// What a solver hands back.
pub(crate) struct SolveOutcome {
    direct: Vec<Rgb>,
    indirect: Vec<Rgb>,
    iterations: usize,
    shots: usize,
    residual: f32,
    residual_history: Vec<f32>,
    row_sums: RowSumStats,
    ambient: Rgb,
    form_factor_seconds: f64,
}

/// Solves radiosity for `scene`. `progress` is called with the fraction done in [0, 1] (from
/// the residual's progress towards the tolerance, on a log scale).
pub fn solve(
    scene: &Scene,
    settings: &RadiositySettings,
    progress: &(dyn Fn(f32) + Sync),
) -> Result<RadiositySolution, RadiosityError> {
    let started = Instant::now();
    let patches = PatchSet::build(scene, settings.patch_size);
    let patch_seconds = started.elapsed().as_secs_f64();
    if settings.solver != Solver::Shooting && patches.len() > settings.max_matrix_patches {
        return Err(RadiosityError::MatrixTooLarge {
            patches: patches.len(),
            limit: settings.max_matrix_patches,
            solver: settings.solver,
        });
    }
    let started = Instant::now();
    let punctual =
        direct::punctual_irradiance(scene, &patches, settings.direct_samples, settings.seed);
    let direct_seconds = started.elapsed().as_secs_f64();

    let started = Instant::now();
    let (outcome, reciprocity) = match settings.form_factors {
        FormFactorMethod::Hemicube => {
            let ff = HemicubeFormFactors::new(scene, &patches, settings.hemicube_resolution);
            run_solver(&ff, &patches, &punctual, settings, progress)
        }
        FormFactorMethod::RayCast => {
            let ff =
                RayCastFormFactors::new(scene, &patches, settings.raycast_samples, settings.seed);
            run_solver(&ff, &patches, &punctual, settings, progress)
        }
    };
    let solve_seconds = started.elapsed().as_secs_f64();

    let stats = RadiosityStats {
        patches: patches.len(),
        specular_triangles_skipped: patches.specular_triangles.len(),
        form_factors: settings.form_factors,
        solver: settings.solver,
        hemicube_resolution: settings.hemicube_resolution,
        patch_seconds,
        direct_seconds,
        form_factor_seconds: outcome.form_factor_seconds,
        solve_seconds,
        iterations: outcome.iterations,
        shots: outcome.shots,
        residual: outcome.residual,
        residual_history: outcome.residual_history,
        row_sums: outcome.row_sums,
        reciprocity,
        ambient: outcome.ambient,
    };
    let irradiance = outcome
        .direct
        .into_iter()
        .zip(outcome.indirect)
        .map(|(direct, indirect)| Irradiance { direct, indirect })
        .collect();
    Ok(RadiositySolution::new(scene, patches, irradiance, stats))
}

fn run_solver(
    ff: &impl FormFactors,
    patches: &PatchSet,
    punctual: &[Rgb],
    settings: &RadiositySettings,
    progress: &(dyn Fn(f32) + Sync),
) -> (SolveOutcome, ReciprocityStats) {
    let method = match settings.solver {
        Solver::Shooting => {
            let input = shooting::ShootingInput {
                patches,
                punctual,
                tolerance: settings.tolerance,
                max_steps: settings.max_iterations,
                shooters_per_step: settings.shooters_per_step,
                overshoot: settings.overshoot,
                add_ambient: settings.ambient,
            };
            let mut outcome = shooting::shoot(ff, &input, progress);
            let started = Instant::now();
            let recip = sampled_reciprocity(
                ff,
                patches,
                settings.reciprocity_rows,
                settings.reciprocity_threshold,
            );
            outcome.form_factor_seconds += started.elapsed().as_secs_f64();
            return (outcome, recip);
        }
        Solver::Jacobi => linear::Iteration::Jacobi,
        Solver::GaussSeidel => linear::Iteration::GaussSeidel,
    };
    let input = gathering::GatheringInput {
        patches,
        punctual,
        method,
        tolerance: settings.tolerance,
        max_sweeps: settings.max_iterations,
        reciprocity_threshold: settings.reciprocity_threshold,
    };
    gathering::gather(ff, &input, progress)
}

/// Reciprocity over `rows` evenly spaced patches and, for each, its three largest form
/// factors' partners (whose rows are computed too).
pub fn sampled_reciprocity(
    ff: &impl FormFactors,
    patches: &PatchSet,
    rows: usize,
    threshold: f32,
) -> ReciprocityStats {
    let n = patches.len();
    if rows == 0 || n < 2 {
        return ReciprocityStats {
            threshold,
            ..Default::default()
        };
    }
    let compute = |ids: &[usize]| -> Vec<Vec<f32>> {
        ids.par_iter()
            .map_init(
                || ff.scratch(),
                |scratch, &i| {
                    let mut row = vec![0.0; n];
                    ff.row(i, scratch, &mut row);
                    row
                },
            )
            .collect()
    };
    let mut ids: Vec<usize> = (0..rows.min(n)).map(|k| k * n / rows.min(n)).collect();
    let first = compute(&ids);
    let mut partners: Vec<usize> = Vec::new();
    for (&i, row) in ids.iter().zip(&first) {
        let mut order: Vec<usize> = (0..n).filter(|&j| j != i && row[j] > 0.0).collect();
        order.sort_unstable_by(|&a, &b| row[b].total_cmp(&row[a]).then(a.cmp(&b)));
        partners.extend(order.into_iter().take(3));
    }
    partners.sort_unstable();
    partners.dedup();
    partners.retain(|j| !ids.contains(j));
    let second = compute(&partners);
    ids.extend(partners);
    let all: Vec<(usize, &[f32])> = ids
        .iter()
        .zip(first.iter().chain(&second))
        .map(|(&i, r)| (i, r.as_slice()))
        .collect();
    form_factors::reciprocity(patches, &all, threshold)
}
