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
    /// A file system error.
    #[error("{path}: {source}")]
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
    /// A task could not be set up (scene, robot).
    #[error("{0}")]
    Task(String),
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
