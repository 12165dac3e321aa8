//! The paper's Algorithm 1 as a loop of [`amend_learn::step`] with a simulated user: plan with
//! w_0 = 0, then N times: the user corrects, the step extrapolates, the learner observes, the
//! task replans. Observers hear about every iteration.

use amend_core::{Interpretation, LearnerSpec, Norm, Trajectory};
use amend_learn::{Reference, Task, step_interpreted};
use amend_plan::Status;
use rand::Rng;
use serde::Serialize;

use crate::error::SimError;
use crate::user::SimulatedUser;

/// One learning run's settings.
#[derive(Debug, Clone)]
pub struct Learning {
    /// How corrections are read: a fixed norm or `adaptive`.
    pub norm: Interpretation,
    /// The candidates of a bare `adaptive` (the experiment's fixed norms).
    pub candidates: Vec<Norm>,
    /// The rule that turns corrections into weights.
    pub learner: LearnerSpec,
    /// The learner's rate beta.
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
    /// Cosine distance between w_i and w* (over the learned features).
    pub weight_error: f64,
    /// Sum of the normalised costs of the plans xi_1 .. xi_i (0 at iteration 0).
    pub regret: f64,
    /// The waypoint corrected to get here (none at iteration 0).
    pub corrected_index: Option<usize>,
    /// How the planner ended on xi_i.
    pub plan_status: Status,
    /// w_i.
    pub weights: Vec<f64>,
    /// The confidence the learner placed in the correction that led here (confidence learner).
    pub confidence: Option<f64>,
    /// The one feature the correction that led here updated (one-feature learner).
    pub updated_feature: Option<usize>,
    /// The standard deviation of each weight after the correction (kalman learner).
    pub weight_sd: Option<Vec<f64>>,
    /// Does the update point the right way: the cosine between the observed feature change
    /// phi(xibar) - phi(xi) and the change to the optimum phi(xi*) - phi(xi), over the learned
    /// features (None at iteration 0, or when either change is zero).
    pub update_alignment: Option<f64>,
    /// Does the interpretation capture the intended trajectory: ||xibar - xi*|| / ||xi - xi*||
    /// in joint space, for the correction that led here (below 1: the extrapolation is closer
    /// to the optimum than the plan it corrected; the paper's H2, measured objectively).
    pub interpretation_error: Option<f64>,
    /// The adaptive interpretation's most probable norm after the correction that led here.
    pub belief_mode: Option<String>,
    /// Its belief after that correction, `norm=probability` space-separated.
    pub belief: Option<String>,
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

/// cos(a, b), None if either is zero.
fn cosine(a: &[f64], b: &[f64]) -> Option<f64> {
    let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
    let (na, nb) = (dot(a, a).sqrt(), dot(b, b).sqrt());
    (na > 0.0 && nb > 0.0).then(|| dot(a, b) / (na * nb))
}

/// Runs Algorithm 1: N corrections from w_0 = 0. Returns the N + 1 records.
pub fn run<T: Task + ?Sized, R: Rng>(
    task: &T,
    reference: &Reference,
    learning: &Learning,
    rng: &mut R,
    observer: &mut dyn Observer,
) -> Result<Vec<IterationRecord>, SimError> {
    let features = task.feature_names().len();
    let mut learner = learning
        .learner
        .build(features, learning.beta, &vec![0.0; features])?;
    let mut interpreter = learning.norm.start(&learning.candidates)?;
    let mut records: Vec<IterationRecord> = Vec::with_capacity(learning.iterations + 1);
    let mut regret = 0.0;
    let mut planned = task.plan(learner.weights(), None);
    let mut last: Option<amend_learn::Step> = None;
    let phi_optimal = task.features(&reference.optimal);
    let (mut alignment, mut interpretation) = (None, None);
    for iteration in 0..=learning.iterations {
        let score = reference.score(task, learner.weights(), &planned.trajectory);
        if iteration > 0 {
            regret += score.normalized_cost;
        }
        let record = IterationRecord {
            iteration,
            normalized_cost: score.normalized_cost,
            true_cost: score.true_cost,
            weight_error: score.weight_error,
            regret,
            corrected_index: last.as_ref().map(|s| s.corrections[0].index),
            plan_status: planned.status.clone(),
            weights: learner.weights().to_vec(),
            confidence: last.as_ref().and_then(|s| s.update.confidence),
            updated_feature: last.as_ref().and_then(|s| s.update.feature),
            weight_sd: last.as_ref().and_then(|s| {
                s.covariance
                    .as_ref()
                    .map(|c| (0..c.len()).map(|k| c[k][k].max(0.0).sqrt()).collect())
            }),
            update_alignment: alignment,
            interpretation_error: interpretation,
            belief_mode: last
                .as_ref()
                .and_then(|s| s.belief.as_ref().map(|b| b.mode.clone())),
            belief: last
                .as_ref()
                .and_then(|s| s.belief.as_ref().map(|b| b.to_field())),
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
        let outcome = step_interpreted(
            task,
            xi,
            std::slice::from_ref(&correction),
            &mut interpreter,
            learner.as_mut(),
        )?;
        let towards: Vec<f64> = phi_optimal
            .iter()
            .zip(&outcome.phi)
            .map(|(o, p)| o - p)
            .collect();
        let observed: Vec<f64> = outcome
            .phi_corrected
            .iter()
            .zip(&outcome.phi)
            .map(|(c, p)| c - p)
            .collect();
        alignment = cosine(&observed, &towards);
        let off = xi.distance(&reference.optimal);
        interpretation = (off > 0.0).then(|| outcome.corrected.distance(&reference.optimal) / off);
        planned = outcome.plan.clone();
        last = Some(outcome);
    }
    Ok(records)
}
