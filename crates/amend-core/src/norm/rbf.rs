//! The Gaussian (RBF) kernel: G = A^{-1} with G[i, j] = exp(-(i - j)^2 / (2 sigma^2)), sigma in
//! waypoints. It propagates a correction as a bump whose width grows with sigma.

use std::fmt;
use std::sync::Arc;

use nalgebra::DMatrix;

use super::kernel_solve::kernel_influence;
use super::{DenseForm, InnerProduct};
use crate::constraints::Constraints;
use crate::error::{Error, Result};

/// Beyond this many waypoints apart the kernel is computed on demand instead of from the table.
const MAX_TABLE: usize = 4096;

/// The Gaussian kernel of width `sigma` waypoints.
///
/// The kernel depends only on |i - j|, so its values are tabulated once at construction (up to
/// the distance where exp underflows to 0), and each extrapolation only reads the table.
#[derive(Clone)]
pub struct Rbf {
    sigma: f64,
    table: Arc<[f64]>,
}

impl Rbf {
    /// The kernel of width `sigma` > 0 (finite), in waypoints.
    pub fn new(sigma: f64) -> Result<Self> {
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(Error::InvalidSigma { sigma });
        }
        // exp(-x) is exactly 0 in f64 for x > 745.2; no need to tabulate further.
        let reach = (sigma * (2.0f64 * 746.0).sqrt()).ceil() as usize + 1;
        let len = reach.clamp(2, MAX_TABLE);
        let table = (0..len).map(|d| Self::formula(sigma, d)).collect();
        Ok(Self { sigma, table })
    }

    /// The width sigma, in waypoints.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    fn formula(sigma: f64, distance: usize) -> f64 {
        let d = distance as f64;
        (-(d * d) / (2.0 * sigma * sigma)).exp()
    }

    /// G[i, j].
    pub fn kernel(&self, i: usize, j: usize) -> f64 {
        let d = i.abs_diff(j);
        match self.table.get(d) {
            Some(&v) => v,
            None => Self::formula(self.sigma, d),
        }
    }
}

impl fmt::Debug for Rbf {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Rbf").field("sigma", &self.sigma).finish()
    }
}

impl PartialEq for Rbf {
    fn eq(&self, other: &Self) -> bool {
        self.sigma == other.sigma
    }
}

impl InnerProduct for Rbf {
    fn label(&self) -> String {
        format!("rbf:{}", self.sigma)
    }

    fn influence(&self, constraints: &Constraints) -> Result<DMatrix<f64>> {
        kernel_influence(
            constraints,
            || self.label(),
            "corrections this close to each other or to a fixed end are nearly indistinguishable under this kernel; \
             use a smaller sigma, correct fewer or farther-apart waypoints, or a finite-difference norm such as velocity",
            |i, j| self.kernel(i, j),
        )
    }

    fn dense(&self, n: usize) -> Result<DenseForm> {
        Ok(DenseForm::Kernel(DMatrix::from_fn(n, n, |i, j| {
            self.kernel(i, j)
        })))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_formula() {
        for sigma in [0.3, 1.0, 3.0, 5.0, 40.0] {
            let rbf = Rbf::new(sigma).unwrap();
            for d in [0, 1, 2, 7, 30, 200, 5000] {
                let expected = (-((d * d) as f64) / (2.0 * sigma * sigma)).exp();
                assert_eq!(rbf.kernel(0, d), expected, "sigma {sigma}, d {d}");
                assert_eq!(rbf.kernel(d, 0), expected);
            }
        }
    }

    #[test]
    fn refuses_bad_sigma() {
        for sigma in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let err = Rbf::new(sigma).unwrap_err().to_string();
            assert!(err.contains(&format!("sigma is {sigma}")), "{err}");
        }
    }
}
