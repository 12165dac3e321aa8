//! Inverse kinematics reaches random reachable targets and refuses unreachable ones.

use amend_robot::{IkSettings, IkTarget, Robot, RobotError};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common::{FIXTURES, assert_message, fixture_path, random_configuration};

/// A bent-elbow JACO2 configuration, a sensible seed away from the straight-up singularity.
const SEED: [f64; 7] = [0.0, 3.0, 0.0, 2.0, 0.0, 3.0, 0.0];

#[test]
fn reaches_random_reachable_positions() {
    let robot = Robot::jaco2();
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let settings = IkSettings::default();
    for _ in 0..100 {
        let q = random_configuration(&robot, &mut rng);
        let goal = robot.tip_pose(&q).unwrap().translation.vector;
        let solution = robot
            .inverse_kinematics(&IkTarget::position(goal), &SEED, &settings)
            .unwrap();
        robot.check_configuration(&solution.q).unwrap();
        let reached = robot.tip_pose(&solution.q).unwrap().translation.vector;
        assert!(
            (reached - goal).norm() < 1e-6,
            "missed by {}",
            (reached - goal).norm()
        );
        assert!(solution.position_residual <= 1e-9);
    }
}

#[test]
fn reaches_random_nearby_poses_on_every_arm() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let mut robots = vec![Robot::jaco2()];
    for (file, base, tip) in FIXTURES {
        robots.push(Robot::from_urdf_file(fixture_path(file), base, tip).unwrap());
    }
    for robot in robots {
        for _ in 0..30 {
            let q = random_configuration(&robot, &mut rng);
            // Pose IK on a joint-limited arm is local: seed within 0.4 rad of an answer.
            let mut seed: Vec<f64> = q.iter().map(|v| v + rng.random_range(-0.4..0.4)).collect();
            robot.clamp_to_limits(&mut seed);
            let pose = robot.tip_pose(&q).unwrap();
            let target = IkTarget {
                position: pose.translation.vector,
                rotation: Some(pose.rotation),
            };
            let solution = robot
                .inverse_kinematics(&target, &seed, &IkSettings::default())
                .unwrap_or_else(|e| panic!("{}: {e}", robot.name()));
            let reached = robot.tip_pose(&solution.q).unwrap();
            assert!((reached.translation.vector - target.position).norm() < 1e-6);
            let angle = (reached.rotation.matrix() - pose.rotation.matrix()).norm();
            assert!(
                angle < 1e-6,
                "{}: rotation off by {angle}, {solution:?}",
                robot.name()
            );
            robot.check_configuration(&solution.q).unwrap();
        }
    }
}

#[test]
fn targets_out_of_reach_are_reported() {
    let robot = Robot::jaco2();
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    for _ in 0..20 {
        let q = random_configuration(&robot, &mut rng);
        let p = robot.tip_pose(&q).unwrap().translation.vector;
        // 2 m farther out from the base.
        let far = p + Vector3::new(p.x, p.y, 0.0).normalize() * 2.0;
        let err = robot
            .inverse_kinematics(&IkTarget::position(far), &SEED, &IkSettings::default())
            .unwrap_err();
        assert!(matches!(err, RobotError::Unreachable { .. }), "{err:?}");
        assert_message(&err, &["out of reach", "reaches at most 1.10"]);
    }
}

#[test]
fn an_impossible_orientation_is_reported_with_its_residual() {
    let robot = Robot::jaco2();
    let pi = std::f64::consts::PI;
    // Straight up, the arm is fully stretched: the tip can only turn about the vertical.
    let up = robot.tip_pose(&[0.0, pi, 0.0, pi, 0.0, pi, 0.0]).unwrap();
    let tilted = up.rotation * nalgebra::Rotation3::from_euler_angles(1.2, 0.0, 0.0);
    let target = IkTarget {
        position: up.translation.vector,
        rotation: Some(tilted),
    };
    let settings = IkSettings {
        restarts: 3,
        ..IkSettings::default()
    };
    let err = robot
        .inverse_kinematics(&target, &SEED, &settings)
        .unwrap_err();
    assert!(
        matches!(err, RobotError::IkDidNotConverge { .. }),
        "{err:?}"
    );
    assert_message(
        &err,
        &["did not converge", " m and ", " rad from the target"],
    );
}

#[test]
fn bad_seeds_and_settings_are_refused() {
    let robot = Robot::jaco2();
    let target = IkTarget::position(Vector3::new(0.3, 0.3, 0.5));
    let err = robot
        .inverse_kinematics(&target, &[0.0; 3], &IkSettings::default())
        .unwrap_err();
    assert_message(&err, &["3 joint values, expected 7"]);
    let mut seed = SEED;
    seed[1] = f64::NAN;
    let err = robot
        .inverse_kinematics(&target, &seed, &IkSettings::default())
        .unwrap_err();
    assert_message(&err, &["joint 1 ('j2s7s300_joint_2') is NaN"]);
    let settings = IkSettings {
        damping: -1.0,
        ..IkSettings::default()
    };
    let err = robot
        .inverse_kinematics(&target, &SEED, &settings)
        .unwrap_err();
    assert_message(&err, &["IK damping is -1", "> 0"]);
}
