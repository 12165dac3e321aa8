//! The scenes built into amend, so that every command and library runs from anywhere without
//! the repository's files: the two scenes of the paper's user study, the prior art's scene, the
//! studio's practice scene and the study scenes' taught variants (`study-wide-taught`,
//! `study-conflict-taught`: every feature whose weight participants teach is active on the
//! straight line, so every one can be learned; docs/STUDIO.md).
//!
//! Their TOML lives in this crate (`scenes/`); the repository's `scenes/` folder holds the same
//! files for people to read and copy, kept equal by a test.

use crate::error::{Result, RobotError};
use crate::robot::Robot;
use crate::scene::Scene;

/// (name, TOML) of every built-in scene.
pub const BUILTIN_SCENES: [(&str, &str); 6] = [
    ("study-wide", include_str!("../scenes/study_wide.toml")),
    (
        "study-conflict",
        include_str!("../scenes/study_conflict.toml"),
    ),
    ("prior-art", include_str!("../scenes/prior_art.toml")),
    ("practice", include_str!("../scenes/practice.toml")),
    (
        "study-wide-taught",
        include_str!("../scenes/study_wide_taught.toml"),
    ),
    (
        "study-conflict-taught",
        include_str!("../scenes/study_conflict_taught.toml"),
    ),
];

/// The names of the built-in scenes of the paper's user study (not their taught variants).
pub const STUDY_SCENE_NAMES: [&str; 2] = ["study-wide", "study-conflict"];

/// The TOML of a built-in scene, by name.
pub fn builtin_scene(name: &str) -> Option<&'static str> {
    BUILTIN_SCENES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

impl Scene {
    /// A built-in scene (`study-wide`, `study-conflict`, `prior-art`, `practice`,
    /// `study-wide-taught`, `study-conflict-taught`) for `robot`.
    pub fn builtin(name: &str, robot: &Robot) -> Result<Scene> {
        let text = builtin_scene(name).ok_or_else(|| RobotError::UnknownScene {
            name: name.to_string(),
            known: BUILTIN_SCENES
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", "),
        })?;
        Scene::from_toml_str(text, robot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The repository's `scenes/` files are the built-in ones, byte for byte.
    #[test]
    fn the_repository_scenes_are_the_built_in_ones() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
        for (name, text) in BUILTIN_SCENES {
            let file = dir.join(format!("{}.toml", name.replace('-', "_")));
            let on_disk = std::fs::read_to_string(&file)
                .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
            assert_eq!(
                on_disk,
                text,
                "{} differs from the built-in {name}",
                file.display()
            );
        }
        let robot = Robot::jaco2();
        for (name, _) in BUILTIN_SCENES {
            Scene::builtin(name, &robot).unwrap();
        }
        let err = Scene::builtin("study-wid", &robot).unwrap_err().to_string();
        assert!(
            err.contains("'study-wid'") && err.contains("study-wide"),
            "{err}"
        );
    }
}
