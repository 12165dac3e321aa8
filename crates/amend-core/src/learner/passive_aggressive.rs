//! A learning rate set by the correction itself: the passive-aggressive update (Crammer et al.
//! 2006), the smallest change of w under which the person's trajectory is no more costly than
//! the robot's.
//!
//! The robot planned xi as the minimum of C_w(xi) = w . phi(xi) + lambda E(xi), so under its
//! current weights the corrected xibar costs at least as much: the loss
//!
//! ```text
//! l = C_w(xibar) - C_w(xi) = w . d + e,     d = phi(xibar) - phi(xi),  e = lambda (E(xibar) - E(xi))
//! ```
//!
//! is >= 0. The update is the projection of w onto the half-space where the correction is
//! preferred, argmin ||w' - w||^2 s.t. w' . d + e <= 0:
//!
//! ```text
//! w <- w - beta * (max(l, 0) / ||d||^2) d
//! ```
//!
//! with beta = 1 the plain rule. It points the same way as the paper's gradient step; only the
//! size differs, and it is set by the evidence (how much the correction costs under the
//! current weights, against how much the features can say about it) rather than tuned: the
//! same correction in a scene whose features are ten times larger gets a step ten times
//! smaller. It needs e, the change of the cost that is not learned, from the caller.

use super::{Learner, Observation, Update, check_beta, check_vector};
use crate::error::{Error, Result};

/// The passive-aggressive learner: w moves just far enough that xibar is preferred.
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
}

impl PassiveAggressiveLearner {
    /// Over `features` features from w_0 = 0; `beta` > 0 scales the step (1: the plain rule).
    pub fn new(features: usize, beta: f64) -> Result<Self> {
        check_beta(beta)?;
        Ok(Self {
            weights: vec![0.0; features],
            beta,
        })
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
                learner: "passive-aggressive",
                field: "efficiency_change",
                how: "lambda (E(xibar) - E(xi)), the change of the cost that is not learned (Task::efficiency_cost)",
            })?;
        let d = observation.difference();
        let squared: f64 = d.iter().map(|v| v * v).sum();
        let loss: f64 = self.weights.iter().zip(&d).map(|(w, v)| w * v).sum::<f64>() + efficiency;
        let tau = if loss > 0.0 && squared > 0.0 {
            self.beta * loss / squared
        } else {
            0.0
        };
        let change: Vec<f64> = d.iter().map(|v| -tau * v).collect();
        let next: Vec<f64> = self
            .weights
            .iter()
            .zip(&change)
            .map(|(w, c)| w + c)
            .collect();
        check_vector("updated weights", &next, self.weights.len())?;
        self.weights = next;
        Ok(Update::new(change))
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
