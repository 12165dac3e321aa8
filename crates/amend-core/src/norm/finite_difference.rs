//! Finite-difference inner products: A = D_k^T D_k with zero ghost points, so that
//! xi^T A xi is the sum of squared k-th differences of a trajectory padded with zeros.
//!
//! k = 1 is the paper's matrix (2 on the diagonal, -1 beside it), whose inverse propagates a
//! correction linearly (the "tent"); k = 2 and k = 3 propagate it with smoother, wider shapes.
//! A is banded (half-bandwidth k), and so is every principal submatrix, which is all that
//! extrapolation needs:
//!
//! - one correction at c (the hot path): with M = A[I, I] over the interior I (1..T-1, or 1..T
//!   with a free goal), the influence is the column of the interior Green's function
//!   M^{-1} e_c scaled to 1 at c. M depends only on n, so M^{-1} is computed once per
//!   (order, n, goal) and thread, and each correction then costs O(n);
//! - several corrections, or more than [`MAX_CACHED`] waypoints: one band Cholesky of A[F, F]
//!   over the free waypoints F and one band solve per correction, A[F, F] p_F = -A[F, c].
//!
//! A is the square of D_k, so solving with it loses about 2k log10(n) digits. Orders 2 and 3
//! therefore factor and solve in double-double arithmetic (about 32 digits), which keeps the
//! answer accurate to f64 rounding up to about a thousand waypoints; order 1 is well enough
//! conditioned for f64. The cached Green's functions are always built in double-double.
//!
//! With a free goal the zero ghost points lie past the goal, so the goal's motion is damped
//! towards them (velocity: the far side of the tent ramps down to index n, not to T).

use std::cell::RefCell;
use std::rc::Rc;

use nalgebra::DMatrix;

use super::{DenseForm, InnerProduct};
use crate::banded::{BandCholesky, Real};
use crate::constraints::{Constraints, Goal};
use crate::double_double::DoubleDouble;
use crate::error::{Error, Result};

/// The finite-difference norm of order 1 (velocity), 2 (acceleration) or 3 (jerk).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FiniteDifference {
    order: usize,
}

/// The entries A[i, i + d] for d = 0..=k: with zero ghost points A is Toeplitz, its diagonals
/// the coefficients of (1 - z)^k (1 - 1/z)^k.
const DIAGONALS: [&[f64]; 3] = [&[2.0, -1.0], &[6.0, -4.0, 1.0], &[20.0, -15.0, 6.0, -1.0]];

/// The difference stencils of D_k (binomial coefficients with alternating sign).
const STENCILS: [&[f64]; 3] = [&[-1.0, 1.0], &[1.0, -2.0, 1.0], &[-1.0, 3.0, -3.0, 1.0]];

/// The largest interior whose Green's function is cached (8 MB of f64 at this size).
pub const MAX_CACHED: usize = 1024;

/// Green's functions kept per thread.
const CACHE_SLOTS: usize = 4;

type GreenKey = (usize, usize, Goal);

/// M^{-1} for one (order, n, goal), column-major, `size` x `size`.
#[derive(Debug)]
struct Green {
    size: usize,
    g: Vec<f64>,
}

thread_local! {
    static GREEN: RefCell<Vec<(GreenKey, Rc<Green>)>> = const { RefCell::new(Vec::new()) };
}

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

    fn entry(&self, gap: usize) -> f64 {
        self.diagonals().get(gap).copied().unwrap_or(0.0)
    }

    /// A[i, i + d], the same on every row (zero ghost points): what a band factor of any
    /// principal block of consecutive waypoints is built from.
    pub(crate) fn band_entry(&self, d: usize) -> f64 {
        self.entry(d)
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

    fn factorisation_failed(&self, constraints: &Constraints, row: usize, pivot: f64) -> Error {
        Error::FactorisationFailed {
            norm: self.label(),
            indices: constraints.fixed().to_vec(),
            row,
            pivot,
        }
    }

    /// M^{-1} for the interior I = 1..=size, in arithmetic T, rounded to f64.
    fn green_matrix<T: Real, const K: usize>(&self, size: usize) -> Option<Green> {
        let factor = BandCholesky::<T>::factor::<K>(size, |_, d| self.entry(d)).ok()?;
        let mut g = vec![0.0; size * size];
        let mut x = vec![T::default(); size];
        for j in 0..size {
            x.fill(T::default());
            x[j] = T::from(1.0);
            factor.solve_from::<K>(j, &mut x);
            for (out, v) in g[j * size..(j + 1) * size].iter_mut().zip(&x) {
                *out = v.to_f64();
            }
        }
        Some(Green { size, g })
    }

    /// The cached Green's function of the interior for these constraints' n and goal.
    fn green<const K: usize>(&self, constraints: &Constraints) -> Result<Rc<Green>> {
        let n = constraints.n();
        let goal = constraints.goal();
        let key = (self.order, n, goal);
        if let Some(found) = GREEN.with_borrow(|cache| {
            cache
                .iter()
                .find(|(k, _)| *k == key)
                .map(|(_, g)| Rc::clone(g))
        }) {
            return Ok(found);
        }
        let size = match goal {
            Goal::Fixed => n - 2,
            Goal::Free => n - 1,
        };
        // Built once, so always in double-double: f64 would cost velocity a few digits at large n.
        let green = self
            .green_matrix::<DoubleDouble, K>(size)
            .ok_or_else(|| self.factorisation_failed(constraints, 1, f64::NAN))?;
        let green = Rc::new(green);
        GREEN.with_borrow_mut(|cache| {
            if cache.len() == CACHE_SLOTS {
                cache.remove(0);
            }
            cache.push((key, Rc::clone(&green)));
        });
        Ok(green)
    }

    /// One correction: the interior Green's function column at c, scaled to 1 at c.
    fn influence_single<const K: usize>(&self, constraints: &Constraints) -> Result<DMatrix<f64>> {
        let n = constraints.n();
        let c = constraints.corrected()[0];
        let green = self.green::<K>(constraints)?;
        let m = green.size;
        let column = &green.g[(c - 1) * m..c * m];
        let scale = 1.0 / column[c - 1];
        let mut p = DMatrix::zeros(n, 1);
        for (out, g) in p.as_mut_slice()[1..=m].iter_mut().zip(column) {
            *out = g * scale;
        }
        p[c] = 1.0;
        Ok(p)
    }

    /// A[F, F] p_F = -A[F, c] for every corrected c, by one band Cholesky of A[F, F] in T.
    fn influence_eliminated<T: Real, const K: usize>(
        &self,
        constraints: &Constraints,
    ) -> Result<DMatrix<f64>> {
        let free: Vec<usize> = constraints.free().collect();
        let chol =
            BandCholesky::<T>::factor::<K>(free.len(), |i, d| self.entry(free[i] - free[i - d]))
                .map_err(|e| self.factorisation_failed(constraints, free[e.row], e.pivot))?;

        let n = constraints.n();
        let corrected = constraints.corrected();
        let mut p = DMatrix::zeros(n, corrected.len());
        let mut x = vec![T::default(); free.len()];
        for (j, &c) in corrected.iter().enumerate() {
            // Only free waypoints within K of c see the correction directly.
            for (xi, &f) in x.iter_mut().zip(&free) {
                *xi = T::from(-self.entry(f.abs_diff(c)));
            }
            chol.solve_in_place::<K>(&mut x);
            let column = &mut p.as_mut_slice()[j * n..(j + 1) * n];
            for (&f, &v) in free.iter().zip(&x) {
                column[f] = v.to_f64();
            }
            column[c] = 1.0;
        }
        Ok(p)
    }

    fn influence_of_order<const K: usize>(
        &self,
        constraints: &Constraints,
    ) -> Result<DMatrix<f64>> {
        let interior = constraints.n() - 1;
        if constraints.corrected().len() == 1 && interior <= MAX_CACHED {
            self.influence_single::<K>(constraints)
        } else if K == 1 {
            self.influence_eliminated::<f64, K>(constraints)
        } else {
            self.influence_eliminated::<DoubleDouble, K>(constraints)
        }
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
        match self.order {
            1 => self.influence_of_order::<1>(constraints),
            2 => self.influence_of_order::<2>(constraints),
            _ => self.influence_of_order::<3>(constraints),
        }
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
                    assert_eq!(
                        a[(i, j)],
                        norm.entry(i.abs_diff(j)),
                        "order {order}, A[{i}, {j}]"
                    );
                }
            }
        }
    }

    /// The two exact paths (Green's function column, elimination over F) give one answer, and
    /// double-double elimination agrees with f64 where f64 is accurate.
    #[test]
    fn single_correction_paths_agree() {
        fn paths<const K: usize>(norm: &FiniteDifference, c: &Constraints) -> [DMatrix<f64>; 3] {
            [
                norm.influence_single::<K>(c).unwrap(),
                norm.influence_eliminated::<DoubleDouble, K>(c).unwrap(),
                norm.influence_eliminated::<f64, K>(c).unwrap(),
            ]
        }
        for order in 1..=3 {
            let norm = FiniteDifference::new(order).unwrap();
            for n in [3, 4, 9, 41, 201] {
                for goal in [Goal::Fixed, Goal::Free] {
                    let last = if goal == Goal::Fixed { n - 2 } else { n - 1 };
                    for c in [1, n / 2, last] {
                        let constraints = Constraints::new(n, &[c], goal).unwrap();
                        let [single, extended, plain] = match order {
                            1 => paths::<1>(&norm, &constraints),
                            2 => paths::<2>(&norm, &constraints),
                            _ => paths::<3>(&norm, &constraints),
                        };
                        let diff = (&single - &extended).amax() / extended.amax().max(1.0);
                        assert!(
                            diff <= 1e-12,
                            "order {order}, n {n}, {goal:?}, c {c}: {diff:e}"
                        );
                        if n <= 41 {
                            let diff = (&plain - &extended).amax();
                            assert!(
                                diff <= 1e-9,
                                "f64, order {order}, n {n}, {goal:?}, c {c}: {diff:e}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn refuses_other_orders() {
        for order in [0, 4] {
            let err = FiniteDifference::new(order).unwrap_err().to_string();
            assert!(
                err.contains(&format!("order {order} is not supported")),
                "{err}"
            );
        }
    }
}
