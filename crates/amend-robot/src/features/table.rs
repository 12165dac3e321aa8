//! Table height: how high the tip is above the table top.

use nalgebra::Vector3;

use super::{Feature, TipSamples};

/// phi = integral over the path of (z_tip - z_top), metres (negative below the top, which
/// collision constraints prevent). Range [0, reach]; scale: the robot's reach.
#[derive(Debug, Clone)]
pub struct TableHeight {
    top: f64,
    scale: f64,
}

impl TableHeight {
    /// The feature for a table whose top is at height `top`.
    pub fn new(top: f64, reach: f64) -> Self {
        TableHeight { top, scale: reach }
    }
}

impl Feature for TableHeight {
    fn name(&self) -> &str {
        "table"
    }

    fn scale(&self) -> f64 {
        self.scale
    }

    fn value_and_gradient(&self, _: &[f64], tips: &TipSamples, grad: Option<&mut [f64]>) -> f64 {
        tips.integrate::<false>(grad, |p, _| {
            (p.z - self.top, Vector3::z(), Vector3::zeros())
        })
    }
}
