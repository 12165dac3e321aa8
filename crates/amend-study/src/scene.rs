//! Which scene a study names: a built-in study scene, or a file beside the protocol.

use std::path::{Path, PathBuf};

use amend_robot::builtin_scene;

use crate::error::{Result, StudyError};

/// A scene's name and TOML: a built-in study scene, or a file (relative to `dir`).
pub fn resolve_scene(entry: &str, dir: Option<&Path>) -> Result<(String, String)> {
    if let Some(text) = builtin_scene(entry) {
        return Ok((entry.to_string(), text.to_string()));
    }
    let path = match dir {
        Some(dir) => dir.join(entry),
        None => PathBuf::from(entry),
    };
    let text = std::fs::read_to_string(&path).map_err(|source| StudyError::Io {
        context: format!(
            "scene '{entry}' is not a built-in scene (study-wide, study-conflict, prior-art, practice, study-wide-taught, study-conflict-taught) and {} cannot be read",
            path.display()
        ),
        source,
    })?;
    Ok((entry.to_string(), text))
}
