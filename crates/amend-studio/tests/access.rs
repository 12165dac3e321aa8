//! Who may use the studio, over real sockets: a studio beyond loopback (its access, served on a
//! 127.0.0.1 listener, and, when this machine has one, on a real non-loopback address) refuses
//! every route without its token, lets the printed link in with a cookie, limits new sessions
//! per minute and bounds bodies; a loopback studio without a token works as it always has.
//!
//! The requests are written by hand (HTTP/1.1, one per connection), so each test says exactly
//! which `Host`, cookie and `Authorization` a request carries.

mod common;

use std::net::{IpAddr, SocketAddr, UdpSocket};
use std::num::NonZeroU32;

use amend_studio::{Access, AccessToken, App, Protocol, StudioConfig, StudioError};
use serde_json::{Value, json};
use tempfile::TempDir;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::oneshot;

/// A short protocol so that the tests stay quick.
const PROTOCOL: &str = "waypoints = 11\nmax_corrections = 2\n";

fn app(dir: &TempDir) -> App {
    App::new(StudioConfig {
        protocol: Protocol::from_toml_str(PROTOCOL, "test protocol").unwrap(),
        protocol_dir: None,
        explore_scene: None,
        db: dir.path().join("study.sqlite"),
    })
    .unwrap()
}

/// A studio serving on a real socket until dropped.
struct Server {
    address: SocketAddr,
    token: Option<String>,
    stop: Option<oneshot::Sender<()>>,
    task: Option<tokio::task::JoinHandle<Result<(), StudioError>>>,
    _dir: TempDir,
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(task) = self.task.take() {
            task.abort();
        }
    }
}

/// Serves a fresh studio on `listener` under the access `access` makes of its address.
async fn start(listener: TcpListener, access: impl FnOnce(SocketAddr) -> Access) -> Server {
    let dir = TempDir::new().unwrap();
    let address = listener.local_addr().unwrap();
    let access = access(address);
    let token = access.token().map(|t| t.as_str().to_string());
    let (stop, stopped) = oneshot::channel::<()>();
    let app = app(&dir);
    let task = tokio::spawn(amend_studio::serve_with(listener, app, access, async {
        let _ = stopped.await;
    }));
    Server {
        address,
        token,
        stop: Some(stop),
        task: Some(task),
        _dir: dir,
    }
}

async fn loopback_listener() -> TcpListener {
    TcpListener::bind("127.0.0.1:0").await.unwrap()
}

/// A studio with the access it would have beyond loopback (any host, a fresh token, the
/// default limit on sessions), served on 127.0.0.1: the token check is the one a LAN address
/// gets, since `Access::for_address` gives exactly this off loopback (the unit tests of
/// `amend_studio::access` check that).
async fn beyond_loopback() -> Server {
    start(loopback_listener().await, |a| {
        Access::beyond_loopback(a.port(), AccessToken::generate().unwrap())
    })
    .await
}

/// One answer, as read off the socket.
#[derive(Debug)]
struct Reply {
    status: u16,
    headers: Vec<(String, String)>,
    body: String,
}

impl Reply {
    fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    fn json(&self) -> Value {
        serde_json::from_str(&self.body)
            .unwrap_or_else(|_| panic!("not JSON ({}): {}", self.status, self.body))
    }

    fn error(&self) -> String {
        self.json()["error"]
            .as_str()
            .unwrap_or_default()
            .to_string()
    }
}

/// A request as a browser or a script on another machine would send it.
struct Call<'a> {
    method: &'a str,
    path: String,
    host: Option<String>,
    headers: Vec<(&'a str, String)>,
    body: Option<String>,
}

fn get(path: impl Into<String>) -> Call<'static> {
    Call {
        method: "GET",
        path: path.into(),
        host: None,
        headers: Vec::new(),
        body: None,
    }
}

fn post(path: impl Into<String>, body: Value) -> Call<'static> {
    Call {
        method: "POST",
        body: Some(body.to_string()),
        ..get(path)
    }
}

impl<'a> Call<'a> {
    fn header(mut self, name: &'a str, value: impl Into<String>) -> Self {
        self.headers.push((name, value.into()));
        self
    }

    fn cookie(self, cookie: &str) -> Self {
        self.header("Cookie", cookie)
    }

    fn bearer(self, token: &str) -> Self {
        self.header("Authorization", format!("Bearer {token}"))
    }

    fn host(mut self, host: &str) -> Self {
        self.host = Some(host.to_string());
        self
    }

    fn raw_body(mut self, body: String) -> Self {
        self.body = Some(body);
        self
    }

    async fn send(self, server: &Server) -> Reply {
        let mut stream = TcpStream::connect(server.address).await.unwrap();
        let host = self.host.unwrap_or_else(|| server.address.to_string());
        let mut request = format!(
            "{} {} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n",
            self.method, self.path
        );
        for (name, value) in &self.headers {
            request.push_str(&format!("{name}: {value}\r\n"));
        }
        let body = self.body.unwrap_or_default();
        if !body.is_empty() || self.method == "POST" {
            request.push_str(&format!(
                "Content-Type: application/json\r\nContent-Length: {}\r\n",
                body.len()
            ));
        }
        request.push_str("\r\n");
        stream.write_all(request.as_bytes()).await.unwrap();
        // The server may answer (and close) before reading a body it refuses.
        let _ = stream.write_all(body.as_bytes()).await;
        let mut bytes = Vec::new();
        let _ = stream.read_to_end(&mut bytes).await;
        parse(&bytes)
    }
}

fn parse(bytes: &[u8]) -> Reply {
    let text = String::from_utf8_lossy(bytes);
    let (head, body) = text
        .split_once("\r\n\r\n")
        .unwrap_or_else(|| panic!("no HTTP answer: {text:?}"));
    let mut lines = head.split("\r\n");
    let status = lines
        .next()
        .and_then(|l| l.split(' ').nth(1))
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no status line: {head:?}"));
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect();
    let chunked = headers.iter().any(|(k, v)| {
        k.eq_ignore_ascii_case("transfer-encoding") && v.eq_ignore_ascii_case("chunked")
    });
    let body = if chunked {
        common::dechunk(body)
    } else {
        body.to_string()
    };
    Reply {
        status,
        headers,
        body,
    }
}

/// The `name=value` part of the reply's Set-Cookie, and the whole header.
fn cookie_of(reply: &Reply) -> (String, String) {
    let set = reply
        .header("set-cookie")
        .unwrap_or_else(|| panic!("no Set-Cookie in {reply:?}"))
        .to_string();
    let pair = set.split(';').next().unwrap().trim().to_string();
    (pair, set)
}

/// Every route the page and its scripts use, and one that does not exist.
fn every_route() -> Vec<Call<'static>> {
    let session = "0123456789abcdef0123456789abcdef";
    let mut calls = vec![
        get("/"),
        get("/?session=0123456789abcdef0123456789abcdef"),
        get("/assets/main.js"),
        get("/assets/api.js"),
        get("/assets/studio.css"),
        get("/assets/no-such-file.js"),
        get("/api/info"),
        get("/api/sessions"),
        post("/api/sessions", json!({"mode": "explore"})),
        get(format!("/api/sessions/{session}")),
        get("/no/such/route"),
    ];
    for action in [
        "begin",
        "drag",
        "correct",
        "ratings",
        "answer",
        "stop",
        "statements",
        "timings",
    ] {
        calls.push(post(format!("/api/sessions/{session}/{action}"), json!({})));
    }
    calls
}

async fn sessions_in_database(server: &Server) -> usize {
    let token = server.token.as_deref().unwrap();
    let reply = get("/api/sessions").bearer(token).send(server).await;
    assert_eq!(reply.status, 200, "{reply:?}");
    reply.json().as_array().unwrap().len()
}

#[tokio::test]
async fn without_the_token_every_route_is_refused() {
    let server = beyond_loopback().await;
    for call in every_route() {
        let what = format!("{} {}", call.method, call.path);
        let reply = call.send(&server).await;
        assert_eq!(reply.status, 401, "{what}: {reply:?}");
        let message = reply.error();
        assert!(
            message.contains("needs the link with its access code")
                && message.contains("open the link that amend studio printed"),
            "{what}: {message}"
        );
        assert_eq!(
            reply.header("www-authenticate"),
            Some("Bearer realm=\"amend studio\""),
            "{what}"
        );
        assert!(reply.header("set-cookie").is_none(), "{what}");
        assert!(
            !reply.body.contains("<html"),
            "{what}: the page is not served"
        );
    }
    assert_eq!(
        sessions_in_database(&server).await,
        0,
        "nothing was created"
    );
}

#[tokio::test]
async fn a_wrong_token_is_refused() {
    let server = beyond_loopback().await;
    let token = server.token.clone().unwrap();
    let cookie = format!("amend_studio_{}", server.address.port());
    let mut off_by_one = token.clone().into_bytes();
    off_by_one[31] = if off_by_one[31] == b'0' { b'1' } else { b'0' };
    let off_by_one = String::from_utf8(off_by_one).unwrap();
    let wrong = [
        off_by_one.clone(),
        token[..31].to_string(),
        format!("{token}0"),
        token
            .to_uppercase()
            .replace(|c: char| c.is_ascii_digit(), "X"),
        String::new(),
    ];
    for bad in &wrong {
        for call in [
            get(format!("/?token={bad}")),
            get("/assets/main.js").cookie(&format!("{cookie}={bad}")),
            get("/api/info").bearer(bad),
            post("/api/sessions", json!({"mode": "explore"})).bearer(bad),
        ] {
            let what = format!("{} {} with {bad:?}", call.method, call.path);
            let reply = call.send(&server).await;
            assert_eq!(reply.status, 401, "{what}: {reply:?}");
            assert!(
                reply.error().contains("not this studio's") || bad.is_empty(),
                "{what}: {}",
                reply.error()
            );
            assert!(reply.header("set-cookie").is_none(), "{what}");
        }
    }
    // The right token under another cookie's name (another studio's port) is not this one's.
    let reply = get("/api/info")
        .cookie(&format!("amend_studio_1={token}"))
        .send(&server)
        .await;
    assert_eq!(reply.status, 401);
    // Another studio's token is refused too.
    let other = beyond_loopback().await;
    let reply = get("/api/info")
        .bearer(other.token.as_deref().unwrap())
        .send(&server)
        .await;
    assert_eq!(reply.status, 401);
    assert_eq!(sessions_in_database(&server).await, 0);
}

#[tokio::test]
async fn the_printed_link_lets_a_browser_in_and_a_whole_correction_works() {
    let server = beyond_loopback().await;
    let token = server.token.clone().unwrap();
    // The experimenter opens the printed link: the page, and the cookie.
    let reply = get(format!("/?token={token}")).send(&server).await;
    assert_eq!(reply.status, 200, "{reply:?}");
    assert!(
        reply
            .body
            .contains("<script type=\"module\" src=\"/assets/main.js\">")
    );
    let (cookie, set_cookie) = cookie_of(&reply);
    assert_eq!(
        cookie,
        format!("amend_studio_{}={token}", server.address.port())
    );
    for attribute in ["Path=/", "HttpOnly", "SameSite=Strict"] {
        assert!(set_cookie.contains(attribute), "{set_cookie}");
    }
    // Everything after it carries the cookie alone, as a browser sends it: the page's files...
    for name in ["main.js", "api.js", "studio.css", "renderer.js"] {
        let reply = get(format!("/assets/{name}"))
            .cookie(&cookie)
            .send(&server)
            .await;
        assert_eq!(reply.status, 200, "{name}: {reply:?}");
        assert!(
            reply.header("set-cookie").is_none(),
            "set once, by the link"
        );
    }
    // ... a reload of the page, and the API: create, drag, correct.
    let reply = get("/?session=x").cookie(&cookie).send(&server).await;
    assert_eq!(reply.status, 200);
    let info = get("/api/info").cookie(&cookie).send(&server).await;
    assert_eq!(info.status, 200, "{info:?}");
    assert_eq!(info.json()["protocol"], "paper");
    let created = post("/api/sessions", json!({"mode": "explore"}))
        .cookie(&format!("other=1; {cookie}"))
        .send(&server)
        .await;
    assert_eq!(created.status, 201, "{created:?}");
    let view = created.json();
    let session = view["token"].as_str().unwrap().to_string();
    let plan = view["plan"]["waypoints"].clone();
    let mut q: Vec<f64> = serde_json::from_value(plan[4].clone()).unwrap();
    q[1] += 0.2;
    let at = |action: &str| format!("/api/sessions/{session}/{action}");
    let drag = post(
        at("drag"),
        json!({"waypoint": 4, "q": q, "norm": "velocity"}),
    )
    .cookie(&cookie)
    .send(&server)
    .await;
    assert_eq!(drag.status, 200, "{drag:?}");
    assert_eq!(drag.json()["corrected"]["waypoints"][4], json!(q));
    // A script may use the bearer header instead of the cookie.
    let corrected = post(
        at("correct"),
        json!({"waypoint": 4, "q": q, "norm": "velocity"}),
    )
    .bearer(&token)
    .send(&server)
    .await;
    assert_eq!(corrected.status, 200, "{corrected:?}");
    let after = corrected.json();
    assert_eq!(after["iteration"], 1);
    assert_ne!(after["plan"]["waypoints"], plan, "the robot replanned");
    let timing = post(at("timings"), json!({"kind": "commit", "ms": 12.5}))
        .cookie(&cookie)
        .send(&server)
        .await;
    assert_eq!(timing.status, 204, "{timing:?}");
    let shown = get(format!("/api/sessions/{session}"))
        .cookie(&cookie)
        .send(&server)
        .await;
    assert_eq!(shown.json()["iteration"], 1);
    // Any host name is accepted beyond loopback (the token is what is checked).
    let reply = get("/api/info")
        .host("lab-pc.local:8765")
        .cookie(&cookie)
        .send(&server)
        .await;
    assert_eq!(reply.status, 200);
    assert_eq!(sessions_in_database(&server).await, 1);
}

#[tokio::test]
async fn new_sessions_are_limited_per_client_and_minute() {
    // The default limit beyond loopback.
    let server = beyond_loopback().await;
    let token = server.token.clone().unwrap();
    let create = || post("/api/sessions", json!({"mode": "explore"})).bearer(&token);
    for k in 0..amend_studio::access::DEFAULT_SESSIONS_PER_MINUTE {
        let reply = create().send(&server).await;
        assert_eq!(reply.status, 201, "session {k}: {reply:?}");
    }
    let reply = create().send(&server).await;
    assert_eq!(reply.status, 429, "{reply:?}");
    let message = reply.error();
    assert!(
        message.contains("too many new sessions from 127.0.0.1: at most 10 a minute")
            && message.contains("try again in"),
        "{message}"
    );
    let wait: u64 = reply.header("retry-after").unwrap().parse().unwrap();
    assert!((1..=60).contains(&wait), "{wait}");
    // Refused before any work: nothing more in the database; the other routes still answer.
    assert_eq!(sessions_in_database(&server).await, 10);
    let reply = get("/api/info").bearer(&token).send(&server).await;
    assert_eq!(reply.status, 200);

    // A limit given: refused requests do not use it up.
    let server = start(loopback_listener().await, |a| {
        Access::beyond_loopback(a.port(), AccessToken::generate().unwrap())
            .with_sessions_per_minute(NonZeroU32::new(2).unwrap())
    })
    .await;
    let token = server.token.clone().unwrap();
    let create = |body: Value| post("/api/sessions", body).bearer(&token);
    assert_eq!(
        create(json!({"mode": "explore"}))
            .send(&server)
            .await
            .status,
        201
    );
    for _ in 0..5 {
        let reply = create(json!({"mode": "nonsense"})).send(&server).await;
        assert_eq!(reply.status, 400, "{reply:?}");
    }
    assert_eq!(
        create(json!({"mode": "study", "participant": "P01"}))
            .send(&server)
            .await
            .status,
        201
    );
    let reply = create(json!({"mode": "explore"})).send(&server).await;
    assert_eq!(reply.status, 429, "{reply:?}");
    assert!(
        reply.error().contains("at most 2 a minute"),
        "{}",
        reply.error()
    );
    // Without the token, the limit is not even reached: 401 first.
    let reply = post("/api/sessions", json!({"mode": "explore"}))
        .send(&server)
        .await;
    assert_eq!(reply.status, 401);
}

#[tokio::test]
async fn bodies_are_bounded() {
    let server = beyond_loopback().await;
    let token = server.token.clone().unwrap();
    let big = format!(
        "{{\"mode\": \"explore\", \"x\": \"{}\"}}",
        "a".repeat(17 * 1024)
    );
    let reply = post("/api/sessions", json!({}))
        .raw_body(big.clone())
        .bearer(&token)
        .send(&server)
        .await;
    assert_eq!(reply.status, 413, "{reply:?}");
    assert!(
        reply.error().contains("16384 byte limit"),
        "{}",
        reply.error()
    );
    // Without the token a body is not even read.
    let reply = post("/api/sessions", json!({}))
        .raw_body(big)
        .send(&server)
        .await;
    assert_eq!(reply.status, 401);
    assert_eq!(sessions_in_database(&server).await, 0);
}

#[tokio::test]
async fn loopback_without_a_token_works_as_before() {
    // `serve`, as `amend studio` without --host or --token does.
    let listener = loopback_listener().await;
    let address = listener.local_addr().unwrap();
    let dir = TempDir::new().unwrap();
    let (stop, stopped) = oneshot::channel::<()>();
    let task = tokio::spawn(amend_studio::serve(listener, app(&dir), async {
        let _ = stopped.await;
    }));
    let server = Server {
        address,
        token: None,
        stop: Some(stop),
        task: Some(task),
        _dir: dir,
    };
    let reply = get("/").send(&server).await;
    assert_eq!(reply.status, 200);
    assert!(reply.header("set-cookie").is_none());
    let reply = get("/assets/main.js")
        .host(&format!("localhost:{}", address.port()))
        .send(&server)
        .await;
    assert_eq!(reply.status, 200);
    // No limit on new sessions on loopback (a load test starts many).
    for k in 0..12 {
        let reply = post("/api/sessions", json!({"mode": "explore"}))
            .send(&server)
            .await;
        assert_eq!(reply.status, 201, "session {k}: {reply:?}");
    }
    // A stray token changes nothing.
    let reply = get("/api/sessions").bearer("whatever").send(&server).await;
    assert_eq!(reply.status, 200);
    assert_eq!(reply.json().as_array().unwrap().len(), 12);
    // The host check stays: another host name is refused.
    let reply = get("/api/info")
        .host(&format!("attacker.example:{}", address.port()))
        .send(&server)
        .await;
    assert_eq!(reply.status, 421, "{reply:?}");
    assert!(reply.error().contains("is not this studio's address"));
}

#[tokio::test]
async fn loopback_with_a_given_token_needs_it_and_keeps_the_host_check() {
    let given = AccessToken::parse("lab-study-2026_token.0123456789abcdef").unwrap();
    let server = start(loopback_listener().await, move |a| {
        Access::for_address(a, Some(given)).unwrap()
    })
    .await;
    let token = server.token.clone().unwrap();
    assert_eq!(token, "lab-study-2026_token.0123456789abcdef");
    assert_eq!(get("/").send(&server).await.status, 401);
    assert_eq!(get("/api/info").send(&server).await.status, 401);
    let reply = get(format!("/?token={token}")).send(&server).await;
    assert_eq!(reply.status, 200);
    let (cookie, _) = cookie_of(&reply);
    let reply = get("/api/info")
        .host(&format!("attacker.example:{}", server.address.port()))
        .cookie(&cookie)
        .send(&server)
        .await;
    assert_eq!(reply.status, 421, "the host check comes first: {reply:?}");
    let reply = get("/api/info").cookie(&cookie).send(&server).await;
    assert_eq!(reply.status, 200);
}

/// This machine's address on its default route, if it has one (a UDP `connect` sends nothing).
fn non_loopback_address() -> Option<IpAddr> {
    let socket = UdpSocket::bind("0.0.0.0:0").ok()?;
    socket.connect("203.0.113.1:9").ok()?;
    let ip = socket.local_addr().ok()?.ip();
    (!ip.is_loopback() && !ip.is_unspecified()).then_some(ip)
}

#[tokio::test]
async fn on_a_real_network_address_the_token_is_needed() {
    let Some(ip) = non_loopback_address() else {
        eprintln!("this machine has no non-loopback address: the test on one is skipped");
        return;
    };
    // `serve` alone refuses such a listener: it would have no token.
    let listener = TcpListener::bind((ip, 0)).await.unwrap();
    let address = listener.local_addr().unwrap();
    let dir = TempDir::new().unwrap();
    match amend_studio::serve(listener, app(&dir), async {}).await {
        Err(StudioError::Unprotected(a)) => assert_eq!(a, address),
        other => panic!("expected Unprotected, got {other:?}"),
    }
    // As `amend studio --host ADDR` serves it.
    let listener = TcpListener::bind((ip, 0)).await.unwrap();
    let server = start(listener, |a| Access::for_address(a, None).unwrap()).await;
    let token = server.token.clone().expect("a token off loopback");
    for call in every_route() {
        let what = format!("{} {}", call.method, call.path);
        assert_eq!(call.send(&server).await.status, 401, "{what} on {ip}");
    }
    let reply = get(format!("/?token={token}")).send(&server).await;
    assert_eq!(reply.status, 200, "{reply:?}");
    let (cookie, _) = cookie_of(&reply);
    let reply = post("/api/sessions", json!({"mode": "explore"}))
        .cookie(&cookie)
        .send(&server)
        .await;
    assert_eq!(reply.status, 201, "{reply:?}");
}
