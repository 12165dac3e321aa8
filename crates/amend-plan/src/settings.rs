//! Planner settings, every field documented with its default.

use serde::{Deserialize, Serialize};

/// Which algorithm solves the problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Levenberg-Marquardt on the efficiency term plus a quadratic penalty for the constraints,
    /// with the exact efficiency curvature and Gauss-Newton curvature of the penalty, solved as
    /// a block-tridiagonal band system; joint limits by projection. The default: see
    /// docs/PLANNER.md for the comparison.
    #[default]
    PenaltyGaussNewton,
    /// TrajOpt's sequential convex optimisation: linearised costs, the efficiency term exact,
    /// l1 penalties on linearised constraints, a trust box, each subproblem a QP solved by
    /// Clarabel.
    TrustRegionQp,
}

/// How the planner runs. `Settings::default()` is what `amend plan` uses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// The algorithm. Default: [`Method::PenaltyGaussNewton`].
    pub method: Method,
    /// Iterations allowed in all (each solves one linear system or QP). Default 300.
    pub max_iterations: usize,
    /// Stop when a step improves the objective by less than this fraction of it (plus this
    /// much in absolute terms). Default 1e-4, TrajOpt's.
    pub tolerance: f64,
    /// First penalty coefficient on constraint violations. Default: 1e4 for the quadratic
    /// penalty, 10 (TrajOpt's) for the l1 penalty of the QP method.
    pub penalty: Option<f64>,
    /// Factor by which the penalty grows while constraints stay violated. Default 10.
    pub penalty_growth: f64,
    /// How many times the penalty may grow. Default 5.
    pub max_penalty_increases: usize,
    /// The quadratic penalty acts on g < buffer rather than g < 0, so that its small residual
    /// violation still leaves g >= 0 (constraint units, metres for collisions). Default 0.005.
    pub buffer: f64,
    /// A constraint counts as satisfied when g >= -feasibility_tolerance. Default 1e-4.
    pub feasibility_tolerance: f64,
    /// QP method: initial half-width of the trust box (radians). Default 0.1, TrajOpt's.
    pub trust_box: f64,
    /// QP method: factor applied to the trust box after a rejected step. Default 0.1.
    pub trust_shrink: f64,
    /// QP method: factor applied to the trust box after an accepted step. Default 1.5.
    pub trust_expand: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            method: Method::default(),
            max_iterations: 300,
            tolerance: 1e-4,
            penalty: None,
            penalty_growth: 10.0,
            max_penalty_increases: 5,
            buffer: 0.005,
            feasibility_tolerance: 1e-4,
            trust_box: 0.1,
            trust_shrink: 0.1,
            trust_expand: 1.5,
        }
    }
}

impl Settings {
    /// The first penalty coefficient for the chosen method.
    pub fn initial_penalty(&self) -> f64 {
        self.penalty.unwrap_or(match self.method {
            Method::PenaltyGaussNewton => 1e4,
            Method::TrustRegionQp => 10.0,
        })
    }
}
