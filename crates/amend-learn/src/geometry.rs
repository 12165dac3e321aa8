//! The geometry of a correction in the norm's inner product, for the learners that weigh how
//! well the features explain it (`confidence`): the squared
//! size of the deformation, D = sum_j ||xibar_j - xi_j||_A^2, and each feature's dual gradient
//! norm, s_k^2 = sum_j g_kj^T A^{-1} g_kj, both on the deformations that keep the start and
//! goal fixed (docs/LEARNERS.md).
//!
//! Metric norms (Euclidean, finite differences, custom A) give A: D directly, s_k through a
//! Cholesky solve with A restricted to the interior. Kernel norms (Gaussian, custom G) give
//! G = A^{-1}, whose A is too ill-conditioned to form: D comes from the pinned set S of the
//! extrapolation, D = sum_j r_j^T G[S, S]^{-1} r_j with r the pinned residual, and s_k from the
//! kernel of the interior given the fixed ends, K = G[I, I] - G[I, E] G[E, E]^{-1} G[E, I],
//! as s_k^2 = sum_j g_kj^T K g_kj, with no inverse of G at all.

use amend_core::{Correction, DenseForm, InnerProduct, Norm, Trajectory};
use nalgebra::{DMatrix, DVector};

use crate::error::LearnError;

/// Relative floor of a feature's scale: a feature whose gradient vanishes at xi gets this
/// fraction of the largest scale (its change is then ~0 too, and the ratio stays finite).
const SCALE_FLOOR: f64 = 1e-12;

/// D and the scales of one correction.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Geometry {
    /// sum_j ||xibar_j - xi_j||_A^2.
    pub deformation: f64,
    /// s_k for every learned feature.
    pub scales: Vec<f64>,
}

fn ill_posed(what: &str) -> LearnError {
    LearnError::Geometry {
        what: what.to_string(),
    }
}

/// The geometry of correcting `xi` into `xibar` (by `corrections`) under `norm`, with the
/// learned features' gradients at xi, `gradients[k]` laid out as `Trajectory::as_flat`.
pub fn geometry(
    norm: &Norm,
    xi: &Trajectory,
    xibar: &Trajectory,
    corrections: &[Correction],
    gradients: &[Vec<f64>],
) -> Result<Geometry, LearnError> {
    let (n, dof) = (xi.len(), xi.dof());
    let column = |flat: &[f64], j: usize| DVector::from_fn(n, |t, _| flat[t * dof + j]);
    let interior = |v: &DVector<f64>| v.rows(1, n - 2).into_owned();
    let delta: Vec<DVector<f64>> = (0..dof)
        .map(|j| column(xibar.as_flat(), j) - column(xi.as_flat(), j))
        .collect();
    let (deformation, squared_scales) = match norm.dense(n)? {
        DenseForm::Metric(a) => {
            let deformation = delta.iter().map(|d| d.dot(&(&a * d))).sum();
            let a_interior = a.view((1, 1), (n - 2, n - 2)).into_owned();
            let cholesky = a_interior
                .cholesky()
                .ok_or_else(|| ill_posed("the metric restricted to the interior waypoints"))?;
            let scales = gradients
                .iter()
                .map(|g| {
                    (0..dof)
                        .map(|j| {
                            let g = interior(&column(g, j));
                            g.dot(&cholesky.solve(&g))
                        })
                        .sum()
                })
                .collect::<Vec<f64>>();
            (deformation, scales)
        }
        DenseForm::Kernel(g_full) => {
            let mut pinned: Vec<usize> = vec![0, n - 1];
            pinned.extend(corrections.iter().map(|c| c.index));
            pinned.sort_unstable();
            pinned.dedup();
            let g_ss = DMatrix::from_fn(pinned.len(), pinned.len(), |a, b| {
                g_full[(pinned[a], pinned[b])]
            });
            let lu = g_ss.lu();
            let deformation = delta
                .iter()
                .map(|d| {
                    let r = DVector::from_fn(pinned.len(), |a, _| d[pinned[a]]);
                    lu.solve(&r).map(|x| r.dot(&x))
                })
                .sum::<Option<f64>>()
                .ok_or_else(|| ill_posed("the kernel at the pinned waypoints"))?;
            let ends = [0, n - 1];
            let g_ee = DMatrix::from_fn(2, 2, |a, b| g_full[(ends[a], ends[b])]);
            let g_ie = DMatrix::from_fn(n - 2, 2, |i, b| g_full[(i + 1, ends[b])]);
            let g_ii = g_full.view((1, 1), (n - 2, n - 2)).into_owned();
            let g_ee_inverse = g_ee
                .try_inverse()
                .ok_or_else(|| ill_posed("the kernel at the start and goal"))?;
            let k = &g_ii - &g_ie * g_ee_inverse * g_ie.transpose();
            let scales = gradients
                .iter()
                .map(|g| {
                    (0..dof)
                        .map(|j| {
                            let g = interior(&column(g, j));
                            g.dot(&(&k * &g))
                        })
                        .sum()
                })
                .collect::<Vec<f64>>();
            (deformation, scales)
        }
    };
    let largest = squared_scales
        .iter()
        .fold(0.0f64, |m, s| m.max(s.max(0.0).sqrt()));
    let floor = (SCALE_FLOOR * largest).max(f64::MIN_POSITIVE);
    Ok(Geometry {
        deformation: deformation.max(0.0),
        scales: squared_scales
            .iter()
            .map(|s| s.max(0.0).sqrt().max(floor))
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Under the Euclidean norm D is the plain squared distance and s_k the Euclidean norm of
    /// the interior gradient; the kernel path agrees with the metric path on a norm given
    /// both ways (a custom metric and its inverse as a custom kernel).
    #[test]
    fn euclidean_and_kernel_forms_agree_with_hand_values() {
        let xi = Trajectory::straight_line(&[0.0, 0.0], &[1.0, 2.0], 5).unwrap();
        let corrections = [Correction::new(2, vec![0.8, 1.5])];
        let xibar = amend_core::extrapolate(
            &xi,
            &corrections,
            &Norm::euclidean(),
            amend_core::Goal::Fixed,
        )
        .unwrap();
        let g = vec![vec![1.0, 0.0, 0.0, 3.0, 2.0, 0.0, 0.0, 4.0, 5.0, 5.0]];
        let got = geometry(&Norm::euclidean(), &xi, &xibar, &corrections, &g).unwrap();
        // xi(2) = (0.5, 1.0): moved by (0.3, 0.5).
        assert!((got.deformation - (0.09 + 0.25)).abs() < 1e-15);
        // Interior rows 1..=3 of joint 0: 0, 2, 0; of joint 1: 3, 0, 4.
        assert!((got.scales[0] - (4.0f64 + 9.0 + 16.0).sqrt()).abs() < 1e-14);

        // The velocity metric A and its inverse G as a kernel: the same geometry.
        let a = match Norm::velocity().dense(5).unwrap() {
            DenseForm::Metric(a) => a,
            DenseForm::Kernel(_) => unreachable!(),
        };
        let rows = |m: &DMatrix<f64>| (0..5).map(|i| m.row(i).iter().copied().collect()).collect();
        let metric = Norm::CustomMetric(
            amend_core::CustomMetric::from_rows(rows(&a))
                .unwrap()
                .into(),
        );
        let inverse = a.clone().try_inverse().unwrap();
        let kernel = Norm::CustomKernel(
            amend_core::CustomKernel::from_rows(rows(&inverse))
                .unwrap()
                .into(),
        );
        let xibar =
            amend_core::extrapolate(&xi, &corrections, &metric, amend_core::Goal::Fixed).unwrap();
        let by_metric = geometry(&metric, &xi, &xibar, &corrections, &g).unwrap();
        let by_kernel = geometry(&kernel, &xi, &xibar, &corrections, &g).unwrap();
        assert!(
            (by_metric.deformation - by_kernel.deformation).abs() < 1e-12 * by_metric.deformation
        );
        assert!((by_metric.scales[0] - by_kernel.scales[0]).abs() < 1e-12 * by_metric.scales[0]);
    }
}
