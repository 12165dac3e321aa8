//! Axis-aligned boxes and the few distances the features need.

use nalgebra::Vector3;

use crate::error::{Result, RobotError};

/// An axis-aligned box: a centre and positive half-extents, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisBox {
    /// The centre.
    pub centre: Vector3<f64>,
    /// Half the size along x, y and z, each > 0.
    pub half_extents: Vector3<f64>,
}

impl AxisBox {
    /// A box, checked: finite centre, finite positive half-extents. `what` names it in errors.
    pub fn new(centre: [f64; 3], half_extents: [f64; 3], what: &str) -> Result<Self> {
        if !half_extents.iter().all(|h| *h > 0.0 && h.is_finite()) {
            return Err(RobotError::NonPositiveSize {
                what: format!("{what} half_extents"),
                value: half_extents,
            });
        }
        if !centre.iter().all(|c| c.is_finite()) {
            return Err(RobotError::Scene {
                source_name: "scene".into(),
                message: format!("{what} centre is {centre:?}, expected three finite numbers"),
            });
        }
        Ok(AxisBox {
            centre: Vector3::from(centre),
            half_extents: Vector3::from(half_extents),
        })
    }

    /// The height of the top face.
    pub fn top(&self) -> f64 {
        self.centre.z + self.half_extents.z
    }

    /// How far `p` lies outside the box along each axis (0 inside the slab).
    pub fn outside(&self, p: &Vector3<f64>) -> Vector3<f64> {
        (p - self.centre).abs() - self.half_extents
    }

    /// The squared distance from `p` to the box (0 inside) and its gradient with respect to p.
    pub fn squared_distance(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        let d = p - self.centre;
        let mut value = 0.0;
        let mut grad = Vector3::zeros();
        for i in 0..3 {
            let excess = d[i].abs() - self.half_extents[i];
            if excess > 0.0 {
                value += excess * excess;
                grad[i] = 2.0 * excess * d[i].signum();
            }
        }
        (value, grad)
    }
}

/// The closest point to `p` on the segment from `a` to `b`.
pub(crate) fn closest_on_segment(
    p: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
) -> Vector3<f64> {
    let ab = b - a;
    let length2 = ab.norm_squared();
    if length2 == 0.0 {
        return *a;
    }
    let s = ((p - a).dot(&ab) / length2).clamp(0.0, 1.0);
    a + ab * s
}
