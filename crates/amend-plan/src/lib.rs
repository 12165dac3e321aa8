//! Trajectory optimisation of a learned cost: the planner of amend.
//!
//! The problem ([`Problem`]) is the one the paper's TrajOpt solves:
//!
//! ```text
//! minimise    lambda * E(xi) + sum_k w_k phi_k(xi)       over the interior waypoints
//! subject to  joint limits at every waypoint
//!             signed distance of every link to every obstacle >= margin,
//!             at the waypoints and between them
//! ```
//!
//! with the start and goal fixed and E the efficiency term. Two solvers are provided
//! ([`Method`]); [`plan`] runs one from an initial trajectory and [`plan_multistart`] keeps the
//! best of several seeds. [`RobotTask`] poses the problem for a robot in a scene with weighted
//! features.
#![warn(missing_docs)]

mod band;
mod error;
mod init;
mod layout;
mod objective;
mod problem;
mod robot_task;
mod settings;
mod solution;
mod solver;

use std::time::Instant;

use amend_core::Trajectory;

pub use error::TaskError;
pub use init::{
    DEFAULT_AMPLITUDE, DEFAULT_RESTARTS, default_seeds, straight_line, via_point_seeds,
};
pub use objective::REPORT_HORIZON;
pub use problem::{ConstraintRows, Problem};
pub use robot_task::{RobotProblem, RobotTask, TaskSettings};
pub use settings::{Method, Settings};
pub use solution::{Cost, Solution, Status};

/// Plans from `init` (its length sets the number of waypoints; its first and last waypoints
/// are replaced by the problem's start and goal, and every waypoint is clipped to the limits).
///
/// Never returns NaN: the trajectory of every [`Solution`] is finite, and its cost is
/// recomputed from it.
///
/// Settings that [`Settings::validate`] rejects are refused before any solving: the status is
/// [`Status::NumericalFailure`] with the validation error's message (naming the setting, its
/// value and its range), after 0 iterations, and the trajectory is `init`.
pub fn plan<P: Problem + ?Sized>(problem: &P, init: &Trajectory, settings: &Settings) -> Solution {
    let clock = Instant::now();
    let dof = problem.dof();
    let n = init.len();
    let dress = |status, xi, iterations| dressed(problem, status, xi, iterations, clock);
    if let Err(why) = settings.validate() {
        return dress(Status::NumericalFailure(why.to_string()), init.clone(), 0);
    }
    if let Err(why) = problem.check_endpoint(problem.start()) {
        return dress(Status::InfeasibleStart(why), init.clone(), 0);
    }
    if let Err(why) = problem.check_endpoint(problem.goal()) {
        return dress(Status::InfeasibleGoal(why), init.clone(), 0);
    }
    if init.dof() != dof {
        let why = format!(
            "the initial trajectory has {} joints, the problem {dof}",
            init.dof()
        );
        return dress(Status::NumericalFailure(why), init.clone(), 0);
    }

    // The seed, with the problem's endpoints and within the limits.
    let (lower, upper) = (problem.lower(), problem.upper());
    let mut data = init.as_flat().to_vec();
    data[..dof].copy_from_slice(problem.start());
    data[(n - 1) * dof..].copy_from_slice(problem.goal());
    for (k, v) in data.iter_mut().enumerate() {
        *v = v.clamp(lower[k % dof], upper[k % dof]);
    }
    let seed = Trajectory::from_flat(n, dof, data).expect("clipping keeps values finite");

    let outcome = match settings.method {
        Method::PenaltyGaussNewton => solver::penalty_gauss_newton::solve(problem, &seed, settings),
        Method::TrustRegionQp => solver::trust_region_qp::solve(problem, &seed, settings),
    };
    let xi = Trajectory::from_flat(n, dof, outcome.x).unwrap_or(seed);
    let solution = dress(outcome.status, xi, outcome.iterations);
    if settings.polish && settings.method == Method::PenaltyGaussNewton {
        polish(problem, solution, settings, clock)
    } else {
        solution
    }
}

/// The polish of a converged penalty plan that the buffer held off an obstacle: the
/// trust-region QP method (whose l1 penalty on the linearised constraints is exact) run on from
/// it, in a small trust box, to a tolerance a thousand times tighter; kept if admissible and
/// cheaper. A plan with no constraint row within the buffer is returned as it is.
fn polish<P: Problem + ?Sized>(
    problem: &P,
    solution: Solution,
    settings: &Settings,
    clock: Instant,
) -> Solution {
    let held = solution.min_constraint.is_some_and(|g| g < settings.buffer);
    if !solution.status.is_success() || !held {
        return solution;
    }
    let finish = Settings {
        method: Method::TrustRegionQp,
        tolerance: settings.tolerance * 1e-3,
        trust_box: POLISH_TRUST_BOX,
        penalty: None,
        ..settings.clone()
    };
    let outcome = solver::trust_region_qp::solve(problem, &solution.trajectory, &finish);
    let iterations = solution.iterations + outcome.iterations;
    let (n, dof) = (solution.trajectory.len(), problem.dof());
    let polished = Trajectory::from_flat(n, dof, outcome.x)
        .ok()
        .filter(|_| outcome.status.is_success())
        .map(|xi| dressed(problem, outcome.status, xi, iterations, clock))
        .filter(|p| {
            p.min_constraint
                .is_none_or(|g| g >= -settings.feasibility_tolerance)
                && p.cost.total < solution.cost.total
        });
    polished.unwrap_or(Solution {
        iterations,
        time: clock.elapsed(),
        ..solution
    })
}

/// A solver's answer as a [`Solution`]: its cost and smallest constraint value recomputed from
/// the trajectory, the time since `clock`.
fn dressed<P: Problem + ?Sized>(
    problem: &P,
    status: Status,
    xi: Trajectory,
    iterations: usize,
    clock: Instant,
) -> Solution {
    Solution {
        cost: objective::cost_of(problem, &xi),
        min_constraint: objective::min_constraint(problem, &xi),
        status,
        trajectory: xi,
        iterations,
        time: clock.elapsed(),
    }
}

/// The polish's trust box, radians: it starts at a converged plan, so its steps are small.
const POLISH_TRUST_BOX: f64 = 0.01;

/// Plans from each seed and keeps the best: the lowest cost among successful plans, or if none
/// succeeded, the one with the largest smallest constraint value. Iterations and time add up.
/// `None` only when there are no seeds.
///
/// Settings that [`Settings::validate`] rejects are refused once, before any seed is planned:
/// the answer is [`plan`]'s refusal for the first seed.
pub fn plan_multistart<P: Problem + ?Sized>(
    problem: &P,
    seeds: &[Trajectory],
    settings: &Settings,
) -> Option<Solution> {
    if settings.validate().is_err() {
        return seeds.first().map(|seed| plan(problem, seed, settings));
    }
    let clock = Instant::now();
    let mut best: Option<Solution> = None;
    let mut iterations = 0;
    for seed in seeds {
        let solution = plan(problem, seed, settings);
        iterations += solution.iterations;
        let better = match &best {
            None => true,
            Some(b) => match (solution.status.is_success(), b.status.is_success()) {
                (true, false) => true,
                (false, true) => false,
                (true, true) => solution.cost.total < b.cost.total,
                // The least violated; no row near activity at all is best.
                (false, false) => {
                    let least = |s: &Solution| s.min_constraint.unwrap_or(f64::INFINITY);
                    least(&solution) > least(b)
                }
            },
        };
        if better {
            best = Some(solution);
        }
    }
    best.map(|mut b| {
        b.iterations = iterations;
        b.time = clock.elapsed();
        b
    })
}
