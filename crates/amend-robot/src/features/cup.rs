//! Cup tilt: how far the cup's axis leans away from upright.

use nalgebra::Vector3;

use super::{Feature, TipSamples};

/// phi = integral over the path of 1 - (R a) . z, where a is the cup axis in the tip frame and
/// z the world's up: 0 upright, 1 on its side, 2 upside down. Range [0, 2]; scale 2.
///
/// Gradient: the axis turns as d(R a)/dq_j = w_j x (R a) with w_j the angular Jacobian column,
/// so d phi / dq_j = -w_j . ((R a) x z).
#[derive(Debug, Clone)]
pub struct CupTilt {
    axis: Vector3<f64>,
}

impl CupTilt {
    /// The feature for a unit cup axis `axis` in the tip frame.
    pub fn new(axis: Vector3<f64>) -> Self {
        CupTilt { axis }
    }
}

impl Feature for CupTilt {
    fn name(&self) -> &str {
        "cup"
    }

    fn scale(&self) -> f64 {
        2.0
    }

    fn value_and_gradient(&self, _: &[f64], tips: &TipSamples, grad: Option<&mut [f64]>) -> f64 {
        tips.integrate::<true>(grad, |_, r| {
            let a = r * self.axis;
            (1.0 - a.z, Vector3::zeros(), -a.cross(&Vector3::z()))
        })
    }
}
