//! Forward kinematics and geometric Jacobians into caller-provided buffers.
//!
//! The chain is walked once per configuration with rotation matrices (no quaternions): per
//! rotational joint one `sin_cos`, the precomputed Rodrigues terms of [`ChainStep`] and one
//! 3 x 3 product. Nothing allocates after the buffers are made.

pub use nalgebra::IsometryMatrix3;
use nalgebra::{Isometry, Matrix3, Matrix6xX, Rotation3, Translation3, Vector3};

use crate::error::{Result, RobotError};
use crate::fast_trig::sin_cos_8;
use crate::robot::Robot;

/// The world pose of every link frame and the tip, and every joint's world axis, at one
/// configuration. Make one with [`Robot::frames`] and reuse it.
#[derive(Debug, Clone)]
pub struct Frames {
    poses: Vec<IsometryMatrix3<f64>>,
    axes: Vec<Vector3<f64>>,
}

impl Frames {
    /// The world pose of link `i` (`0..dof`) or of the tip (`i == dof`). Panics past the tip.
    pub fn pose(&self, i: usize) -> &IsometryMatrix3<f64> {
        &self.poses[i]
    }

    /// All poses: links `0..dof`, then the tip.
    pub fn poses(&self) -> &[IsometryMatrix3<f64>] {
        &self.poses
    }

    /// The tip's world pose.
    pub fn tip(&self) -> &IsometryMatrix3<f64> {
        self.poses.last().expect("a chain has at least one joint")
    }

    /// Joint `j`'s unit axis in the world frame.
    pub fn joint_axis(&self, j: usize) -> &Vector3<f64> {
        &self.axes[j]
    }

    /// Joint `j`'s origin in the world frame (a point on its axis).
    pub fn joint_origin(&self, j: usize) -> &Vector3<f64> {
        &self.poses[j].translation.vector
    }

    /// The world coordinates of `point`, given in link `i`'s frame.
    pub fn to_world(&self, i: usize, point: &Vector3<f64>) -> Vector3<f64> {
        let pose = &self.poses[i];
        pose.rotation * point + pose.translation.vector
    }

    fn dof(&self) -> usize {
        self.axes.len()
    }
}

/// Forward kinematics at every waypoint of a trajectory (the batch form for planners).
#[derive(Debug, Clone, Default)]
pub struct TrajectoryFrames {
    frames: Vec<Frames>,
    n: usize,
}

impl TrajectoryFrames {
    /// The frames at waypoint `t`. Panics if `t` is not below [`TrajectoryFrames::len`].
    pub fn at(&self, t: usize) -> &Frames {
        assert!(t < self.n, "waypoint {t} of {}", self.n);
        &self.frames[t]
    }

    /// The number of waypoints last computed.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether nothing has been computed yet.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
}

#[inline(always)]
fn isometry(rotation: Matrix3<f64>, translation: Vector3<f64>) -> IsometryMatrix3<f64> {
    Isometry::from_parts(
        Translation3::from(translation),
        Rotation3::from_matrix_unchecked(rotation),
    )
}

impl Robot {
    /// A buffer for [`Robot::forward_kinematics`].
    pub fn frames(&self) -> Frames {
        Frames {
            poses: vec![IsometryMatrix3::identity(); self.dof() + 1],
            axes: vec![Vector3::zeros(); self.dof()],
        }
    }

    /// A 6 x dof buffer for [`Robot::jacobian`].
    pub fn jacobian_buffer(&self) -> Matrix6xX<f64> {
        Matrix6xX::zeros(self.dof())
    }

    /// Walks the chain at `q`, calling `visit(i, rotation, origin, world axis)` for each joint
    /// frame, and returns the last link's rotation and position.
    ///
    /// The rotation is kept as three column vectors in locals (not a matrix indexed at run
    /// time, which the compiler keeps in memory): the chain is one long dependency, and its
    /// latency is what this loop costs.
    #[inline(always)]
    fn walk(
        &self,
        q: &[f64],
        mut visit: impl FnMut(usize, &Matrix3<f64>, &Vector3<f64>, &Vector3<f64>),
    ) -> (Matrix3<f64>, Vector3<f64>) {
        // Sines and cosines first, in a loop of independent iterations that pipelines well.
        const CHUNK: usize = 8;
        let (mut c0, mut c1, mut c2) = (Vector3::x(), Vector3::y(), Vector3::z());
        let mut p = Vector3::zeros();
        for (chunk, (steps, values)) in self.steps.chunks(CHUNK).zip(q.chunks(CHUNK)).enumerate() {
            let mut angles = [0.0; CHUNK];
            for (angle, &value) in angles.iter_mut().zip(values) {
                *angle = value;
            }
            let (sines, cosines) = sin_cos_8(&angles);
            for (k, (step, &value)) in steps.iter().zip(values).enumerate() {
                let t = &step.origin.translation;
                p += c0 * t.x + c1 * t.y + c2 * t.z;
                let (s, c) = (sines[k], cosines[k]);
                let axis;
                if let Some([(i0, s0), (i1, s1), (i2, s2)]) = step.z_permutation {
                    // r R_o has columns sign_j * r[:, index_j]; R_o Rot_z(theta) then gives
                    // (c a0 + s a1, c a1 - s a0, a2). Signs fold into the scalars.
                    let pick = |i: usize| match i {
                        0 => c0,
                        1 => c1,
                        _ => c2,
                    };
                    let (a0, a1, a2) = (pick(i0), pick(i1), pick(i2));
                    axis = a2 * s2;
                    c0 = a0 * (c * s0) + a1 * (s * s1);
                    c1 = a1 * (c * s1) - a0 * (s * s0);
                    c2 = axis;
                } else {
                    axis = c0 * step.axis_in_parent.x
                        + c1 * step.axis_in_parent.y
                        + c2 * step.axis_in_parent.z;
                    let m = if step.rotational {
                        step.p0 + step.p1 * c + step.p2 * s
                    } else {
                        p += axis * value;
                        step.origin.rotation
                    };
                    let column = |j: usize| c0 * m[(0, j)] + c1 * m[(1, j)] + c2 * m[(2, j)];
                    (c0, c1, c2) = (column(0), column(1), column(2));
                }
                visit(
                    chunk * CHUNK + k,
                    &Matrix3::from_columns(&[c0, c1, c2]),
                    &p,
                    &axis,
                );
            }
        }
        (Matrix3::from_columns(&[c0, c1, c2]), p)
    }

    /// Forward kinematics: the world pose of every link and the tip at `q`, into `frames`.
    ///
    /// Checks only sizes; values are not checked against limits (use
    /// [`Robot::check_configuration`] on user input).
    pub fn forward_kinematics(&self, q: &[f64], frames: &mut Frames) -> Result<()> {
        self.check_length(q)?;
        self.check_frames(frames)?;
        self.fk_unchecked(q, frames);
        Ok(())
    }

    fn check_frames(&self, frames: &Frames) -> Result<()> {
        if frames.dof() == self.dof() {
            Ok(())
        } else {
            Err(RobotError::BufferSize {
                what: "the Frames buffer (joint axes)",
                len: frames.dof(),
                expected: self.dof(),
            })
        }
    }

    #[inline]
    pub(crate) fn fk_unchecked(&self, q: &[f64], frames: &mut Frames) {
        let Frames { poses, axes } = frames;
        let (r, p) = self.walk(q, |i, r, p, axis| {
            poses[i] = isometry(*r, *p);
            axes[i] = *axis;
        });
        let dof = self.dof();
        poses[dof] = isometry(
            r * self.tip_offset.rotation,
            p + r * self.tip_offset.translation,
        );
    }

    /// The tip's world pose at `q` (no buffer needed).
    pub fn tip_pose(&self, q: &[f64]) -> Result<IsometryMatrix3<f64>> {
        self.check_length(q)?;
        let (r, p) = self.walk(q, |_, _, _, _| {});
        Ok(isometry(
            r * self.tip_offset.rotation,
            p + r * self.tip_offset.translation,
        ))
    }

    /// The 6 x dof geometric Jacobian of the world point `point`, moving with link `link`
    /// (`0..dof`, or `dof` for the tip), at the configuration `frames` was computed for.
    ///
    /// Rows 0..3 are the point's linear velocity, rows 3..6 the link's angular velocity, both
    /// in the world frame, per unit joint velocity (column j). Joints after `link` do not move
    /// it: their columns are zero.
    pub fn jacobian(
        &self,
        frames: &Frames,
        link: usize,
        point: &Vector3<f64>,
        out: &mut Matrix6xX<f64>,
    ) -> Result<()> {
        self.check_frames(frames)?;
        if out.ncols() != self.dof() {
            return Err(RobotError::BufferSize {
                what: "the Jacobian buffer (columns)",
                len: out.ncols(),
                expected: self.dof(),
            });
        }
        if link > self.dof() {
            return Err(RobotError::LinkIndex {
                index: link,
                last: self.dof(),
            });
        }
        self.jacobian_unchecked(frames, link, point, out.as_mut_slice());
        Ok(())
    }

    /// The tip's Jacobian at its origin.
    pub fn tip_jacobian(&self, frames: &Frames, out: &mut Matrix6xX<f64>) -> Result<()> {
        let tip = frames.tip().translation.vector;
        self.jacobian(frames, self.dof(), &tip, out)
    }

    /// The Jacobian into a column-major slice of 6 * dof values.
    #[inline]
    pub(crate) fn jacobian_unchecked(
        &self,
        frames: &Frames,
        link: usize,
        point: &Vector3<f64>,
        out: &mut [f64],
    ) {
        let moving = (link + 1).min(self.dof());
        let (active, still) = out.split_at_mut(6 * moving);
        still.fill(0.0);
        let joints = self.steps.iter().zip(&frames.axes).zip(&frames.poses);
        for (column, ((step, z), pose)) in active.chunks_exact_mut(6).zip(joints) {
            let column: &mut [f64; 6] = column.try_into().expect("chunks of 6");
            *column = if step.rotational {
                let v = z.cross(&(point - pose.translation.vector));
                [v.x, v.y, v.z, z.x, z.y, z.z]
            } else {
                [z.x, z.y, z.z, 0.0, 0.0, 0.0]
            };
        }
    }

    /// Forward kinematics at every waypoint of `waypoints` (`n * dof` values, waypoint after
    /// waypoint, as `Trajectory::as_flat`). Allocates only when `n` grows.
    pub fn forward_kinematics_trajectory(
        &self,
        waypoints: &[f64],
        out: &mut TrajectoryFrames,
    ) -> Result<()> {
        let dof = self.dof();
        if waypoints.is_empty() || !waypoints.len().is_multiple_of(dof) {
            return Err(RobotError::TrajectoryShape {
                len: waypoints.len(),
                dof,
            });
        }
        let n = waypoints.len() / dof;
        if out.frames.len() < n || out.frames.first().is_some_and(|f| f.dof() != dof) {
            out.frames.resize_with(n, || self.frames());
            for frames in &mut out.frames {
                if frames.dof() != dof {
                    *frames = self.frames();
                }
            }
        }
        for (q, frames) in waypoints.chunks_exact(dof).zip(&mut out.frames) {
            self.fk_unchecked(q, frames);
        }
        out.n = n;
        Ok(())
    }
}
