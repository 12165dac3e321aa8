//! Exact extrapolation of corrections: the paper's problem
//!
//! ```text
//! min_xibar 1/2 ||xibar - xi||_A^2   s.t.  xibar(t) = c_t for every corrected t,
//!                                          xibar(0) = xi(0),  xibar(T) = xi(T) (unless free)
//! ```
//!
//! whose solution is xibar = xi + G[:, S] (G[S, S])^{-1} (c_S - xi[S]) with G = A^{-1}; each
//! norm computes the influence P = G[:, S] (G[S, S])^{-1} E_C in its cheapest exact way.

use crate::constraints::{Correction, Goal, check_corrections};
use crate::error::{Error, Result};
use crate::norm::InnerProduct;
use crate::trajectory::Trajectory;

/// The trajectory the person intended, given corrections of `xi`, under `norm`.
///
/// # Examples
/// A correction of the middle waypoint under the velocity norm spreads linearly to the fixed
/// ends (the "tent"):
/// ```
/// use amend_core::{extrapolate, Correction, Goal, Norm, Trajectory};
/// let xi = Trajectory::new(vec![vec![0.0]; 5]).unwrap();
/// let xibar = extrapolate(&xi, &[Correction::new(2, vec![1.0])], &Norm::velocity(), Goal::Fixed)
///     .unwrap();
/// let tent = [0.0, 0.5, 1.0, 0.5, 0.0];
/// for (q, expected) in xibar.waypoints().zip(tent) {
///     assert!((q[0] - expected).abs() < 1e-15);
/// }
/// ```
pub fn extrapolate<N: InnerProduct + ?Sized>(
    xi: &Trajectory,
    corrections: &[Correction],
    norm: &N,
    goal: Goal,
) -> Result<Trajectory> {
    let dof = xi.dof();
    let constraints = check_corrections(xi.len(), dof, corrections, goal)?;
    let p = norm.influence(&constraints)?;

    let mut xibar = xi.clone();
    let (out, bound) = xibar.as_flat_mut();
    // The change of each corrected waypoint; on the stack for arms of up to 16 joints.
    let mut stack = [0.0; 16];
    let mut heap = Vec::new();
    let change: &mut [f64] = if dof <= stack.len() {
        &mut stack[..dof]
    } else {
        heap.resize(dof, 0.0);
        &mut heap
    };
    for (j, c) in corrections.iter().enumerate() {
        for ((d, target), now) in change.iter_mut().zip(&c.q).zip(xi.waypoint(c.index)) {
            *d = target - now;
        }
        let weights = p.column(j);
        let weights = weights.as_slice();
        let largest = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        *bound += largest(weights) * largest(change);
        match dof {
            6 => add_outer::<6>(out, weights, change),
            7 => add_outer::<7>(out, weights, change),
            _ => add_outer_any(out, weights, change),
        }
    }
    // Below the bound nothing can have overflowed; above it (corrections of ~1e308), look.
    let safe = *bound < f64::MAX / 2.0; // false for NaN too
    if !safe && !out.iter().all(|v| v.is_finite()) {
        let (k, &v) = out
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
            .expect("a value is not finite");
        return Err(Error::NonFinite {
            what: format!("extrapolated waypoint {}, joint {}", k / dof, k % dof),
            value: v,
        });
    }
    Ok(xibar)
}

/// out[t, :] += weights[t] * change for a row-major n x D `out`, with D known at compile time
/// for the common arms (6 and 7 joints) so that the row loop unrolls.
fn add_outer<const D: usize>(out: &mut [f64], weights: &[f64], change: &[f64]) {
    let change: &[f64; D] = change.try_into().expect("change has D values");
    for (row, &w) in out.chunks_exact_mut(D).zip(weights) {
        let row: &mut [f64; D] = row.try_into().expect("rows have D values");
        for k in 0..D {
            row[k] += w * change[k];
        }
    }
}

/// [`add_outer`] for any joint count.
fn add_outer_any(out: &mut [f64], weights: &[f64], change: &[f64]) {
    for (row, &w) in out.chunks_exact_mut(change.len()).zip(weights) {
        for (x, d) in row.iter_mut().zip(change) {
            *x += w * d;
        }
    }
}

/// How `norm` spreads a unit correction at waypoint `at` over a trajectory of `n` waypoints:
/// the `n` weights with which the correction moves each waypoint (1 at `at`, 0 at the start,
/// and 0 at the goal unless it is free).
///
/// # Examples
/// ```
/// use amend_core::{propagation, Goal, Norm};
/// let tent = propagation(&Norm::velocity(), 5, 1, Goal::Fixed).unwrap();
/// for (p, expected) in tent.iter().zip([0.0, 1.0, 2.0 / 3.0, 1.0 / 3.0, 0.0]) {
///     assert!((p - expected).abs() < 1e-15);
/// }
/// ```
pub fn propagation<N: InnerProduct + ?Sized>(
    norm: &N,
    n: usize,
    at: usize,
    goal: Goal,
) -> Result<Vec<f64>> {
    let constraints = crate::constraints::Constraints::new(n, &[at], goal)?;
    Ok(norm
        .influence(&constraints)?
        .column(0)
        .iter()
        .copied()
        .collect())
}
