//! The studio's HTTP API as the load generator speaks it: the few fields of each answer a
//! simulated participant reads (serde skips the rest), and one call that times a request from
//! sending it to the last byte of the answer.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper::{Method, Request, header};
use hyper_util::client::legacy::Client;
use hyper_util::client::legacy::connect::HttpConnector;
use hyper_util::rt::TokioExecutor;
use serde::Deserialize;
use serde::de::DeserializeOwned;
use serde_json::Value;

/// A request that takes longer than this is a transport error (the benchmark stays bounded).
const TIMEOUT: Duration = Duration::from_secs(30);

/// The session's view (`GET /api/sessions/{token}` and the answer to create, correct, answer).
#[derive(Debug, Deserialize)]
pub struct View {
    pub token: String,
    pub phase: String,
    pub iteration: usize,
    pub plan: PathView,
    pub scene: SceneView,
    pub norms: Option<Vec<String>>,
    pub plan_ms: Option<f64>,
}

/// A trajectory as the page draws it: its waypoints and the cup at each.
#[derive(Debug, Deserialize)]
pub struct PathView {
    pub waypoints: Vec<Vec<f64>>,
    pub tips: Vec<[f64; 3]>,
}

/// The static scene: its boxes (the table's top bounds a cup target) and the joints' ranges.
#[derive(Debug, Deserialize)]
pub struct SceneView {
    pub boxes: Vec<BoxView>,
    pub joints: Vec<JointView>,
}

#[derive(Debug, Deserialize)]
pub struct BoxView {
    pub label: String,
    pub centre: [f64; 3],
    pub half_extents: [f64; 3],
}

#[derive(Debug, Deserialize)]
pub struct JointView {
    pub limits: Option<[f64; 2]>,
}

/// The answer to a drag.
#[derive(Debug, Deserialize)]
pub struct DragAnswer {
    /// The preview's row id in the database.
    pub preview: i64,
    pub waypoint: usize,
    pub q: Vec<f64>,
    pub server_ms: ServerTimes,
}

#[derive(Debug, Deserialize)]
pub struct ServerTimes {
    pub total: f64,
}

/// A request's outcome and when it was sent and answered, in seconds since the run's origin.
#[derive(Debug)]
pub struct Timed<T> {
    pub start: f64,
    pub end: f64,
    pub outcome: Result<T, String>,
}

impl<T> Timed<T> {
    /// Milliseconds from sending to the answer's last byte.
    pub fn ms(&self) -> f64 {
        (self.end - self.start) * 1e3
    }
}

/// A client of one studio: hyper's pooled HTTP/1.1 client, which keeps each participant's
/// connection alive between requests as a browser does. It connects to the address itself
/// (no proxy from the environment can sit between the benchmark and loopback).
#[derive(Clone)]
pub struct Api {
    http: Client<HttpConnector, Full<Bytes>>,
    base: String,
    origin: Instant,
}

impl Api {
    /// A client of the studio at `address`; times are measured from `origin`.
    pub fn new(address: SocketAddr, origin: Instant) -> anyhow::Result<Self> {
        let http = Client::builder(TokioExecutor::new()).build_http();
        Ok(Api {
            http,
            base: format!("http://{address}"),
            origin,
        })
    }

    /// Seconds since the run's origin.
    pub fn now(&self) -> f64 {
        self.origin.elapsed().as_secs_f64()
    }

    /// `GET path`, its answer read as `T`.
    pub async fn get<T: DeserializeOwned>(&self, path: &str) -> Timed<T> {
        let route = format!("GET {}", route_of(path));
        let request = self.request(Method::GET, path, Bytes::new());
        self.exchange(request, &route, |b| parse(b, &route)).await
    }

    /// `POST path` with a JSON body, its answer read as `T`.
    pub async fn post<T: DeserializeOwned>(&self, path: &str, body: &Value) -> Timed<T> {
        let route = format!("POST {}", route_of(path));
        let request = self.post_request(path, body);
        self.exchange(request, &route, |b| parse(b, &route)).await
    }

    /// `POST path` with a JSON body, answered with no content (204).
    pub async fn post_empty(&self, path: &str, body: &Value) -> Timed<()> {
        let route = format!("POST {}", route_of(path));
        let request = self.post_request(path, body);
        self.exchange(request, &route, |_| Ok(())).await
    }

    fn post_request(&self, path: &str, body: &Value) -> Request<Full<Bytes>> {
        self.request(Method::POST, path, Bytes::from(body.to_string()))
    }

    fn request(&self, method: Method, path: &str, body: Bytes) -> Request<Full<Bytes>> {
        let mut request = Request::builder()
            .method(method)
            .uri(format!("{}{path}", self.base));
        if !body.is_empty() {
            request = request.header(header::CONTENT_TYPE, "application/json");
        }
        request
            .body(Full::new(body))
            .expect("a request from a valid address and path")
    }

    /// Sends the request and reads the whole answer; the clock stops at its last byte, before
    /// `read` parses it. A non-2xx status or a transport failure is an error naming `route`.
    async fn exchange<T>(
        &self,
        request: Request<Full<Bytes>>,
        route: &str,
        read: impl FnOnce(&[u8]) -> Result<T, String>,
    ) -> Timed<T> {
        let start = self.now();
        let answer = async {
            let response = self.http.request(request).await.map_err(|e| chain(&e))?;
            let status = response.status();
            let bytes = response
                .into_body()
                .collect()
                .await
                .map_err(|e| chain(&e))?
                .to_bytes();
            Ok::<_, String>((status, bytes))
        };
        let answer = match tokio::time::timeout(TIMEOUT, answer).await {
            Ok(answer) => answer,
            Err(_) => Err(format!("no answer within {} s", TIMEOUT.as_secs())),
        };
        let end = self.now();
        let outcome = match answer {
            Err(e) => Err(format!("{route}: {e}")),
            Ok((status, bytes)) if !status.is_success() => {
                Err(format!("{route}: HTTP {status}: {}", error_message(&bytes)))
            }
            Ok((_, bytes)) => read(&bytes),
        };
        Timed {
            start,
            end,
            outcome,
        }
    }
}

fn parse<T: DeserializeOwned>(body: &[u8], route: &str) -> Result<T, String> {
    serde_json::from_slice(body)
        .map_err(|e| format!("{route}: the answer is not the JSON expected: {e}"))
}

/// `/api/sessions/0123.../drag` as `/api/sessions/{token}/drag`, for messages.
fn route_of(path: &str) -> String {
    match path.strip_prefix("/api/sessions/") {
        Some(rest) => match rest.split_once('/') {
            Some((_, action)) => format!("/api/sessions/{{token}}/{action}"),
            None => "/api/sessions/{token}".into(),
        },
        None => path.to_string(),
    }
}

/// The studio's `{"error": "..."}`, or the body's first characters.
fn error_message(body: &[u8]) -> String {
    #[derive(Deserialize)]
    struct Error {
        error: String,
    }
    match serde_json::from_slice::<Error>(body) {
        Ok(e) => e.error,
        Err(_) => String::from_utf8_lossy(&body[..body.len().min(200)]).into_owned(),
    }
}

/// An error with its causes, which hyper's own message leaves out.
fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(cause) = source {
        text.push_str(&format!(": {cause}"));
        source = cause.source();
    }
    text
}
