use amend_robot::*;
use nalgebra::{Rotation3, Vector3};
fn main() {
    let robot = Robot::jaco2();
    let half_pi = std::f64::consts::FRAC_PI_2;
    let cases = [
        (
            "wide",
            [-0.35, -0.45, 0.5],
            [-0.35, 0.45, 0.5],
            [-0.45, 0.0, -0.05],
            [0.6, 0.85, 0.05],
        ),
        (
            "conflict",
            [-0.45, -0.4, 0.25],
            [-0.45, 0.4, 0.25],
            [-0.55, 0.0, -0.05],
            [0.6, 0.6, 0.05],
        ),
    ];
    for (name, ps, pg, tc, th) in cases {
        let table = AxisBox::new(tc, th, "table").unwrap();
        let model = CollisionModel::new(vec![Obstacle {
            name: "table".into(),
            shape: table,
        }]);
        let mut contacts = Contacts::new(&robot);
        let yaw_s = f64::atan2(-ps[0], ps[1]); // approach direction outward
        let yaw_g = f64::atan2(-pg[0], pg[1]);
        let target = |p: [f64; 3], yaw: f64| IkTarget {
            position: Vector3::from(p),
            rotation: Some(Rotation3::from_euler_angles(-half_pi, 0.0, yaw)),
        };
        let mut best: Option<(f64, Vec<f64>)> = None;
        for j2 in [2.4, 2.7, 3.0, 3.3] {
            for j4 in [0.9, 1.3, 1.8] {
                for j1 in [3.5, 4.0, 4.5] {
                    let seed = [j1, j2, 0.0, j4, 0.0, 3.0, 0.0];
                    if let Ok(sol) =
                        robot.inverse_kinematics(&target(ps, yaw_s), &seed, &IkSettings::default())
                    {
                        model.distances(&robot, &sol.q, 1.0, &mut contacts).unwrap();
                        let d = contacts.min_distance().unwrap_or(1.0);
                        // prefer small |j3|,|j5| (elbow-up, no wrist flips)
                        let score = d - 0.05 * (sol.q[2].sin().abs() + sol.q[4].sin().abs());
                        if best.as_ref().is_none_or(|(b, _)| score > *b) {
                            best = Some((score, sol.q));
                        }
                    }
                }
            }
        }
        let (_, qs) = best.unwrap();
        let mut seed_g = qs.clone();
        let az_s = f64::atan2(ps[1], ps[0]);
        let az_g = f64::atan2(pg[1], pg[0]);
        let mut daz = az_g - az_s;
        if daz > std::f64::consts::PI {
            daz -= std::f64::consts::TAU
        }
        if daz < -std::f64::consts::PI {
            daz += std::f64::consts::TAU
        }
        seed_g[0] -= daz;
        let qg = robot
            .inverse_kinematics(&target(pg, yaw_g), &seed_g, &IkSettings::default())
            .unwrap()
            .q;
        println!(
            "{name}: yaw_s {yaw_s:.4} yaw_g {yaw_g:.4}\n start {:?}\n seed_g {:?}\n goal {:?}",
            qs, seed_g, qg
        );
        for t in 0..11 {
            let s = t as f64 / 10.0;
            let q: Vec<f64> = qs.iter().zip(&qg).map(|(a, b)| a + s * (b - a)).collect();
            let tip = robot.tip_pose(&q).unwrap();
            model.distances(&robot, &q, 1.0, &mut contacts).unwrap();
            let cup = tip.rotation * Vector3::new(0.0, -1.0, 0.0);
            println!(
                "  s={s:.1} tip {:.3?} cup_z {:.3} min dist {:.3?}",
                tip.translation.vector.as_slice(),
                cup.z,
                contacts.min_distance()
            );
        }
    }
}
