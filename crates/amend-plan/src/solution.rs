//! What a planner returns.

use std::time::Duration;

use amend_core::Trajectory;
use serde::Serialize;

/// How a solve ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "status", content = "reason", rename_all = "kebab-case")]
pub enum Status {
    /// The objective stopped improving (by the tolerance) at a point satisfying every
    /// constraint and limit.
    Converged,
    /// The iteration budget ran out first; the trajectory is the best feasible one seen if any.
    IterationLimit,
    /// The objective stopped improving, but some constraint is violated beyond tolerance even
    /// at the largest penalty: no admissible plan was found from this start.
    Infeasible,
    /// The start configuration is not admissible (why).
    InfeasibleStart(String),
    /// The goal configuration is not admissible (why).
    InfeasibleGoal(String),
    /// The computation broke down (why); the trajectory is the last finite iterate.
    NumericalFailure(String),
}

impl Status {
    /// Whether the trajectory can be executed: converged, or stopped at the iteration limit
    /// with every constraint satisfied.
    pub fn is_success(&self) -> bool {
        matches!(self, Status::Converged)
    }
}

/// The cost of a trajectory, in parts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cost {
    /// lambda * E + c: what the planner minimised.
    pub total: f64,
    /// lambda * E, the weighted efficiency term.
    pub smoothness: f64,
    /// The named parts of c.
    pub terms: Vec<(String, f64)>,
}

/// The result of planning.
#[derive(Debug, Clone, Serialize)]
pub struct Solution {
    /// How the solve ended.
    pub status: Status,
    /// The planned trajectory (always finite).
    pub trajectory: Trajectory,
    /// Its cost, recomputed from the trajectory.
    pub cost: Cost,
    /// The smallest constraint value g_i at the end (>= 0 means satisfied) among the rows
    /// within [`crate::REPORT_HORIZON`] of activity; `None` (null in JSON) when there is none,
    /// e.g. no part of the arm within 0.1 m (beyond the margin) of a solid box.
    pub min_constraint: Option<f64>,
    /// Iterations used.
    pub iterations: usize,
    /// Wall-clock time of the solve.
    #[serde(serialize_with = "seconds")]
    pub time: Duration,
}

fn seconds<S: serde::Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64())
}
