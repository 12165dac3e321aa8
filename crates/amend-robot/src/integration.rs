//! What a scene's path features integrate over: a setting of the scene (`integration` in its
//! TOML) that the features read, so it sits below both.

/// What the path features integrate over.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Integration {
    /// Time, the trajectory's parameter (evenly timed waypoints): the paper's features. Moving
    /// faster past an object lowers its cost without leaving the path.
    #[default]
    Time,
    /// The tip's path length, divided by the straight distance from the start's tip to the
    /// goal's (a constant of the task, so values stay near the time integral's): re-timing
    /// along the same path changes nothing, only the path does.
    PathLength,
}
