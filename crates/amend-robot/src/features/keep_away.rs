//! Keep away from the laptop or the human: a hinge on the distance to them.

use nalgebra::Vector3;

use super::{Feature, TipSamples};
use crate::geometry::closest_on_segment;
use crate::scene::HumanShape;

/// What the distance is measured to.
#[derive(Debug, Clone, PartialEq)]
pub enum KeepAwayFrom {
    /// The horizontal (xy) distance to a point (the prior art's laptop and human).
    Point(Vector3<f64>),
    /// The 3D distance to a capsule's surface (negative inside).
    Capsule {
        /// One end of the axis.
        a: Vector3<f64>,
        /// The other end.
        b: Vector3<f64>,
        /// The capsule's radius.
        radius: f64,
    },
}

impl From<&HumanShape> for KeepAwayFrom {
    fn from(shape: &HumanShape) -> Self {
        match shape {
            HumanShape::Point(p) => KeepAwayFrom::Point(*p),
            HumanShape::Capsule { a, b, radius } => KeepAwayFrom::Capsule {
                a: *a,
                b: *b,
                radius: *radius,
            },
        }
    }
}

/// phi = integral over the path of max(0, r - d), d the distance from the tip to the target,
/// metres. Range [0, r] for a point; scale r. Named "laptop" or "human".
#[derive(Debug, Clone)]
pub struct KeepAway {
    name: String,
    from: KeepAwayFrom,
    radius: f64,
}

impl KeepAway {
    /// The feature `name`, with hinge radius `radius` (metres).
    pub fn new(name: &str, from: KeepAwayFrom, radius: f64) -> Self {
        KeepAway {
            name: name.to_string(),
            from,
            radius,
        }
    }

    /// The distance from `p` and its gradient.
    fn distance(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        let (v, offset) = match &self.from {
            KeepAwayFrom::Point(c) => (Vector3::new(p.x - c.x, p.y - c.y, 0.0), 0.0),
            KeepAwayFrom::Capsule { a, b, radius } => (p - closest_on_segment(p, a, b), *radius),
        };
        let norm = v.norm();
        // At the centre itself the direction is undefined; any subgradient will do.
        let grad = if norm > 0.0 {
            v / norm
        } else {
            Vector3::zeros()
        };
        (norm - offset, grad)
    }
}

impl Feature for KeepAway {
    fn name(&self) -> &str {
        &self.name
    }

    fn scale(&self) -> f64 {
        self.radius
    }

    fn value_and_gradient(&self, _: &[f64], tips: &TipSamples, grad: Option<&mut [f64]>) -> f64 {
        tips.integrate::<false>(grad, |p, _| {
            let (d, dd) = self.distance(p);
            if d < self.radius {
                (self.radius - d, -dd, Vector3::zeros())
            } else {
                (0.0, Vector3::zeros(), Vector3::zeros())
            }
        })
    }
}
