//! The tip's pose and Jacobian at every sample point of a trajectory, computed once and shared
//! by all features.
//!
//! With n waypoints and m sub-steps per segment there are (n - 1) m + 1 samples at times
//! s_k = k / ((n - 1) m) in [0, 1]; sample k lies on segment t = min(k / m, n - 2) at
//! alpha = k / m - t, at the configuration q(s_k) = (1 - alpha) q_t + alpha q_{t+1}. Features
//! integrate over s with the trapezoid rule, weights h = 1 / ((n - 1) m) (h / 2 at the ends), so
//! that a value approximates an integral over the path and does not depend on n.

use nalgebra::{Matrix3, Vector3};

use crate::robot::Robot;

/// Tip samples of one trajectory; a reusable buffer.
#[derive(Debug, Clone)]
pub struct TipSamples {
    n: usize,
    dof: usize,
    substeps: usize,
    positions: Vec<Vector3<f64>>,
    rotations: Vec<Matrix3<f64>>,
    jacobians: Vec<f64>,
    /// Each sample's segment t and position alpha along it, computed once per trajectory
    /// (every feature reads them; dividing per feature and sample was measurable).
    segments: Vec<(usize, f64)>,
    with_jacobians: bool,
    q: Vec<f64>,
}

impl TipSamples {
    pub(crate) fn new(robot: &Robot, substeps: usize) -> Self {
        TipSamples {
            n: 0,
            dof: robot.dof(),
            substeps,
            positions: Vec::new(),
            rotations: Vec::new(),
            jacobians: Vec::new(),
            segments: Vec::new(),
            with_jacobians: false,
            q: vec![0.0; robot.dof()],
        }
    }

    /// Computes the samples of `waypoints` (n * dof values, n >= 2; checked by the caller).
    pub(crate) fn compute(&mut self, robot: &Robot, waypoints: &[f64], with_jacobians: bool) {
        let dof = self.dof;
        let n = waypoints.len() / dof;
        let m = self.substeps;
        let count = (n - 1) * m + 1;
        self.n = n;
        self.with_jacobians = with_jacobians;
        self.positions.resize(count, Vector3::zeros());
        self.rotations.resize(count, Matrix3::zeros());
        if with_jacobians {
            self.jacobians.resize(count * 6 * dof, 0.0);
        }
        self.segments.clear();
        self.segments.extend((0..count).map(|k| {
            let t = (k / m).min(n - 2);
            (t, (k - t * m) as f64 / m as f64)
        }));
        for k in 0..count {
            let (t, alpha) = self.segments[k];
            let q = if alpha == 0.0 {
                &waypoints[t * dof..(t + 1) * dof]
            } else {
                let (a, b) = (
                    &waypoints[t * dof..(t + 1) * dof],
                    &waypoints[(t + 1) * dof..(t + 2) * dof],
                );
                for ((q, a), b) in self.q.iter_mut().zip(a).zip(b) {
                    *q = a + alpha * (b - a);
                }
                &self.q
            };
            // Only the tip: the other links' frames are not needed.
            let tip = if with_jacobians {
                let out = &mut self.jacobians[k * 6 * dof..(k + 1) * 6 * dof];
                robot.tip_pose_and_jacobian_unchecked(q, out)
            } else {
                robot.tip_pose_unchecked(q)
            };
            self.positions[k] = tip.translation.vector;
            self.rotations[k] = *tip.rotation.matrix();
        }
    }

    /// The number of waypoints.
    pub fn waypoints(&self) -> usize {
        self.n
    }

    /// Degrees of freedom.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// The number of samples, (n - 1) m + 1.
    pub fn len(&self) -> usize {
        self.positions
            .len()
            .min((self.n.max(1) - 1) * self.substeps + 1)
    }

    /// Whether there are no samples (before the first computation).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Sample `k`'s segment t and position alpha in [0, 1] along it.
    pub fn segment(&self, k: usize) -> (usize, f64) {
        self.segments[k]
    }

    /// Sample `k`'s trapezoid weight.
    pub fn weight(&self, k: usize) -> f64 {
        self.weight_at(k, self.spacing())
    }

    /// The samples' spacing in the trajectory's parameter, which runs from 0 to 1.
    fn spacing(&self) -> f64 {
        1.0 / ((self.n - 1) * self.substeps) as f64
    }

    /// Sample `k`'s trapezoid weight for spacing `h` (half at both ends).
    #[inline]
    fn weight_at(&self, k: usize, h: f64) -> f64 {
        if k == 0 || k + 1 == self.len() {
            0.5 * h
        } else {
            h
        }
    }

    /// The tip position at sample `k`.
    pub fn position(&self, k: usize) -> &Vector3<f64> {
        &self.positions[k]
    }

    /// The tip rotation at sample `k`.
    pub fn rotation(&self, k: usize) -> &Matrix3<f64> {
        &self.rotations[k]
    }

    /// Integrates f(tip pose) over the samples: returns sum_k w_k f_k and, if `grad` is given,
    /// writes its gradient with respect to every waypoint (n * dof values, overwritten).
    ///
    /// `f` returns the value, its gradient with respect to the tip position, and (if `ANGULAR`)
    /// the gradient with respect to a small world-frame rotation of the tip.
    #[inline]
    pub fn integrate<const ANGULAR: bool>(
        &self,
        grad: Option<&mut [f64]>,
        f: impl Fn(&Vector3<f64>, &Matrix3<f64>) -> (f64, Vector3<f64>, Vector3<f64>),
    ) -> f64 {
        let dof = self.dof;
        let mut grad = grad;
        if let Some(g) = grad.as_deref_mut() {
            g.fill(0.0);
        }
        let h = self.spacing();
        let mut total = 0.0;
        for k in 0..self.len() {
            let w = self.weight_at(k, h);
            let (value, dp, da) = f(&self.positions[k], &self.rotations[k]);
            total += w * value;
            let Some(g) = grad.as_deref_mut() else {
                continue;
            };
            if dp == Vector3::zeros() && (!ANGULAR || da == Vector3::zeros()) {
                continue;
            }
            let (t, alpha) = self.segments[k];
            let jac = &self.jacobians[k * 6 * dof..(k + 1) * 6 * dof];
            // d(value)/dq at the sample, spread over the segment's two ends.
            let per_joint = jac.chunks_exact(6).map(|col| {
                let mut d = col[0] * dp.x + col[1] * dp.y + col[2] * dp.z;
                if ANGULAR {
                    d += col[3] * da.x + col[4] * da.y + col[5] * da.z;
                }
                w * d
            });
            let (lo, hi) = g[t * dof..(t + 2) * dof].split_at_mut(dof);
            // At a waypoint (alpha 0, or 1 at the last) the other end's share is zero.
            if alpha == 0.0 {
                lo.iter_mut().zip(per_joint).for_each(|(g, d)| *g += d);
            } else if alpha == 1.0 {
                hi.iter_mut().zip(per_joint).for_each(|(g, d)| *g += d);
            } else {
                for ((lo, hi), d) in lo.iter_mut().zip(hi.iter_mut()).zip(per_joint) {
                    *lo += (1.0 - alpha) * d;
                    *hi += alpha * d;
                }
            }
        }
        total
    }
}
