//! The one error type of `amend-ros`.

use thiserror::Error;

/// Everything the bridge can refuse or fail at; each message names the bad value and what was
/// expected.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum BridgeError {
    /// A config file that does not parse or holds a bad value.
    #[error("config {file}: {message}")]
    Config {
        /// The file.
        file: String,
        /// What is wrong, naming the field.
        message: String,
    },
    /// The arm, scene or learning setup does not load.
    #[error("{0}")]
    Setup(String),
    /// A file that cannot be read or written.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The ROS master or a peer cannot be reached or refused us.
    #[error("ROS: {0}")]
    Ros(String),
    /// The learning step failed.
    #[error("the learning step failed: {0}")]
    Learn(#[from] amend_learn::LearnError),
    /// The study database failed.
    #[error("the database: {0}")]
    Store(#[from] amend_study::StudyError),
}

/// `Result` with [`BridgeError`].
pub type Result<T> = std::result::Result<T, BridgeError>;
