//! A learning rate set by the correction itself: the passive-aggressive updates (Crammer,
//! Dekel, Keshet, Shalev-Shwartz and Singer, "Online passive-aggressive algorithms", JMLR 2006),
//! the smallest change of w under which the person's trajectory is no more costly than the
//! robot's, and its two relaxations for a noisy person.
//!
//! The robot planned xi to minimise C_w(xi) = w . phi(xi) + lambda E(xi). The loss of the
//! correction is how much more the person's xibar costs under the current weights:
//!
//! ```text
//! l = C_w(xibar) - C_w(xi) = w . d + e,     d = phi(xibar) - phi(xi),  e = lambda (E(xibar) - E(xi))
//! ```
//!
//! It is >= 0 when xi is the optimum of C_w, but the planner finds a local optimum in a finite
//! number of iterations, so a correction can cost less than the plan (l < 0); the correction
//! is then already preferred and nothing changes. Otherwise w <- w - tau d, with
//!
//! ```text
//! PA      tau = beta l / ||d||^2                (beta = 1: the projection onto w' . d + e <= 0)
//! PA-I    tau = min(C, l / ||d||^2)             C = beta
//! PA-II   tau = l / (||d||^2 + 1 / (2 C))       C = beta
//! ```
//!
//! PA moves w all the way onto the half-space where the correction is preferred, however
//! noisy the correction: the step is unbounded as ||d|| -> 0. PA-I caps the step at the
//! aggressiveness C; PA-II shrinks it smoothly (a squared slack). For those two, the rate beta
//! is C, so the sweeps tune C on the grid on which they tune the paper's beta; PA itself runs
//! untuned at beta = 1. It needs e, the change of the cost that is not learned, from the caller.

use super::{Learner, Observation, Update, check_beta, check_vector};
use crate::error::{Error, Result};

/// Which passive-aggressive update (Crammer et al. 2006).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Aggressiveness {
    /// PA: tau = beta l / ||d||^2, unbounded.
    Unbounded,
    /// PA-I: tau = min(C, l / ||d||^2), C = beta.
    Capped,
    /// PA-II: tau = l / (||d||^2 + 1 / (2 C)), C = beta.
    Smoothed,
}

impl Aggressiveness {
    /// The learner's name: `passive-aggressive`, `passive-aggressive-i`, `passive-aggressive-ii`.
    pub fn label(self) -> &'static str {
        match self {
            Aggressiveness::Unbounded => "passive-aggressive",
            Aggressiveness::Capped => "passive-aggressive-i",
            Aggressiveness::Smoothed => "passive-aggressive-ii",
        }
    }
}

/// The passive-aggressive learner: w moves just far enough that xibar is preferred (PA), or
/// at most C far (PA-I), or a shrunk step (PA-II).
///
/// # Examples
/// ```
/// use amend_core::{Learner, Observation, PassiveAggressiveLearner};
/// let mut learner = PassiveAggressiveLearner::new(2, 1.0).unwrap();
/// // d = (-1, 0.5) and the correction costs 0.25 more efficiency: l = 0.25, ||d||^2 = 1.25.
/// let observation = Observation::new(&[1.0, 0.0], &[0.0, 0.5]).with_efficiency_change(0.25);
/// learner.observe(&observation).unwrap();
/// assert_eq!(learner.weights(), &[0.2, -0.1]);
/// // Now the correction and the plan cost the same: w . d + e = -0.2 - 0.05 + 0.25 = 0.
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PassiveAggressiveLearner {
    weights: Vec<f64>,
    beta: f64,
    aggressiveness: Aggressiveness,
}

impl PassiveAggressiveLearner {
    /// PA over `features` features from w_0 = 0; `beta` > 0 scales the step (1: the plain
    /// rule).
    pub fn new(features: usize, beta: f64) -> Result<Self> {
        Self::with_aggressiveness(features, beta, Aggressiveness::Unbounded)
    }

    /// PA, PA-I or PA-II over `features` features from w_0 = 0; `beta` > 0 is PA's multiplier
    /// and PA-I's and PA-II's aggressiveness C.
    ///
    /// ```
    /// use amend_core::{Aggressiveness, Learner, Observation, PassiveAggressiveLearner};
    /// // l = 1 and ||d||^2 = 0.25: PA would step tau = 4.
    /// let o = Observation::new(&[0.5], &[0.0]).with_efficiency_change(1.0);
    /// let mut capped =
    ///     PassiveAggressiveLearner::with_aggressiveness(1, 1.0, Aggressiveness::Capped).unwrap();
    /// assert_eq!(capped.observe(&o).unwrap().step_size, Some(1.0)); // C = 1
    /// let mut smoothed =
    ///     PassiveAggressiveLearner::with_aggressiveness(1, 1.0, Aggressiveness::Smoothed).unwrap();
    /// assert_eq!(smoothed.observe(&o).unwrap().step_size, Some(1.0 / (0.25 + 0.5)));
    /// ```
    pub fn with_aggressiveness(
        features: usize,
        beta: f64,
        aggressiveness: Aggressiveness,
    ) -> Result<Self> {
        check_beta(beta)?;
        Ok(Self {
            weights: vec![0.0; features],
            beta,
            aggressiveness,
        })
    }

    /// Which update this is.
    pub fn aggressiveness(&self) -> Aggressiveness {
        self.aggressiveness
    }

    /// The step size tau for loss `loss` and ||d||^2 = `squared` (0 unless both are > 0).
    pub fn step_size(&self, loss: f64, squared: f64) -> f64 {
        if !(loss > 0.0 && squared > 0.0) {
            return 0.0;
        }
        match self.aggressiveness {
            Aggressiveness::Unbounded => self.beta * loss / squared,
            Aggressiveness::Capped => (loss / squared).min(self.beta),
            Aggressiveness::Smoothed => loss / (squared + 0.5 / self.beta),
        }
    }

    /// Starts from `weights` instead of 0.
    pub fn with_initial(mut self, weights: &[f64]) -> Result<Self> {
        check_vector("initial weights", weights, self.weights.len())?;
        self.weights = weights.to_vec();
        Ok(self)
    }
}

impl Learner for PassiveAggressiveLearner {
    fn feature_count(&self) -> usize {
        self.weights.len()
    }

    fn weights(&self) -> &[f64] {
        &self.weights
    }

    fn observe(&mut self, observation: &Observation<'_>) -> Result<Update> {
        observation.check(self.weights.len())?;
        let efficiency = observation
            .efficiency_change
            .ok_or(Error::MissingObservation {
                learner: self.aggressiveness.label(),
                field: "efficiency_change",
                how: "lambda (E(xibar) - E(xi)), the change of the cost that is not learned (Task::efficiency_cost)",
            })?;
        let d = observation.difference();
        let squared: f64 = d.iter().map(|v| v * v).sum();
        let loss: f64 = self.weights.iter().zip(&d).map(|(w, v)| w * v).sum::<f64>() + efficiency;
        let tau = self.step_size(loss, squared);
        let change: Vec<f64> = d.iter().map(|v| -tau * v).collect();
        let next: Vec<f64> = self
            .weights
            .iter()
            .zip(&change)
            .map(|(w, c)| w + c)
            .collect();
        check_vector("updated weights", &next, self.weights.len())?;
        self.weights = next;
        let mut update = Update::new(change);
        update.loss = Some(loss);
        update.step_size = Some(tau);
        Ok(update)
    }

    fn wants_efficiency(&self) -> bool {
        true
    }

    fn clone_box(&self) -> Box<dyn Learner> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_update_that_is_already_satisfied_changes_nothing() {
        let mut learner = PassiveAggressiveLearner::new(2, 1.0)
            .unwrap()
            .with_initial(&[1.0, 0.0])
            .unwrap();
        // w . d + e = -1 + 0.5 < 0: the correction is already preferred.
        let o = Observation::new(&[1.0, 0.0], &[0.0, 0.0]).with_efficiency_change(0.5);
        assert_eq!(learner.observe(&o).unwrap().change, vec![0.0, 0.0]);
        // No feature change: nothing the features can say.
        let o = Observation::new(&[1.0, 0.0], &[1.0, 0.0]).with_efficiency_change(0.5);
        assert_eq!(learner.observe(&o).unwrap().change, vec![0.0, 0.0]);
        assert_eq!(learner.weights(), &[1.0, 0.0]);
    }

    #[test]
    fn the_efficiency_change_is_required() {
        let mut learner = PassiveAggressiveLearner::new(1, 1.0).unwrap();
        let err = learner
            .observe(&Observation::new(&[1.0], &[0.0]))
            .unwrap_err()
            .to_string();
        assert!(err.contains("efficiency_change"), "{err}");
        let err = learner
            .observe(&Observation::new(&[1.0], &[0.0]).with_efficiency_change(f64::NAN))
            .unwrap_err()
            .to_string();
        assert!(err.contains("NaN"), "{err}");
        assert_eq!(learner.weights(), &[0.0]);
    }
}
