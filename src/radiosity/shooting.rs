//! Progressive refinement, "sorting and shooting" (Cohen, Chen, Wallace & Greenberg 1988):
//! repeatedly take the patches with the most unshot power ΔB·A and distribute it. From the
//! shooter's own row F_ij (its hemicube), receiver j gets irradiance ΔE_j = ΔB_i F_ij A_i / A_j
//! (reciprocity turns the shooter's form factor into the receiver's share) and reflects
//! ΔB_j += ρ_j ΔE_j, which it will shoot later. Matrix-free: one row per shooter, memory
//! O(patches).
//!
//! Each step shoots the `shooters_per_step` patches with the most unshot power at once: their
//! rows are computed in parallel, then applied in order of decreasing power, each shooter
//! shooting what is unshot at that moment, so the result does not depend on the thread count
//! (the step size is a setting, never the thread count). A step of 1 is the textbook
//! one-shooter-at-a-time loop.
//!
//! # Overshooting
//! A patch shot now will receive more light later, from the patches still holding unshot
//! light, and will have to be shot again. Overshooting (Feda & Purgathofer 1992) shoots that
//! light ahead: the shooter's row also gives the irradiance it would gather from the unshot
//! reflected radiosity it sees, G_i = Σ_j F_ij ΔB_j, so it shoots ΔB_i + ω ρ_i G_i and keeps
//! the unshot radiosity −ω ρ_i G_i, which is cancelled when that light does arrive. Unshot
//! radiosity may thus be negative; the bookkeeping is exact whatever ω, so the solution
//! converges to the same B, in fewer shots: with ω = 1 (the one-bounce estimate) the Cornell
//! box reaches residual 1e-3 in about 40% fewer shots, with ω = 1.5 (which also anticipates
//! some of the further bounces) in about 50% fewer; ω = 0 is plain shooting, and ω ≳ 2.5
//! overshoots so far that convergence slows or fails. Emitted light is never overshot, so
//! that direct and indirect stay apart.
//!
//! # Residual
//! The unshot power Σ_i |ΔB_i| A_i (per channel, averaged over the channels) relative to the
//! initial unshot power: the absolute value counts overshot (negative) light as unfinished
//! too, so overshooting cannot make the residual look smaller than the work left.
//!
//! The *ambient term* (Cohen et al.) estimates, for display of an unfinished solution, the
//! light that the unshot radiosity will still deliver: ambient = R · Σ ΔB_i A_i / Σ A_i with
//! the overall interreflection factor R = 1 / (1 − ρ_avg), ρ_avg the area-weighted mean albedo.
//! It is irradiance (W/m²), added to every patch's indirect irradiance when asked for.

use super::form_factors::{FormFactors, RowSumStats};
use super::patches::PatchSet;
use super::SolveOutcome;
use crate::math::Rgb;
use rayon::prelude::*;
use std::time::Instant;

/// What the shooting loop needs besides the form factors.
pub(crate) struct ShootingInput<'a> {
    pub patches: &'a PatchSet,
    /// Direct irradiance already delivered by shadow rays (punctual lights), W/m².
    pub punctual: &'a [Rgb],
    pub tolerance: f32,
    /// Most steps.
    pub max_steps: usize,
    pub shooters_per_step: usize,
    /// Overshooting factor ω (dimensionless, ≥ 0; see the module documentation).
    pub overshoot: f32,
    pub add_ambient: bool,
}

/// A shot's row, kept sparse: (receiver, F_ij) for F_ij > 0, and the row sum.
struct Row {
    receivers: Vec<(u32, f32)>,
    sum: f32,
}

pub(crate) fn shoot(
    ff: &impl FormFactors,
    input: &ShootingInput,
    progress: &(dyn Fn(f32) + Sync),
) -> SolveOutcome {
    let patches = &input.patches.patches;
    let n = patches.len();
    let mut direct = input.punctual.to_vec();
    let mut indirect = vec![Rgb::BLACK; n];
    // Unshot radiosity (W/m²): emitted light not yet shot, and reflected light not yet shot.
    let mut unshot_emitted: Vec<Rgb> = patches.iter().map(|p| p.emission).collect();
    let mut unshot_reflected: Vec<Rgb> = patches
        .iter()
        .zip(input.punctual)
        .map(|(p, &e)| p.albedo * e)
        .collect();
    // Unshot power (W): |unshot radiosity| × area, averaged over the channels.
    let power = |e: &[Rgb], r: &[Rgb], i: usize| {
        (e[i] + r[i]).map(f32::abs).average() as f64 * patches[i].area as f64
    };
    let total_unshot = |e: &[Rgb], r: &[Rgb]| (0..n).map(|i| power(e, r, i)).sum::<f64>();
    let initial = total_unshot(&unshot_emitted, &unshot_reflected);

    let mut history = vec![1.0f32];
    let mut row_sums = Vec::new();
    let mut form_factor_seconds = 0.0;
    let mut steps = 0;
    let mut residual = if initial > 0.0 { 1.0 } else { 0.0 };
    let log_tol = (input.tolerance as f64).ln();
    while residual > input.tolerance as f64 && steps < input.max_steps {
        // Sort: the shooters with the most unshot power, ties by index.
        let mut candidates: Vec<(f64, u32)> = (0..n)
            .map(|i| (power(&unshot_emitted, &unshot_reflected, i), i as u32))
            .filter(|&(p, _)| p > 0.0)
            .collect();
        let by_power = |a: &(f64, u32), b: &(f64, u32)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
        let k = input.shooters_per_step.max(1);
        if candidates.len() > k {
            candidates.select_nth_unstable_by(k - 1, by_power);
            candidates.truncate(k);
        }
        candidates.sort_unstable_by(by_power);
        if candidates.is_empty() {
            break;
        }

        // The shooters' rows, in parallel.
        let started = Instant::now();
        let rows: Vec<Row> = candidates
            .par_iter()
            .map_init(
                || (ff.scratch(), vec![0.0f32; n]),
                |(scratch, row), &(_, i)| {
                    ff.row(i as usize, scratch, row);
                    let receivers: Vec<(u32, f32)> = row
                        .iter()
                        .enumerate()
                        .filter(|&(_, &f)| f > 0.0)
                        .map(|(j, &f)| (j as u32, f))
                        .collect();
                    let sum = receivers.iter().fold(0.0f64, |s, &(_, f)| s + f as f64) as f32;
                    Row { receivers, sum }
                },
            )
            .collect();
        form_factor_seconds += started.elapsed().as_secs_f64();

        // Shoot, in order.
        for (&(_, i), row) in candidates.iter().zip(&rows) {
            let i = i as usize;
            let emitted = std::mem::replace(&mut unshot_emitted[i], Rgb::BLACK);
            let mut reflected = unshot_reflected[i];
            let mut overshot = Rgb::BLACK;
            if input.overshoot > 0.0 {
                // The irradiance G_i (W/m²) that i would gather from the unshot reflected
                // radiosity it sees.
                let mut gathered = Rgb::BLACK;
                for &(j, f) in &row.receivers {
                    gathered += unshot_reflected[j as usize] * f;
                }
                overshot = patches[i].albedo * gathered * input.overshoot;
                reflected += overshot;
            }
            unshot_reflected[i] = Rgb::BLACK - overshot;
            let a_i = patches[i].area;
            for &(j, f) in &row.receivers {
                let j = j as usize;
                let share = f * a_i / patches[j].area;
                let from_emission = emitted * share;
                let from_reflection = reflected * share;
                direct[j] += from_emission;
                indirect[j] += from_reflection;
                unshot_reflected[j] += patches[j].albedo * (from_emission + from_reflection);
            }
            row_sums.push(row.sum);
        }
        steps += 1;
        residual = total_unshot(&unshot_emitted, &unshot_reflected) / initial;
        history.push(residual as f32);
        progress((residual.ln() / log_tol).clamp(0.0, 1.0) as f32);
    }

    let ambient = ambient_irradiance(input.patches, &unshot_emitted, &unshot_reflected);
    if input.add_ambient {
        for e in &mut indirect {
            *e += ambient;
        }
    }
    SolveOutcome {
        direct,
        indirect,
        iterations: steps,
        shots: row_sums.len(),
        residual: residual as f32,
        residual_history: history,
        row_sums: RowSumStats::of(row_sums),
        ambient,
        form_factor_seconds,
    }
}

/// The ambient term: R · (area-weighted mean unshot radiosity), R = 1 / (1 − ρ_avg), per
/// channel, in W/m² of irradiance.
pub(crate) fn ambient_irradiance(
    patches: &PatchSet,
    unshot_emitted: &[Rgb],
    unshot_reflected: &[Rgb],
) -> Rgb {
    let area = patches.total_area();
    if area <= 0.0 {
        return Rgb::BLACK;
    }
    let mut albedo = [0.0f64; 3];
    let mut unshot = [0.0f64; 3];
    for (i, p) in patches.patches.iter().enumerate() {
        let a = p.area as f64;
        let u = (unshot_emitted[i] + unshot_reflected[i]).to_array();
        for c in 0..3 {
            albedo[c] += p.albedo.to_array()[c] as f64 * a;
            unshot[c] += u[c] as f64 * a;
        }
    }
    let channel = |c: usize| {
        let rho = (albedo[c] / area).min(0.999);
        (unshot[c] / area / (1.0 - rho)) as f32
    };
    Rgb::new(channel(0), channel(1), channel(2))
}
