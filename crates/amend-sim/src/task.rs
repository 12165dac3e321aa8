//! What the learning loop needs of an environment: plan with weights, featurise, judge.

use amend_core::Trajectory;

/// A plan and whether the planner succeeded.
#[derive(Debug, Clone)]
pub struct Planned {
    /// The trajectory (finite, even when planning failed).
    pub trajectory: Trajectory,
    /// Whether the planner converged to an admissible plan.
    pub success: bool,
    /// The planner's status, in words, for the results.
    pub status: String,
}

/// An environment in which a robot plans with learned weights.
///
/// The planning objective is lambda * efficiency + w . phi; `plan` minimises it for given w,
/// `features` computes phi. Both must be deterministic.
pub trait Task: Sync {
    /// The names of the features phi, in order.
    fn feature_names(&self) -> &[String];

    /// The features phi(xi).
    fn features(&self, xi: &Trajectory) -> Vec<f64>;

    /// lambda * efficiency(xi), the part of every cost that is not learned.
    fn efficiency_cost(&self, xi: &Trajectory) -> f64;

    /// Plans with feature weights `weights`, from the straight line and, if given, also from
    /// `warm` (keeping the better).
    fn plan(&self, weights: &[f64], warm: Option<&Trajectory>) -> Planned;

    /// Plans as well as the task can (more restarts) for the optimal trajectory.
    fn plan_best(&self, weights: &[f64]) -> Planned;

    /// The straight line in joint space from start to goal: the paper's initial trajectory.
    fn initial(&self) -> Trajectory;

    /// Clips a configuration to the joint limits.
    fn clip(&self, q: &mut [f64]);
}
