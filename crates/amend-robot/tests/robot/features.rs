//! Feature gradients against central finite differences at random trajectories (proptest),
//! values against direct formulas, and independence from the number of waypoints.
//!
//! Tolerance: |analytic - central difference| <= 1e-6 (1 + |value|) with step 1e-6 rad (the
//! difference's own error is about 1e-10 here). Trajectories whose samples lie within 1e-4 of
//! a feature's kink (a hinge's radius, the table's edge) are skipped by `prop_assume`.

use std::sync::Arc;

use amend_core::Trajectory;
use amend_robot::{FeatureSet, FeatureSettings, Integration, Robot, Scene};
use proptest::prelude::*;

use crate::scenes::scene_path;

fn prior_art() -> (Arc<Robot>, Scene, FeatureSet) {
    prior_art_with(1)
}

/// The prior-art scene (every feature) sampled with `substeps` samples per segment.
fn prior_art_with(substeps: usize) -> (Arc<Robot>, Scene, FeatureSet) {
    prior_art_integrated(substeps, Integration::Time)
}

/// The same, integrating over time or over the tip's path length.
fn prior_art_integrated(
    substeps: usize,
    integration: Integration,
) -> (Arc<Robot>, Scene, FeatureSet) {
    let robot = Arc::new(Robot::jaco2());
    let scene = Scene::from_file(scene_path("prior_art.toml"), &robot).unwrap();
    let settings = FeatureSettings {
        substeps,
        integration,
        ..scene.feature_settings().clone()
    };
    let scene = scene.with_feature_settings(settings).unwrap();
    let features = FeatureSet::from_scene(robot.clone(), &scene);
    (robot, scene, features)
}

/// The distance of a tip position from the nearest kink of any feature in the scene.
fn distance_to_kinks(scene: &Scene, p: &nalgebra::Vector3<f64>) -> f64 {
    let mut d = f64::INFINITY;
    let outside = scene.table().outside(p);
    if outside.x > -1e-3 || outside.y > -1e-3 {
        d = d.min(outside.x.abs()).min(outside.y.abs());
    }
    if let Some(laptop) = scene.laptop() {
        let h = (p - laptop.shape.centre).xy().norm();
        d = d.min((h - laptop.radius).abs()).min(h);
    }
    if let Some(human) = scene.human()
        && let amend_robot::HumanShape::Capsule { a, b, radius } = &human.shape
    {
        let ab = b - a;
        let s = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
        let dist = (p - (a + ab * s)).norm() - radius;
        d = d.min((dist - human.radius).abs());
    }
    d
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn every_gradient_matches_central_differences(
        n in 3usize..7,
        substeps in prop::sample::select(vec![1usize, 3]),
        by_length in any::<bool>(),
        noise in prop::collection::vec(-0.4f64..0.4, 7 * 7),
    ) {
        let integration = if by_length { Integration::PathLength } else { Integration::Time };
        let (robot, scene, features) = prior_art_integrated(substeps, integration);
        let dof = robot.dof();
        let line = Trajectory::straight_line(scene.start(), scene.goal(), n).unwrap();
        let mut xi = line.as_flat().to_vec();
        for (v, e) in xi.iter_mut().zip(&noise) {
            *v += e;
        }
        let mut ws = features.workspace();
        let k = features.len();
        let mut values = vec![0.0; k];
        let mut grads = vec![0.0; k * xi.len()];
        features.values_and_gradients(&xi, &mut ws, &mut values, &mut grads).unwrap();
        let tips = ws.tips();
        let clearance = (0..tips.len()).map(|s| distance_to_kinks(&scene, tips.position(s))).fold(f64::INFINITY, f64::min);
        prop_assume!(clearance > 1e-4);

        let h = 1e-6;
        let (mut plus, mut minus) = (vec![0.0; k], vec![0.0; k]);
        for i in 0..n * dof {
            let mut x = xi.clone();
            x[i] += h;
            features.values(&x, &mut ws, &mut plus).unwrap();
            x[i] -= 2.0 * h;
            features.values(&x, &mut ws, &mut minus).unwrap();
            for f in 0..k {
                let fd = (plus[f] - minus[f]) / (2.0 * h);
                let analytic = grads[f * n * dof + i];
                prop_assert!(
                    (analytic - fd).abs() <= 1e-6 * (1.0 + values[f].abs()),
                    "{}: d/dx[{i}] analytic {analytic}, central difference {fd}", features.names()[f]
                );
            }
        }
    }
}

#[test]
fn names_scales_and_weights() {
    let (robot, scene, features) = prior_art();
    assert_eq!(
        features.names(),
        [
            "efficiency",
            "table",
            "over_table",
            "laptop",
            "human",
            "cup",
            "proximity:box",
            "proximity:vase"
        ]
    );
    let scales = features.scales();
    let straight: f64 = scene
        .start()
        .iter()
        .zip(scene.goal())
        .map(|(a, b)| (a - b).powi(2))
        .sum();
    assert!((scales[0] - straight).abs() < 1e-12);
    assert_eq!(scales[1], robot.reach());
    assert_eq!(&scales[3..], &[0.3, 0.4, 2.0, 1.0, 1.0]);
    let w = features
        .weights(&[("laptop".into(), 5.0), ("table".into(), 1.0)])
        .unwrap();
    assert_eq!(w, [0.0, 1.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0]);
    let err = features.weights(&[("lamp".into(), 1.0)]).unwrap_err();
    crate::common::assert_message(&err, &["unknown feature 'lamp'", "efficiency, table"]);
    let err = features
        .evaluate(&Trajectory::straight_line(&[0.0; 3], &[1.0; 3], 5).unwrap())
        .unwrap_err();
    crate::common::assert_message(&err, &["15 values", "7-joint"]);
}

#[test]
fn a_trajectory_at_rest_integrates_the_pointwise_formulas() {
    let (robot, scene, features) = prior_art();
    let q = scene.start().to_vec();
    let xi = Trajectory::new(vec![q.clone(); 5]).unwrap();
    let phi = features.evaluate(&xi).unwrap();
    let tip = robot.tip_pose(&q).unwrap();
    let p = tip.translation.vector;
    assert_eq!(phi[0], 0.0);
    assert!((phi[1] - (p.z - scene.table().top())).abs() < 1e-12);
    let laptop = scene.laptop().unwrap();
    let d = ((p.x - laptop.shape.centre.x).powi(2) + (p.y - laptop.shape.centre.y).powi(2)).sqrt();
    assert!((phi[3] - (laptop.radius - d).max(0.0)).abs() < 1e-12);
    let up = (tip.rotation * nalgebra::Vector3::new(0.0, -1.0, 0.0)).z;
    assert!((phi[5] - (1.0 - up)).abs() < 1e-12);
    let vase = scene
        .objects()
        .iter()
        .find(|o| o.label == "vase")
        .unwrap()
        .shape;
    let gap = (p - vase.centre).abs() - vase.half_extents;
    let d2: f64 = gap.iter().map(|g| g.max(0.0).powi(2)).sum();
    assert!((phi[7] - (-d2 / (2.0 * 0.1f64.powi(2))).exp()).abs() < 1e-12);
}

/// A smooth path from start to goal: the straight line plus a bump and a wiggle on every
/// joint, `amp` radians at most, sampled at `n` waypoints.
fn smooth_path(scene: &Scene, n: usize, amp: f64) -> Trajectory {
    use std::f64::consts::PI;
    let rows = (0..n)
        .map(|t| {
            let s = t as f64 / (n - 1) as f64;
            let line = scene.start().iter().zip(scene.goal());
            line.enumerate()
                .map(|(j, (a, b))| {
                    let j = j as f64;
                    a + s * (b - a)
                        + amp * ((j + 1.0) * 0.37).sin() * (PI * s).sin()
                        + 0.5 * amp * (j * 1.3).cos() * (3.0 * PI * s).sin()
                })
                .collect()
        })
        .collect();
    Trajectory::new(rows).unwrap()
}

/// The largest |phi_a - phi_b| / scale over the sampled features of `scene` (all but
/// efficiency, whose value on a curved path is the discretised path's own energy) and the
/// smooth paths.
fn largest_difference(
    scene: &Scene,
    (n_a, m_a): (usize, usize),
    (n_b, m_b): (usize, usize),
) -> (f64, String) {
    let robot = Arc::new(Robot::jaco2());
    let set = |substeps| {
        let settings = FeatureSettings {
            substeps,
            ..scene.feature_settings().clone()
        };
        FeatureSet::from_scene(
            robot.clone(),
            &scene.clone().with_feature_settings(settings).unwrap(),
        )
    };
    let (a, b) = (set(m_a), set(m_b));
    let mut worst = (0.0, String::new());
    for amp in [0.0, 0.3, 0.6] {
        let pa = a.evaluate(&smooth_path(scene, n_a, amp)).unwrap();
        let pb = b.evaluate(&smooth_path(scene, n_b, amp)).unwrap();
        for (f, scale) in a.scales().iter().enumerate().skip(1) {
            let d = (pa[f] - pb[f]).abs() / scale;
            // A NaN is kept (and fails the caller's bound) rather than passed over.
            if d > worst.0 || d.is_nan() {
                worst = (d, format!("{} at amplitude {amp}", a.names()[f]));
            }
        }
    }
    worst
}

/// Values approximate an integral over the path: they hardly change with the number of
/// waypoints, and sub-steps between waypoints add less than the path's own discretisation.
/// Measured maxima (|difference| / scale, three scenes, three paths) are in docs/ROBOT.md.
#[test]
fn values_do_not_depend_on_the_number_of_waypoints() {
    let robot = Robot::jaco2();
    for file in ["study_wide.toml", "study_conflict.toml", "prior_art.toml"] {
        let scene = Scene::from_file(scene_path(file), &robot).unwrap();
        for (a, b, tolerance) in [
            // The default, one sample per segment, at 21 and 41 against 81 waypoints.
            ((21, 1), (81, 1), 2e-3),
            ((41, 1), (81, 1), 5e-4),
            // Four sub-steps (the prior art's) against one, at the same waypoints.
            ((21, 4), (21, 1), 2e-3),
            ((41, 4), (41, 1), 5e-4),
        ] {
            let (d, what) = largest_difference(&scene, a, b);
            eprintln!("{file}: (n, m) = {a:?} vs {b:?}: {d:.1e} of the scale ({what})");
            assert!(
                d < tolerance,
                "{file}: {a:?} vs {b:?} differ by {d} of the scale ({what})"
            );
        }
    }
    // Efficiency of a straight line is exactly its squared length at any n.
    let (_, scene, features) = prior_art();
    let straight: f64 = scene
        .start()
        .iter()
        .zip(scene.goal())
        .map(|(a, b)| (a - b).powi(2))
        .sum();
    for n in [21, 81] {
        let xi = Trajectory::straight_line(scene.start(), scene.goal(), n).unwrap();
        assert!((features.evaluate(&xi).unwrap()[0] - straight).abs() < 1e-12);
    }
}
