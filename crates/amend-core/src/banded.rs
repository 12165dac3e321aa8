//! Cholesky factorisation and solves for symmetric positive definite band matrices.
//!
//! nalgebra has no band solver and a general sparse one costs more in set-up than the whole
//! solve at the sizes we meet (n <= a few hundred, bandwidth <= 3); `amend bench extrapolate`
//! measures this path against a dense baseline.

/// L of A = L L^T for an m x m SPD matrix of half-bandwidth b, stored by rows:
/// `l[i * (b + 1) + d]` is L[i, i - d].
#[derive(Debug, Clone)]
pub(crate) struct BandCholesky {
    m: usize,
    b: usize,
    l: Vec<f64>,
    inv_diag: Vec<f64>,
}

/// Where a factorisation broke down: the row and the non-positive pivot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct NotPositiveDefinite {
    pub row: usize,
    pub pivot: f64,
}

impl BandCholesky {
    /// Factors the m x m matrix whose entry (i, i - d), d <= b, is `entry(i, d)`.
    pub fn factor(
        m: usize,
        b: usize,
        entry: impl Fn(usize, usize) -> f64,
    ) -> Result<Self, NotPositiveDefinite> {
        let w = b + 1;
        let mut l = vec![0.0; m * w];
        let mut inv_diag = vec![0.0; m];
        for i in 0..m {
            let first = i.saturating_sub(b);
            for j in first..=i {
                let d = i - j;
                let mut s = entry(i, d);
                for k in first..j {
                    s -= l[i * w + (i - k)] * l[j * w + (j - k)];
                }
                if d == 0 {
                    if !(s > 0.0) || !s.is_finite() {
                        return Err(NotPositiveDefinite { row: i, pivot: s });
                    }
                    let root = s.sqrt();
                    l[i * w] = root;
                    inv_diag[i] = 1.0 / root;
                } else {
                    l[i * w + d] = s * inv_diag[j];
                }
            }
        }
        Ok(Self { m, b, l, inv_diag })
    }

    /// Solves A x = rhs in place.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        debug_assert_eq!(x.len(), self.m);
        let w = self.b + 1;
        for i in 0..self.m {
            let mut s = x[i];
            for k in i.saturating_sub(self.b)..i {
                s -= self.l[i * w + (i - k)] * x[k];
            }
            x[i] = s * self.inv_diag[i];
        }
        for i in (0..self.m).rev() {
            let mut s = x[i];
            for k in i + 1..self.m.min(i + w) {
                s -= self.l[k * w + (k - i)] * x[k];
            }
            x[i] = s * self.inv_diag[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn agrees_with_dense_solve() {
        // A pentadiagonal SPD matrix (diagonally dominant) and a dense LU reference.
        let m = 9;
        let b = 2;
        let entry = |i: usize, d: usize| match d {
            0 => 6.0 + i as f64 * 0.1,
            1 => -1.5 + 0.01 * i as f64,
            _ => 0.7,
        };
        let dense = DMatrix::from_fn(m, m, |i, j| {
            let (hi, lo) = if i >= j { (i, j) } else { (j, i) };
            if hi - lo <= b { entry(hi, hi - lo) } else { 0.0 }
        });
        let rhs = DVector::from_fn(m, |i, _| (i as f64 * 1.3).sin());
        let reference = dense.clone().lu().solve(&rhs).unwrap();
        let chol = BandCholesky::factor(m, b, entry).unwrap();
        let mut x = rhs.as_slice().to_vec();
        chol.solve_in_place(&mut x);
        for i in 0..m {
            assert!((x[i] - reference[i]).abs() < 1e-13, "row {i}");
        }
    }

    #[test]
    fn reports_indefinite_matrix() {
        let err = BandCholesky::factor(3, 1, |_, d| if d == 0 { 1.0 } else { 2.0 }).unwrap_err();
        assert_eq!(err.row, 1);
        assert!(err.pivot <= 0.0);
    }
}
