//! Forward kinematics and geometric Jacobians into caller-provided buffers.
//!
//! The chain is walked once per configuration with rotation matrices (no quaternions): per
//! rotational joint one `sin_cos`, the precomputed Rodrigues terms of [`ChainStep`] and one
//! 3 x 3 product. Nothing allocates after the buffers are made.

use arrayvec::ArrayVec;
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

/// Joints are walked in chunks of this many, with their sines and cosines computed together.
const CHUNK: usize = 8;

/// The angles of a chunk of up to 8 joints as 8 lanes, and the lane of each joint: for 4 to 8
/// joints, the first four and the last four (overlapping when fewer than 8), each read with one
/// fixed-size load straight from `values`; fewer than 4 are padded with zeros.
///
/// Why not a zero-padded copy: a copy of a run-time length is a `memcpy` call, and reading its
/// result back as vectors stalls on store forwarding.
#[inline(always)]
fn chunk_lanes(values: &[f64]) -> ([f64; CHUNK], impl Fn(usize) -> usize) {
    let n = values.len();
    let mut lanes = [0.0; CHUNK];
    let shift = if (4..=CHUNK).contains(&n) {
        let head: [f64; 4] = values[..4].try_into().expect("four values");
        let tail: [f64; 4] = values[n - 4..].try_into().expect("four values");
        lanes = [
            head[0], head[1], head[2], head[3], tail[0], tail[1], tail[2], tail[3],
        ];
        CHUNK - n
    } else {
        for (lane, value) in lanes.iter_mut().zip(values) {
            *lane = *value;
        }
        0
    };
    (lanes, move |k: usize| if k < 4 { k } else { k + shift })
}

/// Writes column `j` of a 6 x `dof` column-major Jacobian of the point `tip`: (z x (tip - o),
/// z) for a rotational joint with world axis z through o, (z, 0) for a prismatic one, as
/// [`Robot::jacobian`] computes them.
///
/// Columns must be written in order: every column but the last is written as two overlapping
/// four-lane stores, the second of which writes one value into column j + 1.
#[inline(always)]
fn write_jacobian_column<L: Lanes>(
    out: &mut [f64],
    j: usize,
    dof: usize,
    rotational: bool,
    axis: L,
    origin: L,
    tip: L,
) {
    let (linear, angular) = if rotational {
        (axis.cross(tip - origin), axis)
    } else {
        (axis, L::from_vector(&Vector3::zeros()))
    };
    let column = 6 * j;
    if j + 1 < dof {
        out[column..column + 4].copy_from_slice(&linear.array());
        out[column + 3..column + 7].copy_from_slice(&angular.array());
    } else {
        out[column..column + 3].copy_from_slice(linear.vector().as_slice());
        out[column + 3..column + 6].copy_from_slice(angular.vector().as_slice());
    }
}

/// `start + r t` for rotation columns `r`, in fused steps.
#[inline(always)]
fn affine<L: Lanes>(start: L, r: &[L; 3], t: &Vector3<f64>) -> L {
    r[2].mul_add(t.z, r[1].mul_add(t.y, r[0].mul_add(t.x, start)))
}

/// The columns of `r m` for rotation columns `r`.
#[inline(always)]
fn rotate<L: Lanes>(r: &[L; 3], m: &Matrix3<f64>) -> [L; 3] {
    // No closures or `array::map` here: they are not inlined into the AVX2 functions.
    let zero = L::from_vector(&Vector3::zeros());
    [
        affine(zero, r, &Vector3::new(m[(0, 0)], m[(1, 0)], m[(2, 0)])),
        affine(zero, r, &Vector3::new(m[(0, 1)], m[(1, 1)], m[(2, 1)])),
        affine(zero, r, &Vector3::new(m[(0, 2)], m[(1, 2)], m[(2, 2)])),
    ]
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
        let mut r = [Vector3::x(), Vector3::y(), Vector3::z()].map(|v| L::from_vector(&v));
        let mut p = L::from_vector(&Vector3::zeros());
        let zero = L::from_vector(&Vector3::zeros());
        let chunks = self.steps.chunks(CHUNK).zip(q.chunks(CHUNK));
        for (chunk, (steps, values)) in chunks.enumerate() {
            // Sines and cosines first, eight at a time.
            let (angles, lane) = chunk_lanes(values);
            let (sines, cosines) = sin_cos_8(&angles);
            for (k, (step, &value)) in steps.iter().zip(values).enumerate() {
                p = affine(p, &r, &step.origin.translation);
                let (s, c) = (sines[lane(k)], cosines[lane(k)]);
                let axis;
                if let Some([(i0, s0), (i1, s1), (_, s2)]) = step.z_permutation {
                    // r R_o has columns b_j = sign_j * r[:, index_j]; R_o Rot_z(theta) then gives
                    // (c b0 + s b1, c b1 - s b0, b2). A match on the permutation keeps the
                    // columns in registers (indexing would store them to memory and load them
                    // back).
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
                    r = [b0.mul_add(c, b1 * s), b1.mul_add(c, b0 * -s), axis];
                } else {
                    axis = affine(zero, &r, &step.axis_in_parent);
                    let m = if step.rotational {
                        step.p0 + step.p1 * c + step.p2 * s
                    } else {
                        p = axis.mul_add(value, p);
                        step.origin.rotation
                    };
                    r = rotate(&r, &m);
                }
                visit(chunk * CHUNK + k, &r, p, axis);
            }
        }
        let tip = &self.tip_offset;
        (rotate(&r, &tip.rotation), affine(p, &r, &tip.translation))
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
    #[target_feature(enable = "avx2,fma")]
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
    #[target_feature(enable = "avx2,fma")]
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
    /// Faster than [`Robot::forward_kinematics`] plus [`Robot::tip_jacobian`], with the same
    /// answer bit for bit (tested): the walk keeps each joint's world axis and origin in
    /// vector-sized slots on the stack instead of building every link's pose, and the columns
    /// are written once the tip is known.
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
    #[target_feature(enable = "avx2,fma")]
    fn tip_pose_and_jacobian_avx2(&self, q: &[f64], out: &mut [f64]) -> IsometryMatrix3<f64> {
        self.tip_pose_and_jacobian_lanes::<Avx2>(q, out)
    }

    #[inline(always)]
    fn tip_pose_and_jacobian_lanes<L: Lanes>(
        &self,
        q: &[f64],
        out: &mut [f64],
    ) -> IsometryMatrix3<f64> {
        let dof = self.dof();
        // Room for every joint of all but unusually long chains. (An `ArrayVec` is not
        // initialised when made; zeroing a plain array costs more than this function saves.)
        const STASH: usize = 16;
        if dof > STASH {
            // Walk once for the tip, then again writing each column as its joint is reached.
            let (_, tip) = self.walk::<L>(q, |_, _, _, _| {});
            let (r, tip) = self.walk::<L>(q, |j, _, origin, axis| {
                let rotational = self.steps[j].rotational;
                write_jacobian_column(out, j, dof, rotational, axis, origin, tip);
            });
            return isometry(&r, tip);
        }
        let mut stash = ArrayVec::<(L, L), STASH>::new();
        let (r, tip) = self.walk::<L>(q, |_, _, origin, axis| stash.push((axis, origin)));
        for (j, (&(axis, origin), step)) in stash.iter().zip(&self.steps).enumerate() {
            write_jacobian_column(out, j, dof, step.rotational, axis, origin, tip);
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

    /// The AVX2 backend (where this CPU has AVX2 and FMA) gives the portable one's answers
    /// bit for bit.
    #[test]
    fn both_backends_agree_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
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
                    // SAFETY: AVX2 and FMA are available, checked above.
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
        eprintln!("no AVX2 and FMA on this CPU: only the portable backend runs");
    }
}
