//! TrajOpt's sequential convex optimisation (Schulman et al. 2014), with each convex subproblem
//! a QP solved by Clarabel.
//!
//! At the current trajectory: the efficiency term is kept exactly (it is quadratic), the cost c
//! is linearised, and every constraint row g_i >= 0 is linearised and enforced through an l1
//! penalty mu * max(0, -g_i) carried by a slack. The step is confined to a trust box around
//! the current trajectory (and to the joint limits). A step is accepted when the true
//! improvement of the merit (objective + l1 penalty) is at least a quarter of the model's; the
//! box then grows by `trust_expand`, otherwise it shrinks by `trust_shrink`. When the model
//! promises less than the tolerance, or the box is below 1e-4, the penalty level is done; while
//! constraints stay violated, mu grows by `penalty_growth`. These are TrajOpt's published
//! defaults (penalty 10, x10, box 0.1, x0.1 / x1.5, 1e-4).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};

use super::{BestFeasible, Outcome};
use crate::layout::Layout;
use crate::objective::{Evaluation, evaluate};
use crate::problem::{ConstraintRows, Problem};
use crate::settings::Settings;
use crate::solution::Status;

/// Rows this close to activity are linearised into the subproblem (constraint units).
const HORIZON: f64 = 0.05;

/// The smallest trust box before a penalty level counts as done (TrajOpt's).
const MIN_TRUST_BOX: f64 = 1e-4;

fn l1_merit(e: &Evaluation, mu: f64) -> f64 {
    let violation: f64 = (0..e.rows.len()).map(|i| (-e.rows.row(i).0).max(0.0)).sum();
    e.objective + mu * violation
}

/// The variables a row touches and the coefficients of its linearisation on them.
fn row_terms(layout: Layout, rows: &ConstraintRows, i: usize) -> Vec<(usize, f64)> {
    let mut terms = Vec::with_capacity(2 * layout.dof);
    rows.terms(layout, i, &mut terms);
    terms
}

/// The convex subproblem at one trajectory.
struct Subproblem {
    layout: Layout,
    /// Upper triangle of the efficiency Hessian over the variables, as triplets.
    hessian: Vec<(usize, usize, f64)>,
    gradient: Vec<f64>,
    rows: Vec<(f64, Vec<(usize, f64)>)>,
}

impl Subproblem {
    fn new<P: Problem + ?Sized>(problem: &P, layout: Layout, e: &Evaluation) -> Self {
        let Layout { n, dof } = layout;
        let h = problem.smoothness() * 2.0 * (n - 1) as f64;
        let mut hessian = Vec::new();
        for t in 1..n - 1 {
            for j in 0..dof {
                let v = layout.variable(t, j).expect("interior");
                hessian.push((v, v, 2.0 * h));
                if let Some(w) = layout.variable(t + 1, j) {
                    hessian.push((v, w, -h));
                }
            }
        }
        let gradient = (0..layout.variables())
            .map(|v| e.gradient[layout.flat(v)])
            .collect();
        let rows = (0..e.rows.len())
            .map(|i| (e.rows.row(i).0, row_terms(layout, &e.rows, i)))
            .collect();
        Self {
            layout,
            hessian,
            gradient,
            rows,
        }
    }

    /// The model's merit change for step `d`: linear and quadratic terms plus the l1 penalty
    /// of the linearised rows (the objective's constant part left out).
    fn model(&self, d: &[f64], mu: f64) -> f64 {
        let mut value: f64 = self.gradient.iter().zip(d).map(|(g, x)| g * x).sum();
        for &(a, b, h) in &self.hessian {
            value += if a == b {
                0.5 * h * d[a] * d[a]
            } else {
                h * d[a] * d[b]
            };
        }
        for (g, terms) in &self.rows {
            let linear = g + terms.iter().map(|(v, c)| c * d[*v]).sum::<f64>();
            value += mu * (-linear).max(0.0);
        }
        value
    }

    /// Solves the QP within the trust box `trust` and the limits, from trajectory `x`.
    fn solve(
        &self,
        x: &[f64],
        lower: &[f64],
        upper: &[f64],
        trust: f64,
        mu: f64,
    ) -> Option<Vec<f64>> {
        let m = self.layout.variables();
        let r = self.rows.len();
        let size = m + r;
        let (pi, pj, pv): (Vec<_>, Vec<_>, Vec<_>) = {
            let mut i = Vec::new();
            let mut j = Vec::new();
            let mut v = Vec::new();
            for &(a, b, h) in &self.hessian {
                i.push(a.min(b));
                j.push(a.max(b));
                v.push(h);
            }
            (i, j, v)
        };
        let p = CscMatrix::new_from_triplets(size, size, pi, pj, pv);
        let mut q = self.gradient.clone();
        q.extend(std::iter::repeat_n(mu, r));

        let (mut ai, mut aj, mut av, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
        for (k, (g, terms)) in self.rows.iter().enumerate() {
            // -(grad g . d) - s_k <= g
            for &(v, c) in terms {
                ai.push(row);
                aj.push(v);
                av.push(-c);
            }
            ai.push(row);
            aj.push(m + k);
            av.push(-1.0);
            b.push(*g);
            row += 1;
            // -s_k <= 0
            ai.push(row);
            aj.push(m + k);
            av.push(-1.0);
            b.push(0.0);
            row += 1;
        }
        for v in 0..m {
            let (lo, hi) = self.layout.bounds(lower, upper, v);
            let now = x[self.layout.flat(v)];
            ai.push(row);
            aj.push(v);
            av.push(1.0);
            b.push((hi - now).min(trust));
            row += 1;
            ai.push(row);
            aj.push(v);
            av.push(-1.0);
            b.push(-(lo - now).max(-trust));
            row += 1;
        }
        let a = CscMatrix::new_from_triplets(row, size, ai, aj, av);
        let cones = [NonnegativeConeT(row)];
        let settings = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                Some(solver.solution.x[..m].to_vec())
            }
            _ => None,
        }
    }
}

/// Runs TrajOpt's loop from `init` (already within the joint limits).
pub(crate) fn solve<P: Problem + ?Sized>(
    problem: &P,
    init: &amend_core::Trajectory,
    settings: &Settings,
) -> Outcome {
    let dof = problem.dof();
    let n = init.len();
    let layout = Layout { n, dof };
    let (lower, upper) = (problem.lower(), problem.upper());
    let mut x = init.as_flat().to_vec();
    let Some(mut current) = evaluate(problem, &x, n, HORIZON, true, ConstraintRows::new(dof))
    else {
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
    let mut trust = settings.trust_box;
    let mut iterations = 0;
    let mut increases = 0;

    let status = 'penalty: loop {
        'convexify: loop {
            let sub = Subproblem::new(problem, layout, &current);
            let merit_now = l1_merit(&current, mu);
            loop {
                if iterations >= settings.max_iterations {
                    break 'penalty Status::IterationLimit;
                }
                iterations += 1;
                let Some(step) = sub.solve(&x, lower, upper, trust, mu) else {
                    trust *= settings.trust_shrink;
                    if trust < MIN_TRUST_BOX {
                        break 'convexify;
                    }
                    continue;
                };
                let model_improve = sub.model(&vec![0.0; step.len()], mu) - sub.model(&step, mu);
                if model_improve < settings.tolerance * (1e-2 + merit_now.abs()) {
                    break 'convexify;
                }
                let mut trial_x = x.clone();
                for (v, d) in step.iter().enumerate() {
                    let (lo, hi) = layout.bounds(lower, upper, v);
                    let k = layout.flat(v);
                    trial_x[k] = (x[k] + d).clamp(lo, hi);
                }
                let trial = evaluate(
                    problem,
                    &trial_x,
                    n,
                    HORIZON,
                    true,
                    ConstraintRows::new(dof),
                );
                let accepted = trial.and_then(|trial| {
                    let ratio = (merit_now - l1_merit(&trial, mu)) / model_improve;
                    (ratio > 0.25).then_some(trial)
                });
                match accepted {
                    Some(trial) => {
                        x = trial_x;
                        current = trial;
                        best_feasible.offer(&current, &x);
                        trust *= settings.trust_expand;
                        break;
                    }
                    None => {
                        trust *= settings.trust_shrink;
                        if trust < MIN_TRUST_BOX {
                            break 'convexify;
                        }
                    }
                }
            }
        }
        if best_feasible.is_feasible(&current) {
            break Status::Converged;
        }
        if increases >= settings.max_penalty_increases {
            break Status::Infeasible;
        }
        increases += 1;
        mu *= settings.penalty_growth;
        trust = trust.max(settings.trust_box);
    };

    // Never end worse than a feasible point already seen (the seed included).
    Outcome {
        status,
        x: best_feasible.finish(&current, x),
        iterations,
    }
}
