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

/// Constraint rows g_i(xi) >= 0. A row depends on two consecutive waypoints q_t and q_{t+1}
/// and carries its gradient with respect to each: a collision row at the configuration
/// (1 - s) q_t + s q_{t+1} ([`ConstraintRows::push`]), or a row on the segment itself such as
/// a velocity limit on q_{t+1} - q_t ([`ConstraintRows::push_segment`]).
#[derive(Debug, Clone, Default)]
pub struct ConstraintRows {
    dof: usize,
    values: Vec<f64>,
    waypoints: Vec<usize>,
    /// 2 dof per row: the gradient with respect to q_t, then to q_{t+1}.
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
        self.gradients.clear();
    }

    /// Adds the row g = `value` at the configuration between waypoint `waypoint` and the next
    /// at fraction `blend`, with gradient `gradient` (dof values) with respect to it.
    pub fn push(&mut self, value: f64, waypoint: usize, blend: f64, gradient: &[f64]) {
        debug_assert_eq!(gradient.len(), self.dof);
        self.values.push(value);
        self.waypoints.push(waypoint);
        let (near, far) = (1.0 - blend, blend);
        self.gradients.extend(gradient.iter().map(|g| near * g));
        self.gradients.extend(gradient.iter().map(|g| far * g));
    }

    /// Adds the row g = `value` on the segment from waypoint `waypoint` to the next, with
    /// gradients `at_start` and `at_end` (dof values each) with respect to its two ends.
    pub fn push_segment(&mut self, value: f64, waypoint: usize, at_start: &[f64], at_end: &[f64]) {
        debug_assert_eq!(at_start.len(), self.dof);
        debug_assert_eq!(at_end.len(), self.dof);
        self.values.push(value);
        self.waypoints.push(waypoint);
        self.gradients.extend_from_slice(at_start);
        self.gradients.extend_from_slice(at_end);
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Row `i`: its value, its segment's first waypoint t, and its gradients with respect to
    /// q_t and q_{t+1}.
    pub fn row(&self, i: usize) -> (f64, usize, &[f64], &[f64]) {
        let block = &self.gradients[2 * i * self.dof..2 * (i + 1) * self.dof];
        let (at_start, at_end) = block.split_at(self.dof);
        (self.values[i], self.waypoints[i], at_start, at_end)
    }

    /// The variables row `i` touches (those of `layout`, skipping fixed waypoints and the
    /// end of a row that does not depend on it) with its gradient on each.
    pub(crate) fn terms(
        &self,
        layout: crate::layout::Layout,
        i: usize,
        out: &mut Vec<(usize, f64)>,
    ) {
        out.clear();
        let (_, t, at_start, at_end) = self.row(i);
        for (waypoint, gradient) in [(t, at_start), (t + 1, at_end)] {
            if gradient.iter().all(|&g| g == 0.0) {
                continue;
            }
            for (j, &g) in gradient.iter().enumerate() {
                if let Some(v) = layout.variable(waypoint, j) {
                    out.push((v, g));
                }
            }
        }
    }

    /// The smallest value, or +infinity without rows.
    pub fn min_value(&self) -> f64 {
        self.values.iter().copied().fold(f64::INFINITY, f64::min)
    }
}
