//! The tip's pose and Jacobian at every sample point of a trajectory, computed once and shared
//! by all features.
//!
//! With n waypoints and m sub-steps per segment there are (n - 1) m + 1 samples at times
//! s_k = k / ((n - 1) m) in [0, 1]; sample k lies on segment t = min(k / m, n - 2) at
//! alpha = k / m - t, at the configuration q(s_k) = (1 - alpha) q_t + alpha q_{t+1}. Features
//! integrate over s with the trapezoid rule, weights h = 1 / ((n - 1) m) (h / 2 at the ends), so
//! that a value approximates an integral over the path and does not depend on n. With
//! [`Integration::PathLength`] they integrate over the tip's path length instead.

use nalgebra::{Matrix3, Vector3};

use crate::integration::Integration;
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
    /// Integrate over the tip's path length instead of time.
    by_length: bool,
    q: Vec<f64>,
}

impl TipSamples {
    pub(crate) fn new(robot: &Robot, substeps: usize, integration: Integration) -> Self {
        TipSamples {
            by_length: integration == Integration::PathLength,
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
        if self.by_length {
            return self.integrate_by_length::<ANGULAR>(grad, f);
        }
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
            spread(&mut g[t * dof..(t + 2) * dof], dof, alpha, per_joint);
        }
        total
    }

    /// [`TipSamples::integrate`] over the path length: the trapezoid rule on the tip's
    /// polyline, sum over segments of |p_{k+1} - p_k| (f_k + f_{k+1}) / 2, divided by the
    /// chord |p_last - p_0| (fixed: start and goal do not move). Its gradient has, besides
    /// each sample's own term weighted by its share of the length, the change of the lengths:
    /// d|p_{k+1} - p_k| / dp_{k+1} = u_k, the segment's unit vector.
    fn integrate_by_length<const ANGULAR: bool>(
        &self,
        grad: Option<&mut [f64]>,
        f: impl Fn(&Vector3<f64>, &Matrix3<f64>) -> (f64, Vector3<f64>, Vector3<f64>),
    ) -> f64 {
        let (dof, count) = (self.dof, self.len());
        let terms: Vec<(f64, Vector3<f64>, Vector3<f64>)> = (0..count)
            .map(|k| f(&self.positions[k], &self.rotations[k]))
            .collect();
        let chord = (self.positions[count - 1] - self.positions[0]).norm();
        // A path that ends where it starts has no chord to divide by: take the length as is.
        let scale = if chord > 1e-9 { 1.0 / chord } else { 1.0 };
        let segments: Vec<(f64, Vector3<f64>)> = (0..count - 1)
            .map(|k| {
                let d = self.positions[k + 1] - self.positions[k];
                let length = d.norm();
                let unit = if length > 0.0 {
                    d / length
                } else {
                    Vector3::zeros()
                };
                (length, unit)
            })
            .collect();
        let total = scale
            * segments
                .iter()
                .enumerate()
                .map(|(k, (length, _))| length * 0.5 * (terms[k].0 + terms[k + 1].0))
                .sum::<f64>();
        let Some(g) = grad else {
            return total;
        };
        g.fill(0.0);
        // The chord moves with the start and the goal: d(total)/dp_0 = total e / chord and
        // d(total)/dp_last = -total e / chord, e its unit vector (zero when not divided by).
        let along_chord = if chord > 1e-9 {
            (self.positions[count - 1] - self.positions[0]) * (total / (chord * chord))
        } else {
            Vector3::zeros()
        };
        for k in 0..count {
            let (value, dp, da) = terms[k];
            let before = k.checked_sub(1).map(|s| (segments[s], terms[s].0));
            let after = segments.get(k).map(|&seg| (seg, terms[k + 1].0));
            let share = 0.5
                * scale
                * (before.map_or(0.0, |((l, _), _)| l) + after.map_or(0.0, |((l, _), _)| l));
            let mut position = dp * share;
            if let Some(((_, unit), other)) = before {
                position += unit * (0.5 * scale * (other + value));
            }
            if let Some(((_, unit), other)) = after {
                position -= unit * (0.5 * scale * (value + other));
            }
            if k == 0 {
                position += along_chord;
            }
            if k + 1 == count {
                position -= along_chord;
            }
            let angular = da * share;
            if position == Vector3::zeros() && (!ANGULAR || angular == Vector3::zeros()) {
                continue;
            }
            let (t, alpha) = self.segments[k];
            let jac = &self.jacobians[k * 6 * dof..(k + 1) * 6 * dof];
            let per_joint = jac.chunks_exact(6).map(|col| {
                let mut d = col[0] * position.x + col[1] * position.y + col[2] * position.z;
                if ANGULAR {
                    d += col[3] * angular.x + col[4] * angular.y + col[5] * angular.z;
                }
                d
            });
            spread(&mut g[t * dof..(t + 2) * dof], dof, alpha, per_joint);
        }
        total
    }
}

/// Adds a sample's gradient `per_joint` (dof values) to the two waypoints of its segment,
/// `ends` (2 dof values), in the shares 1 - alpha and alpha.
#[inline]
fn spread(ends: &mut [f64], dof: usize, alpha: f64, per_joint: impl Iterator<Item = f64>) {
    let (lo, hi) = ends.split_at_mut(dof);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples of a straight tip path along x from 0 to 1 at the parameters `at` (sorted, from 0
    /// to 1), one segment per pair, as if each were a waypoint.
    fn along_x(at: &[f64], integration: Integration) -> TipSamples {
        let n = at.len();
        TipSamples {
            n,
            dof: 1,
            substeps: 1,
            positions: at.iter().map(|&x| Vector3::new(x, 0.0, 0.0)).collect(),
            rotations: vec![Matrix3::identity(); n],
            jacobians: Vec::new(),
            segments: (0..n)
                .map(|k| (k.min(n - 2), if k == n - 1 { 1.0 } else { 0.0 }))
                .collect(),
            with_jacobians: false,
            by_length: integration == Integration::PathLength,
            q: vec![0.0],
        }
    }

    /// Re-timing moves the samples along the same path: the length integral of f = x (exact
    /// under the trapezoid rule for a linear f) stays 1/2, the time integral does not.
    #[test]
    fn re_timing_changes_the_time_integral_not_the_length_integral() {
        let even = [0.0, 0.25, 0.5, 0.75, 1.0];
        let hurried = [0.0, 0.05, 0.1, 0.4, 1.0];
        let f = |p: &Vector3<f64>, _: &Matrix3<f64>| (p.x, Vector3::x(), Vector3::zeros());
        let length = |at: &[f64]| along_x(at, Integration::PathLength).integrate::<false>(None, f);
        let time = |at: &[f64]| along_x(at, Integration::Time).integrate::<false>(None, f);
        assert!((length(&even) - 0.5).abs() < 1e-15);
        assert!((length(&hurried) - 0.5).abs() < 1e-15);
        assert!((time(&even) - 0.5).abs() < 1e-15);
        // Trapezoid weights 1/8, 1/4, 1/4, 1/4, 1/8 on 0, 0.05, 0.1, 0.4, 1: 0.2625.
        assert!(
            (time(&hurried) - 0.2625).abs() < 1e-15,
            "{}",
            time(&hurried)
        );
    }

    /// A detour costs more path: f = 1 integrates to the path's length over the chord.
    #[test]
    fn the_length_integral_of_one_is_the_length_over_the_chord() {
        let mut samples = along_x(&[0.0, 0.5, 1.0], Integration::PathLength);
        samples.positions[1] = Vector3::new(0.5, 0.5, 0.0);
        let one = |_: &Vector3<f64>, _: &Matrix3<f64>| (1.0, Vector3::zeros(), Vector3::zeros());
        let value = samples.integrate::<false>(None, one);
        assert!((value - 2.0 * 0.5f64.hypot(0.5)).abs() < 1e-15, "{value}");
    }
}
