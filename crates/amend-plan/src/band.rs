//! Symmetric positive definite band systems of runtime bandwidth, for the planner's
//! Gauss-Newton steps (waypoint-major variables make the Hessian block tridiagonal: bandwidth
//! 2 * dof - 1). A dense solve would cost (n dof)^3; this costs n dof (2 dof)^2.

/// A symmetric band matrix of half-bandwidth b, its lower half stored by rows in column order:
/// row i holds entries (i, i - b) ..= (i, i) at `i * (b + 1)` onwards (the first b - i slots of
/// the first rows unused). Cholesky overwrites it with L, A = L L^T; the inner products of the
/// factorisation are then dot products of contiguous slices of two rows.
#[derive(Debug, Clone)]
pub(crate) struct BandMatrix {
    m: usize,
    b: usize,
    data: Vec<f64>,
}

/// a . b with four partial sums, so that the loop vectorises (a strict left-to-right sum
/// would not).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

impl BandMatrix {
    /// The m x m zero matrix of half-bandwidth b.
    pub fn zeros(m: usize, b: usize) -> Self {
        Self {
            m,
            b,
            data: vec![0.0; m * (b + 1)],
        }
    }

    /// Where entry (i, k), k <= i <= k + b, lives.
    fn at(&self, i: usize, k: usize) -> usize {
        i * (self.b + 1) + k + self.b - i
    }

    /// Sets every entry to 0.
    pub fn clear(&mut self) {
        self.data.fill(0.0);
    }

    /// Adds `v` to entry (i, j) and, by symmetry, (j, i). Requires |i - j| <= b.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (hi, lo) = if i >= j { (i, j) } else { (j, i) };
        debug_assert!(
            hi - lo <= self.b,
            "({i}, {j}) is outside the band {}",
            self.b
        );
        let k = self.at(hi, lo);
        self.data[k] += v;
    }

    /// Entry (i, j), zero outside the band.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (hi, lo) = if i >= j { (i, j) } else { (j, i) };
        if hi - lo > self.b {
            0.0
        } else {
            self.data[self.at(hi, lo)]
        }
    }

    /// Replaces row and column `i` by those of the identity (pins variable i).
    pub fn pin(&mut self, i: usize) {
        for k in i.saturating_sub(self.b)..i {
            let at = self.at(i, k);
            self.data[at] = 0.0;
        }
        for r in i + 1..self.m.min(i + self.b + 1) {
            let at = self.at(r, i);
            self.data[at] = 0.0;
        }
        let at = self.at(i, i);
        self.data[at] = 1.0;
    }

    /// Factors in place, A = L L^T. Fails with the row of a non-positive pivot.
    pub fn factor(&mut self) -> Result<(), usize> {
        let (m, b) = (self.m, self.b);
        let w = b + 1;
        for i in 0..m {
            let k0 = i.saturating_sub(b);
            for j in k0..=i {
                // L[i, k] for k in k0..j, and L[j, k] for the same k: contiguous in both rows.
                let (row_i, row_j) = (i * w + b - i, j * w + b - j);
                let s = self.data[row_i + j]
                    - dot(
                        &self.data[row_i + k0..row_i + j],
                        &self.data[row_j + k0..row_j + j],
                    );
                if i == j {
                    if !(s > 0.0 && s.is_finite()) {
                        return Err(i);
                    }
                    self.data[row_i + i] = s.sqrt();
                } else {
                    self.data[row_i + j] = s / self.data[row_j + j];
                }
            }
        }
        Ok(())
    }

    /// Solves A x = rhs in place after [`BandMatrix::factor`].
    pub fn solve(&self, x: &mut [f64]) {
        let (m, b) = (self.m, self.b);
        let w = b + 1;
        for i in 0..m {
            let k0 = i.saturating_sub(b);
            let row = i * w + b - i;
            x[i] = (x[i] - dot(&self.data[row + k0..row + i], &x[k0..i])) / self.data[row + i];
        }
        for i in (0..m).rev() {
            let below = i + 1..m.min(i + w);
            let s: f64 = below
                .clone()
                .map(|k| self.data[self.at(k, i)])
                .zip(&x[below])
                .map(|(l, v)| l * v)
                .sum();
            x[i] = (x[i] - s) / self.data[self.at(i, i)];
        }
    }

    /// y = A x (before factoring).
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        for i in 0..self.m {
            y[i] += self.data[self.at(i, i)] * x[i];
            for k in i.saturating_sub(self.b)..i {
                let a = self.data[self.at(i, k)];
                y[i] += a * x[k];
                y[k] += a * x[i];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn agrees_with_dense_cholesky() {
        let (m, b) = (17, 5);
        let mut band = BandMatrix::zeros(m, b);
        for i in 0..m {
            band.add(i, i, 10.0 + i as f64);
            for d in 1..=b.min(i) {
                band.add(i, i - d, ((i * 7 + d * 3) % 5) as f64 * 0.3 - 0.6);
            }
        }
        band.pin(4);
        let dense = DMatrix::from_fn(m, m, |i, j| band.get(i, j));
        let rhs = DVector::from_fn(m, |i, _| (i as f64).cos());
        let mut y = vec![0.0; m];
        band.multiply(rhs.as_slice(), &mut y);
        let reference_y = &dense * &rhs;
        let reference = dense.cholesky().unwrap().solve(&rhs);
        band.factor().unwrap();
        let mut x = rhs.as_slice().to_vec();
        band.solve(&mut x);
        for i in 0..m {
            assert!((x[i] - reference[i]).abs() < 1e-12, "row {i}");
            assert!((y[i] - reference_y[i]).abs() < 1e-12, "product row {i}");
        }
        assert_eq!(
            reference[4], rhs[4],
            "a pinned variable solves to its right-hand side"
        );
    }

    #[test]
    fn reports_indefinite() {
        let mut band = BandMatrix::zeros(2, 1);
        band.add(0, 0, 1.0);
        band.add(1, 1, 1.0);
        band.add(1, 0, 3.0);
        assert_eq!(band.factor(), Err(1));
    }
}
