//! The experimenter's view: `/experimenter` and its API under `/api/experimenter/`.
//!
//! It lists the study sessions with their cells and progress, the balance per cell (the
//! counts the assignment uses), voids and restores a session for a stated reason, keeps notes
//! per session, and shows a running session's latest events. It is not the participant's
//! door: whatever the access code and host check allow, these routes answer only requests
//! whose peer address is loopback, the machine the studio runs on ([`may_enter`]). A
//! participant's browser on another machine holds the access code (its cookie) and may use
//! the participant's page, never this one.

use std::net::SocketAddr;
use std::sync::Arc;

use axum::extract::{ConnectInfo, Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde::{Deserialize, Serialize};

use crate::app::{App, blocking};
use crate::assets;
use crate::assignment;
use crate::error::{Result, StudioError};
use crate::extract::{JsonBody, Token};
use crate::session::with_store;
use crate::store::{Event, LatestDrag, Note, StudySession};
use amend_study::StudyError;

/// Events the live view shows, newest first.
pub const LIVE_EVENTS: usize = 25;

/// Longest void or restore reason, in characters.
pub const REASON_LIMIT: usize = 500;

/// Longest note, in characters.
pub const NOTE_LIMIT: usize = 2000;

/// The experimenter's routes, each behind the loopback check.
pub(crate) fn routes() -> Router<Arc<App>> {
    Router::new()
        .route(
            "/experimenter",
            get(|| async { assets::serve("experimenter.html") }),
        )
        .route("/api/experimenter/study", get(overview))
        .route("/api/experimenter/sessions/{token}", get(live))
        .route("/api/experimenter/sessions/{token}/void", post(void))
        .route("/api/experimenter/sessions/{token}/restore", post(restore))
        .route("/api/experimenter/sessions/{token}/notes", post(note))
        .route_layer(middleware::from_fn(loopback_only))
}

/// Whether a request from `peer` may use the experimenter's view: only from loopback (an
/// IPv4 address mapped into IPv6 counts as the IPv4 one). An unknown peer is refused: the
/// studio always knows it (`serve_with` records it), so not knowing it means another way in.
pub fn may_enter(peer: Option<SocketAddr>) -> std::result::Result<(), String> {
    match peer {
        Some(peer) if peer.ip().to_canonical().is_loopback() => Ok(()),
        Some(peer) => Err(format!(
            "The experimenter's view opens only on the computer amend studio runs on, and this request came from {}: open http://127.0.0.1:PORT/experimenter in a browser there (with --host, listen on 0.0.0.0 so that 127.0.0.1 is served too).",
            peer.ip().to_canonical()
        )),
        None => Err(
            "The experimenter's view opens only on the computer amend studio runs on, and this request's address is unknown: open http://127.0.0.1:PORT/experimenter in a browser there."
                .into(),
        ),
    }
}

async fn loopback_only(request: Request, next: Next) -> Response {
    let peer = request
        .extensions()
        .get::<ConnectInfo<SocketAddr>>()
        .map(|c| c.0);
    match may_enter(peer) {
        Ok(()) => next.run(request).await,
        Err(message) => {
            let mut response = (
                StatusCode::FORBIDDEN,
                Json(serde_json::json!({ "error": message })),
            )
                .into_response();
            response
                .headers_mut()
                .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
            response
        }
    }
}

/// One cell of the design and how many take part in it.
#[derive(Debug, Clone, Serialize)]
pub struct CellBalance {
    /// The cell's number, as stored.
    pub cell: usize,
    /// Its scene.
    pub scene: String,
    /// Its location instruction.
    pub instruction: String,
    /// Its order of the norms.
    pub order: Vec<String>,
    /// Its sessions that count (the assignment's count: voided ones left out).
    pub participants: usize,
    /// Its voided sessions.
    pub voided: usize,
}

/// `GET /api/experimenter/study`.
#[derive(Debug, Clone, Serialize)]
pub struct Overview {
    /// The protocol new sessions follow (the balance is its).
    pub protocol: String,
    /// Every study session, newest first (of any protocol).
    pub sessions: Vec<StudySession>,
    /// The protocol's cells.
    pub balance: Vec<CellBalance>,
    /// The cell the next participant gets.
    pub next_cell: usize,
    /// Labels of one study differing only in case, from before they were compared so.
    pub label_clashes: Vec<[String; 2]>,
}

/// `GET /api/experimenter/sessions/{token}`: the live view.
#[derive(Debug, Clone, Serialize)]
pub struct LiveView {
    /// The session, with its progress.
    pub session: StudySession,
    /// Its latest events, newest first.
    pub events: Vec<Event>,
    /// Its notes, oldest first.
    pub notes: Vec<Note>,
    /// The participant's latest drag (the page draws its cup target while it belongs to the
    /// correction in progress).
    pub drag: Option<LatestDrag>,
}

/// `POST .../void` and `POST .../restore`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReasonRequest {
    /// Why (required: 1 to [`REASON_LIMIT`] characters).
    pub reason: String,
}

/// `POST .../notes`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoteRequest {
    /// The note (1 to [`NOTE_LIMIT`] characters).
    pub text: String,
}

/// `text` trimmed, if it has 1 to `limit` characters and no control characters but line
/// breaks and tabs; else a refusal naming `what`.
fn checked_text<'a>(text: &'a str, what: &str, limit: usize) -> Result<&'a str> {
    let text = text.trim();
    let length = text.chars().count();
    if length == 0 {
        return Err(StudioError::BadRequest(format!(
            "{what} is empty: write one (1 to {limit} characters)"
        )));
    }
    if length > limit {
        return Err(StudioError::BadRequest(format!(
            "{what} has {length} characters: at most {limit}"
        )));
    }
    if let Some(c) = text
        .chars()
        .find(|c| c.is_control() && !matches!(c, '\n' | '\t'))
    {
        return Err(StudioError::BadRequest(format!(
            "{what} holds the control character U+{:04X}: only text, line breaks and tabs",
            u32::from(c)
        )));
    }
    Ok(text)
}

async fn overview(State(app): State<Arc<App>>) -> Result<Json<Overview>> {
    let worker = Arc::clone(&app);
    let overview = blocking(move || {
        let protocol = &worker.protocol;
        let (sessions, counts, label_clashes) = with_store(&worker.store, |s| {
            Ok::<_, StudyError>((
                s.study_sessions()?,
                s.cell_counts(&protocol.name)?,
                s.label_clashes()?,
            ))
        })?;
        let balance = assignment::cells(protocol)
            .into_iter()
            .map(|c| CellBalance {
                cell: c.cell,
                scene: protocol.scenes[c.scene].clone(),
                instruction: c.instruction.to_string(),
                order: c
                    .order
                    .iter()
                    .map(|&k| protocol.norms[k].name.clone())
                    .collect(),
                participants: counts.get(c.cell).copied().unwrap_or(0),
                voided: sessions
                    .iter()
                    .filter(|s| {
                        s.protocol == protocol.name && s.cell == Some(c.cell) && s.voided.is_some()
                    })
                    .count(),
            })
            .collect();
        Ok(Overview {
            protocol: protocol.name.clone(),
            next_cell: assignment::next(protocol, &counts).cell,
            sessions,
            balance,
            label_clashes,
        })
    })
    .await?;
    Ok(Json(overview))
}

fn live_view(app: &App, token: &str) -> Result<LiveView> {
    with_store(&app.store, |s| {
        Ok::<_, StudyError>(LiveView {
            session: s.study_session(token)?,
            events: s.events(token, LIVE_EVENTS)?,
            notes: s.notes(token)?,
            drag: s.latest_drag(token)?,
        })
    })
}

async fn live(State(app): State<Arc<App>>, Token(token): Token) -> Result<Json<LiveView>> {
    Ok(Json(blocking(move || live_view(&app, &token)).await?))
}

async fn void(
    State(app): State<Arc<App>>,
    Token(token): Token,
    JsonBody(request): JsonBody<ReasonRequest>,
) -> Result<Json<LiveView>> {
    set_voided(app, token, true, request).await
}

async fn restore(
    State(app): State<Arc<App>>,
    Token(token): Token,
    JsonBody(request): JsonBody<ReasonRequest>,
) -> Result<Json<LiveView>> {
    set_voided(app, token, false, request).await
}

async fn set_voided(
    app: Arc<App>,
    token: String,
    void: bool,
    request: ReasonRequest,
) -> Result<Json<LiveView>> {
    let view = blocking(move || {
        let what = if void {
            "the reason for voiding"
        } else {
            "the reason for restoring"
        };
        let reason = checked_text(&request.reason, what, REASON_LIMIT)?;
        with_store(&app.store, |s| s.set_voided(&token, void, reason))?;
        live_view(&app, &token)
    })
    .await?;
    Ok(Json(view))
}

async fn note(
    State(app): State<Arc<App>>,
    Token(token): Token,
    JsonBody(request): JsonBody<NoteRequest>,
) -> Result<(StatusCode, Json<LiveView>)> {
    let view = blocking(move || {
        let text = checked_text(&request.text, "the note", NOTE_LIMIT)?;
        with_store(&app.store, |s| s.add_note(&token, text))?;
        live_view(&app, &token)
    })
    .await?;
    Ok((StatusCode::CREATED, Json(view)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_loopback_peers_may_enter() {
        for peer in [
            "127.0.0.1:50000",
            "127.8.9.10:1",
            "[::1]:50000",
            "[::ffff:127.0.0.1]:2",
        ] {
            assert_eq!(may_enter(Some(peer.parse().unwrap())), Ok(()), "{peer}");
        }
        for (peer, shown) in [
            ("192.168.1.7:50000", "192.168.1.7"),
            ("0.0.0.0:1", "0.0.0.0"),
            ("[fe80::1]:1", "fe80::1"),
            ("[::ffff:10.0.0.3]:1", "10.0.0.3"),
        ] {
            let refused = may_enter(Some(peer.parse().unwrap())).unwrap_err();
            assert!(
                refused.contains(&format!("this request came from {shown}:")),
                "{peer}: {refused}"
            );
        }
        assert!(may_enter(None).unwrap_err().contains("address is unknown"));
    }

    #[test]
    fn reasons_and_notes_are_checked() {
        assert_eq!(
            checked_text("  left early \n", "r", 20).unwrap(),
            "left early"
        );
        assert_eq!(checked_text("a\tb\nc", "r", 20).unwrap(), "a\tb\nc");
        let empty = checked_text(" \n ", "the reason for voiding", 20).unwrap_err();
        assert!(
            empty
                .to_string()
                .contains("the reason for voiding is empty"),
            "{empty}"
        );
        let long = checked_text(&"é".repeat(21), "the note", 20).unwrap_err();
        assert!(
            long.to_string().contains("has 21 characters: at most 20"),
            "{long}"
        );
        let control = checked_text("a\u{7}b", "the note", 20).unwrap_err();
        assert!(control.to_string().contains("U+0007"), "{control}");
        assert_eq!(
            checked_text(&"é".repeat(20), "n", 20)
                .unwrap()
                .chars()
                .count(),
            20
        );
    }
}
