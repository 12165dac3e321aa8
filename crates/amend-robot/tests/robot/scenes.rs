//! The shipped scenes load and are sound (start and goal collision-free and above the table,
//! the cup upright), the study scenes and their taught variants are what they are meant to be;
//! every bad scene input is refused with a message naming the field.

use std::sync::Arc;

use amend_core::Trajectory;
use amend_robot::{AxisBox, Contacts, FeatureSet, Robot, Scene};
use nalgebra::Vector3;

use crate::common::assert_message;

pub fn scene_path(name: &str) -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name)
}

/// The straight joint-space line from the scene's start to its goal, at s in [0, 1].
pub fn on_line(scene: &Scene, s: f64) -> Vec<f64> {
    scene
        .start()
        .iter()
        .zip(scene.goal())
        .map(|(a, b)| a + s * (b - a))
        .collect()
}

pub const SCENES: [&str; 6] = [
    "study_wide.toml",
    "study_conflict.toml",
    "prior_art.toml",
    "practice.toml",
    "study_wide_taught.toml",
    "study_conflict_taught.toml",
];

#[test]
fn shipped_scenes_are_sound() {
    let robot = Robot::jaco2();
    for file in SCENES {
        let scene = Scene::from_file(scene_path(file), &robot).unwrap();
        let model = scene.collision_model();
        let mut contacts = Contacts::new(&robot);
        // Along the straight joint-space line: no collision, tip above the table, cup upright.
        for t in 0..=20 {
            let s = t as f64 / 20.0;
            let q = on_line(&scene, s);
            model.distances(&robot, &q, 0.05, &mut contacts).unwrap();
            assert!(
                contacts.contacts().is_empty(),
                "{file} at s = {s}: {:?}",
                contacts.contacts()
            );
            let tip = robot.tip_pose(&q).unwrap();
            assert!(
                tip.translation.z > scene.table().top() + 0.2,
                "{file}: tip low at s = {s}"
            );
            let cup = tip.rotation * scene.feature_settings().cup_axis;
            assert!(cup.z > 0.99, "{file}: cup tilted at s = {s}");
        }
    }
}

/// How the straight line from start to goal passes the scene's laptop: the tip's closest
/// horizontal approach to its centre, the feature's radius, and whether the tip ever comes
/// over the laptop's box.
fn past_the_laptop(robot: &Robot, scene: &Scene) -> (f64, f64, bool) {
    let laptop = scene.laptop().unwrap();
    let mut closest = f64::INFINITY;
    let mut over_it = false;
    for t in 0..=40 {
        let s = t as f64 / 40.0;
        let q = on_line(scene, s);
        let p = robot.tip_pose(&q).unwrap().translation.vector;
        closest = closest.min((p - laptop.shape.centre).xy().norm());
        let outside = laptop.shape.outside(&p);
        over_it |= outside.x < 0.0 && outside.y < 0.0;
    }
    (closest, laptop.radius, over_it)
}

#[test]
fn the_study_scenes_differ_as_intended() {
    let robot = Robot::jaco2();
    let horizontal = |file: &str| {
        let scene = Scene::from_file(scene_path(file), &robot).unwrap();
        let (closest, radius, _) = past_the_laptop(&robot, &scene);
        (closest, radius)
    };
    let (wide, r) = horizontal("study_wide.toml");
    assert!(
        wide > r,
        "the wide scene's path keeps clear of the laptop ({wide} vs {r})"
    );
    let (conflict, r) = horizontal("study_conflict.toml");
    assert!(
        conflict < 0.2 * r,
        "the conflict scene's path passes over the laptop ({conflict})"
    );
}

/// The taught variants: the same task, start, goal and taught weights as their study scene,
/// but every taught feature is active (phi > 0.01) on the straight line, the plan before any
/// correction (w = 0), so the first correction can already teach every weight. In the study
/// scenes themselves laptop and over_table (study-wide) and over_table (study-conflict) are 0
/// on it, and at the study's betas stay 0 on every plan and extrapolation ideal corrections
/// lead to, so their weights are never learned (docs/STUDIO.md). study-wide-taught's path comes
/// inside the laptop's radius but beside it, not over it (the conflict scenes' condition);
/// study-conflict-taught's still passes over it.
#[test]
fn in_the_taught_variants_every_taught_weight_matters() {
    let robot = Arc::new(Robot::jaco2());
    let straight_phi = |scene: &Scene, name: &str| {
        let features = FeatureSet::from_scene(Arc::clone(&robot), scene);
        let xi = Trajectory::straight_line(scene.start(), scene.goal(), 41).unwrap();
        features.evaluate(&xi).unwrap()[features.index(name).unwrap()]
    };
    for (default, taught, inactive) in [
        (
            "study_wide.toml",
            "study_wide_taught.toml",
            &["laptop", "over_table"][..],
        ),
        (
            "study_conflict.toml",
            "study_conflict_taught.toml",
            &["over_table"][..],
        ),
    ] {
        let default = Scene::from_file(scene_path(default), &robot).unwrap();
        let scene = Scene::from_file(scene_path(taught), &robot).unwrap();
        assert_eq!(scene.start(), default.start(), "{taught}");
        assert_eq!(scene.goal(), default.goal(), "{taught}");
        assert_eq!(scene.preferences(), default.preferences(), "{taught}");
        for name in inactive {
            let phi = straight_phi(&default, name);
            assert!(
                phi == 0.0,
                "{} on {}'s straight line: {phi}",
                name,
                default.name()
            );
        }
        for (name, _) in scene.preferences() {
            let phi = straight_phi(&scene, name);
            assert!(phi > 0.01, "{name} on {taught}'s straight line: {phi}");
        }
    }
    let wide = Scene::from_file(scene_path("study_wide_taught.toml"), &robot).unwrap();
    let (closest, r, over_it) = past_the_laptop(&robot, &wide);
    assert!(
        0.2 * r < closest && closest < r && !over_it,
        "study-wide-taught's path comes inside the laptop's radius, beside it ({closest} vs {r}, over it: {over_it})"
    );
    let conflict = Scene::from_file(scene_path("study_conflict_taught.toml"), &robot).unwrap();
    let (closest, r, _) = past_the_laptop(&robot, &conflict);
    assert!(
        closest < 0.2 * r,
        "study-conflict-taught's path passes over the laptop ({closest})"
    );
}

const MINIMAL: &str = r#"
[table]
centre = [-0.45, 0.0, -0.05]
half_extents = [0.6, 0.85, 0.05]
[start]
q = [4.6, 3.0, 0.0, 1.3, 0.0, 3.0, 0.0]
[goal]
q = [1.6, 3.0, 0.0, 1.3, 0.0, 3.0, 0.0]
"#;

fn refused(text: &str, needles: &[&str]) {
    let err = Scene::from_toml_str(text, &Robot::jaco2()).unwrap_err();
    assert_message(&err, needles);
}

#[test]
fn defaults_and_the_programmatic_form() {
    let robot = Robot::jaco2();
    let scene = Scene::from_toml_str(MINIMAL, &robot).unwrap();
    assert_eq!(scene.name(), "scene text");
    assert!(scene.laptop().is_none() && scene.human().is_none());
    assert_eq!(scene.feature_settings().substeps, 1);
    assert_eq!(scene.feature_settings().cup_axis, -Vector3::y());
    assert_eq!(scene.obstacles().len(), 1);
    let table = AxisBox::new([-0.45, 0.0, -0.05], [0.6, 0.85, 0.05], "table").unwrap();
    let built = Scene::new(&robot, "scene text", table, scene.start(), scene.goal()).unwrap();
    assert_eq!(built, scene);
}

#[test]
fn unknown_fields_and_wrong_types() {
    refused(
        &format!("{MINIMAL}\ncolour = 'red'"),
        &["scene text", "unknown field `colour`"],
    );
    refused(
        &MINIMAL.replace(
            "half_extents = [0.6, 0.85, 0.05]",
            "half_extents = [0.6, 0.85, 0.05]\nheight = 1",
        ),
        &["unknown field `height`", "line 5"],
    );
    refused(
        &MINIMAL.replace("centre = [-0.45, 0.0, -0.05]", "centre = 'middle'"),
        &["centre", "invalid type: string"],
    );
    refused(
        &MINIMAL.replace("[start]\nq = [4.6", "[start]\nq = ['a'"),
        &["invalid type: string", "expected f64"],
    );
    refused(
        &MINIMAL.replace("[table]", "[tabel]"),
        &["unknown field `tabel`"],
    );
    refused(
        &MINIMAL.replace("[goal]\nq = [1.6, 3.0, 0.0, 1.3, 0.0, 3.0, 0.0]", ""),
        &["missing field `goal`"],
    );
}

#[test]
fn non_positive_sizes() {
    refused(
        &MINIMAL.replace("[0.6, 0.85, 0.05]", "[0.6, 0.0, 0.05]"),
        &["table half_extents is [0.6, 0.0, 0.05]", "> 0"],
    );
    let object = "\n[[objects]]\ntype = 'vase'\ncentre = [-0.5, 0, 0.1]\nhalf_extents = [0.05, -0.05, 0.1]\n";
    refused(
        &format!("{MINIMAL}{object}"),
        &["objects[0] (vase) half_extents is [0.05, -0.05, 0.1]"],
    );
    let laptop =
        "\n[laptop]\ncentre = [-0.5, 0, 0.01]\nhalf_extents = [0.1, 0.15, 0.01]\nradius = 0\n";
    refused(
        &format!("{MINIMAL}{laptop}"),
        &["laptop radius is 0", "> 0"],
    );
}

#[test]
fn bad_starts_goals_and_humans() {
    refused(
        &MINIMAL.replace("q = [4.6, 3.0, 0.0, 1.3, 0.0, 3.0, 0.0]", "q = [4.6, 3.0]"),
        &["start:", "2 joint values, expected 7"],
    );
    refused(
        &MINIMAL.replace(
            "q = [1.6, 3.0, 0.0, 1.3, 0.0, 3.0, 0.0]",
            "q = [1.6, 0.1, 0.0, 1.3, 0.0, 3.0, 0.0]",
        ),
        &[
            "goal:",
            "joint 1 ('j2s7s300_joint_2') is 0.1, outside its limits",
        ],
    );
    refused(
        &MINIMAL.replace(
            "q = [4.6, 3.0, 0.0, 1.3, 0.0, 3.0, 0.0]",
            "position = [3.0, 0.0, 0.5]",
        ),
        &["start: tip pose [3.0, 0.0, 0.5]", "out of reach"],
    );
    refused(
        &MINIMAL.replace(
            "q = [4.6, 3.0, 0.0, 1.3, 0.0, 3.0, 0.0]",
            "q = [4.6, 3.0, 0.0, 1.3, 0.0, 3.0, 0.0]\nposition = [0.3, 0, 0.4]",
        ),
        &["start: give exactly one of `q"],
    );
    refused(
        &format!("{MINIMAL}\n[human]\nradius = 0.4\n"),
        &["[human] needs exactly one of `point"],
    );
    refused(
        &format!("{MINIMAL}\n[features]\nsubsteps = 0\n"),
        &["features.substeps is 0"],
    );
    let err = Scene::from_file("/no/such/scene.toml", &Robot::jaco2()).unwrap_err();
    assert_message(&err, &["cannot read /no/such/scene.toml"]);
    let err = Scene::from_file(
        scene_path("../crates/amend-robot/robots/jaco2.urdf"),
        &Robot::jaco2(),
    )
    .unwrap_err();
    assert_message(&err, &["jaco2.urdf", "TOML parse error"]);
}
