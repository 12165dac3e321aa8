//! Every bad URDF and every bad configuration is refused with a message naming what is wrong.

use amend_robot::{Robot, RobotError};

use crate::common::{assert_message, fixture_path};

/// A three-link arm whose second joint has the given type and extra XML.
fn arm(second_type: &str, extra: &str) -> String {
    format!(
        r#"<robot name="t">
          <link name="base"/><link name="a"/><link name="b"/>{extra}
          <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
          <joint name="j2" type="{second_type}"><parent link="a"/><child link="b"/>
            <origin xyz="0 0 0.5"/><axis xyz="0 1 0"/></joint>
        </robot>"#
    )
}

fn refused(xml: &str, base: &str, tip: &str) -> RobotError {
    Robot::from_urdf_str(xml, base, tip).unwrap_err()
}

#[test]
fn malformed_xml() {
    let err = refused("<robot name='x'><link name='a'>", "a", "a");
    assert!(matches!(err, RobotError::MalformedUrdf { .. }), "{err:?}");
    assert_message(&err, &["URDF text is not a valid URDF document"]);
    let err = refused("not xml at all", "a", "a");
    assert_message(&err, &["not a valid URDF document"]);
}

#[test]
fn missing_file_names_the_path() {
    let err = Robot::from_urdf_file("/no/such/robot.urdf", "a", "b").unwrap_err();
    assert_message(&err, &["cannot read /no/such/robot.urdf"]);
}

#[test]
fn missing_tip_or_base() {
    let xml = arm("continuous", "");
    let err = refused(&xml, "base", "gripper");
    assert_message(
        &err,
        &["tip link 'gripper' is not in the URDF", "base, a, b"],
    );
    let err = refused(&xml, "plinth", "b");
    assert_message(&err, &["base link 'plinth' is not in the URDF"]);
}

#[test]
fn tip_not_below_base() {
    let xml = arm("continuous", "");
    let err = refused(&xml, "b", "a");
    assert_message(
        &err,
        &["tip link 'a' is not below the base link 'b'", "root 'base'"],
    );
    let err = refused(&xml, "a", "a");
    assert_message(&err, &["no movable joint between base 'a' and tip 'a'"]);
}

#[test]
fn kinematic_loops() {
    // A link that is the child of two joints.
    let extra = r#"<joint name="j3" type="fixed"><parent link="base"/><child link="b"/></joint>"#;
    let err = refused(&arm("continuous", extra), "base", "b");
    assert!(matches!(err, RobotError::KinematicLoop { .. }), "{err:?}");
    assert_message(&err, &["kinematic loop at link 'b'", "'j2'", "'j3'"]);
    // A cycle in which every link has one parent: a -> b -> a.
    let xml = r#"<robot name="c"><link name="a"/><link name="b"/>
        <joint name="ab" type="continuous"><parent link="a"/><child link="b"/></joint>
        <joint name="ba" type="continuous"><parent link="b"/><child link="a"/></joint></robot>"#;
    let err = refused(xml, "base_that_is_a", "b");
    assert_message(&err, &["base link 'base_that_is_a' is not in the URDF"]);
    let xml = xml.replace(r#"<link name="a"/>"#, r#"<link name="a"/><link name="z"/>"#);
    let err = refused(&xml, "z", "b");
    assert_message(&err, &["kinematic loop at link 'b'", "ab", "ba"]);
}

#[test]
fn floating_and_planar_joints() {
    for kind in ["floating", "planar"] {
        let err = refused(&arm(kind, ""), "base", "b");
        assert_message(
            &err,
            &[
                &format!("joint 'j2' is {kind}"),
                "revolute, continuous, prismatic",
            ],
        );
    }
    // Off the chain they do not matter.
    let robot = Robot::from_urdf_str(&arm("floating", ""), "base", "a").unwrap();
    assert_eq!(robot.dof(), 1);
}

#[test]
fn bad_axes_limits_and_links() {
    let xml = arm("continuous", "").replace(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 0 0"/>"#);
    assert_message(
        &refused(&xml, "base", "b"),
        &["joint 'j2' has axis [0.0, 0.0, 0.0]"],
    );
    let xml = arm("continuous", "").replace(r#"lower="-1" upper="1""#, r#"lower="1" upper="-1""#);
    assert_message(
        &refused(&xml, "base", "b"),
        &["joint 'j1'", "lower = 1, upper = -1", "continuous"],
    );
    // A revolute joint without a <limit> element has lower = upper = 0.
    let xml = arm("revolute", "");
    assert_message(
        &refused(&xml, "base", "b"),
        &["joint 'j2'", "lower = 0, upper = 0"],
    );
    let xml = arm("continuous", "").replace(r#"<child link="b"/>"#, r#"<child link="ghost"/>"#);
    assert_message(
        &refused(&xml, "base", "b"),
        &["joint 'j2' names child link 'ghost'"],
    );
}

#[test]
fn configurations_of_the_wrong_length_nan_or_outside_limits() {
    let robot = Robot::jaco2();
    let err = robot.check_configuration(&[0.0; 6]).unwrap_err();
    assert_message(&err, &["6 joint values, expected 7", "j2s7s300_joint_1"]);
    let err = robot.tip_pose(&[0.0; 8]).unwrap_err();
    assert_message(&err, &["8 joint values, expected 7"]);
    let mut q = [0.0, 3.0, 0.0, 3.0, 0.0, 3.0, 0.0];
    robot.check_configuration(&q).unwrap();
    q[2] = f64::NAN;
    let err = robot.check_configuration(&q).unwrap_err();
    assert_message(&err, &["joint 2 ('j2s7s300_joint_3') is NaN"]);
    q[2] = 0.0;
    q[3] = 0.1;
    let err = robot.check_configuration(&q).unwrap_err();
    assert!(matches!(err, RobotError::OutOfLimits { index: 3, .. }));
    assert_message(
        &err,
        &[
            "joint 3 ('j2s7s300_joint_4') is 0.1",
            "[0.5235987755982988, 5.759586531581287] rad",
        ],
    );
    // Continuous joints have no limits.
    q[3] = 3.0;
    q[0] = 100.0;
    robot.check_configuration(&q).unwrap();
    // Prismatic limits are in metres.
    let gantry = Robot::from_urdf_file(fixture_path("gantry.urdf"), "floor", "hand").unwrap();
    let err = gantry
        .check_configuration(&[0.7, 0.0, 0.0, 0.0])
        .unwrap_err();
    assert_message(&err, &["joint 0 ('rail') is 0.7", "[-0.5, 0.5] m"]);
}

#[test]
fn fixed_joints_fold_and_branches_are_ignored() {
    let robot = Robot::from_urdf_file(fixture_path("panda_like.urdf"), "world", "hand").unwrap();
    assert_eq!(robot.dof(), 7, "the finger joint is off the chain");
    assert_eq!(robot.links().last().unwrap(), "hand");
    // link1 capsule, link2 cylinder-as-capsule, hand sphere carried by link7.
    let capsules = robot.capsules();
    assert_eq!(capsules.len(), 3);
    assert_eq!(capsules[2].source_link, "hand");
    assert_eq!(capsules[2].link, 6);
    assert_eq!(capsules[2].length(), 0.0);
    let gantry = Robot::from_urdf_file(fixture_path("gantry.urdf"), "floor", "hand").unwrap();
    assert_eq!(gantry.capsules()[0].source_link, "mount");
    assert_eq!(
        gantry.capsules()[0].link,
        0,
        "the mount is fixed to the carriage"
    );
    assert_eq!(
        gantry.link_index("hand").unwrap(),
        4,
        "the tip's index is dof"
    );
    assert_eq!(gantry.link_index("fore").unwrap(), 2);
    assert_message(
        &gantry.link_index("mount").unwrap_err(),
        &["'mount' is not on the chain"],
    );
}
