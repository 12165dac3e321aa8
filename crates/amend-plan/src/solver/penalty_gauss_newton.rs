//! Levenberg-Marquardt on lambda E + c + (mu / 2) sum max(0, buffer - g_i)^2.
//!
//! The efficiency term's curvature is exact, the penalty's is Gauss-Newton (mu grad g grad g^T
//! for the rows it acts on), the cost c contributes its gradient only. With the variables
//! ordered waypoint by waypoint, that curvature is block tridiagonal, so every step is one band
//! Cholesky of half-bandwidth 2 dof - 1. Joint limits are kept by projection: variables at a
//! bound whose gradient points out of the box are pinned for the step, and the step is clipped
//! to the box. While any constraint stays violated after convergence, mu grows.

use amend_core::Trajectory;

use super::{BestFeasible, Outcome};
use crate::band::BandMatrix;
use crate::layout::Layout;
use crate::objective::{Evaluation, evaluate};
use crate::problem::{ConstraintRows, Problem};
use crate::settings::Settings;
use crate::solution::Status;

/// The merit (objective plus penalty) of an evaluation at penalty `mu`.
fn merit(e: &Evaluation, mu: f64, buffer: f64) -> f64 {
    let mut penalty = 0.0;
    for i in 0..e.rows.len() {
        let (g, ..) = e.rows.row(i);
        if g < buffer {
            penalty += (buffer - g) * (buffer - g);
        }
    }
    e.objective + 0.5 * mu * penalty
}

/// Gradient (over the variables) and Gauss-Newton curvature of the merit.
fn model<P: Problem + ?Sized>(
    problem: &P,
    layout: Layout,
    e: &Evaluation,
    mu: f64,
    buffer: f64,
    gradient: &mut [f64],
    hessian: &mut BandMatrix,
) {
    let Layout { n, dof } = layout;
    for (v, g) in gradient.iter_mut().enumerate() {
        *g = e.gradient[layout.flat(v)];
    }
    hessian.clear();
    let h = problem.smoothness() * 2.0 * (n - 1) as f64;
    for t in 1..n - 1 {
        for j in 0..dof {
            let v = layout.variable(t, j).expect("interior");
            hessian.add(v, v, 2.0 * h);
            if let Some(w) = layout.variable(t + 1, j) {
                hessian.add(w, v, -h);
            }
        }
    }
    // Each penalised row touches the variables of q_t and q_{t+1}.
    let mut touched: Vec<(usize, f64)> = Vec::with_capacity(2 * dof);
    for i in 0..e.rows.len() {
        let (g, ..) = e.rows.row(i);
        if g >= buffer {
            continue;
        }
        let residual = buffer - g;
        e.rows.terms(layout, i, &mut touched);
        for (a, &(va, da)) in touched.iter().enumerate() {
            gradient[va] -= mu * residual * da;
            for &(vb, db) in &touched[..=a] {
                hessian.add(va, vb, mu * da * db);
            }
        }
    }
}

/// Runs the solver from `init` (already within the joint limits).
pub(crate) fn solve<P: Problem + ?Sized>(
    problem: &P,
    init: &Trajectory,
    settings: &Settings,
) -> Outcome {
    let dof = problem.dof();
    let n = init.len();
    let layout = Layout { n, dof };
    let m = layout.variables();
    let (lower, upper) = (problem.lower(), problem.upper());
    let buffer = settings.buffer;

    let mut x = init.as_flat().to_vec();
    let Some(mut current) = evaluate(problem, &x, n, buffer, true, ConstraintRows::new(dof)) else {
        return Outcome {
            status: Status::NumericalFailure(
                "the initial trajectory's cost or constraints are not finite".into(),
            ),
            x,
            iterations: 0,
        };
    };
    let mut best_feasible = BestFeasible::new(settings.feasibility_tolerance);
    best_feasible.offer(&current, &x);

    let mut mu = settings.initial_penalty();
    let mut gradient = vec![0.0; m];
    let mut hessian = BandMatrix::zeros(m, 2 * dof - 1);
    let mut system = hessian.clone();
    let mut step = vec![0.0; m];
    let mut curvature_step = vec![0.0; m];
    let mut trial_x = x.clone();
    let mut spare_rows = ConstraintRows::new(dof);
    let mut iterations = 0;
    let mut increases = 0;

    let status = 'outer: loop {
        // Levenberg-Marquardt at this penalty.
        let mut merit_now = merit(&current, mu, buffer);
        model(
            problem,
            layout,
            &current,
            mu,
            buffer,
            &mut gradient,
            &mut hessian,
        );
        let scale = (0..m).map(|v| hessian.get(v, v)).fold(1e-3, f64::max);
        let mut damping = 1e-4 * scale;
        let mut growth = 2.0;
        let converged = loop {
            if iterations >= settings.max_iterations {
                break 'outer Status::IterationLimit;
            }
            iterations += 1;

            // Pin variables held at a bound by the gradient; solve (H + damping I) step = -g.
            system.clone_from(&hessian);
            for v in 0..m {
                system.add(v, v, damping);
            }
            let mut pinned = vec![false; m];
            for v in 0..m {
                let (lo, hi) = layout.bounds(lower, upper, v);
                let value = x[layout.flat(v)];
                if (value <= lo && gradient[v] > 0.0) || (value >= hi && gradient[v] < 0.0) {
                    pinned[v] = true;
                    system.pin(v);
                }
            }
            for v in 0..m {
                step[v] = if pinned[v] { 0.0 } else { -gradient[v] };
            }
            if system.factor().is_err() {
                damping *= 10.0;
                continue;
            }
            system.solve(&mut step);

            // Clip to the box and predict the improvement from the undamped model.
            trial_x.copy_from_slice(&x);
            let mut largest = 0.0f64;
            for (v, d) in step.iter_mut().enumerate() {
                let (lo, hi) = layout.bounds(lower, upper, v);
                let k = layout.flat(v);
                trial_x[k] = (x[k] + *d).clamp(lo, hi);
                *d = trial_x[k] - x[k];
                largest = largest.max(d.abs());
            }
            hessian.multiply(&step, &mut curvature_step);
            let predicted = -(0..m)
                .map(|v| gradient[v] * step[v] + 0.5 * step[v] * curvature_step[v])
                .sum::<f64>();
            if largest < 1e-9 || predicted <= 0.0 {
                // Nothing left to gain within the model.
                break predicted <= settings.tolerance * (1e-2 + merit_now.abs());
            }

            let trial = evaluate(
                problem,
                &trial_x,
                n,
                buffer,
                true,
                std::mem::take(&mut spare_rows),
            );
            let Some(trial) = trial else {
                damping *= growth;
                growth *= 2.0;
                spare_rows = ConstraintRows::new(dof);
                continue;
            };
            let trial_merit = merit(&trial, mu, buffer);
            let actual = merit_now - trial_merit;
            let ratio = actual / predicted;
            if ratio > 1e-4 {
                std::mem::swap(&mut x, &mut trial_x);
                spare_rows = std::mem::replace(&mut current, trial).rows;
                best_feasible.offer(&current, &x);
                let done = actual <= settings.tolerance * (1e-2 + merit_now.abs());
                merit_now = trial_merit;
                model(
                    problem,
                    layout,
                    &current,
                    mu,
                    buffer,
                    &mut gradient,
                    &mut hessian,
                );
                // Nielsen's damping update.
                damping *= (1.0 - (2.0 * ratio - 1.0).powi(3)).max(1.0 / 3.0);
                growth = 2.0;
                if done {
                    break true;
                }
            } else {
                spare_rows = trial.rows;
                damping *= growth;
                growth *= 2.0;
                if damping > 1e12 * scale {
                    break true;
                }
            }
        };

        if converged && best_feasible.is_feasible(&current) {
            break Status::Converged;
        }
        if increases >= settings.max_penalty_increases {
            break Status::Infeasible;
        }
        increases += 1;
        mu *= settings.penalty_growth;
    };

    // Never end worse than a feasible point already seen (the seed included).
    Outcome {
        status,
        x: best_feasible.finish(&current, x),
        iterations,
    }
}
