//! Finite-difference inner products: A = D_k^T D_k with zero ghost points, so that
//! xi^T A xi is the sum of squared k-th differences of a trajectory padded with zeros.
//!
//! k = 1 is the paper's matrix (2 on the diagonal, -1 beside it), whose inverse propagates a
//! correction linearly (the "tent"); k = 2 and k = 3 propagate it with smoother, wider shapes.
//! A is banded (half-bandwidth k), and so is every principal submatrix A[F, F], which is all
//! that extrapolation needs: one band Cholesky of A[F, F], one band solve per correction.

use nalgebra::DMatrix;

use super::{DenseForm, InnerProduct};
use crate::banded::BandCholesky;
use crate::constraints::Constraints;
use crate::error::{Error, Result};

/// The finite-difference norm of order 1 (velocity), 2 (acceleration) or 3 (jerk).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FiniteDifference {
    order: usize,
}

/// The entries A[i, i + d] for d = 0..=k, away from nothing: with zero ghost points A is
/// Toeplitz, its diagonals the coefficients of (1 - z)^k (1 - 1/z)^k.
const DIAGONALS: [&[f64]; 3] = [
    &[2.0, -1.0],
    &[6.0, -4.0, 1.0],
    &[20.0, -15.0, 6.0, -1.0],
];

/// The difference stencils of D_k (binomial coefficients with alternating sign).
const STENCILS: [&[f64]; 3] = [&[-1.0, 1.0], &[1.0, -2.0, 1.0], &[-1.0, 3.0, -3.0, 1.0]];

impl FiniteDifference {
    /// First differences: the paper's "velocities" norm.
    pub const VELOCITY: Self = Self { order: 1 };
    /// Second differences.
    pub const ACCELERATION: Self = Self { order: 2 };
    /// Third differences.
    pub const JERK: Self = Self { order: 3 };

    /// The norm of difference order `order`, 1..=3.
    pub fn new(order: usize) -> Result<Self> {
        if (1..=3).contains(&order) {
            Ok(Self { order })
        } else {
            Err(Error::InvalidOrder { order })
        }
    }

    /// The difference order k.
    pub fn order(&self) -> usize {
        self.order
    }

    fn diagonals(&self) -> &'static [f64] {
        DIAGONALS[self.order - 1]
    }

    /// D_k for `n` waypoints: (n + k) x n, one row per k-th difference of the zero-padded
    /// trajectory.
    pub fn difference_matrix(&self, n: usize) -> DMatrix<f64> {
        let k = self.order;
        let stencil = STENCILS[k - 1];
        let mut d = DMatrix::zeros(n + k, n);
        for j in 0..n {
            for (i, &c) in stencil.iter().enumerate() {
                d[(j + k - i, j)] = c;
            }
        }
        d
    }
}

impl InnerProduct for FiniteDifference {
    fn label(&self) -> String {
        match self.order {
            1 => "velocity",
            2 => "acceleration",
            _ => "jerk",
        }
        .into()
    }

    fn influence(&self, constraints: &Constraints) -> Result<DMatrix<f64>> {
        let k = self.order;
        let diag = self.diagonals();
        let a = |gap: usize| if gap <= k { diag[gap] } else { 0.0 };
        let free: Vec<usize> = constraints.free().collect();
        let chol = BandCholesky::factor(free.len(), k, |i, d| a(free[i] - free[i - d])).map_err(
            |e| Error::FactorisationFailed {
                norm: self.label(),
                indices: constraints.fixed().to_vec(),
                row: free[e.row],
                pivot: e.pivot,
            },
        )?;

        let n = constraints.n();
        let corrected = constraints.corrected();
        let mut p = DMatrix::zeros(n, corrected.len());
        let mut x = vec![0.0; free.len()];
        for (j, &c) in corrected.iter().enumerate() {
            // A[F, F] p_F = -A[F, c]: only free waypoints within k of c see the correction directly.
            for (xi, &f) in x.iter_mut().zip(&free) {
                *xi = -a(f.abs_diff(c));
            }
            chol.solve_in_place(&mut x);
            let mut column = p.column_mut(j);
            for (&f, &v) in free.iter().zip(&x) {
                column[f] = v;
            }
            column[c] = 1.0;
        }
        Ok(p)
    }

    fn dense(&self, n: usize) -> Result<DenseForm> {
        let d = self.difference_matrix(n);
        Ok(DenseForm::Metric(d.transpose() * d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_matrix_is_the_papers() {
        let DenseForm::Metric(a) = FiniteDifference::VELOCITY.dense(5).unwrap() else {
            panic!("finite differences are given as a metric");
        };
        for i in 0..5usize {
            for j in 0..5 {
                let expected = match i.abs_diff(j) {
                    0 => 2.0,
                    1 => -1.0,
                    _ => 0.0,
                };
                assert_eq!(a[(i, j)], expected, "A[{i}, {j}]");
            }
        }
    }

    #[test]
    fn band_diagonals_match_the_difference_matrices() {
        for order in 1..=3 {
            let norm = FiniteDifference::new(order).unwrap();
            let DenseForm::Metric(a) = norm.dense(12).unwrap() else {
                panic!("metric expected");
            };
            for i in 0..12usize {
                for j in 0..12 {
                    let gap = i.abs_diff(j);
                    let expected = if gap <= order { norm.diagonals()[gap] } else { 0.0 };
                    assert_eq!(a[(i, j)], expected, "order {order}, A[{i}, {j}]");
                }
            }
        }
    }

    #[test]
    fn refuses_other_orders() {
        for order in [0, 4] {
            let err = FiniteDifference::new(order).unwrap_err().to_string();
            assert!(err.contains(&format!("order {order} is not supported")), "{err}");
        }
    }
}
