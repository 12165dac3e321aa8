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
#[cfg(target_arch = "x86_64")]
use crate::simd::avx2::Avx2;
use crate::simd::{Lanes, Portable, dispatch};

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

fn check_size(what: &'static str, len: usize, expected: usize) -> Result<()> {
    if len == expected {
        Ok(())
    } else {
        Err(RobotError::BufferSize {
            what,
            len,
            expected,
        })
    }
}

/// The isometry of rotation columns `r` and position `p`.
#[inline(always)]
fn isometry<L: Lanes>(r: &[L; 3], p: L) -> IsometryMatrix3<f64> {
    Isometry::from_parts(
        Translation3::from(p.vector()),
        Rotation3::from_matrix_unchecked(Matrix3::from_columns(&r.map(|c| c.vector()))),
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

    /// Walks the chain at `q` in the lanes of `L`, calling `visit(i, rotation columns,
    /// origin, world axis)` for each joint frame, and returns the tip's rotation columns and
    /// position. Callers run it under [`dispatch!`], once per backend.
    ///
    /// The rotation is kept as three column vectors in registers (not a matrix indexed at run
    /// time, which the compiler keeps in memory): the chain is one long dependency, and its
    /// latency and the instructions per joint are what this loop costs.
    #[inline(always)]
    fn walk<L: Lanes>(
        &self,
        q: &[f64],
        mut visit: impl FnMut(usize, &[L; 3], L, L),
    ) -> ([L; 3], L) {
        // Sines and cosines first, in a loop of independent iterations that pipelines well.
        const CHUNK: usize = 8;
        let mut r = [Vector3::x(), Vector3::y(), Vector3::z()].map(|v| L::from_vector(&v));
        let mut p = L::from_vector(&Vector3::zeros());
        // Column j of r m: sum_k r_k m_kj.
        let product = |r: &[L; 3], m: &Matrix3<f64>| {
            let column = |j: usize| r[0] * m[(0, j)] + r[1] * m[(1, j)] + r[2] * m[(2, j)];
            [column(0), column(1), column(2)]
        };
        let apply = |r: &[L; 3], t: &Vector3<f64>| r[0] * t.x + r[1] * t.y + r[2] * t.z;
        for (chunk, (steps, values)) in self.steps.chunks(CHUNK).zip(q.chunks(CHUNK)).enumerate() {
            // A `memcpy` call, which is cheaper here than a copy lane by lane of a run-time
            // count (a chain of compares and scalar moves).
            let mut angles = [0.0; CHUNK];
            angles[..values.len()].copy_from_slice(values);
            let (sines, cosines) = sin_cos_8(&angles);
            for (k, (step, &value)) in steps.iter().zip(values).enumerate() {
                p = p + apply(&r, &step.origin.translation);
                let (s, c) = (sines[k], cosines[k]);
                let axis;
                if let Some([(i0, s0), (i1, s1), (_, s2)]) = step.z_permutation {
                    // r R_o has columns b_j = sign_j * r[:, index_j]; R_o Rot_z(theta) then gives
                    // (c b0 + s b1, c b1 - s b0, b2). A match on
                    // the permutation keeps the columns in registers (indexing would store
                    // them to memory and load them back).
                    let [r0, r1, r2] = r;
                    let (a0, a1, a2) = match (i0, i1) {
                        (0, 1) => (r0, r1, r2),
                        (0, _) => (r0, r2, r1),
                        (1, 0) => (r1, r0, r2),
                        (1, _) => (r1, r2, r0),
                        (_, 0) => (r2, r0, r1),
                        _ => (r2, r1, r0),
                    };
                    // Signs first: products by +-1 are exact, and c and s stay broadcast
                    // from memory instead of being multiplied and broadcast per term.
                    let (b0, b1) = (a0 * s0, a1 * s1);
                    axis = a2 * s2;
                    r = [b0 * c + b1 * s, b1 * c - b0 * s, axis];
                } else {
                    axis = apply(&r, &step.axis_in_parent);
                    let m = if step.rotational {
                        step.p0 + step.p1 * c + step.p2 * s
                    } else {
                        p = p + axis * value;
                        step.origin.rotation
                    };
                    r = product(&r, &m);
                }
                visit(chunk * CHUNK + k, &r, p, axis);
            }
        }
        let tip = &self.tip_offset;
        (product(&r, &tip.rotation), p + apply(&r, &tip.translation))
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

    fn check_jacobian(&self, jacobian: &Matrix6xX<f64>) -> Result<()> {
        let what = "the Jacobian buffer (columns)";
        check_size(what, jacobian.ncols(), self.dof())
    }

    fn check_frames(&self, frames: &Frames) -> Result<()> {
        check_size("the Frames buffer (joint axes)", frames.dof(), self.dof())
    }

    #[inline]
    pub(crate) fn fk_unchecked(&self, q: &[f64], frames: &mut Frames) {
        dispatch!(
            avx2: self.fk_avx2(q, frames),
            portable: self.fk_lanes::<Portable>(q, frames),
        )
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn fk_avx2(&self, q: &[f64], frames: &mut Frames) {
        self.fk_lanes::<Avx2>(q, frames)
    }

    #[inline(always)]
    fn fk_lanes<L: Lanes>(&self, q: &[f64], frames: &mut Frames) {
        let Frames { poses, axes } = frames;
        let (r, p) = self.walk::<L>(q, |i, r, p, axis| {
            poses[i] = isometry(r, p);
            axes[i] = axis.vector();
        });
        poses[self.dof()] = isometry(&r, p);
    }

    /// The tip's world pose at `q` (no buffer needed).
    pub fn tip_pose(&self, q: &[f64]) -> Result<IsometryMatrix3<f64>> {
        self.check_length(q)?;
        Ok(self.tip_pose_unchecked(q))
    }

    #[inline]
    pub(crate) fn tip_pose_unchecked(&self, q: &[f64]) -> IsometryMatrix3<f64> {
        dispatch!(
            avx2: self.tip_pose_avx2(q),
            portable: self.tip_pose_lanes::<Portable>(q),
        )
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn tip_pose_avx2(&self, q: &[f64]) -> IsometryMatrix3<f64> {
        self.tip_pose_lanes::<Avx2>(q)
    }

    #[inline(always)]
    fn tip_pose_lanes<L: Lanes>(&self, q: &[f64]) -> IsometryMatrix3<f64> {
        let (r, p) = self.walk::<L>(q, |_, _, _, _| {});
        isometry(&r, p)
    }

    /// The tip's world pose at `q`, and its 6 x dof Jacobian (as [`Robot::tip_jacobian`]
    /// gives) into `jacobian`, without the other links' frames: what task features need at
    /// each sample of a path.
    ///
    /// Faster than [`Robot::forward_kinematics`] plus [`Robot::tip_jacobian`]: a rotational
    /// joint's column z x (p_tip - o) is computed as z x p_tip - z x o, with z x o taken
    /// during the walk while z and o are in registers. Agrees with the two-step result to
    /// rounding (tested to 1e-14).
    pub fn tip_pose_and_jacobian(
        &self,
        q: &[f64],
        jacobian: &mut Matrix6xX<f64>,
    ) -> Result<IsometryMatrix3<f64>> {
        self.check_length(q)?;
        self.check_jacobian(jacobian)?;
        Ok(self.tip_pose_and_jacobian_unchecked(q, jacobian.as_mut_slice()))
    }

    /// [`Robot::tip_pose_and_jacobian`] into a column-major slice of 6 * dof values.
    #[inline]
    pub(crate) fn tip_pose_and_jacobian_unchecked(
        &self,
        q: &[f64],
        out: &mut [f64],
    ) -> IsometryMatrix3<f64> {
        dispatch!(
            avx2: self.tip_pose_and_jacobian_avx2(q, out),
            portable: self.tip_pose_and_jacobian_lanes::<Portable>(q, out),
        )
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn tip_pose_and_jacobian_avx2(&self, q: &[f64], out: &mut [f64]) -> IsometryMatrix3<f64> {
        self.tip_pose_and_jacobian_lanes::<Avx2>(q, out)
    }

    #[inline(always)]
    fn tip_pose_and_jacobian_lanes<L: Lanes>(
        &self,
        q: &[f64],
        out: &mut [f64],
    ) -> IsometryMatrix3<f64> {
        // First pass: (z x o, z) for a rotational joint, (z, 0) for a prismatic one.
        let mut walk_columns = out.chunks_exact_mut(6).zip(&self.steps);
        let (r, tip) = self.walk::<L>(q, |_, _, origin, axis| {
            let (column, step) = walk_columns.next().expect("one column per joint");
            let (linear, angular) = column.split_at_mut(3);
            if step.rotational {
                linear.copy_from_slice(axis.cross(origin).vector().as_slice());
                angular.copy_from_slice(axis.vector().as_slice());
            } else {
                linear.copy_from_slice(axis.vector().as_slice());
                angular.fill(0.0);
            }
        });
        // Second pass, with the tip known: z x p_tip - z x o.
        let columns = out.chunks_exact_mut(6).zip(&self.steps);
        for (column, _) in columns.filter(|(_, step)| step.rotational) {
            let (linear, angular) = column.split_at_mut(3);
            let z = L::from_slice(angular);
            let v = z.cross(tip) - L::from_slice(linear);
            linear.copy_from_slice(v.vector().as_slice());
        }
        isometry(&r, tip)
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
        self.check_jacobian(out)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The built-in arm and the test fixtures.
    fn robots() -> Vec<Robot> {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/");
        let mut all = vec![Robot::jaco2()];
        for (file, base, tip) in [
            ("panda_like.urdf", "world", "hand"),
            ("iiwa_like.urdf", "iiwa_link_0", "iiwa_link_ee"),
            ("gantry.urdf", "floor", "hand"),
        ] {
            all.push(Robot::from_urdf_file(format!("{dir}{file}"), base, tip).unwrap());
        }
        all
    }

    /// The AVX2 backend (where this CPU has it) gives the portable one's answers bit for bit.
    #[test]
    fn both_backends_agree_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let mut rng = ChaCha8Rng::seed_from_u64(21);
            for robot in robots() {
                let (mut a, mut b) = (robot.frames(), robot.frames());
                let (mut ja, mut jb) = (vec![0.0; 6 * robot.dof()], vec![0.0; 6 * robot.dof()]);
                for _ in 0..200 {
                    // Beyond the limits too: the backends must agree everywhere.
                    let q: Vec<f64> = (0..robot.dof())
                        .map(|_| rng.random_range(-7.0..7.0))
                        .collect();
                    robot.fk_lanes::<Portable>(&q, &mut a);
                    // SAFETY: AVX2 is available, checked above.
                    unsafe { robot.fk_avx2(&q, &mut b) };
                    assert_eq!(a.poses, b.poses);
                    assert_eq!(a.axes, b.axes);
                    let pa = robot.tip_pose_and_jacobian_lanes::<Portable>(&q, &mut ja);
                    // SAFETY: as above.
                    let pb = unsafe { robot.tip_pose_and_jacobian_avx2(&q, &mut jb) };
                    assert_eq!((pa, &ja), (pb, &jb));
                }
            }
            return;
        }
        eprintln!("no AVX2 on this CPU: only the portable backend runs");
    }
}
