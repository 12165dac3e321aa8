//! The errors of `amend-sim`.

use std::path::PathBuf;

use thiserror::Error;

/// Everything the simulator can refuse or fail at.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SimError {
    /// A user model name that does not exist.
    #[error("unknown user model '{0}', expected 'largest' or 'anywhere'")]
    UnknownUser(String),
    /// A configuration value out of range.
    #[error("in {file}: {field} is {value}, expected {expected}")]
    Config {
        /// The config file.
        file: String,
        /// The field.
        field: String,
        /// Its value, as written.
        value: String,
        /// What it must be.
        expected: String,
    },
    /// A configuration file that does not parse.
    #[error("cannot read the experiment config {file}: {message}")]
    ConfigSyntax {
        /// The file.
        file: String,
        /// What the parser said.
        message: String,
    },
    /// A results directory that holds another experiment.
    #[error(
        "{dir} holds results of a different configuration ({what}); use another --out directory, or --overwrite to discard them"
    )]
    DifferentRun {
        /// The directory.
        dir: PathBuf,
        /// What differs.
        what: String,
    },
    /// A results directory with an unfinished run, without --resume.
    #[error(
        "{dir} holds an unfinished run of this configuration ({done} of {total} runs done); use --resume to continue it or --overwrite to start over"
    )]
    Unfinished {
        /// The directory.
        dir: PathBuf,
        /// Runs finished.
        done: usize,
        /// Runs in all.
        total: usize,
    },
    /// A results file that cannot be parsed.
    #[error("{file} line {line}: {message}")]
    CorruptResults {
        /// The file.
        file: PathBuf,
        /// The 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A core error (a norm, a correction).
    #[error(transparent)]
    Core(#[from] amend_core::Error),
    /// A file system error (the operating system's reason is its source, printed after it).
    #[error("cannot access {path}")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Drawing a figure failed.
    #[error("cannot draw {figure}: {message}")]
    Figure {
        /// The figure's file.
        figure: String,
        /// What failed.
        message: String,
    },
    /// Merging shards that do not belong together.
    #[error("cannot merge: {0}")]
    Merge(String),
    /// A task could not be set up or a learning step was refused (scene, robot, features,
    /// weights, a correction, a learner's input).
    #[error(transparent)]
    Learn(#[from] amend_learn::LearnError),
    /// The robot: kinematics, inverse kinematics, a scene.
    #[error(transparent)]
    Robot(#[from] amend_robot::RobotError),
    /// A built-in profile name that does not exist.
    #[error(
        "there is no built-in profile '{name}': the profiles are {known} (or give --config FILE)"
    )]
    UnknownProfile {
        /// The name given.
        name: String,
        /// The built-in names, comma separated.
        known: String,
    },
    /// A norm and learner that were not tuned.
    #[error(
        "no tuned beta for learner {learner} under norm {norm}: tuning.json does not belong to this configuration"
    )]
    Untuned {
        /// The learner.
        learner: String,
        /// The norm.
        norm: String,
    },
    /// A comparison of norms that cannot be made (a bad level, a test the data refuses).
    #[error("cannot compare the norms: {0}")]
    Compare(String),
}

impl SimError {
    /// Wraps an I/O error with its path.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SimError::Io {
            path: path.into(),
            source,
        }
    }
}
