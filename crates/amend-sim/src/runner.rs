//! The paper's Algorithm 1 as a reusable loop: plan with w_i, get a correction, extrapolate it,
//! update w, replan; observers hear about every iteration.

use amend_core::{Goal, GradientLearner, Learner, Norm, Observation, Trajectory, extrapolate};
use rand::Rng;
use serde::Serialize;

use crate::error::SimError;
use crate::metrics::{Normaliser, cosine_distance, true_cost};
use crate::task::Task;
use crate::user::SimulatedUser;

/// What the learner is judged against: the true weights, the optimal trajectory planned with
/// them, and the normalisation that maps its cost to 0 and the straight line's to 1.
#[derive(Debug, Clone)]
pub struct Reference {
    /// w*.
    pub truth: Vec<f64>,
    /// xi*, the best plan found with w*.
    pub optimal: Trajectory,
    /// Maps true costs to the paper's normalised cost.
    pub normaliser: Normaliser,
}

impl Reference {
    /// Plans xi* with `truth` (the task's best effort). If the straight line happens to score
    /// lower than that plan, the straight line is the reference instead: the optimum is never
    /// worse than the initial trajectory.
    pub fn new<T: Task + ?Sized>(task: &T, truth: &[f64]) -> Self {
        let initial = task.initial();
        let planned = task.plan_best(truth).trajectory;
        let (u_plan, u_init) = (
            true_cost(task, truth, &planned),
            true_cost(task, truth, &initial),
        );
        let (optimal, u_opt) = if u_plan <= u_init {
            (planned, u_plan)
        } else {
            (initial.clone(), u_init)
        };
        Self {
            truth: truth.to_vec(),
            optimal,
            normaliser: Normaliser {
                optimal: u_opt,
                initial: u_init,
            },
        }
    }
}

/// One learning run's settings.
#[derive(Debug, Clone)]
pub struct Learning {
    /// The inner product that interprets corrections.
    pub norm: Norm,
    /// The learning rate beta.
    pub beta: f64,
    /// Who corrects.
    pub user: SimulatedUser,
    /// Corrections N.
    pub iterations: usize,
}

/// What happened in one iteration (iteration 0 is the plan with w_0 = 0, before any
/// correction).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IterationRecord {
    /// i.
    pub iteration: usize,
    /// The normalised true cost of the plan xi_i.
    pub normalized_cost: f64,
    /// The true cost U(xi_i).
    pub true_cost: f64,
    /// Cosine distance between w_i and w*.
    pub weight_error: f64,
    /// Sum of the normalised costs of the plans xi_1 .. xi_i (0 at iteration 0).
    pub regret: f64,
    /// The waypoint corrected to get here (none at iteration 0).
    pub corrected_index: Option<usize>,
    /// Whether the planner succeeded on xi_i.
    pub plan_success: bool,
    /// The planner's status.
    pub plan_status: String,
    /// w_i.
    pub weights: Vec<f64>,
    /// xi_i, the plan (kept in memory for figures and the page; not written to the CSV).
    #[serde(skip)]
    pub plan: Trajectory,
}

/// Hears about each iteration as it happens.
pub trait Observer {
    /// Called after every iteration, 0 included.
    fn iteration(&mut self, _record: &IterationRecord) {}
}

/// An observer that does nothing.
pub struct Silent;
impl Observer for Silent {}

/// Runs Algorithm 1: N corrections from w_0 = 0. Returns the N + 1 records.
pub fn run<T: Task + ?Sized, R: Rng>(
    task: &T,
    reference: &Reference,
    learning: &Learning,
    rng: &mut R,
    observer: &mut dyn Observer,
) -> Result<Vec<IterationRecord>, SimError> {
    let features = task.feature_names().len();
    let mut learner = GradientLearner::new(features, learning.beta)?;
    let mut records: Vec<IterationRecord> = Vec::with_capacity(learning.iterations + 1);
    let mut regret = 0.0;
    let mut planned = task.plan(learner.weights(), None);
    let mut corrected_index = None;
    for iteration in 0..=learning.iterations {
        let cost = true_cost(task, &reference.truth, &planned.trajectory);
        let normalized_cost = reference.normaliser.normalise(cost);
        if iteration > 0 {
            regret += normalized_cost;
        }
        let record = IterationRecord {
            iteration,
            normalized_cost,
            true_cost: cost,
            weight_error: cosine_distance(learner.weights(), &reference.truth),
            regret,
            corrected_index,
            plan_success: planned.success,
            plan_status: planned.status.clone(),
            weights: learner.weights().to_vec(),
            plan: planned.trajectory.clone(),
        };
        observer.iteration(&record);
        records.push(record);
        if iteration == learning.iterations {
            break;
        }

        let xi = &planned.trajectory;
        let correction = learning
            .user
            .correct(task, &reference.truth, &reference.optimal, xi, rng);
        corrected_index = Some(correction.index);
        let xibar = extrapolate(
            xi,
            std::slice::from_ref(&correction),
            &learning.norm,
            Goal::Fixed,
        )?;
        let (phi, phi_bar) = (task.features(xi), task.features(&xibar));
        learner.observe(&Observation::new(&phi, &phi_bar))?;
        planned = task.plan(learner.weights(), Some(xi));
    }
    Ok(records)
}
