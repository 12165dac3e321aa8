//! Inverse kinematics: damped least squares (Levenberg-Marquardt) to a tip position, and
//! optionally an orientation, from a seed, within joint limits.
//!
//! Each iteration solves (J J^T + lambda^2 I) y = e and steps dq = J^T y, where e is the
//! position error (and the orientation error as a rotation vector, log(R_target R^T)), J the
//! matching rows of the tip Jacobian. A step that lowers |e| is kept and lambda shrinks; one
//! that does not is refused and lambda grows. Joints at a limit that the step would push
//! further out are frozen for that step (their Jacobian columns zeroed), then the step is
//! clamped into the limits. If the seed does not lead to the target, the solver restarts from
//! a fixed, deterministic sequence of seeds around it. It never returns a configuration that
//! misses the tolerance: it fails with the residual instead.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

use crate::error::{Result, RobotError};
use crate::robot::Robot;

/// Where the tip should go.
#[derive(Debug, Clone, PartialEq)]
pub struct IkTarget {
    /// The tip's position in the world frame, metres.
    pub position: Vector3<f64>,
    /// The tip's rotation in the world frame, if it matters.
    pub rotation: Option<Rotation3<f64>>,
}

impl IkTarget {
    /// A position-only target.
    pub fn position(position: Vector3<f64>) -> Self {
        IkTarget {
            position,
            rotation: None,
        }
    }
}

/// Solver settings; the defaults suit arms of about a metre.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSettings {
    /// Iterations per attempt.
    pub max_iterations: usize,
    /// Success when the tip is this close to the target position, metres.
    pub position_tolerance: f64,
    /// Success when the rotation error is below this, radians (pose targets only).
    pub orientation_tolerance: f64,
    /// The initial damping lambda (metres); it adapts during the solve.
    pub damping: f64,
    /// The largest joint step per iteration (radians or metres, max norm).
    pub max_step: f64,
    /// Further attempts from deterministic seeds around the given one if the first fails.
    pub restarts: usize,
}

impl Default for IkSettings {
    fn default() -> Self {
        IkSettings {
            max_iterations: 200,
            position_tolerance: 1e-9,
            orientation_tolerance: 1e-9,
            damping: 1e-2,
            max_step: 0.5,
            restarts: 12,
        }
    }
}

/// A configuration that reaches the target, and how well.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// The joint values, within limits.
    pub q: Vec<f64>,
    /// The remaining distance to the target position, metres.
    pub position_residual: f64,
    /// The remaining rotation error, radians (0 for position-only targets).
    pub orientation_residual: f64,
    /// Iterations used, over all attempts.
    pub iterations: usize,
}

/// The error vector (3 or 6 entries) at tip pose (p, R).
fn error(target: &IkTarget, p: &Vector3<f64>, r: &Matrix3<f64>, e: &mut DVector<f64>) {
    let dp = target.position - p;
    e.fixed_rows_mut::<3>(0).copy_from(&dp);
    if let Some(goal) = &target.rotation {
        let w = rotation_vector(&(goal.matrix() * r.transpose()));
        e.fixed_rows_mut::<3>(3).copy_from(&w);
    }
}

/// The rotation vector (axis times angle) of rotation matrix `m`, accurate at small angles
/// (where nalgebra's `scaled_axis` rounds to zero, which would stall the solver).
fn rotation_vector(m: &Matrix3<f64>) -> Vector3<f64> {
    let v = 0.5
        * Vector3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        );
    let sin = v.norm();
    let cos = 0.5 * (m.trace() - 1.0);
    let angle = sin.atan2(cos);
    if angle < 3.0 {
        // v = sin(angle) * axis; angle / sin -> 1 as the angle -> 0.
        if sin > 0.0 { v * (angle / sin) } else { v }
    } else {
        Rotation3::from_matrix_unchecked(*m).scaled_axis()
    }
}

fn residuals(target: &IkTarget, e: &DVector<f64>) -> (f64, f64) {
    let position = e.fixed_rows::<3>(0).norm();
    let orientation = if target.rotation.is_some() {
        e.fixed_rows::<3>(3).norm()
    } else {
        0.0
    };
    (position, orientation)
}

impl Robot {
    /// Solves for a configuration whose tip reaches `target`, starting from `seed`.
    ///
    /// # Examples
    /// ```
    /// use amend_robot::{IkSettings, IkTarget, Robot};
    /// let robot = Robot::jaco2();
    /// let q_true = [0.5, 2.9, 0.3, 1.3, -2.0, 2.5, 0.7];
    /// let target = IkTarget::position(robot.tip_pose(&q_true).unwrap().translation.vector);
    /// let seed = [0.0, 3.0, 0.0, 2.0, 0.0, 3.0, 0.0];
    /// let solution = robot.inverse_kinematics(&target, &seed, &IkSettings::default()).unwrap();
    /// let reached = robot.tip_pose(&solution.q).unwrap().translation.vector;
    /// assert!((reached - target.position).norm() < 1e-6);
    /// ```
    pub fn inverse_kinematics(
        &self,
        target: &IkTarget,
        seed: &[f64],
        settings: &IkSettings,
    ) -> Result<IkSolution> {
        self.check_length(seed)?;
        check_settings(settings)?;
        if !target.position.iter().all(|v| v.is_finite()) {
            return Err(RobotError::InvalidSetting {
                what: format!("IK target position {:?}", target.position.as_slice()),
                value: f64::NAN,
                expected: "three finite numbers",
            });
        }
        for (index, (&value, joint)) in seed.iter().zip(self.joints()).enumerate() {
            if !value.is_finite() {
                return Err(RobotError::NonFiniteJoint {
                    index,
                    joint: joint.name.clone(),
                    value,
                });
            }
        }
        let first_joint = self.steps[0].origin.translation;
        let distance = (target.position - first_joint).norm();
        if distance > self.reach() {
            return Err(RobotError::Unreachable {
                target: [target.position.x, target.position.y, target.position.z],
                distance,
                reach: self.reach(),
            });
        }

        let mut total = 0;
        let mut best: Option<(f64, f64)> = None;
        for attempt in 0..=settings.restarts {
            let mut start = seed.to_vec();
            perturb(&mut start, attempt);
            self.clamp_to_limits(&mut start);
            let (outcome, iterations) = self.solve_from(target, start, settings);
            total += iterations;
            match outcome {
                Ok(mut solution) => {
                    solution.iterations = total;
                    return Ok(solution);
                }
                Err((p, o)) => {
                    if best.is_none_or(|(bp, _)| p < bp) {
                        best = Some((p, o));
                    }
                }
            }
        }
        let (position_residual, orientation_residual) = best.unwrap_or((f64::NAN, f64::NAN));
        Err(RobotError::IkDidNotConverge {
            iterations: total,
            position_residual,
            orientation: if target.rotation.is_some() {
                format!(" and {orientation_residual:.3e} rad")
            } else {
                String::new()
            },
            tolerance: settings.position_tolerance,
        })
    }

    /// One damped-least-squares attempt: the solution, or the best residuals it reached.
    #[allow(clippy::type_complexity)]
    fn solve_from(
        &self,
        target: &IkTarget,
        mut q: Vec<f64>,
        settings: &IkSettings,
    ) -> (std::result::Result<IkSolution, (f64, f64)>, usize) {
        let dof = self.dof();
        let rows = if target.rotation.is_some() { 6 } else { 3 };
        let mut frames = self.frames();
        let mut jacobian = self.jacobian_buffer();
        let mut e = DVector::zeros(rows);
        let mut trial_e = DVector::zeros(rows);
        let mut j = DMatrix::zeros(rows, dof);
        let mut trial = vec![0.0; dof];
        let mut lambda = settings.damping;

        self.fk_unchecked(&q, &mut frames);
        error(
            target,
            &frames.tip().translation.vector,
            frames.tip().rotation.matrix(),
            &mut e,
        );
        let mut norm = e.norm();
        for iteration in 1..=settings.max_iterations {
            let (position, orientation) = residuals(target, &e);
            if position <= settings.position_tolerance
                && orientation <= settings.orientation_tolerance
            {
                let solution = IkSolution {
                    q,
                    position_residual: position,
                    orientation_residual: orientation,
                    iterations: iteration - 1,
                };
                return (Ok(solution), iteration - 1);
            }
            let tip = frames.tip().translation.vector;
            self.jacobian_unchecked(&frames, dof, &tip, jacobian.as_mut_slice());
            for c in 0..dof {
                for r in 0..rows {
                    j[(r, c)] = jacobian[(r, c)];
                }
            }
            // Freeze joints at a limit that the step would push outward, then re-solve.
            let mut step = DVector::zeros(dof);
            for _ in 0..2 {
                step = damped_step(&j, &e, lambda);
                let mut frozen = false;
                for (c, joint) in self.joints().iter().enumerate() {
                    if let Some(limits) = joint.limits {
                        let pushes_out = (q[c] <= limits.lower && step[c] < 0.0)
                            || (q[c] >= limits.upper && step[c] > 0.0);
                        if pushes_out && j.column(c).iter().any(|v| *v != 0.0) {
                            j.column_mut(c).fill(0.0);
                            frozen = true;
                        }
                    }
                }
                if !frozen {
                    break;
                }
            }
            let largest = step.amax();
            if largest > settings.max_step {
                step *= settings.max_step / largest;
            }
            for ((t, v), d) in trial.iter_mut().zip(&q).zip(step.iter()) {
                *t = v + d;
            }
            self.clamp_to_limits(&mut trial);
            self.fk_unchecked(&trial, &mut frames);
            error(
                target,
                &frames.tip().translation.vector,
                frames.tip().rotation.matrix(),
                &mut trial_e,
            );
            let trial_norm = trial_e.norm();
            if trial_norm < norm {
                std::mem::swap(&mut q, &mut trial);
                std::mem::swap(&mut e, &mut trial_e);
                norm = trial_norm;
                // Keep lambda^2 well above rounding so J J^T + lambda^2 I stays positive definite
                // when J has fewer independent columns than rows.
                lambda = (lambda * 0.3).max(1e-6);
            } else {
                lambda *= 4.0;
                self.fk_unchecked(&q, &mut frames);
                if lambda > 1e6 {
                    break;
                }
            }
        }
        let (position, orientation) = residuals(target, &e);
        if position <= settings.position_tolerance && orientation <= settings.orientation_tolerance
        {
            let iterations = settings.max_iterations;
            let solution = IkSolution {
                q,
                position_residual: position,
                orientation_residual: orientation,
                iterations,
            };
            return (Ok(solution), iterations);
        }
        (Err((position, orientation)), settings.max_iterations)
    }
}

/// dq = J^T (J J^T + lambda^2 I)^-1 e.
fn damped_step(j: &DMatrix<f64>, e: &DVector<f64>, lambda: f64) -> DVector<f64> {
    let mut jjt = j * j.transpose();
    for i in 0..jjt.nrows() {
        jjt[(i, i)] += lambda * lambda;
    }
    match jjt.cholesky() {
        Some(chol) => j.transpose() * chol.solve(e),
        None => DVector::zeros(j.ncols()),
    }
}

/// Seed number `attempt` of a fixed sequence: the seed itself, then offsets of up to 1.5 rad
/// per joint from the additive recurrence of the golden ratio (deterministic, well spread).
fn perturb(q: &mut [f64], attempt: usize) {
    if attempt == 0 {
        return;
    }
    const GOLDEN: f64 = 0.618_033_988_749_894_9;
    for (j, v) in q.iter_mut().enumerate() {
        let u = ((attempt * (j + 1)) as f64 * GOLDEN + 0.5 * j as f64).fract();
        *v += 3.0 * (u - 0.5);
    }
}

fn check_settings(settings: &IkSettings) -> Result<()> {
    let checks = [
        ("IK position_tolerance", settings.position_tolerance),
        ("IK orientation_tolerance", settings.orientation_tolerance),
        ("IK damping", settings.damping),
        ("IK max_step", settings.max_step),
    ];
    for (what, value) in checks {
        if !(value > 0.0 && value.is_finite()) {
            return Err(RobotError::InvalidSetting {
                what: what.to_string(),
                value,
                expected: "a finite number > 0",
            });
        }
    }
    Ok(())
}
