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

    let mut delta = vec![0.0; xi.len() * dof];
    for (j, c) in corrections.iter().enumerate() {
        let current = xi.waypoint(c.index);
        for (t, &weight) in p.column(j).iter().enumerate() {
            if weight == 0.0 {
                continue;
            }
            let row = &mut delta[t * dof..(t + 1) * dof];
            for ((d, target), now) in row.iter_mut().zip(&c.q).zip(current) {
                *d += weight * (target - now);
            }
        }
    }
    let mut xibar = xi.clone();
    xibar.add_flat(&delta);
    if let Some((k, &v)) = xibar.as_flat().iter().enumerate().find(|(_, v)| !v.is_finite()) {
        // Only reachable with corrections of ~1e308; say so rather than return garbage.
        return Err(Error::NonFinite {
            what: format!("extrapolated waypoint {}, joint {}", k / dof, k % dof),
            value: v,
        });
    }
    Ok(xibar)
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
    Ok(norm.influence(&constraints)?.column(0).iter().copied().collect())
}
