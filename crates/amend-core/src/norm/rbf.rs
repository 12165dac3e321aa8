//! The Gaussian (RBF) kernel: G = A^{-1} with G[i, j] = exp(-(i - j)^2 / (2 sigma^2)), sigma in
//! waypoints. It propagates a correction as a bump whose width grows with sigma.

use std::fmt;
use std::sync::Arc;

use nalgebra::DMatrix;

use super::kernel_solve::{Kernel, kernel_influence};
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
    /// Whether the kernel is 0 at every distance past the table.
    complete: bool,
}

impl Rbf {
    /// The kernel of width `sigma` > 0 (finite), in waypoints.
    pub fn new(sigma: f64) -> Result<Self> {
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(Error::InvalidSigma { sigma });
        }
        // Entries below the smallest normal f64 (exp(-708.4)) are taken as 0: they are 1e-292
        // times the diagonal, and subnormal arithmetic is a hundred times slower.
        let mut reach = ((sigma * (2.0f64 * 708.4).sqrt()).ceil() as usize).min(MAX_TABLE + 1);
        // The first distance where the kernel is 0 (the estimate above is off by at most one).
        while reach > 1 && Self::formula(sigma, reach - 1) == 0.0 {
            reach -= 1;
        }
        while reach <= MAX_TABLE && Self::formula(sigma, reach) != 0.0 {
            reach += 1;
        }
        // At least two entries: for a sigma so small (below about 0.027) that the kernel is 0 at
        // distance 1, the second is that 0 (the kernel is then the identity).
        let len = reach.clamp(2, MAX_TABLE);
        let table: Arc<[f64]> = (0..len).map(|d| Self::formula(sigma, d)).collect();
        debug_assert!(table.iter().all(|v| v.is_normal() || *v == 0.0));
        Ok(Self {
            sigma,
            table,
            complete: len == reach || Self::formula(sigma, len) == 0.0,
        })
    }

    /// The width sigma, in waypoints.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// exp(-d^2 / (2 sigma^2)), flushed to 0 below the smallest normal f64.
    fn formula(sigma: f64, distance: usize) -> f64 {
        // exp(0) = 1 whatever sigma; said outright, since 2 sigma^2 underflows to 0 for
        // sigma < 1e-154 and 0 / 0 is NaN.
        if distance == 0 {
            return 1.0;
        }
        let d = distance as f64;
        let g = (-(d * d) / (2.0 * sigma * sigma)).exp();
        if g < f64::MIN_POSITIVE { 0.0 } else { g }
    }

    /// G[i, j].
    pub fn kernel(&self, i: usize, j: usize) -> f64 {
        let d = i.abs_diff(j);
        match self.table.get(d) {
            Some(&v) => v,
            None if self.complete => 0.0,
            None => Self::formula(self.sigma, d),
        }
    }
}

impl Kernel for Rbf {
    fn entry(&self, i: usize, j: usize) -> f64 {
        self.kernel(i, j)
    }

    fn add_column(&self, j: usize, w: f64, out: &mut [f64]) {
        if w == 0.0 {
            return;
        }
        // G[t, j] = table[|t - j|]: read the table forwards after j and backwards before it.
        // Terms w * G below the smallest normal f64 are dropped: they are 1e-292 of the answer
        // and would otherwise run through slow subnormal arithmetic.
        let floor = f64::MIN_POSITIVE / w.abs();
        let reach = self.table.partition_point(|&g| g >= floor);
        let table = &self.table[..reach];
        let (before, after) = out.split_at_mut(j);
        for (o, g) in after.iter_mut().zip(table) {
            *o += w * g;
        }
        for (o, g) in before.iter_mut().rev().zip(table.iter().skip(1)) {
            *o += w * g;
        }
        if !self.complete && reach == self.table.len() {
            for (t, o) in out.iter_mut().enumerate() {
                let d = t.abs_diff(j);
                if d >= reach {
                    *o += w * Self::formula(self.sigma, d);
                }
            }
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
            self,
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
            for d in [0, 1, 2, 7, 30, 38, 39, 40, 41, 200, 5000, 200_000] {
                let exact = (-((d * d) as f64) / (2.0 * sigma * sigma)).exp();
                let expected = if exact < f64::MIN_POSITIVE {
                    0.0
                } else {
                    exact
                };
                assert_eq!(rbf.kernel(0, d), expected, "sigma {sigma}, d {d}");
                assert_eq!(rbf.kernel(d, 0), expected);
            }
        }
    }

    /// Found by the long fuzzing campaign (`rbf:35e-324`: a NaN diagonal, 0 / 0, which a debug
    /// build caught): a sigma so small that the kernel vanishes at distance 1 is the identity,
    /// Euclidean extrapolation.
    #[test]
    fn a_vanishing_width_is_the_identity() {
        for sigma in [5e-324, 1e-300, 1e-3, 0.02] {
            let rbf = Rbf::new(sigma).unwrap();
            assert_eq!(rbf.kernel(0, 0), 1.0);
            assert_eq!(rbf.kernel(0, 1), 0.0);
            assert_eq!(rbf.kernel(3, 9), 0.0);
        }
        let xi = crate::Trajectory::new(vec![vec![0.0]; 7]).unwrap();
        let c = [crate::Correction::new(3, vec![1.0])];
        let tiny = crate::extrapolate(
            &xi,
            &c,
            &crate::Norm::rbf(5e-324).unwrap(),
            crate::Goal::Fixed,
        )
        .unwrap();
        let euclidean =
            crate::extrapolate(&xi, &c, &crate::Norm::euclidean(), crate::Goal::Fixed).unwrap();
        assert_eq!(tiny, euclidean);
    }

    #[test]
    fn refuses_bad_sigma() {
        for sigma in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let err = Rbf::new(sigma).unwrap_err().to_string();
            assert!(err.contains(&format!("sigma is {sigma}")), "{err}");
        }
    }
}
