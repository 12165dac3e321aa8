//! Cholesky factorisation and solves for symmetric positive definite band matrices of
//! half-bandwidth B <= 3, in f64 or in double-double.
//!
//! nalgebra has no band solver, and a general sparse one costs more in set-up than the whole
//! solve at the sizes we meet (n up to a few hundred, bandwidth <= 3). The bandwidth is a const
//! parameter of the methods so that the inner loops unroll; `amend bench extrapolate` measures
//! the extrapolation built on this against the dense closed form.

use std::ops::{Add, Div, Mul, Sub};

use crate::double_double::DoubleDouble;

/// Row storage width: L[i, i - d] for d = 0..=3.
const WIDTH: usize = 4;

/// The arithmetic the solver needs: f64, or double-double where f64 loses too many digits.
pub(crate) trait Real:
    Copy
    + Default
    + From<f64>
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
{
    fn sqrt(self) -> Self;
    fn to_f64(self) -> f64;
    fn is_finite(self) -> bool;
}

impl Real for f64 {
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
}

impl Real for DoubleDouble {
    fn sqrt(self) -> Self {
        DoubleDouble::sqrt(self)
    }
    fn to_f64(self) -> f64 {
        DoubleDouble::to_f64(self)
    }
    fn is_finite(self) -> bool {
        DoubleDouble::is_finite(self)
    }
}

/// L of A = L L^T for an m x m SPD matrix of half-bandwidth B <= 3: `rows[i][d]` is
/// L[i, i - d], with the reciprocal of the diagonal kept for the solves. Solve with the B you
/// factored with.
#[derive(Debug, Clone)]
pub(crate) struct BandCholesky<T> {
    rows: Vec<[T; WIDTH]>,
    inv_diag: Vec<T>,
}

/// Where a factorisation broke down: the row and the non-positive pivot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct NotPositiveDefinite {
    pub row: usize,
    pub pivot: f64,
}

impl<T: Real> BandCholesky<T> {
    /// Factors the m x m matrix whose entry (i, i - d), d <= B, is `entry(i, d)`.
    pub fn factor<const B: usize>(
        m: usize,
        entry: impl Fn(usize, usize) -> f64,
    ) -> Result<Self, NotPositiveDefinite> {
        const { assert!(B >= 1 && B < WIDTH) };
        let zero = T::default();
        let mut rows = vec![[zero; WIDTH]; m];
        let mut inv_diag = vec![zero; m];
        for i in 0..m {
            // L[i, j] for j = i - B ..= i; L[i, k] L[j, k] summed over k = i - B .. j.
            for d in (0..=B.min(i)).rev() {
                let j = i - d;
                let mut s = T::from(entry(i, d));
                for e in d + 1..=B.min(i) {
                    // k = i - e, so L[i, k] = rows[i][e] and L[j, k] = rows[j][e - d].
                    s = s - rows[i][e] * rows[j][e - d];
                }
                if d == 0 {
                    if !(s > zero && s.is_finite()) {
                        return Err(NotPositiveDefinite {
                            row: i,
                            pivot: s.to_f64(),
                        });
                    }
                    let root = s.sqrt();
                    rows[i][0] = root;
                    inv_diag[i] = T::from(1.0) / root;
                } else {
                    rows[i][d] = s * inv_diag[j];
                }
            }
        }
        Ok(Self { rows, inv_diag })
    }

    /// The diagonal of A^{-1}, by the Takahashi recurrence on the factor: O(m B^2), where
    /// inverting A would cost O(m^3) (the belief's prior needs the mean variance at n in
    /// the thousands). Z = A^{-1} = L^{-T} L^{-1} satisfies, for the entries within the band,
    /// Z[j, i] = (delta_ij / L[i, i] - sum_{k = i+1}^{i+B} L[k, i] Z[k, j]) / L[i, i], j >= i,
    /// computed from the last row up; only a band of Z is ever touched.
    pub fn inverse_diagonal<const B: usize>(&self) -> Vec<T> {
        let m = self.rows.len();
        let zero = T::default();
        // band[i][d] = Z[i + d, i] for d = 0..=B.
        let mut band = vec![[zero; WIDTH]; m];
        let z = |band: &[[T; WIDTH]], a: usize, b: usize| {
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            band[lo][hi - lo]
        };
        for i in (0..m).rev() {
            let reach = B.min(m - 1 - i);
            for d in (0..=reach).rev() {
                let j = i + d;
                let mut s = if d == 0 { self.inv_diag[i] } else { zero };
                for e in 1..=reach {
                    // L[i + e, i] = rows[i + e][e]
                    s = s - self.rows[i + e][e] * z(&band, i + e, j);
                }
                band[i][d] = s * self.inv_diag[i];
            }
        }
        band.iter().map(|row| row[0]).collect()
    }

    /// The matrix's size m.
    pub fn size(&self) -> usize {
        self.rows.len()
    }

    /// Solves A x = rhs in place.
    pub fn solve_in_place<const B: usize>(&self, x: &mut [T]) {
        self.solve_from::<B>(0, x);
    }

    /// Solves A x = rhs in place for a right-hand side that is zero before row `first`.
    pub fn solve_from<const B: usize>(&self, first: usize, x: &mut [T]) {
        let m = self.rows.len();
        debug_assert_eq!(x.len(), m);
        let rows = &self.rows[..m];
        let inv = &self.inv_diag[..m];
        for i in first..m {
            let mut s = x[i];
            if i >= B {
                // Full rows: a fixed-length loop the compiler unrolls.
                for e in 1..=B {
                    s = s - rows[i][e] * x[i - e];
                }
            } else {
                for e in 1..=i {
                    s = s - rows[i][e] * x[i - e];
                }
            }
            x[i] = s * inv[i];
        }
        for i in (0..m).rev() {
            let mut s = x[i];
            if i + B < m {
                for e in 1..=B {
                    s = s - rows[i + e][e] * x[i + e];
                }
            } else {
                for e in 1..m - i {
                    s = s - rows[i + e][e] * x[i + e];
                }
            }
            x[i] = s * inv[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    fn check<T: Real, const B: usize>() {
        // A diagonally dominant SPD band matrix and a dense LU reference.
        let m = 11;
        let entry = |i: usize, d: usize| match d {
            0 => 8.0 + i as f64 * 0.1,
            1 => -1.5 + 0.01 * i as f64,
            2 => 0.7,
            _ => -0.3,
        };
        let dense = DMatrix::from_fn(m, m, |i, j| {
            let (hi, lo) = if i >= j { (i, j) } else { (j, i) };
            if hi - lo <= B {
                entry(hi, hi - lo)
            } else {
                0.0
            }
        });
        let rhs = DVector::from_fn(m, |i, _| (i as f64 * 1.3).sin());
        let reference = dense.clone().lu().solve(&rhs).unwrap();
        let chol = BandCholesky::<T>::factor::<B>(m, entry).unwrap();
        let mut x: Vec<T> = rhs.iter().map(|&v| T::from(v)).collect();
        chol.solve_in_place::<B>(&mut x);
        for i in 0..m {
            assert!(
                (x[i].to_f64() - reference[i]).abs() < 1e-13,
                "B = {B}, row {i}"
            );
        }
        let mut unit = vec![T::default(); m];
        unit[4] = T::from(1.0);
        chol.solve_from::<B>(4, &mut unit);
        let column = dense.try_inverse().unwrap().column(4).clone_owned();
        for i in 0..m {
            assert!(
                (unit[i].to_f64() - column[i]).abs() < 1e-13,
                "B = {B}, unit solve row {i}"
            );
        }
    }

    #[test]
    fn agrees_with_dense_solve() {
        check::<f64, 1>();
        check::<f64, 2>();
        check::<f64, 3>();
        check::<DoubleDouble, 1>();
        check::<DoubleDouble, 3>();
    }

    fn check_inverse_diagonal<T: Real, const B: usize>() {
        for m in [1, 2, 3, 5, 12] {
            let entry = |i: usize, d: usize| match d {
                0 => 6.0 + (i as f64 * 0.7).cos(),
                1 => -1.2 + 0.05 * i as f64,
                2 => 0.4,
                _ => -0.2,
            };
            let dense = DMatrix::from_fn(m, m, |i, j| {
                let (hi, lo) = if i >= j { (i, j) } else { (j, i) };
                if hi - lo <= B {
                    entry(hi, hi - lo)
                } else {
                    0.0
                }
            });
            let reference = dense.try_inverse().unwrap();
            let got = BandCholesky::<T>::factor::<B>(m, entry)
                .unwrap()
                .inverse_diagonal::<B>();
            for i in 0..m {
                let (g, e) = (got[i].to_f64(), reference[(i, i)]);
                assert!(
                    (g - e).abs() < 1e-14 * e.abs(),
                    "B = {B}, m = {m}, row {i}: {g} vs {e}"
                );
            }
        }
    }

    /// The Takahashi diagonal against a dense inverse, every bandwidth, sizes below and above it.
    #[test]
    fn inverse_diagonal_agrees_with_dense_inverse() {
        check_inverse_diagonal::<f64, 1>();
        check_inverse_diagonal::<f64, 2>();
        check_inverse_diagonal::<f64, 3>();
        check_inverse_diagonal::<DoubleDouble, 2>();
        check_inverse_diagonal::<DoubleDouble, 3>();
    }

    #[test]
    fn reports_indefinite_matrix() {
        let err =
            BandCholesky::<f64>::factor::<1>(3, |_, d| if d == 0 { 1.0 } else { 2.0 }).unwrap_err();
        assert_eq!(err.row, 1);
        assert!(err.pivot <= 0.0);
    }
}
