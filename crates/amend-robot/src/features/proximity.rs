//! Proximity to one type of object: the random environments' features.

use nalgebra::Vector3;

use super::{Feature, TipSamples};
use crate::geometry::AxisBox;

/// phi = integral over the path of sum_i exp(-d_i^2 / (2 sigma^2)), d_i the distance from the
/// tip to instance i's box (0 inside). Smooth (d^2 is continuously differentiable), bounded:
/// range [0, instances]; scale: the number of instances. Named `proximity:<type>`.
#[derive(Debug, Clone)]
pub struct Proximity {
    name: String,
    boxes: Vec<AxisBox>,
    sigma: f64,
}

impl Proximity {
    /// The feature for objects of type `label` with these boxes.
    pub fn new(label: &str, boxes: Vec<AxisBox>, sigma: f64) -> Self {
        Proximity {
            name: format!("proximity:{label}"),
            boxes,
            sigma,
        }
    }
}

impl Feature for Proximity {
    fn name(&self) -> &str {
        &self.name
    }

    fn scale(&self) -> f64 {
        self.boxes.len() as f64
    }

    fn value_and_gradient(&self, _: &[f64], tips: &TipSamples, grad: Option<&mut [f64]>) -> f64 {
        let k = 0.5 / (self.sigma * self.sigma);
        tips.integrate::<false>(grad, |p, _| {
            let mut value = 0.0;
            let mut dp = Vector3::zeros();
            for b in &self.boxes {
                let (d2, grad_d2) = b.squared_distance(p);
                let g = (-k * d2).exp();
                value += g;
                dp -= grad_d2 * (k * g);
            }
            (value, dp, Vector3::zeros())
        })
    }
}
