//! What the learning loop needs of an environment: plan with weights, featurise, judge.

use amend_core::Trajectory;
use amend_plan::Solution;

/// An environment in which a robot plans with learned weights.
///
/// The planning objective is lambda * efficiency + w . phi; [`Task::plan`] minimises it for
/// given w, [`Task::features`] computes phi. The person (real or simulated) may care about more
/// features than the robot learns: [`Task::truth_features`] are the ones the person's true
/// weights apply to (by default the learned ones). Every method must be deterministic.
pub trait Task: Sync {
    /// The names of the learned features phi, in order.
    fn feature_names(&self) -> &[String];

    /// The learned features phi(xi).
    fn features(&self, xi: &Trajectory) -> Vec<f64>;

    /// The gradient of every learned feature at `xi`, each laid out as
    /// [`Trajectory::as_flat`] (waypoint after waypoint). By default central differences of
    /// [`Task::features`] (step 1e-6); tasks with exact gradients override it.
    fn feature_gradients(&self, xi: &Trajectory) -> Vec<Vec<f64>> {
        const H: f64 = 1e-6;
        let k = self.feature_names().len();
        let mut gradients = vec![vec![0.0; xi.as_flat().len()]; k];
        for index in 0..xi.as_flat().len() {
            let (t, j) = (index / xi.dof(), index % xi.dof());
            let mut q = xi.waypoint(t).to_vec();
            let mut shifted = xi.clone();
            q[j] += H;
            shifted.set_waypoint(t, &q).expect("same shape");
            let up = self.features(&shifted);
            q[j] -= 2.0 * H;
            shifted.set_waypoint(t, &q).expect("same shape");
            let down = self.features(&shifted);
            for (g, (u, d)) in gradients.iter_mut().zip(up.iter().zip(&down)) {
                g[index] = (u - d) / (2.0 * H);
            }
        }
        gradients
    }

    /// A range r_k > 0 per learned feature, fixed for the task: how far the feature can go
    /// over the workspace (the one-feature learner compares |d_k| / r_k). By default all 1;
    /// [`crate::SceneTask`] gives each robot feature's declared range (its scale: the reach
    /// for the table heights, the radius for keep-away features, 2 for the cup's tilt).
    fn feature_ranges(&self) -> Vec<f64> {
        vec![1.0; self.feature_names().len()]
    }

    /// The names of the features the person's true weights apply to.
    fn truth_feature_names(&self) -> &[String] {
        self.feature_names()
    }

    /// The features the person's true weights apply to (the learned ones, unless the task is
    /// misspecified: then also features the robot does not have).
    fn truth_features(&self, xi: &Trajectory) -> Vec<f64> {
        self.features(xi)
    }

    /// The part of the true weights that weighs learned features, in their order (the weights
    /// of features the robot does not have are left out).
    fn learned_part(&self, truth: &[f64]) -> Vec<f64> {
        truth.to_vec()
    }

    /// lambda * efficiency(xi), the part of every cost that is not learned.
    fn efficiency_cost(&self, xi: &Trajectory) -> f64;

    /// Plans with learned weights `weights` (finite, one per learned feature), from the
    /// straight line and, if given, also from `warm` (keeping the better).
    fn plan(&self, weights: &[f64], warm: Option<&Trajectory>) -> Solution;

    /// Plans as well as the task can (more restarts) with the person's true weights, over
    /// [`Task::truth_features`]: the optimal trajectory.
    fn plan_best(&self, truth: &[f64]) -> Solution;

    /// The straight line in joint space from start to goal: the paper's initial trajectory.
    fn initial(&self) -> Trajectory;

    /// Clips a configuration to the joint limits.
    fn clip(&self, q: &mut [f64]);
}
