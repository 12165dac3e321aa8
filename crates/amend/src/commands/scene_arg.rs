//! `--scene NAME|FILE`: a built-in scene by name, or a scene TOML file.

use std::path::Path;

use amend_robot::{BUILTIN_SCENES, Robot, Scene, builtin_scene};
use anyhow::{Result, bail};

/// The scene `name` names for `robot`: a built-in one (study-wide, study-conflict,
/// prior-art, practice, study-wide-taught, study-conflict-taught) or the TOML file at that
/// path.
pub fn load_scene(name: &str, robot: &Robot) -> Result<Scene> {
    if builtin_scene(name).is_some() {
        return Ok(Scene::builtin(name, robot)?);
    }
    let path = Path::new(name);
    if !path.exists() {
        let names: Vec<&str> = BUILTIN_SCENES.iter().map(|(n, _)| *n).collect();
        let hint = amend_core::closest(&name.to_ascii_lowercase().replace('_', "-"), &names)
            .map(|n| format!(" (did you mean '{n}'?)"))
            .unwrap_or_default();
        bail!(
            "--scene {name} is neither a built-in scene ({}) nor an existing file{hint}",
            names.join(", ")
        );
    }
    Ok(Scene::from_file(path, robot)?)
}
