//! What a planner is asked to solve.

use amend_core::Trajectory;

/// A trajectory optimisation problem:
///
/// ```text
/// minimise    lambda * E(xi) + c(xi)          over the interior waypoints q_1 .. q_{T-1}
/// subject to  lower <= q_t <= upper           for every waypoint
///             g_i(xi) >= 0                    for every constraint row
/// ```
///
/// with the start q_0 and goal q_T fixed and E(xi) = (n - 1) sum_t ||q_{t+1} - q_t||^2 the
/// efficiency term (the squared joint-space speed integrated over unit time), whose curvature
/// the planners use exactly. Everything else about the task (features, weights, the robot,
/// obstacles) hides behind `cost` and `constraints`.
pub trait Problem: Sync {
    /// Joints per waypoint.
    fn dof(&self) -> usize;
    /// The start configuration q_0.
    fn start(&self) -> &[f64];
    /// The goal configuration q_T.
    fn goal(&self) -> &[f64];
    /// Lower joint limits (-infinity where a joint has none).
    fn lower(&self) -> &[f64];
    /// Upper joint limits (+infinity where a joint has none).
    fn upper(&self) -> &[f64];
    /// lambda, the weight of the efficiency term.
    fn smoothness(&self) -> f64;

    /// c(xi), and if asked its gradient with respect to every waypoint (`n * dof` values laid
    /// out like [`Trajectory::as_flat`]; entries of the start and goal are ignored).
    fn cost(&self, xi: &Trajectory, gradient: Option<&mut [f64]>) -> f64;

    /// c(xi) in named parts (features times weights), for reporting; they sum to `cost`.
    fn cost_terms(&self, xi: &Trajectory) -> Vec<(String, f64)>;

    /// Every constraint row with g_i(xi) < `horizon`, with its gradient. Rows further from
    /// activity may be left out: they do not affect the solution.
    fn constraints(&self, xi: &Trajectory, horizon: f64, rows: &mut ConstraintRows);

    /// Whether a single configuration is admissible as a start or goal; the reason if not.
    fn check_endpoint(&self, q: &[f64]) -> Result<(), String>;
}

/// Constraint rows g_i(xi) >= 0. A row depends on one configuration interpolated between
/// waypoints t and t + 1, q = (1 - s) q_t + s q_{t+1} with s in [0, 1), and carries the
/// gradient of g_i with respect to that configuration.
#[derive(Debug, Clone, Default)]
pub struct ConstraintRows {
    dof: usize,
    values: Vec<f64>,
    waypoints: Vec<usize>,
    blends: Vec<f64>,
    gradients: Vec<f64>,
}

impl ConstraintRows {
    /// An empty set of rows for configurations of `dof` joints.
    pub fn new(dof: usize) -> Self {
        Self {
            dof,
            ..Self::default()
        }
    }

    /// Removes every row, keeping the allocations.
    pub fn clear(&mut self) {
        self.values.clear();
        self.waypoints.clear();
        self.blends.clear();
        self.gradients.clear();
    }

    /// Adds the row g = `value` at the configuration between waypoint `waypoint` and the next
    /// at fraction `blend`, with gradient `gradient` (dof values) with respect to it.
    pub fn push(&mut self, value: f64, waypoint: usize, blend: f64, gradient: &[f64]) {
        debug_assert_eq!(gradient.len(), self.dof);
        self.values.push(value);
        self.waypoints.push(waypoint);
        self.blends.push(blend);
        self.gradients.extend_from_slice(gradient);
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Row `i`: its value, waypoint, blend and gradient.
    pub fn row(&self, i: usize) -> (f64, usize, f64, &[f64]) {
        (
            self.values[i],
            self.waypoints[i],
            self.blends[i],
            &self.gradients[i * self.dof..(i + 1) * self.dof],
        )
    }

    /// The smallest value, or +infinity without rows.
    pub fn min_value(&self) -> f64 {
        self.values.iter().copied().fold(f64::INFINITY, f64::min)
    }
}
