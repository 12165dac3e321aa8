//! The one error type of `amend-studio`, and how each kind of error answers over HTTP.

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use thiserror::Error;

/// Everything the studio can refuse or fail at. Variants that a request can cause carry the
/// bad value and say what was expected; they answer 4xx. The others answer 500.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum StudioError {
    /// A request that is malformed or carries a bad value (400).
    #[error("{0}")]
    BadRequest(String),
    /// A request body above the size cap (413).
    #[error("the request body is larger than the {limit} byte limit")]
    TooLarge {
        /// The cap, in bytes.
        limit: usize,
    },
    /// A request without the studio's access token, or with another one (401).
    #[error("{0}")]
    Unauthorized(String),
    /// A client that started more sessions than the limit allows (429).
    #[error("{0}")]
    TooManyRequests(String),
    /// A session, participant or route that does not exist (404).
    #[error("{0}")]
    NotFound(String),
    /// A request that does not fit the session's state, e.g. ratings while correcting (409).
    #[error("{0}")]
    Conflict(String),
    /// A valid request the robot cannot carry out, e.g. a cup position out of reach (422).
    #[error("{0}")]
    Unprocessable(String),
    /// A protocol file that does not parse or holds a bad value.
    #[error("protocol {file}: {message}")]
    Protocol {
        /// The file (or "built-in").
        file: String,
        /// What is wrong, naming the field.
        message: String,
    },
    /// A scene that does not load.
    #[error("scene {name}: {message}")]
    Scene {
        /// The scene's name or file.
        name: String,
        /// What the scene loader said.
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
    /// Reading or writing a file, or binding the socket.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A learning step or a plan that should not fail did (a bug, reported rather than
    /// panicking).
    #[error("internal error in learning: {0}")]
    Learn(#[from] amend_learn::LearnError),
    /// Kinematics that should not fail did (a bug, reported rather than panicking).
    #[error("internal error in the robot's kinematics: {0}")]
    Robot(#[from] amend_robot::RobotError),
    /// A worker thread stopped before answering (it panicked or was cancelled).
    #[error("internal error: a worker stopped: {0}")]
    Worker(#[from] tokio::task::JoinError),
    /// A request handler panicked (a bug; the server's log has the panic).
    #[error("internal error: the request failed unexpectedly")]
    Panicked,
    /// A server asked to listen beyond loopback without an access token.
    #[error(
        "listening on {0}, beyond loopback, needs an access token: serve with amend_studio::serve_with and Access::for_address"
    )]
    Unprotected(std::net::SocketAddr),
    /// A study started with another number of scenes than its protocol names.
    #[error("internal error: {loaded} scenes loaded for a protocol of {expected}")]
    SceneCount {
        /// Scenes loaded.
        loaded: usize,
        /// Scenes the protocol names.
        expected: usize,
    },
}

impl From<amend_study::StudyError> for StudioError {
    /// The study's errors keep their kind, and with it their HTTP status.
    fn from(e: amend_study::StudyError) -> Self {
        use amend_study::StudyError as S;
        match e {
            S::BadRequest(m) => StudioError::BadRequest(m),
            S::NotFound(m) => StudioError::NotFound(m),
            S::Conflict(m) => StudioError::Conflict(m),
            S::Protocol { file, message } => StudioError::Protocol { file, message },
            S::Database { context, source } => StudioError::Database { context, source },
            S::Corrupt(m) => StudioError::Corrupt(m),
            S::Io { context, source } => StudioError::Io { context, source },
            S::Learn(e) => StudioError::Learn(e),
            other => StudioError::Corrupt(other.to_string()),
        }
    }
}

/// The result type of the studio.
pub type Result<T, E = StudioError> = std::result::Result<T, E>;

impl StudioError {
    /// The HTTP status this error answers with.
    pub fn status(&self) -> StatusCode {
        match self {
            StudioError::BadRequest(_) => StatusCode::BAD_REQUEST,
            StudioError::TooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            StudioError::Unauthorized(_) => StatusCode::UNAUTHORIZED,
            StudioError::TooManyRequests(_) => StatusCode::TOO_MANY_REQUESTS,
            StudioError::NotFound(_) => StatusCode::NOT_FOUND,
            StudioError::Conflict(_) => StatusCode::CONFLICT,
            StudioError::Unprocessable(_) => StatusCode::UNPROCESSABLE_ENTITY,
            _ => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }
}

#[derive(Serialize)]
struct ErrorBody {
    error: String,
}

impl IntoResponse for StudioError {
    fn into_response(self) -> Response {
        let body = ErrorBody {
            error: self.to_string(),
        };
        (self.status(), Json(body)).into_response()
    }
}
