//! Update only the feature the correction is about (Bajcsy et al., HRI 2018, "Learning from
//! Physical Human Corrections, One Feature at a Time"). `docs/LEARNERS.md` gives the model and
//! its sources.
//!
//! # The inference
//! The person is taken to mean to change one feature i, and the most likely one is the feature
//! whose change is largest for its kind: i* = argmax_i |d_i| / r_i, with r_i a range fixed per
//! feature (how far the feature can go over the workspace), the normalisation of the authors'
//! code (a fixed range per feature). The range is a property of the feature and the scene,
//! never of the plan: a normalisation by the feature's gradient at the plan (its dual norm, which
//! a linearised likelihood suggests) divides by almost zero where a feature is almost flat
//! along the plan, and that feature then wins whatever the person did (measured on
//! study-conflict: the cup's gradient norm 8.6e-7 against the table's 0.93, so the cup was
//! chosen for a correction that changed the table four times more).
//! The weight of that feature takes the paper's step, w_i <- w_i - beta d_i.
//!
//! # What beta means
//! The step size of the chosen feature, as for the gradient learner.

use super::{Learner, Observation, Update, check_beta, check_scales, check_vector};
use crate::error::{Error, Result};

/// Infers the one feature a correction is about and updates only its weight.
///
/// The ranges come from [`Observation::with_ranges`] when given, else from
/// [`OneFeatureLearner::with_ranges`], else all 1.
///
/// # Examples
/// ```
/// use amend_core::{Learner, Observation, OneFeatureLearner};
/// let mut learner = OneFeatureLearner::new(2, 1.0).unwrap();
/// // Feature 1 changes less, but its range is ten times smaller.
/// let update = learner
///     .observe(&Observation::new(&[0.0, 0.0], &[0.5, 0.1]).with_ranges(&[1.0, 0.1]))
///     .unwrap();
/// assert_eq!(update.feature, Some(1));
/// assert_eq!(update.scores, Some(vec![0.5, 1.0]));
/// assert_eq!(learner.weights(), &[0.0, -0.1]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct OneFeatureLearner {
    weights: Vec<f64>,
    beta: f64,
    ranges: Vec<f64>,
}

impl OneFeatureLearner {
    /// A learner over `features` features, from w_0 = 0, with step size `beta` > 0.
    pub fn new(features: usize, beta: f64) -> Result<Self> {
        check_beta(beta)?;
        Ok(Self {
            weights: vec![0.0; features],
            beta,
            ranges: vec![1.0; features],
        })
    }

    /// Starts from `weights` instead of 0.
    pub fn with_initial(mut self, weights: &[f64]) -> Result<Self> {
        check_vector("initial weights", weights, self.weights.len())?;
        self.weights = weights.to_vec();
        Ok(self)
    }

    /// Default ranges r_k > 0, used when an observation brings none.
    pub fn with_ranges(mut self, ranges: &[f64]) -> Result<Self> {
        if ranges.len() != self.weights.len() {
            return Err(Error::FeatureCount {
                what: "ranges",
                len: ranges.len(),
                expected: self.weights.len(),
            });
        }
        check_scales(ranges, "range")?;
        self.ranges = ranges.to_vec();
        Ok(self)
    }

    /// The ranges used when an observation brings none.
    pub fn ranges(&self) -> &[f64] {
        &self.ranges
    }

    /// The step size beta.
    pub fn beta(&self) -> f64 {
        self.beta
    }

    /// Each feature's score |d_k| / r_k for the feature change `difference`.
    pub fn scores(difference: &[f64], ranges: &[f64]) -> Vec<f64> {
        difference
            .iter()
            .zip(ranges)
            .map(|(d, r)| (d / r).abs())
            .collect()
    }

    /// The most likely intended feature for the feature change `difference`: the first
    /// argmax of |d_k| / r_k, or None when no feature changed.
    pub fn infer(difference: &[f64], ranges: &[f64]) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (k, score) in Self::scores(difference, ranges).into_iter().enumerate() {
            if score > 0.0 && best.is_none_or(|(_, b)| score > b) {
                best = Some((k, score));
            }
        }
        best.map(|(k, _)| k)
    }
}

impl Learner for OneFeatureLearner {
    fn clone_box(&self) -> Box<dyn Learner> {
        Box::new(self.clone())
    }

    fn wants_ranges(&self) -> bool {
        true
    }

    fn feature_count(&self) -> usize {
        self.weights.len()
    }

    fn weights(&self) -> &[f64] {
        &self.weights
    }

    fn observe(&mut self, observation: &Observation<'_>) -> Result<Update> {
        observation.check(self.weights.len())?;
        let difference = observation.difference();
        let ranges = observation.ranges.unwrap_or(&self.ranges);
        let mut change = vec![0.0; self.weights.len()];
        let feature = Self::infer(&difference, ranges);
        if let Some(i) = feature {
            let before = self.weights[i];
            self.weights[i] -= self.beta * difference[i];
            change[i] = self.weights[i] - before;
        }
        let mut update = Update::new(change);
        update.feature = feature;
        update.scores = Some(Self::scores(&difference, ranges));
        Ok(update)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_change_chooses_nothing() {
        let mut l = OneFeatureLearner::new(2, 1.0).unwrap();
        let update = l
            .observe(&Observation::new(&[1.0, 2.0], &[1.0, 2.0]))
            .unwrap();
        assert_eq!(update.feature, None);
        assert_eq!(update.change, vec![0.0, 0.0]);
    }

    #[test]
    fn ties_go_to_the_first_feature() {
        assert_eq!(
            OneFeatureLearner::infer(&[-1.0, 1.0, 0.5], &[1.0; 3]),
            Some(0)
        );
        assert_eq!(OneFeatureLearner::infer(&[0.1, -2.0], &[0.1, 1.0]), Some(1));
    }
}
