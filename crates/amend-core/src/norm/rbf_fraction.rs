//! The Gaussian kernel with its width given as a share of the trajectory (`rbf:15%`):
//! sigma = 15 % of the n - 1 intervals for a trajectory of n waypoints, so that the bump a
//! correction makes covers the same share of the motion whatever the resolution. At n = 21,
//! `rbf:15%` is `rbf:3`; at n = 81 it is `rbf:12`.

use std::fmt;

use nalgebra::DMatrix;

use super::rbf::Rbf;
use super::{DenseForm, InnerProduct};
use crate::constraints::Constraints;
use crate::error::{Error, Result};

/// The Gaussian kernel whose width is `percent` percent of the trajectory's n - 1 intervals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RbfFraction {
    /// Kept as given, so that the label reads back as written (0.15 x 100 is not 15 in f64).
    percent: f64,
}

impl RbfFraction {
    /// The kernel of width `percent` / 100 x (n - 1) waypoints; `percent` finite and > 0.
    pub fn new(percent: f64) -> Result<Self> {
        if !(percent.is_finite() && percent > 0.0) {
            return Err(Error::InvalidSigmaPercent { percent });
        }
        Ok(Self { percent })
    }

    /// The width in percent of the trajectory.
    pub fn percent(&self) -> f64 {
        self.percent
    }

    /// The width in waypoints for trajectories of `n` waypoints: percent x (n - 1) / 100, in
    /// that order, so that whole results are exact (15 % of 20 intervals is 3.0).
    pub fn sigma(&self, n: usize) -> f64 {
        self.percent * n.saturating_sub(1) as f64 / 100.0
    }

    /// The kernel in waypoints for `n` waypoints (a trajectory of one waypoint has no
    /// interval, and no width to take a fraction of).
    pub fn at(&self, n: usize) -> Result<Rbf> {
        if n < 2 {
            return Err(Error::InvalidSigma {
                sigma: self.sigma(n),
            });
        }
        Rbf::new(self.sigma(n))
    }
}

impl fmt::Display for RbfFraction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "rbf:{}%", self.percent)
    }
}

impl InnerProduct for RbfFraction {
    fn label(&self) -> String {
        self.to_string()
    }

    fn influence(&self, constraints: &Constraints) -> Result<DMatrix<f64>> {
        // The table of the kernel is a few hundred exponentials at most: built per call,
        // as its width depends on n.
        self.at(constraints.n())?.influence(constraints)
    }

    fn dense(&self, n: usize) -> Result<DenseForm> {
        self.at(n)?.dense(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Correction, Goal, Norm, Trajectory, extrapolate};

    fn wave(n: usize) -> Trajectory {
        Trajectory::new(
            (0..n)
                .map(|t| vec![(t as f64 * 0.3).sin(), (t as f64 * 0.17).cos()])
                .collect(),
        )
        .unwrap()
    }

    /// At every n the fraction is the kernel of width fraction x (n - 1) waypoints, entry for
    /// entry and in what it extrapolates.
    #[test]
    fn is_the_kernel_of_its_width_in_waypoints() {
        for (n, percent) in [(11, 15.0), (21, 15.0), (41, 5.0), (81, 25.0)] {
            let fraction = RbfFraction::new(percent).unwrap();
            let sigma = percent * (n - 1) as f64 / 100.0;
            assert_eq!(
                fraction.dense(n).unwrap(),
                Rbf::new(sigma).unwrap().dense(n).unwrap()
            );
            let xi = wave(n);
            let c = [Correction::new(n / 3, vec![0.4, -0.2])];
            let by_fraction =
                extrapolate(&xi, &c, &Norm::RbfFraction(fraction), Goal::Fixed).unwrap();
            let by_width = extrapolate(&xi, &c, &Norm::rbf(sigma).unwrap(), Goal::Fixed).unwrap();
            assert_eq!(by_fraction, by_width, "n = {n}, {percent}%");
        }
    }

    #[test]
    fn refuses_bad_fractions_and_single_waypoints() {
        for bad in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            assert!(RbfFraction::new(bad).is_err(), "{bad}");
        }
        let err = RbfFraction::new(15.0).unwrap().at(1).unwrap_err();
        assert!(err.to_string().contains("sigma is 0"), "{err}");
        assert_eq!(RbfFraction::new(15.0).unwrap().sigma(21), 3.0);
        assert_eq!(RbfFraction::new(15.0).unwrap().sigma(81), 12.0);
    }
}
