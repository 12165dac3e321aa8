//! Efficiency: the integral of squared joint speed along the path.

use super::{Feature, TipSamples};

/// phi = (n - 1) sum_t ||q_{t+1} - q_t||^2 = sum_t ||(q_{t+1} - q_t) / dt||^2 dt with
/// dt = 1 / (n - 1): the same value for a path at any n. Units rad^2; >= the straight
/// line's ||q_T - q_0||^2, which is the scale.
#[derive(Debug, Clone)]
pub struct Efficiency {
    scale: f64,
}

impl Efficiency {
    /// The feature, with the straight line's value as its scale (1 if start = goal).
    pub fn new(start: &[f64], goal: &[f64]) -> Self {
        let straight: f64 = start.iter().zip(goal).map(|(a, b)| (b - a) * (b - a)).sum();
        Efficiency {
            scale: if straight > 0.0 { straight } else { 1.0 },
        }
    }
}

impl Feature for Efficiency {
    fn name(&self) -> &str {
        "efficiency"
    }

    fn scale(&self) -> f64 {
        self.scale
    }

    fn value_and_gradient(
        &self,
        waypoints: &[f64],
        tips: &TipSamples,
        grad: Option<&mut [f64]>,
    ) -> f64 {
        let dof = tips.dof();
        let n = waypoints.len() / dof;
        let factor = (n - 1) as f64;
        let mut grad = grad;
        if let Some(g) = grad.as_deref_mut() {
            g.fill(0.0);
        }
        let mut total = 0.0;
        for t in 0..n - 1 {
            for j in 0..dof {
                let d = waypoints[(t + 1) * dof + j] - waypoints[t * dof + j];
                total += d * d;
                if let Some(g) = grad.as_deref_mut() {
                    g[(t + 1) * dof + j] += 2.0 * factor * d;
                    g[t * dof + j] -= 2.0 * factor * d;
                }
            }
        }
        factor * total
    }
}
