//! One iteration of the paper's Algorithm 1, after the person's correction: extrapolate the
//! intended trajectory, featurise both, let the learner observe, replan warm-started.
//!
//! Every front end calls this: the simulated study (with a simulated user), the studio (with a
//! person's drag), the `amend step` command, and the bindings.

use amend_core::{Correction, Goal, Interpreter, Learner, Norm, Observation, Trajectory, Update};
use amend_plan::Solution;
use serde::{Deserialize, Serialize};

use crate::error::LearnError;
use crate::geometry::{Geometry, geometry};
use crate::task::Task;

/// What a learner observed of one correction: enough to replay it into a fresh learner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observed {
    /// phi(xi).
    pub phi: Vec<f64>,
    /// phi(xibar).
    pub phi_corrected: Vec<f64>,
    /// The correction's geometry, for the learners that read it (else absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geometry: Option<Geometry>,
    /// lambda (E(xibar) - E(xi)), for the learners that read it (passive-aggressive; else
    /// absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub efficiency_change: Option<f64>,
    /// The task's feature ranges, for the learners that read them (one-feature; else absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ranges: Option<Vec<f64>>,
}

/// An adaptive interpretation's belief after a correction: each candidate norm and its
/// probability.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BeliefState {
    /// The candidate norms' labels.
    pub candidates: Vec<String>,
    /// P(norm | corrections), in the same order.
    pub probabilities: Vec<f64>,
    /// The most probable candidate.
    pub mode: String,
}

impl BeliefState {
    /// The state of `belief`: its candidates' labels, probabilities and mode.
    pub fn of(belief: &amend_core::Belief) -> Self {
        Self {
            candidates: belief.candidates().iter().map(Norm::to_string).collect(),
            probabilities: belief.probabilities(),
            mode: belief.mode().to_string(),
        }
    }

    /// `euclidean=0.0123 velocity=0.9876 ...`: the belief in one CSV field.
    pub fn to_field(&self) -> String {
        self.candidates
            .iter()
            .zip(&self.probabilities)
            .map(|(c, p)| format!("{c}={p:.6}"))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// Everything one step computed, for the caller to log.
///
/// [`Step::observed`] is what the learner saw, for replaying it later.
#[derive(Debug, Clone, Serialize)]
pub struct Step {
    /// The corrections, as given.
    pub corrections: Vec<Correction>,
    /// xibar: the trajectory the person intended, extrapolated from the correction.
    pub corrected: Trajectory,
    /// phi(xi), the learned features of the plan that was corrected.
    pub phi: Vec<f64>,
    /// phi(xibar).
    pub phi_corrected: Vec<f64>,
    /// The correction's size and the features' dual gradient norms in the norm, computed only
    /// for the learners that read them (confidence).
    pub geometry: Option<Geometry>,
    /// lambda (E(xibar) - E(xi)), computed only for the learners that read it.
    pub efficiency_change: Option<f64>,
    /// The task's feature ranges, given only to the learners that read them (one-feature).
    pub ranges: Option<Vec<f64>>,
    /// xi: the plan that was corrected.
    pub planned: Trajectory,
    /// The weights before the correction.
    pub weights_before: Vec<f64>,
    /// The learner's covariance before the update, row by row, if it keeps one.
    pub covariance_before: Option<Vec<Vec<f64>>>,
    /// The weights after it (what the new plan was made with).
    pub weights: Vec<f64>,
    /// What the learner reported of the update (its change, confidence, chosen feature).
    pub update: Update,
    /// The learner's covariance after the update, row by row, if it keeps one.
    pub covariance: Option<Vec<Vec<f64>>>,
    /// The new plan, warm-started from the corrected plan (and from the straight line,
    /// keeping the better).
    pub plan: Solution,
    /// The adaptive interpretation's belief after this correction (None for a fixed norm).
    pub belief: Option<BeliefState>,
}

/// The correction's geometry if `learner` reads it (else None, at no cost): what [`step`]
/// computes, and what a caller replaying stored corrections recomputes the same way.
pub fn geometry_for<T: Task + ?Sized>(
    learner: &dyn Learner,
    task: &T,
    norm: &Norm,
    plan: &Trajectory,
    corrected: &Trajectory,
    corrections: &[Correction],
) -> Result<Option<Geometry>, LearnError> {
    if !learner.wants_geometry() {
        return Ok(None);
    }
    let gradients = task.feature_gradients(plan);
    Ok(Some(geometry(
        norm,
        plan,
        corrected,
        corrections,
        &gradients,
    )?))
}

/// Lets `learner` observe one correction: phi(xi), phi(xibar) and, for the learners that
/// read it, the correction's geometry (which must then be given).
pub fn learn(learner: &mut dyn Learner, observed: &Observed) -> Result<Update, LearnError> {
    let mut observation = Observation::new(&observed.phi, &observed.phi_corrected);
    if let Some(e) = observed.efficiency_change {
        observation = observation.with_efficiency_change(e);
    }
    if let Some(g) = &observed.geometry {
        observation = observation
            .with_deformation(g.deformation)
            .with_scales(&g.scales);
    }
    if let Some(r) = &observed.ranges {
        observation = observation.with_ranges(r);
    }
    Ok(learner.observe(&observation)?)
}

impl Step {
    /// What the learner observed in this step.
    pub fn observed(&self) -> Observed {
        Observed {
            phi: self.phi.clone(),
            phi_corrected: self.phi_corrected.clone(),
            geometry: self.geometry.clone(),
            efficiency_change: self.efficiency_change,
            ranges: self.ranges.clone(),
        }
    }
}

/// The task's feature ranges if `learner` reads them (else None): what [`step`] passes, and
/// what a caller replaying stored corrections passes the same way.
pub fn ranges_for<T: Task + ?Sized>(learner: &dyn Learner, task: &T) -> Option<Vec<f64>> {
    learner.wants_ranges().then(|| task.feature_ranges())
}

/// A learner's covariance row by row, if it keeps one.
fn covariance_rows(learner: &dyn Learner) -> Option<Vec<Vec<f64>>> {
    learner.covariance().map(|c| {
        c.row_iter()
            .map(|row| row.iter().copied().collect())
            .collect()
    })
}

/// Checks that `weights` fit `task`'s learned features and are finite.
pub fn check_weights<T: Task + ?Sized>(task: &T, weights: &[f64]) -> Result<(), LearnError> {
    let names = task.feature_names();
    if weights.len() != names.len() {
        return Err(LearnError::WeightCount {
            len: weights.len(),
            expected: names.len(),
            names: names.join(", "),
        });
    }
    if let Some((index, &value)) = weights.iter().enumerate().find(|(_, w)| !w.is_finite()) {
        return Err(LearnError::NonFiniteWeight {
            index,
            feature: names[index].clone(),
            value,
        });
    }
    Ok(())
}

/// The efficiency change lambda (E(xibar) - E(xi)) if `learner` reads it (else None, at no
/// cost): what [`step`] computes, and what a caller replaying stored corrections recomputes.
pub fn efficiency_change_for<T: Task + ?Sized>(
    learner: &dyn Learner,
    task: &T,
    plan: &Trajectory,
    corrected: &Trajectory,
) -> Option<f64> {
    learner
        .wants_efficiency()
        .then(|| task.efficiency_cost(corrected) - task.efficiency_cost(plan))
}

/// One step: `corrections` of `plan` (one or more waypoints, the start and goal fixed) are
/// extrapolated under `norm` into xibar; `learner` observes phi(xi) and phi(xibar); the task
/// replans with the learner's new weights, warm-started from `plan`.
///
/// Nothing changes if the step is refused: a correction or a learner input that is bad is an
/// error before the learner has moved.
pub fn step<T: Task + ?Sized>(
    task: &T,
    plan: &Trajectory,
    corrections: &[Correction],
    norm: &Norm,
    learner: &mut dyn Learner,
) -> Result<Step, LearnError> {
    step_interpreted(
        task,
        plan,
        corrections,
        &mut Interpreter::Fixed(norm.clone()),
        learner,
    )
}

/// [`step`] with any interpretation: a fixed norm, or an adaptive belief, which takes the
/// corrections as evidence before extrapolating them (see `amend_core::Belief`). The
/// learner's geometry, for the learners that read it, is measured in the interpreter's norm
/// (the belief's mode).
///
/// Nothing changes if the step is refused: neither the learner nor the interpreter.
pub fn step_interpreted<T: Task + ?Sized>(
    task: &T,
    plan: &Trajectory,
    corrections: &[Correction],
    interpreter: &mut Interpreter,
    learner: &mut dyn Learner,
) -> Result<Step, LearnError> {
    let weights_before = learner.weights().to_vec();
    check_weights(task, &weights_before)?;
    let covariance_before = covariance_rows(learner);
    let mut reading = interpreter.clone();
    let corrected = reading.interpret(plan, corrections, Goal::Fixed)?;
    let observed = Observed {
        phi: task.features(plan),
        phi_corrected: task.features(&corrected),
        geometry: geometry_for(learner, task, reading.norm(), plan, &corrected, corrections)?,
        efficiency_change: efficiency_change_for(learner, task, plan, &corrected),
        ranges: ranges_for(learner, task),
    };
    let mut stepped = learner.clone_box();
    let update = learn(stepped.as_mut(), &observed)?;
    let weights = stepped.weights().to_vec();
    check_weights(task, &weights)?;
    let Observed {
        phi,
        phi_corrected,
        geometry,
        efficiency_change,
        ranges,
    } = observed;
    // Every check has passed: the learner and the interpreter move together.
    learn(
        learner,
        &Observed {
            phi: phi.clone(),
            phi_corrected: phi_corrected.clone(),
            geometry: geometry.clone(),
            efficiency_change,
            ranges: ranges.clone(),
        },
    )?;
    *interpreter = reading;
    let covariance = covariance_rows(learner);
    let belief = interpreter.belief().map(BeliefState::of);
    let planned = plan.clone();
    let plan = task.plan(&weights, Some(plan));
    Ok(Step {
        corrections: corrections.to_vec(),
        corrected,
        phi,
        phi_corrected,
        geometry,
        efficiency_change,
        ranges,
        planned,
        weights_before,
        covariance_before,
        weights,
        update,
        covariance,
        plan,
        belief,
    })
}
