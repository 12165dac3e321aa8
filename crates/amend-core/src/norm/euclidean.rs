//! The Euclidean inner product, A = I: only the corrected waypoint moves (Jain et al. 2013).

use nalgebra::DMatrix;

use super::{DenseForm, InnerProduct};
use crate::constraints::Constraints;
use crate::error::Result;

/// A = I. Waypoints are independent, so a correction changes its own waypoint and nothing else.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Euclidean;

impl InnerProduct for Euclidean {
    fn label(&self) -> String {
        "euclidean".into()
    }

    fn influence(&self, constraints: &Constraints) -> Result<DMatrix<f64>> {
        let corrected = constraints.corrected();
        let mut p = DMatrix::zeros(constraints.n(), corrected.len());
        for (j, &t) in corrected.iter().enumerate() {
            p[(t, j)] = 1.0;
        }
        Ok(p)
    }

    fn dense(&self, n: usize) -> Result<DenseForm> {
        Ok(DenseForm::Metric(DMatrix::identity(n, n)))
    }
}
