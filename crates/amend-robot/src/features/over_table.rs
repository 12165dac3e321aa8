//! Over the table: how far, horizontally, the tip is outside the table's footprint.

use nalgebra::Vector3;

use super::{Feature, TipSamples};
use crate::geometry::AxisBox;

/// phi = integral over the path of the horizontal distance from the tip to the table's
/// footprint rectangle (0 over the table), metres. Range [0, reach]; scale: the reach.
/// Continuous, with a kink where the tip crosses the table's edge.
#[derive(Debug, Clone)]
pub struct OverTable {
    table: AxisBox,
    scale: f64,
}

impl OverTable {
    /// The feature for this table.
    pub fn new(table: AxisBox, reach: f64) -> Self {
        OverTable {
            table,
            scale: reach,
        }
    }
}

impl Feature for OverTable {
    fn name(&self) -> &str {
        "over_table"
    }

    fn scale(&self) -> f64 {
        self.scale
    }

    fn value_and_gradient(&self, _: &[f64], tips: &TipSamples, grad: Option<&mut [f64]>) -> f64 {
        tips.integrate::<false>(grad, |p, _| {
            let outside = self.table.outside(p);
            let (ex, ey) = (outside.x.max(0.0), outside.y.max(0.0));
            let d = (ex * ex + ey * ey).sqrt();
            if d == 0.0 {
                return (0.0, Vector3::zeros(), Vector3::zeros());
            }
            let sx = (p.x - self.table.centre.x).signum();
            let sy = (p.y - self.table.centre.y).signum();
            (
                d,
                Vector3::new(sx * ex / d, sy * ey / d, 0.0),
                Vector3::zeros(),
            )
        })
    }
}
