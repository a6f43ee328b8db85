//! One Sutherland–Hodgman step: a convex polygon clipped to a half-space, shared by the
//! analytic direct light (f64, [`super::lambert`]) and the hemicube's view volume (f32).

use std::ops::{Add, Div, Mul, Sub};

/// Writes into `out` the polygon `input` (vertices in order, closed) clipped to the half-space
/// where `distance` ≥ 0, and returns its vertex count: at most one more than `input` has.
/// A new vertex lies where the edge crosses the plane, `u + (v − u)·(du / (du − dv))`.
///
/// # Panics
/// If `out` holds fewer than `input.len() + 1` vertices and the clip needs them.
pub fn clip_to_half_space<V, S>(input: &[V], out: &mut [V], distance: impl Fn(V) -> S) -> usize
where
    V: Copy + Add<Output = V> + Sub<Output = V> + Mul<S, Output = V>,
    S: Copy + PartialOrd + Default + Sub<Output = S> + Div<Output = S>,
{
    let zero = S::default();
    let mut m = 0;
    for k in 0..input.len() {
        let (u, v) = (
            input[k],
            input[if k + 1 == input.len() { 0 } else { k + 1 }],
        );
        let (du, dv) = (distance(u), distance(v));
        if du >= zero {
            out[m] = u;
            m += 1;
        }
        if (du >= zero) != (dv >= zero) {
            out[m] = u + (v - u) * (du / (du - dv));
            m += 1;
        }
    }
    m
}
