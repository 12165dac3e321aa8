//! Learners: how a correction changes the weights of the cost w . phi(xi).
//!
//! A learner sees the features of the planned trajectory and of the extrapolated one, and moves
//! its estimate. The paper's rule is [`GradientLearner`]; a belief-based learner fits the same
//! trait by returning its mean from [`Learner::weights`] (the planning cost is linear in w, so
//! planning with the mean is planning with the expectation) and updating its belief in
//! [`Learner::observe`].

mod gradient;

pub use gradient::{GradientLearner, UpdateRule};

use crate::error::{Error, Result, check_finite};

/// What a learner is told after one correction.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Observation<'a> {
    /// phi(xi): features of the trajectory the robot planned.
    pub planned: &'a [f64],
    /// phi(xibar): features of the extrapolated, intended trajectory.
    pub corrected: &'a [f64],
}

impl<'a> Observation<'a> {
    /// An observation from the planned and the corrected features.
    pub fn new(planned: &'a [f64], corrected: &'a [f64]) -> Self {
        Self { planned, corrected }
    }

    /// Checks both feature vectors against the learner's feature count and for finiteness.
    pub fn check(&self, features: usize) -> Result<()> {
        for (what, phi) in [
            ("phi(planned)", self.planned),
            ("phi(corrected)", self.corrected),
        ] {
            if phi.len() != features {
                return Err(Error::FeatureCount {
                    what,
                    len: phi.len(),
                    expected: features,
                });
            }
            for (k, &v) in phi.iter().enumerate() {
                check_finite(v, || format!("{what} feature {k}"))?;
            }
        }
        Ok(())
    }
}

/// A rule that turns corrections into weights.
pub trait Learner: Send {
    /// The number of features.
    fn feature_count(&self) -> usize;

    /// The weights to plan with.
    fn weights(&self) -> &[f64];

    /// Takes one correction into account; returns the change of [`Learner::weights`].
    fn observe(&mut self, observation: &Observation<'_>) -> Result<Vec<f64>>;
}
