//! The HTTP API. Every handler checks its request (the extractors, then the session's
//! actions), answers bad ones with 4xx and a JSON `{"error": "..."}`, and runs planning and
//! database work off the async threads. The experimenter's routes are in [`experimenter`],
//! behind their own door (loopback peers only).

pub mod experimenter;

use std::any::Any;
use std::sync::{Arc, Mutex};

use axum::Json;
use axum::Router;
use axum::extract::{DefaultBodyLimit, Path, Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde::Serialize;
use tower_http::catch_panic::CatchPanicLayer;

use crate::access::{self, Guard};
pub use crate::access::{Access, HostCheck};
use crate::app::{App, blocking};
use crate::assets;
use crate::error::{Result, StudioError};
use crate::extract::{BODY_LIMIT, JsonBody, Token};
use crate::intake::IntakeRequest;
use crate::session::{
    AnswerRequest, CorrectRequest, CreateRequest, DragAnswer, DragRequest, RatingsRequest, Session,
    SessionView, StatementsRequest, TimingRequest,
};
use crate::store::{SessionSummary, Store};

/// The studio's router, with its access rules in front of every route: the host check, the
/// token (if `access` needs one) and the limit on new sessions (if it has one). A
/// [`HostCheck`] alone is an [`Access`] without token or limit.
pub fn router(app: Arc<App>, access: impl Into<Access>) -> Router {
    let api = Router::new()
        .route("/", get(|| async { assets::serve("index.html") }))
        .route("/assets/{name}", get(asset))
        .route("/api/info", get(info))
        .route("/api/sessions", get(list).post(create))
        .route("/api/sessions/{token}", get(show))
        .route("/api/sessions/{token}/intake", post(intake))
        .route("/api/sessions/{token}/begin", post(begin))
        .route("/api/sessions/{token}/drag", post(drag))
        .route("/api/sessions/{token}/correct", post(correct))
        .route("/api/sessions/{token}/ratings", post(ratings))
        .route("/api/sessions/{token}/answer", post(answer))
        .route("/api/sessions/{token}/stop", post(stop))
        .route("/api/sessions/{token}/statements", post(statements))
        .route("/api/sessions/{token}/timings", post(timings))
        .merge(experimenter::routes())
        .fallback(|| async { StudioError::NotFound("no such page or API route".into()) })
        .method_not_allowed_fallback(|| async {
            (
                StatusCode::METHOD_NOT_ALLOWED,
                Json(serde_json::json!({"error": "this route does not take that method"})),
            )
        })
        .layer(DefaultBodyLimit::max(BODY_LIMIT))
        .with_state(app);
    let guard = Arc::new(Guard::new(access.into()));
    api.layer(middleware::from_fn(read_whole_body))
        .layer(middleware::from_fn(move |request: Request, next: Next| {
            let guard = Arc::clone(&guard);
            async move { access::check(&guard, request, next).await }
        }))
        .layer(CatchPanicLayer::custom(panic_response))
}

/// Reads each admitted request's body to its end (up to [`BODY_LIMIT`]) before any route or
/// extractor answers it. A route that takes no body (`begin`, `stop`), or a refusal before the
/// body is parsed (a bad token, an unknown route), would otherwise answer with the body still
/// unread; closing a connection with unread bytes makes the kernel reset it, and the reset can
/// reach the client before the answer: a failed request in a browser (found by the long
/// fuzzing campaign, docs/RELIABILITY.md). It runs after the access check, which refuses
/// without reading what an unknown client sends; a body over the limit is refused unread.
async fn read_whole_body(request: Request, next: Next) -> Response {
    let (parts, body) = request.into_parts();
    match axum::body::to_bytes(body, BODY_LIMIT).await {
        Ok(bytes) => {
            next.run(Request::from_parts(parts, axum::body::Body::from(bytes)))
                .await
        }
        Err(_) => StudioError::TooLarge { limit: BODY_LIMIT }.into_response(),
    }
}

fn panic_response(_: Box<dyn Any + Send + 'static>) -> Response {
    let mut response = StudioError::Panicked.into_response();
    response
        .headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    response
}

async fn asset(Path(name): Path<String>) -> Response {
    assets::serve(&name)
}

#[derive(Serialize)]
struct Info {
    version: &'static str,
    release_build: bool,
    protocol: String,
    explore_norms: Vec<String>,
    scenes: Vec<String>,
    explore_scene: String,
}

async fn info(State(app): State<Arc<App>>) -> Json<Info> {
    Json(Info {
        version: env!("CARGO_PKG_VERSION"),
        release_build: !cfg!(debug_assertions),
        protocol: app.protocol.name.clone(),
        explore_norms: app
            .protocol
            .explore_norms
            .iter()
            .map(|n| n.name.clone())
            .collect(),
        scenes: app.protocol.scenes.clone(),
        explore_scene: app.explore_world.name().to_string(),
    })
}

async fn list(State(app): State<Arc<App>>) -> Result<Json<Vec<SessionSummary>>> {
    let store = Arc::clone(&app.store);
    let sessions = blocking(move || crate::session::with_store(&store, |s| s.sessions())).await?;
    Ok(Json(sessions))
}

async fn create(
    State(app): State<Arc<App>>,
    JsonBody(request): JsonBody<CreateRequest>,
) -> Result<(StatusCode, Json<SessionView>)> {
    let worker = Arc::clone(&app);
    let session = blocking(move || {
        Session::create(
            &request,
            &worker.protocol,
            &worker.explore_world,
            &worker.study_worlds,
            worker.practice_world.as_ref(),
            &worker.store,
        )
    })
    .await?;
    let shared = app.insert(session).await;
    let guard = shared.lock_owned().await;
    let view = blocking(move || guard.view()).await?;
    Ok((StatusCode::CREATED, Json(view)))
}

async fn show(State(app): State<Arc<App>>, Token(token): Token) -> Result<Json<SessionView>> {
    act(&app, &token, |_, _| Ok(None)).await
}

/// Runs `action` on the session with `token` and answers with the session's view.
async fn act(
    app: &Arc<App>,
    token: &str,
    action: impl FnOnce(&mut Session, &Mutex<Store>) -> Result<Option<f64>> + Send + 'static,
) -> Result<Json<SessionView>> {
    let session = app.session(token).await?;
    let mut guard = session.lock_owned().await;
    let store = Arc::clone(&app.store);
    let view = blocking(move || {
        let plan_ms = action(&mut guard, &store)?;
        let mut view = guard.view()?;
        view.plan_ms = plan_ms;
        Ok(view)
    })
    .await?;
    Ok(Json(view))
}

async fn intake(
    State(app): State<Arc<App>>,
    Token(token): Token,
    JsonBody(request): JsonBody<IntakeRequest>,
) -> Result<Json<SessionView>> {
    act(&app, &token, move |s, store| {
        s.give_intake(&request, store).map(|_| None)
    })
    .await
}

async fn begin(State(app): State<Arc<App>>, Token(token): Token) -> Result<Json<SessionView>> {
    act(&app, &token, |s, store| s.begin(store).map(|_| None)).await
}

async fn drag(
    State(app): State<Arc<App>>,
    Token(token): Token,
    JsonBody(request): JsonBody<DragRequest>,
) -> Result<Json<DragAnswer>> {
    let session = app.session(&token).await?;
    let guard = session.lock_owned().await;
    let store = Arc::clone(&app.store);
    let answer = blocking(move || guard.drag(&request, &store)).await?;
    Ok(Json(answer))
}

async fn correct(
    State(app): State<Arc<App>>,
    Token(token): Token,
    JsonBody(request): JsonBody<CorrectRequest>,
) -> Result<Json<SessionView>> {
    act(&app, &token, move |s, store| {
        s.correct(&request, store).map(Some)
    })
    .await
}

async fn ratings(
    State(app): State<Arc<App>>,
    Token(token): Token,
    JsonBody(request): JsonBody<RatingsRequest>,
) -> Result<Json<SessionView>> {
    act(&app, &token, move |s, store| {
        s.rate(&request, store).map(|_| None)
    })
    .await
}

async fn answer(
    State(app): State<Arc<App>>,
    Token(token): Token,
    JsonBody(request): JsonBody<AnswerRequest>,
) -> Result<Json<SessionView>> {
    act(&app, &token, move |s, store| {
        s.answer(&request, store).map(|_| None)
    })
    .await
}

async fn stop(State(app): State<Arc<App>>, Token(token): Token) -> Result<Json<SessionView>> {
    act(&app, &token, |s, store| s.stop(store).map(|_| None)).await
}

async fn statements(
    State(app): State<Arc<App>>,
    Token(token): Token,
    JsonBody(request): JsonBody<StatementsRequest>,
) -> Result<Json<SessionView>> {
    act(&app, &token, move |s, store| {
        s.answer_statements(&request, store).map(|_| None)
    })
    .await
}

async fn timings(
    State(app): State<Arc<App>>,
    Token(token): Token,
    JsonBody(request): JsonBody<TimingRequest>,
) -> Result<StatusCode> {
    let session = app.session(&token).await?;
    let guard = session.lock_owned().await;
    let store = Arc::clone(&app.store);
    blocking(move || guard.record_timing(&request, &store)).await?;
    Ok(StatusCode::NO_CONTENT)
}
