//! FK and Jacobians against the `k` crate (an independent implementation with its own URDF
//! parser and quaternion arithmetic) at random configurations, to 1e-9; Jacobians at points
//! off the link origins against central differences of our own FK, to 1e-7.

use std::path::Path;

use amend_robot::{IsometryMatrix3, Robot, TrajectoryFrames};
use nalgebra::{Matrix6xX, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common::{FIXTURES, fixture_path, jaco2_path, random_configuration};

const TOL: f64 = 1e-9;

/// Every robot tested: (URDF file, base, tip, our model).
fn robots() -> Vec<(std::path::PathBuf, String, Robot)> {
    let mut all = vec![(
        jaco2_path(),
        amend_robot::JACO2_TIP.to_string(),
        Robot::jaco2(),
    )];
    for (file, base, tip) in FIXTURES {
        let path = fixture_path(file);
        let robot = Robot::from_urdf_file(&path, base, tip).unwrap();
        all.push((path, tip.to_string(), robot));
    }
    all
}

/// k's serial chain from the URDF root to `link`.
fn k_chain(path: &Path, link: &str) -> k::SerialChain<f64> {
    let chain = k::Chain::<f64>::from_urdf_file(path).unwrap();
    let end = chain.find_link(link).unwrap().clone();
    k::SerialChain::from_end(&end)
}

/// Asserts that our pose and k's agree to `TOL` in every entry.
fn assert_same_pose(path: &Path, ours: &IsometryMatrix3<f64>, theirs: &k::Isometry3<f64>) {
    let their_r = theirs.rotation.to_rotation_matrix();
    for i in 0..3 {
        let d = ours.translation.vector[i] - theirs.translation.vector[i];
        assert!(d.abs() < TOL, "{}: p[{i}] differs by {d}", path.display());
        for j in 0..3 {
            let d = ours.rotation.matrix()[(i, j)] - their_r.matrix()[(i, j)];
            assert!(
                d.abs() < TOL,
                "{}: R[{i}][{j}] differs by {d}",
                path.display()
            );
        }
    }
}

#[test]
fn is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<Robot>();
}

#[test]
fn tip_pose_and_jacobian_agree_with_k() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (path, tip, robot) in robots() {
        let arm = k_chain(&path, &tip);
        assert_eq!(arm.dof(), robot.dof(), "{}", path.display());
        let mut frames = robot.frames();
        let mut jac = robot.jacobian_buffer();
        for _ in 0..300 {
            let q = random_configuration(&robot, &mut rng);
            arm.set_joint_positions_unchecked(&q);
            arm.update_transforms();
            let theirs = arm.end_transform();
            robot.forward_kinematics(&q, &mut frames).unwrap();
            robot.tip_jacobian(&frames, &mut jac).unwrap();
            let ours = frames.tip();
            assert_same_pose(&path, ours, &theirs);
            let their_j = k::jacobian(&arm);
            for r in 0..6 {
                for c in 0..robot.dof() {
                    let d = jac[(r, c)] - their_j[(r, c)];
                    assert!(
                        d.abs() < TOL,
                        "{}: J[{r}][{c}] differs by {d}",
                        path.display()
                    );
                }
            }
            // The allocation-free tip_pose agrees with the buffered FK.
            let direct = robot.tip_pose(&q).unwrap();
            assert!((direct.translation.vector - ours.translation.vector).norm() < 1e-15);
        }
    }
}

#[test]
fn fused_tip_pose_and_jacobian_agree_with_k_and_with_the_two_step_path_bit_for_bit() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    for (path, tip, robot) in robots() {
        let arm = k_chain(&path, &tip);
        let mut frames = robot.frames();
        let mut two_step = robot.jacobian_buffer();
        let mut fused = robot.jacobian_buffer();
        for _ in 0..300 {
            let q = random_configuration(&robot, &mut rng);
            arm.set_joint_positions_unchecked(&q);
            arm.update_transforms();
            let theirs = arm.end_transform();
            let their_j = k::jacobian(&arm);
            let pose = robot.tip_pose_and_jacobian(&q, &mut fused).unwrap();
            robot.forward_kinematics(&q, &mut frames).unwrap();
            robot.tip_jacobian(&frames, &mut two_step).unwrap();
            assert_same_pose(&path, &pose, &theirs);
            // The same walk gives the same pose, bit for bit.
            assert_eq!(&pose, frames.tip(), "{}", path.display());
            assert_eq!(fused, two_step, "{}", path.display());
            for r in 0..6 {
                for c in 0..robot.dof() {
                    let d = fused[(r, c)] - their_j[(r, c)];
                    assert!(d.abs() < TOL, "{}: J[{r}][{c}] off by {d}", path.display());
                }
            }
        }
    }
}

/// A serial chain of `dof` joints: revolute about z, y or x, or prismatic, with origins
/// rotated by multiples of pi/2 (the walk's fast case) or by general angles.
fn generated_chain(dof: usize, rng: &mut impl Rng) -> String {
    let mut xml = String::from("<robot name=\"generated\"><link name=\"l0\"/>");
    for j in 0..dof {
        let kind = if j % 5 == 3 { "prismatic" } else { "revolute" };
        let axis = ["0 0 1", "0 1 0", "1 0 0", "0 0 -1"][rng.random_range(0..4)];
        let rpy: Vec<f64> = (0..3)
            .map(|_| {
                if rng.random_bool(0.6) {
                    rng.random_range(-2..=2) as f64 * std::f64::consts::FRAC_PI_2
                } else {
                    rng.random_range(-3.0..3.0)
                }
            })
            .collect();
        let xyz: Vec<f64> = (0..3).map(|_| rng.random_range(-0.2..0.2)).collect();
        xml += &format!(
            "<link name=\"l{}\"/><joint name=\"j{j}\" type=\"{kind}\">\
             <parent link=\"l{j}\"/><child link=\"l{}\"/>\
             <origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/><axis xyz=\"{axis}\"/>\
             <limit lower=\"-2\" upper=\"2\" effort=\"1\" velocity=\"1\"/></joint>",
            j + 1,
            j + 1,
            xyz[0],
            xyz[1],
            xyz[2],
            rpy[0],
            rpy[1],
            rpy[2]
        );
    }
    xml + "</robot>"
}

/// Chains of every length the walk treats differently: fewer than 4 joints, 4 to 8 (one chunk
/// of sines), 9 to 16 (two chunks), and more than 16 (the Jacobian's two-walk path).
#[test]
fn chains_of_every_length_agree_with_k() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let dir = std::env::temp_dir().join(format!("amend-chains-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for dof in [1, 2, 3, 4, 5, 7, 8, 9, 12, 16, 17, 23] {
        let xml = generated_chain(dof, &mut rng);
        let path = dir.join(format!("chain{dof}.urdf"));
        std::fs::write(&path, &xml).unwrap();
        let robot = Robot::from_urdf_str(&xml, "l0", &format!("l{dof}")).unwrap();
        let arm = k_chain(&path, &format!("l{dof}"));
        let mut frames = robot.frames();
        let (mut two_step, mut fused) = (robot.jacobian_buffer(), robot.jacobian_buffer());
        for _ in 0..50 {
            let q = random_configuration(&robot, &mut rng);
            arm.set_joint_positions_unchecked(&q);
            arm.update_transforms();
            let pose = robot.tip_pose_and_jacobian(&q, &mut fused).unwrap();
            assert_same_pose(&path, &pose, &arm.end_transform());
            robot.forward_kinematics(&q, &mut frames).unwrap();
            robot.tip_jacobian(&frames, &mut two_step).unwrap();
            assert_eq!(&pose, frames.tip(), "{dof} joints");
            assert_eq!(fused, two_step, "{dof} joints");
            let their_j = k::jacobian(&arm);
            for r in 0..6 {
                for c in 0..dof {
                    let d = fused[(r, c)] - their_j[(r, c)];
                    assert!(d.abs() < TOL, "{dof} joints: J[{r}][{c}] off by {d}");
                }
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn fused_tip_pose_and_jacobian_check_sizes() {
    let robot = Robot::jaco2();
    let mut jac = robot.jacobian_buffer();
    let err = robot
        .tip_pose_and_jacobian(&[0.0; 6], &mut jac)
        .unwrap_err();
    assert!(err.to_string().contains("6"), "{err}");
    let mut small = Matrix6xX::zeros(6);
    let err = robot
        .tip_pose_and_jacobian(&[0.0; 7], &mut small)
        .unwrap_err();
    assert!(err.to_string().contains("Jacobian"), "{err}");
}

#[test]
fn every_link_pose_and_jacobian_agree_with_k() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for (path, _, robot) in robots() {
        let mut frames = robot.frames();
        let mut jac = robot.jacobian_buffer();
        for link in 0..robot.dof() {
            let arm = k_chain(&path, &robot.links()[link]);
            assert_eq!(arm.dof(), link + 1);
            for _ in 0..40 {
                let q = random_configuration(&robot, &mut rng);
                arm.set_joint_positions_unchecked(&q[..=link]);
                arm.update_transforms();
                let theirs = arm.end_transform();
                robot.forward_kinematics(&q, &mut frames).unwrap();
                let origin = frames.pose(link).translation.vector;
                for i in 0..3 {
                    assert!((origin[i] - theirs.translation.vector[i]).abs() < TOL);
                }
                robot.jacobian(&frames, link, &origin, &mut jac).unwrap();
                let their_j = k::jacobian(&arm);
                for c in 0..robot.dof() {
                    for r in 0..6 {
                        let expected = if c <= link { their_j[(r, c)] } else { 0.0 };
                        let d = jac[(r, c)] - expected;
                        assert!(
                            d.abs() < TOL,
                            "{} link {link}: J[{r}][{c}] off by {d}",
                            path.display()
                        );
                    }
                }
            }
        }
    }
}

/// The world position of `local` (in link `link`'s frame) at `q`.
fn point_at(robot: &Robot, q: &[f64], link: usize, local: &Vector3<f64>) -> Vector3<f64> {
    let mut frames = robot.frames();
    robot.forward_kinematics(q, &mut frames).unwrap();
    frames.to_world(link, local)
}

#[test]
fn jacobians_of_points_off_the_origin_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let h = 1e-6;
    for (path, _, robot) in robots() {
        let mut frames = robot.frames();
        let mut jac = Matrix6xX::zeros(robot.dof());
        for _ in 0..50 {
            let q = random_configuration(&robot, &mut rng);
            let link = rng.random_range(0..=robot.dof());
            let local = Vector3::new(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
            );
            robot.forward_kinematics(&q, &mut frames).unwrap();
            let point = frames.to_world(link, &local);
            robot.jacobian(&frames, link, &point, &mut jac).unwrap();
            for j in 0..robot.dof() {
                let (mut plus, mut minus) = (q.clone(), q.clone());
                plus[j] += h;
                minus[j] -= h;
                let fd = (point_at(&robot, &plus, link, &local)
                    - point_at(&robot, &minus, link, &local))
                    / (2.0 * h);
                // Angular velocity from the rotation's derivative: [w]x = dR/dq R^T.
                let mut fp = robot.frames();
                let mut fm = robot.frames();
                robot.forward_kinematics(&plus, &mut fp).unwrap();
                robot.forward_kinematics(&minus, &mut fm).unwrap();
                let dr =
                    (fp.pose(link).rotation.matrix() - fm.pose(link).rotation.matrix()) / (2.0 * h);
                let w = dr * frames.pose(link).rotation.matrix().transpose();
                let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
                for r in 0..3 {
                    assert!(
                        (jac[(r, j)] - fd[r]).abs() < 1e-7,
                        "{}: linear",
                        path.display()
                    );
                    assert!(
                        (jac[(r + 3, j)] - omega[r]).abs() < 1e-7,
                        "{}: angular",
                        path.display()
                    );
                }
            }
        }
    }
}

#[test]
fn batch_form_matches_one_configuration_at_a_time() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let robot = Robot::jaco2();
    let mut batch = TrajectoryFrames::default();
    for n in [3, 41, 5] {
        let waypoints: Vec<f64> = (0..n)
            .flat_map(|_| random_configuration(&robot, &mut rng))
            .collect();
        robot
            .forward_kinematics_trajectory(&waypoints, &mut batch)
            .unwrap();
        assert_eq!(batch.len(), n);
        for t in 0..n {
            let q = &waypoints[t * 7..(t + 1) * 7];
            let single = robot.tip_pose(q).unwrap();
            assert_eq!(batch.at(t).tip(), &single);
        }
    }
    let err = robot
        .forward_kinematics_trajectory(&[0.0; 10], &mut batch)
        .unwrap_err();
    crate::common::assert_message(&err, &["10 values", "7-joint"]);
}

#[test]
fn buffers_of_the_wrong_size_are_refused() {
    let jaco = Robot::jaco2();
    let gantry = Robot::from_urdf_file(fixture_path("gantry.urdf"), "floor", "hand").unwrap();
    let mut small = gantry.frames();
    let err = jaco.forward_kinematics(&[0.0; 7], &mut small).unwrap_err();
    crate::common::assert_message(&err, &["Frames buffer", "expected 7"]);
    let mut frames = jaco.frames();
    jaco.forward_kinematics(&[0.0; 7], &mut frames).unwrap();
    let mut jac = Matrix6xX::zeros(4);
    let err = jaco.tip_jacobian(&frames, &mut jac).unwrap_err();
    crate::common::assert_message(&err, &["Jacobian buffer", "4 entries", "expected 7"]);
    let mut jac = jaco.jacobian_buffer();
    let err = jaco
        .jacobian(&frames, 8, &Vector3::zeros(), &mut jac)
        .unwrap_err();
    crate::common::assert_message(&err, &["link index 8", "0..=7"]);
}
