//! The one error type of `amend-study`. Variants a caller's input can cause carry the bad value
//! and say what was expected; the studio answers each with its HTTP status.

use thiserror::Error;

/// Everything the study's protocol, store, export and analysis can refuse or fail at.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A value that is malformed or out of range (a rating, an intake answer, an analysis
    /// request).
    #[error("{0}")]
    BadRequest(String),
    /// A session, participant or row that does not exist.
    #[error("{0}")]
    NotFound(String),
    /// A write that does not fit what is stored, e.g. a second answer to the same question.
    #[error("{0}")]
    Conflict(String),
    /// A protocol file that does not parse or holds a bad value.
    #[error("protocol {file}: {message}")]
    Protocol {
        /// The file (or "built-in").
        file: String,
        /// What is wrong, naming the field.
        message: String,
    },
    /// The study database.
    #[error("database {context}: {source}")]
    Database {
        /// What was being done.
        context: String,
        /// SQLite's error.
        #[source]
        source: rusqlite::Error,
    },
    /// A database whose content is not what the studio wrote (a schema from elsewhere, a
    /// hand-edited row).
    #[error("database holds unexpected data: {0}")]
    Corrupt(String),
    /// Reading or writing a file.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A learning step that should not fail did (a bug, reported rather than panicking).
    #[error("internal error in learning: {0}")]
    Learn(#[from] amend_learn::LearnError),
}

/// The result type of the study crate.
pub type Result<T, E = StudyError> = std::result::Result<T, E>;

impl StudyError {
    /// Wraps an SQLite error with what was being done.
    pub fn db(context: impl Into<String>) -> impl FnOnce(rusqlite::Error) -> StudyError {
        let context = context.into();
        move |source| StudyError::Database { context, source }
    }
}
