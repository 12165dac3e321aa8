//! The objective both planners work on, evaluated at full trajectories (start and goal
//! included, laid out waypoint after waypoint).

use amend_core::Trajectory;

use crate::problem::{ConstraintRows, Problem};
use crate::solution::Cost;

/// E(xi) = (n - 1) sum_t ||q_{t+1} - q_t||^2 and, if asked, its gradient.
pub(crate) fn efficiency(x: &[f64], n: usize, dof: usize, gradient: Option<&mut [f64]>) -> f64 {
    let scale = (n - 1) as f64;
    let mut value = 0.0;
    for t in 0..n - 1 {
        for j in 0..dof {
            let d = x[(t + 1) * dof + j] - x[t * dof + j];
            value += d * d;
        }
    }
    if let Some(g) = gradient {
        for t in 0..n {
            for j in 0..dof {
                let here = x[t * dof + j];
                let mut v = 0.0;
                if t > 0 {
                    v += here - x[(t - 1) * dof + j];
                }
                if t + 1 < n {
                    v += here - x[(t + 1) * dof + j];
                }
                g[t * dof + j] = 2.0 * scale * v;
            }
        }
    }
    scale * value
}

/// One evaluation of lambda E + c and the constraint rows.
pub(crate) struct Evaluation {
    /// lambda E + c.
    pub objective: f64,
    /// Its gradient (n * dof), if asked.
    pub gradient: Vec<f64>,
    /// Constraint rows below the horizon.
    pub rows: ConstraintRows,
}

/// Evaluates the problem at `x` (a full trajectory); `None` if anything is not finite.
pub(crate) fn evaluate<P: Problem + ?Sized>(
    problem: &P,
    x: &[f64],
    n: usize,
    horizon: f64,
    with_gradient: bool,
    rows: ConstraintRows,
) -> Option<Evaluation> {
    let dof = problem.dof();
    let xi = Trajectory::from_flat(n, dof, x.to_vec()).ok()?;
    let lambda = problem.smoothness();
    let mut gradient = Vec::new();
    let mut objective;
    if with_gradient {
        gradient = vec![0.0; n * dof];
        let mut cost_gradient = vec![0.0; n * dof];
        objective = lambda * efficiency(x, n, dof, Some(&mut gradient));
        objective += problem.cost(&xi, Some(&mut cost_gradient));
        for (g, c) in gradient.iter_mut().zip(&cost_gradient) {
            *g = lambda * *g + c;
        }
    } else {
        objective = lambda * efficiency(x, n, dof, None) + problem.cost(&xi, None);
    }
    let mut rows = rows;
    rows.clear();
    problem.constraints(&xi, horizon, &mut rows);
    let finite = objective.is_finite()
        && gradient.iter().all(|v| v.is_finite())
        && (0..rows.len()).all(|i| {
            let (v, _, a, b) = rows.row(i);
            v.is_finite() && a.iter().chain(b).all(|x| x.is_finite())
        });
    finite.then_some(Evaluation {
        objective,
        gradient,
        rows,
    })
}

/// The cost of a trajectory, in parts.
pub(crate) fn cost_of<P: Problem + ?Sized>(problem: &P, xi: &Trajectory) -> Cost {
    let smoothness = problem.smoothness() * efficiency(xi.as_flat(), xi.len(), xi.dof(), None);
    let terms = problem.cost_terms(xi);
    let total = smoothness + problem.cost(xi, None);
    Cost {
        total,
        smoothness,
        terms,
    }
}

/// How far from activity a constraint row may be and still be reported by
/// [`min_constraint`] (in the rows' units: metres beyond the margin for collision rows).
pub const REPORT_HORIZON: f64 = 0.1;

/// The smallest constraint value of a trajectory among the rows within [`REPORT_HORIZON`] of
/// activity, or `None` if there is none.
pub(crate) fn min_constraint<P: Problem + ?Sized>(problem: &P, xi: &Trajectory) -> Option<f64> {
    let mut rows = ConstraintRows::new(problem.dof());
    problem.constraints(xi, REPORT_HORIZON, &mut rows);
    Some(rows.min_value()).filter(|m| m.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn efficiency_gradient_matches_central_differences() {
        let (n, dof) = (6, 2);
        let x: Vec<f64> = (0..n * dof).map(|k| (k as f64 * 0.7).sin()).collect();
        let mut g = vec![0.0; n * dof];
        efficiency(&x, n, dof, Some(&mut g));
        let h = 1e-6;
        for k in 0..n * dof {
            let mut up = x.clone();
            up[k] += h;
            let mut down = x.clone();
            down[k] -= h;
            let fd = (efficiency(&up, n, dof, None) - efficiency(&down, n, dof, None)) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-7, "entry {k}: {fd} vs {}", g[k]);
        }
    }

    #[test]
    fn efficiency_of_a_line_does_not_depend_on_the_waypoint_count() {
        for n in [3, 11, 101] {
            let x: Vec<f64> = (0..n).map(|t| 2.0 * t as f64 / (n - 1) as f64).collect();
            assert!((efficiency(&x, n, 1, None) - 4.0).abs() < 1e-12);
        }
    }
}
