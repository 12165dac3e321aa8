//! A candidate norm read as a Gaussian-process prior over the person's deviation from the
//! robot's trajectory: K = A^{-1} conditioned on the pinned start (and goal), with zero rows
//! and columns there. The belief never needs K whole, only its columns at the corrected
//! waypoints and its mean variance over the free waypoints, and each norm gives those without
//! n x n storage:
//!
//! - Euclidean: K is the identity on the free waypoints;
//! - finite differences: K = (A[F, F])^{-1} with A[F, F] banded, so a column is one band solve
//!   and the diagonal comes from the Takahashi recurrence on the band Cholesky factor, O(n)
//!   each (in double-double for orders 2 and 3, as the extrapolation does);
//! - kernels: K = G[F, F] - G[F, E] G[E, E]^{-1} G[E, F] entry by entry, with E the one or two
//!   pinned ends;
//! - a custom metric, given dense by its user, is inverted densely.
//!
//! So a belief at n = 2,000 costs what its corrections cost, not n^3 (`amend bench adaptive`).

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};

use crate::banded::{BandCholesky, Real};
use crate::constraints::Goal;
use crate::double_double::DoubleDouble;
use crate::error::{Error, Result};
use crate::norm::{DenseForm, InnerProduct, Kernel, Norm, Rbf};

/// The smallest mean variance of a kernel given the pinned ends, as a share of the kernel's
/// own variance, that is computed to better than about 1e-7.
const MIN_CONDITIONED_VARIANCE: f64 = 1e-9;

/// K for one candidate at one length and goal rule.
#[derive(Debug, Clone)]
pub(crate) struct Prior {
    n: usize,
    /// The first free waypoint is 1; the last is n - 2 (fixed goal) or n - 1 (free goal).
    free: usize,
    form: Form,
    /// mean(diag K[F, F]), the scale the belief measures K in.
    scale: f64,
    /// Columns of K already computed ([`Prior::remember`]): a belief asks for the same
    /// corrected waypoints at every later correction.
    known: BTreeMap<usize, Vec<f64>>,
}

#[derive(Debug, Clone)]
enum Form {
    Identity,
    Velocity(BandCholesky<f64>),
    Acceleration(BandCholesky<DoubleDouble>),
    Jerk(BandCholesky<DoubleDouble>),
    /// A kernel G with the pinned ends E and G[E, E]^{-1}.
    Kernel {
        g: KernelSource,
        ends: Vec<usize>,
        g_ee_inverse: DMatrix<f64>,
    },
    Dense(DMatrix<f64>),
}

#[derive(Debug, Clone)]
enum KernelSource {
    Rbf(Rbf),
    Custom(std::sync::Arc<crate::norm::CustomKernel>),
}

impl KernelSource {
    fn entry(&self, i: usize, j: usize) -> f64 {
        match self {
            KernelSource::Rbf(g) => g.entry(i, j),
            KernelSource::Custom(g) => g.entry(i, j),
        }
    }
    fn add_column(&self, j: usize, w: f64, out: &mut [f64]) {
        match self {
            KernelSource::Rbf(g) => g.add_column(j, w, out),
            KernelSource::Custom(g) => g.add_column(j, w, out),
        }
    }
}

impl Prior {
    /// The prior of `norm` for trajectories of `n` waypoints under `goal`.
    pub fn new(norm: &Norm, n: usize, goal: Goal) -> Result<Self> {
        let free = match goal {
            Goal::Fixed => n.saturating_sub(2),
            Goal::Free => n.saturating_sub(1),
        };
        let ends: Vec<usize> = match goal {
            Goal::Fixed => vec![0, n - 1],
            Goal::Free => vec![0],
        };
        let singular = |row: usize, pivot: f64| Error::FactorisationFailed {
            norm: norm.to_string(),
            indices: ends.clone(),
            row,
            pivot,
        };
        let form = match norm {
            Norm::Euclidean(_) => Form::Identity,
            Norm::FiniteDifference(fd) => {
                let entry = |_: usize, d: usize| fd.band_entry(d);
                let err = |e: crate::banded::NotPositiveDefinite| singular(e.row + 1, e.pivot);
                match fd.order() {
                    1 => Form::Velocity(BandCholesky::factor::<1>(free, entry).map_err(err)?),
                    2 => Form::Acceleration(BandCholesky::factor::<2>(free, entry).map_err(err)?),
                    _ => Form::Jerk(BandCholesky::factor::<3>(free, entry).map_err(err)?),
                }
            }
            Norm::Rbf(_) | Norm::RbfFraction(_) | Norm::CustomKernel(_) => {
                let g = match norm {
                    Norm::Rbf(g) => KernelSource::Rbf(g.clone()),
                    Norm::RbfFraction(f) => KernelSource::Rbf(f.at(n)?),
                    Norm::CustomKernel(g) => {
                        norm.dense(n)?; // refuses a kernel of another size
                        KernelSource::Custom(std::sync::Arc::clone(g))
                    }
                    _ => unreachable!(),
                };
                let g_ee =
                    DMatrix::from_fn(ends.len(), ends.len(), |a, b| g.entry(ends[a], ends[b]));
                let norm1 = |m: &DMatrix<f64>| {
                    m.column_iter()
                        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
                        .fold(0.0, f64::max)
                };
                let g_ee_inverse = g_ee
                    .clone()
                    .cholesky()
                    .ok_or_else(|| singular(0, f64::NAN))?
                    .inverse();
                // The ends must be told apart, as the extrapolation requires of every pinned
                // set (the same limit); otherwise K is rounding.
                let condition = norm1(&g_ee) * norm1(&g_ee_inverse);
                if condition.is_nan() || condition > 1e6 {
                    return Err(Error::IllConditionedKernel {
                        norm: norm.to_string(),
                        indices: ends,
                        condition,
                        limit: 1e6,
                        hint: format!(
                            "the kernel is too wide for {n} waypoints: it cannot tell the \
                             pinned ends apart; use a narrower width"
                        ),
                    });
                }
                Form::Kernel {
                    g,
                    ends: ends.clone(),
                    g_ee_inverse,
                }
            }
            Norm::CustomMetric(_) => {
                let DenseForm::Metric(a) = norm.dense(n)? else {
                    unreachable!("a custom metric is a metric")
                };
                let k_free = DMatrix::from_fn(free, free, |i, j| a[(i + 1, j + 1)])
                    .cholesky()
                    .ok_or_else(|| singular(0, f64::NAN))?
                    .inverse();
                Form::Dense(k_free)
            }
        };
        let mut prior = Self {
            n,
            free,
            form,
            scale: 1.0,
            known: BTreeMap::new(),
        };
        let variances = prior.variances();
        prior.scale = variances.iter().sum::<f64>() / variances.len().max(1) as f64;
        // A kernel's variance given the ends is a difference of nearly equal numbers; when it
        // is below 1e-9 of the kernel's own, rounding is most of it (rbf:1e5 at n = 21 reads
        // a plateau of rounding): refused, as the extrapolation refuses such a system.
        if let Form::Kernel { g, .. } = &prior.form {
            let own = (1..=free).map(|i| g.entry(i, i)).fold(0.0f64, f64::max);
            if prior.scale.is_nan() || prior.scale <= MIN_CONDITIONED_VARIANCE * own {
                return Err(Error::IllConditionedKernel {
                    norm: norm.to_string(),
                    indices: ends,
                    condition: own / prior.scale.abs(),
                    limit: 1.0 / MIN_CONDITIONED_VARIANCE,
                    hint: format!(
                        "the kernel is too wide for {n} waypoints: given the pinned ends, its \
                         variance is lost to rounding; use a narrower width"
                    ),
                });
            }
        }
        Ok(prior)
    }

    /// Whether `other` is the same prior (the same K to 1e-12 of its size), compared on the
    /// scale and on K's columns at the first, middle and last free waypoints: two names of one
    /// inner product at this length, which no evidence could separate.
    pub fn same_as(&self, other: &Prior) -> bool {
        if (self.n, self.free) != (other.n, other.free) || self.free == 0 {
            return false;
        }
        let close = |a: f64, b: f64, size: f64| (a - b).abs() <= 1e-12 * size;
        if !close(
            self.scale,
            other.scale,
            self.scale.abs().max(other.scale.abs()),
        ) {
            return false;
        }
        let at = [1, self.free.div_ceil(2), self.free];
        let (a, b) = (self.columns(&at), other.columns(&at));
        let size = a.abs().max().max(b.abs().max());
        a.iter().zip(b.iter()).all(|(x, y)| close(*x, *y, size))
    }

    /// mean(diag K[F, F]).
    pub fn scale(&self) -> f64 {
        self.scale
    }

    fn is_free(&self, i: usize) -> bool {
        (1..=self.free).contains(&i)
    }

    /// diag K[F, F], waypoints 1..=free.
    fn variances(&self) -> Vec<f64> {
        fn diagonal<T: Real, const B: usize>(f: &BandCholesky<T>) -> Vec<f64> {
            f.inverse_diagonal::<B>()
                .iter()
                .map(|v| v.to_f64())
                .collect()
        }
        match &self.form {
            Form::Identity => vec![1.0; self.free],
            Form::Velocity(f) => diagonal::<_, 1>(f),
            Form::Acceleration(f) => diagonal::<_, 2>(f),
            Form::Jerk(f) => diagonal::<_, 3>(f),
            Form::Kernel {
                g,
                ends,
                g_ee_inverse,
            } => (1..=self.free)
                .map(|i| {
                    let g_ie = DVector::from_fn(ends.len(), |a, _| g.entry(i, ends[a]));
                    g.entry(i, i) - g_ie.dot(&(g_ee_inverse * &g_ie))
                })
                .collect(),
            Form::Dense(k) => k.diagonal().iter().copied().collect(),
        }
    }

    /// Computes and keeps the columns of `cols` not yet known.
    pub fn remember(&mut self, cols: &[usize]) {
        for &c in cols {
            if !self.known.contains_key(&c) {
                let mut column = vec![0.0; self.n];
                self.column_into(c, &mut column);
                self.known.insert(c, column);
            }
        }
    }

    /// K[:, cols] (n x cols.len()), every column a free waypoint's.
    pub fn columns(&self, cols: &[usize]) -> DMatrix<f64> {
        debug_assert!(cols.iter().all(|&c| self.is_free(c)));
        let n = self.n;
        let mut out = DMatrix::zeros(n, cols.len());
        for (k, &c) in cols.iter().enumerate() {
            let column = &mut out.as_mut_slice()[k * n..(k + 1) * n];
            match self.known.get(&c) {
                Some(known) => column.copy_from_slice(known),
                None => self.column_into(c, column),
            }
        }
        out
    }

    /// K[:, c] into `column` (zeros on entry).
    fn column_into(&self, c: usize, column: &mut [f64]) {
        {
            match &self.form {
                Form::Identity => column[c] = 1.0,
                Form::Velocity(f) => band_column::<_, 1>(f, c, column),
                Form::Acceleration(f) => band_column::<_, 2>(f, c, column),
                Form::Jerk(f) => band_column::<_, 3>(f, c, column),
                Form::Kernel {
                    g,
                    ends,
                    g_ee_inverse,
                } => {
                    g.add_column(c, 1.0, column);
                    let g_ec = DVector::from_fn(ends.len(), |a, _| g.entry(ends[a], c));
                    let w = g_ee_inverse * g_ec;
                    for (&e, &w) in ends.iter().zip(w.iter()) {
                        g.add_column(e, -w, column);
                    }
                    // The pinned ends are exactly 0 (the subtraction leaves rounding there),
                    // and so is everything past a free goal's ghost.
                    for (t, v) in column.iter_mut().enumerate() {
                        if !self.is_free(t) {
                            *v = 0.0;
                        }
                    }
                }
                Form::Dense(k_free) => {
                    for (i, v) in k_free.column(c - 1).iter().enumerate() {
                        column[i + 1] = *v;
                    }
                }
            }
        }
    }
}

/// Column c of (A[F, F])^{-1} placed at waypoints 1..=free of `out`.
fn band_column<T: Real, const B: usize>(f: &BandCholesky<T>, c: usize, out: &mut [f64]) {
    let size = f.size();
    let mut x = vec![T::default(); size];
    x[c - 1] = T::from(1.0);
    f.solve_from::<B>(c - 1, &mut x);
    for (o, v) in out[1..=size].iter_mut().zip(&x) {
        *o = v.to_f64();
    }
}

/// K by dense linear algebra (the way the belief computed it before this module), for the
/// tests of this module and of the belief.
#[cfg(test)]
pub(crate) fn dense_k(norm: &Norm, n: usize, goal: Goal) -> DMatrix<f64> {
    let free: Vec<usize> = match goal {
        Goal::Fixed => (1..n - 1).collect(),
        Goal::Free => (1..n).collect(),
    };
    let ends: Vec<usize> = match goal {
        Goal::Fixed => vec![0, n - 1],
        Goal::Free => vec![0],
    };
    let pick = |m: &DMatrix<f64>, r: &[usize], c: &[usize]| {
        DMatrix::from_fn(r.len(), c.len(), |i, j| m[(r[i], c[j])])
    };
    let k_free = match norm.dense(n).unwrap() {
        DenseForm::Metric(a) => pick(&a, &free, &free).try_inverse().unwrap(),
        DenseForm::Kernel(g) => {
            let g_fe = pick(&g, &free, &ends);
            pick(&g, &free, &free)
                - &g_fe * pick(&g, &ends, &ends).try_inverse().unwrap() * g_fe.transpose()
        }
    };
    let mut k = DMatrix::zeros(n, n);
    for (a, &i) in free.iter().enumerate() {
        for (b, &j) in free.iter().enumerate() {
            k[(i, j)] = k_free[(a, b)];
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kind of norm, both goal rules: the columns and the scale equal the dense K's.
    #[test]
    fn prior_equals_the_dense_covariance() {
        let custom_kernel: Norm = Norm::CustomKernel(std::sync::Arc::new(
            crate::norm::CustomKernel::from_rows(
                (0..12)
                    .map(|i| {
                        (0..12)
                            .map(|j| (-(i as f64 - j as f64).abs() / 2.0).exp())
                            .collect()
                    })
                    .collect(),
            )
            .unwrap(),
        ));
        let custom_metric: Norm = Norm::CustomMetric(std::sync::Arc::new(
            crate::norm::CustomMetric::from_rows(
                (0..12usize)
                    .map(|i| {
                        (0..12)
                            .map(|j: usize| match j.abs_diff(i) {
                                0 => 3.0,
                                1 => -1.0,
                                _ => 0.0,
                            })
                            .collect()
                    })
                    .collect(),
            )
            .unwrap(),
        ));
        let norms = [
            Norm::euclidean(),
            Norm::velocity(),
            "acceleration".parse().unwrap(),
            "jerk".parse().unwrap(),
            Norm::rbf(2.5).unwrap(),
            "rbf:20%".parse().unwrap(),
            custom_kernel,
            custom_metric,
        ];
        for norm in &norms {
            for goal in [Goal::Fixed, Goal::Free] {
                let n = 12;
                let dense = dense_k(norm, n, goal);
                let prior = Prior::new(norm, n, goal).unwrap();
                let free: Vec<usize> = (1..=prior.free).collect();
                let columns = prior.columns(&free);
                let big = dense.abs().max();
                for (b, &c) in free.iter().enumerate() {
                    for t in 0..n {
                        let (g, e) = (columns[(t, b)], dense[(t, c)]);
                        assert!(
                            (g - e).abs() <= 1e-12 * big,
                            "{norm} {goal:?} K[{t}, {c}]: {g} vs {e}"
                        );
                    }
                }
                let mean = free.iter().map(|&i| dense[(i, i)]).sum::<f64>() / free.len() as f64;
                assert!(
                    (prior.scale() - mean).abs() <= 1e-12 * mean,
                    "{norm} {goal:?}: {} vs {mean}",
                    prior.scale()
                );
            }
        }
    }
}
