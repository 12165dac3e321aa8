//! The `[preferences]` of a scene: the weights a study's participants teach.

use amend_robot::{FeatureSet, Robot, Scene};
use std::sync::Arc;

use crate::common::assert_message;
use crate::scenes::scene_path;

#[test]
fn study_scenes_carry_their_preferences_and_they_name_real_features() {
    let robot = Arc::new(Robot::jaco2());
    for file in [
        "study_wide.toml",
        "study_conflict.toml",
        "study_wide_taught.toml",
        "study_conflict_taught.toml",
    ] {
        let scene = Scene::from_file(scene_path(file), &robot).unwrap();
        let names: Vec<&str> = scene
            .preferences()
            .iter()
            .map(|(n, _)| n.as_str())
            .collect();
        assert_eq!(names, ["laptop", "over_table", "table"], "{file}");
        let features = FeatureSet::from_scene(Arc::clone(&robot), &scene);
        let w = features.weights(scene.preferences()).unwrap();
        assert_eq!(w[features.index("table").unwrap()], 8.0);
    }
}

#[test]
fn bad_preferences_are_named() {
    let robot = Robot::jaco2();
    let base = std::fs::read_to_string(scene_path("study_wide.toml")).unwrap();
    let cut = base.find("[preferences]").unwrap();
    let with = |section: &str| format!("{}{section}", &base[..cut]);
    let err = Scene::from_toml_str(
        &with("[preferences]\nweights = { table = \"high\" }\n"),
        &robot,
    )
    .unwrap_err();
    assert_message(&err, &["preferences.weights.table", "expected a number"]);
    let err = Scene::from_toml_str(&with("[preferences]\nweights = { table = nan }\n"), &robot)
        .unwrap_err();
    assert_message(&err, &["preferred weight of table", "finite"]);
    let err =
        Scene::from_toml_str(&with("[preferences]\nweight = { table = 1 }\n"), &robot).unwrap_err();
    assert_message(&err, &["unknown field `weight`"]);
    assert!(
        Scene::from_toml_str(&with(""), &robot)
            .unwrap()
            .preferences()
            .is_empty()
    );
}
