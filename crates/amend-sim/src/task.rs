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

/// Counts plans and the time spent making them, across threads.
#[derive(Debug, Default)]
pub struct PlanClock {
    nanos: std::sync::atomic::AtomicU64,
    plans: std::sync::atomic::AtomicUsize,
}

impl PlanClock {
    /// Plans made so far.
    pub fn plans(&self) -> usize {
        self.plans.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Seconds spent planning so far, summed over threads.
    pub fn seconds(&self) -> f64 {
        self.nanos.load(std::sync::atomic::Ordering::Relaxed) as f64 * 1e-9
    }

    fn time<R>(&self, f: impl FnOnce() -> R) -> R {
        let start = std::time::Instant::now();
        let out = f();
        let nanos = start.elapsed().as_nanos() as u64;
        self.nanos
            .fetch_add(nanos, std::sync::atomic::Ordering::Relaxed);
        self.plans
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        out
    }
}

/// A task whose plans are counted and timed by a [`PlanClock`].
pub struct Timed<'a, T: ?Sized> {
    /// The task.
    pub task: &'a T,
    /// Where its plans are counted.
    pub clock: &'a PlanClock,
}

impl<T: Task + ?Sized> Task for Timed<'_, T> {
    fn feature_names(&self) -> &[String] {
        self.task.feature_names()
    }
    fn features(&self, xi: &Trajectory) -> Vec<f64> {
        self.task.features(xi)
    }
    fn efficiency_cost(&self, xi: &Trajectory) -> f64 {
        self.task.efficiency_cost(xi)
    }
    fn plan(&self, weights: &[f64], warm: Option<&Trajectory>) -> Planned {
        self.clock.time(|| self.task.plan(weights, warm))
    }
    fn plan_best(&self, weights: &[f64]) -> Planned {
        self.clock.time(|| self.task.plan_best(weights))
    }
    fn initial(&self) -> Trajectory {
        self.task.initial()
    }
    fn clip(&self, q: &mut [f64]) {
        self.task.clip(q)
    }
}
