//! The errors of `amend-learn`.

use thiserror::Error;

/// What a learning step or a task can refuse or fail at. Every variant keeps its source.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum LearnError {
    /// The math: a correction, a norm, a learner's input.
    #[error(transparent)]
    Core(#[from] amend_core::Error),
    /// Posing a planning task: the scene, a feature name, weights.
    #[error(transparent)]
    Task(#[from] amend_plan::TaskError),
    /// The robot: kinematics, a scene file.
    #[error(transparent)]
    Robot(#[from] amend_robot::RobotError),
    /// Weights that do not fit the task's features.
    #[error("{len} weights given, expected {expected} (one per learned feature: {names})")]
    WeightCount {
        /// Given.
        len: usize,
        /// Learned features.
        expected: usize,
        /// Their names.
        names: String,
    },
    /// The norm's matrix at the correction cannot be factorised (measuring a correction's
    /// geometry for the confidence learner).
    #[error(
        "cannot measure the correction in the norm: {what} is not positive definite or is singular"
    )]
    Geometry {
        /// Which matrix.
        what: String,
    },
    /// A weight that is not a finite number.
    #[error("weight {index} ({feature}) is {value}, expected a finite number")]
    NonFiniteWeight {
        /// Its position.
        index: usize,
        /// The feature it weighs.
        feature: String,
        /// Its value.
        value: f64,
    },
}
