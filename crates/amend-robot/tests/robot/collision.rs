//! Capsule-box signed distances: against a hand-made case with a known answer, and their
//! gradients against central differences of the distance itself, to 1e-6.

use amend_robot::{AxisBox, CollisionModel, Contacts, Obstacle, Robot};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::common::{assert_message, fixture_path, random_configuration};

/// A one-joint arm whose capsule (radius 0.1) runs from the origin 1 m along x.
const STICK: &str = r#"<robot name="stick"><link name="base"/>
  <link name="arm"><collision><origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
    <geometry><capsule radius="0.1" length="1.0"/></geometry></collision></link>
  <joint name="hinge" type="continuous"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/></joint>
</robot>"#;

fn boxes(list: &[([f64; 3], [f64; 3])]) -> CollisionModel {
    CollisionModel::new(
        list.iter()
            .enumerate()
            .map(|(i, (c, h))| Obstacle {
                name: format!("box {i}"),
                shape: AxisBox::new(*c, *h, "box").unwrap(),
            })
            .collect(),
    )
}

#[test]
fn known_distances_apart_and_in_penetration() {
    let robot = Robot::from_urdf_str(STICK, "base", "arm").unwrap();
    // A box whose face is at y = 0.5, beside the stick's far end: distance 0.5 - 0.1.
    let model = boxes(&[([0.8, 1.0, 0.0], [0.1, 0.5, 0.1])]);
    let mut contacts = Contacts::new(&robot);
    model.distances(&robot, &[0.0], 1.0, &mut contacts).unwrap();
    let c = &contacts.contacts()[0];
    assert!((c.distance - 0.4).abs() < 1e-12, "{c:?}");
    assert!((c.normal - nalgebra::Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12);
    // Turning the stick toward the box (+q) closes the gap at the speed of the witness point.
    let g = contacts.gradient(0)[0];
    assert!((g - -c.point_on_link.x).abs() < 1e-9, "gradient {g}");
    // Sunk 0.05 into a box below it: signed distance -0.05.
    let model = boxes(&[([0.5, 0.0, -0.55], [0.2, 0.2, 0.5])]);
    model.distances(&robot, &[0.3], 0.0, &mut contacts).unwrap();
    assert_eq!(contacts.contacts().len(), 1);
    assert!(
        (contacts.contacts()[0].distance + 0.05).abs() < 1e-9,
        "{:?}",
        contacts.contacts()
    );
    // Beyond the margin: nothing reported.
    model
        .distances(&robot, &[0.3 + std::f64::consts::PI], -0.1, &mut contacts)
        .unwrap();
    assert!(contacts.contacts().is_empty());
}

#[test]
fn gradients_match_central_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let robots = [
        Robot::jaco2(),
        Robot::from_urdf_file(fixture_path("panda_like.urdf"), "world", "hand").unwrap(),
    ];
    let model = boxes(&[
        ([-0.4, 0.0, -0.05], [0.6, 0.8, 0.05]),
        ([-0.4, 0.3, 0.3], [0.15, 0.1, 0.2]),
        ([0.3, -0.3, 0.5], [0.1, 0.2, 0.3]),
    ]);
    let h = 1e-6;
    let mut checked = 0;
    for robot in &robots {
        let (mut contacts, mut plus, mut minus) = (
            Contacts::new(robot),
            Contacts::new(robot),
            Contacts::new(robot),
        );
        for _ in 0..150 {
            let q = random_configuration(robot, &mut rng);
            model.distances(robot, &q, 0.3, &mut contacts).unwrap();
            for (c, grad) in contacts.iter() {
                for j in 0..robot.dof() {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[j] += h;
                    qm[j] -= h;
                    model.distances(robot, &qp, 10.0, &mut plus).unwrap();
                    model.distances(robot, &qm, 10.0, &mut minus).unwrap();
                    let pick = |cs: &Contacts| {
                        cs.contacts()
                            .iter()
                            .find(|o| o.capsule == c.capsule && o.obstacle == c.obstacle)
                            .unwrap()
                            .distance
                    };
                    let fd = (pick(&plus) - pick(&minus)) / (2.0 * h);
                    assert!(
                        (grad[j] - fd).abs() <= 1e-6,
                        "{}: capsule {} obstacle {} joint {j}: analytic {} vs {fd} (distance {})",
                        robot.name(),
                        c.capsule,
                        c.obstacle,
                        grad[j],
                        c.distance
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(
        checked > 500,
        "only {checked} gradient entries were checked"
    );
}

#[test]
fn bad_buffers_and_margins() {
    let robot = Robot::jaco2();
    let model = boxes(&[([0.0, 0.0, -0.05], [0.5, 0.5, 0.05])]);
    let gantry = Robot::from_urdf_file(fixture_path("gantry.urdf"), "floor", "hand").unwrap();
    let mut wrong = Contacts::new(&gantry);
    let err = model
        .distances(&robot, &[0.0; 7], 0.1, &mut wrong)
        .unwrap_err();
    assert_message(&err, &["Contacts buffer", "expected 7"]);
    let mut contacts = Contacts::new(&robot);
    let err = model
        .distances(&robot, &[0.0; 7], f64::NAN, &mut contacts)
        .unwrap_err();
    assert_message(&err, &["collision margin is NaN"]);
    let err = model
        .distances(&robot, &[0.0; 5], 0.1, &mut contacts)
        .unwrap_err();
    assert_message(&err, &["5 joint values, expected 7"]);
}
