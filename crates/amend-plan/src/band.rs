//! Symmetric positive definite band systems of runtime bandwidth, for the planner's
//! Gauss-Newton steps (waypoint-major variables make the Hessian block tridiagonal: bandwidth
//! 2 * dof - 1). A dense solve would cost (n dof)^3; this costs n dof (2 dof)^2.

/// A symmetric band matrix (lower half stored by rows: entry (i, i - d) at `i * (b + 1) + d`),
/// factored in place by Cholesky.
#[derive(Debug, Clone)]
pub(crate) struct BandMatrix {
    m: usize,
    b: usize,
    data: Vec<f64>,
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
        self.data[hi * (self.b + 1) + (hi - lo)] += v;
    }

    /// Entry (i, j), zero outside the band.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (hi, lo) = if i >= j { (i, j) } else { (j, i) };
        if hi - lo > self.b {
            0.0
        } else {
            self.data[hi * (self.b + 1) + (hi - lo)]
        }
    }

    /// Replaces row and column `i` by those of the identity (pins variable i).
    pub fn pin(&mut self, i: usize) {
        let w = self.b + 1;
        for d in 0..=self.b.min(i) {
            self.data[i * w + d] = 0.0;
        }
        for k in i + 1..self.m.min(i + w) {
            self.data[k * w + (k - i)] = 0.0;
        }
        self.data[i * w] = 1.0;
    }

    /// Factors in place, A = L L^T. Fails with the row of a non-positive pivot.
    pub fn factor(&mut self) -> Result<(), usize> {
        let (m, b, w) = (self.m, self.b, self.b + 1);
        let l = &mut self.data;
        for i in 0..m {
            let first = i.saturating_sub(b);
            for j in first..=i {
                let mut s = l[i * w + (i - j)];
                let k0 = first.max(j.saturating_sub(b));
                for k in k0..j {
                    s -= l[i * w + (i - k)] * l[j * w + (j - k)];
                }
                if i == j {
                    if !(s > 0.0 && s.is_finite()) {
                        return Err(i);
                    }
                    l[i * w] = s.sqrt();
                } else {
                    l[i * w + (i - j)] = s / l[j * w];
                }
            }
        }
        Ok(())
    }

    /// Solves A x = rhs in place after [`BandMatrix::factor`].
    pub fn solve(&self, x: &mut [f64]) {
        let (m, b, w) = (self.m, self.b, self.b + 1);
        let l = &self.data;
        for i in 0..m {
            let mut s = x[i];
            for k in i.saturating_sub(b)..i {
                s -= l[i * w + (i - k)] * x[k];
            }
            x[i] = s / l[i * w];
        }
        for i in (0..m).rev() {
            let mut s = x[i];
            for k in i + 1..m.min(i + w) {
                s -= l[k * w + (k - i)] * x[k];
            }
            x[i] = s / l[i * w];
        }
    }

    /// y = A x (before factoring).
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        let (m, b, w) = (self.m, self.b, self.b + 1);
        y.fill(0.0);
        for i in 0..m {
            y[i] += self.data[i * w] * x[i];
            for d in 1..=b.min(i) {
                let a = self.data[i * w + d];
                y[i] += a * x[i - d];
                y[i - d] += a * x[i];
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
