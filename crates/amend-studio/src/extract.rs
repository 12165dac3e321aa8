//! Request extractors that answer bad requests with the studio's JSON errors: a JSON body and
//! a session token in the path.

use axum::extract::rejection::JsonRejection;
use axum::extract::{FromRequest, FromRequestParts, Path, Request};
use axum::http::StatusCode;
use axum::http::request::Parts;
use serde::de::DeserializeOwned;

use crate::error::StudioError;

/// Request bodies above this many bytes are refused with 413 (the largest real request, a
/// correction with seven joint values, is about 300 bytes).
pub const BODY_LIMIT: usize = 16 * 1024;

/// A JSON request body, refused with a message when it is not one.
#[derive(Debug, Clone)]
pub struct JsonBody<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for JsonBody<T> {
    type Rejection = StudioError;

    async fn from_request(request: Request, state: &S) -> Result<Self, Self::Rejection> {
        match axum::Json::<T>::from_request(request, state).await {
            Ok(axum::Json(value)) => Ok(JsonBody(value)),
            Err(rejection) => Err(rejected(rejection)),
        }
    }
}

fn rejected(rejection: JsonRejection) -> StudioError {
    if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
        return StudioError::TooLarge { limit: BODY_LIMIT };
    }
    match rejection {
        JsonRejection::MissingJsonContentType(_) => StudioError::BadRequest(
            "expected a JSON body with the header Content-Type: application/json".into(),
        ),
        other => StudioError::BadRequest(format!(
            "the body is not the expected JSON: {}",
            other.body_text()
        )),
    }
}

/// Longest token accepted in a path: a real one has 32 hex digits.
const TOKEN_LENGTH: usize = 32;

/// A session token from the path, checked to look like one.
#[derive(Debug, Clone)]
pub struct Token(pub String);

impl<S: Send + Sync> FromRequestParts<S> for Token {
    type Rejection = StudioError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        let Path(token) = Path::<String>::from_request_parts(parts, state)
            .await
            .map_err(|e| StudioError::BadRequest(format!("bad session path: {}", e.body_text())))?;
        if token.len() == TOKEN_LENGTH && token.bytes().all(|b| b.is_ascii_hexdigit()) {
            Ok(Token(token))
        } else {
            Err(StudioError::NotFound(format!(
                "no session '{}': a session token is {TOKEN_LENGTH} hex digits",
                token.chars().take(64).collect::<String>()
            )))
        }
    }
}
