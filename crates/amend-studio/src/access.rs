//! Who may use the studio. On loopback (the default) it accepts only the loopback host names, so
//! a web page elsewhere cannot reach it through DNS rebinding. Beyond loopback every request
//! (the page, its files and the API) must carry the studio's access token, and each client
//! address may start only so many sessions a minute. A studio on loopback asks for the token
//! too when it is given one.
//!
//! The token travels in a cookie: the printed link (`http://ADDR:PORT/?token=...`) carries it
//! once, the answer sets the cookie, and the browser then sends it with every request of the
//! page, including the ones no script can add a header to (the page's `<script>` and
//! stylesheet, the scripts' imports). Scripts may send `Authorization: Bearer TOKEN` instead.

use std::collections::{HashMap, VecDeque};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::num::NonZeroU32;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use axum::extract::{ConnectInfo, Request};
use axum::http::{HeaderMap, HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use rand::TryRngCore;
use subtle::ConstantTimeEq;

use crate::error::{Result, StudioError};

/// New sessions a client address may start in any minute, beyond loopback, unless told.
pub const DEFAULT_SESSIONS_PER_MINUTE: u32 = 10;

/// The window the session limit counts in.
const WINDOW: Duration = Duration::from_secs(60);

/// Which `Host` headers to accept. A page on another site can point its own host name at
/// 127.0.0.1 (DNS rebinding) and would then reach the studio; refusing host names the studio
/// was not opened under stops that.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HostCheck {
    /// Accept any host (the studio was told to listen beyond loopback, or in tests).
    Any,
    /// Accept only these `Host` values (e.g. `127.0.0.1:8080`, `localhost:8080`).
    Only(Vec<String>),
}

impl HostCheck {
    /// The host names a loopback studio on `port` is reached by.
    pub fn loopback(port: u16) -> Self {
        HostCheck::Only(vec![
            format!("127.0.0.1:{port}"),
            format!("localhost:{port}"),
            format!("[::1]:{port}"),
        ])
    }
}

/// The secret a studio beyond loopback asks every request for.
#[derive(Clone, PartialEq, Eq)]
pub struct AccessToken(String);

impl std::fmt::Debug for AccessToken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("AccessToken(..)")
    }
}

impl AccessToken {
    /// A fresh token: 128 bits from the operating system's generator, as 32 hex digits.
    pub fn generate() -> Result<AccessToken> {
        let mut bytes = [0u8; 16];
        rand::rngs::OsRng
            .try_fill_bytes(&mut bytes)
            .map_err(|e| StudioError::Io {
                context: "cannot draw an access token from the operating system's generator".into(),
                source: std::io::Error::other(e.to_string()),
            })?;
        Ok(AccessToken(
            bytes.iter().map(|b| format!("{b:02x}")).collect(),
        ))
    }

    /// A token given by the experimenter: 32 to 128 characters, each a letter, a digit, '-',
    /// '_', '.' or '~' (so it goes into a URL and a cookie as it is). The message of a refusal
    /// says what is expected and never repeats the token.
    pub fn parse(text: &str) -> Result<AccessToken> {
        let expected = "expected 32 to 128 characters, each a letter, a digit, '-', '_', '.' or '~' (e.g. 32 hex digits from `openssl rand -hex 16`)";
        let length = text.chars().count();
        if !(32..=128).contains(&length) {
            return Err(StudioError::BadRequest(format!(
                "the access token has {length} characters: {expected}"
            )));
        }
        if let Some((position, _)) = text
            .chars()
            .enumerate()
            .find(|(_, c)| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.' | '~')))
        {
            return Err(StudioError::BadRequest(format!(
                "character {} of the access token is not allowed: {expected}",
                position + 1
            )));
        }
        Ok(AccessToken(text.to_string()))
    }

    /// The token's text, for the printed link.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Whether `candidate` is this token, in time independent of where they differ.
    fn matches(&self, candidate: &str) -> bool {
        bool::from(self.0.as_bytes().ct_eq(candidate.as_bytes()))
    }
}

/// Who may use a studio: which host names, whether a token is needed, and how many sessions a
/// client address may start a minute.
#[derive(Debug, Clone)]
pub struct Access {
    hosts: HostCheck,
    token: Option<AccessToken>,
    cookie: String,
    sessions_per_minute: Option<NonZeroU32>,
}

impl From<HostCheck> for Access {
    fn from(hosts: HostCheck) -> Self {
        Access::open(hosts)
    }
}

impl Access {
    /// No token and no limit on sessions; only the host check (the studio on loopback as it
    /// has always been, or, with [`HostCheck::Any`], the tests of the API).
    pub fn open(hosts: HostCheck) -> Access {
        Access {
            hosts,
            token: None,
            cookie: "amend_studio".into(),
            sessions_per_minute: None,
        }
    }

    /// What a studio listening on `address` needs. On loopback: the loopback host names only,
    /// no limit on sessions, and no token unless `token` is given (then that one). Beyond
    /// loopback (an unspecified address such as 0.0.0.0 included): [`Access::beyond_loopback`]
    /// with `token`, or a fresh one when none is given.
    pub fn for_address(address: SocketAddr, token: Option<AccessToken>) -> Result<Access> {
        if address.ip().is_loopback() {
            let mut access = Access::open(HostCheck::loopback(address.port()));
            if let Some(token) = token {
                access = access.with_token(token, address.port());
            }
            Ok(access)
        } else {
            let token = match token {
                Some(t) => t,
                None => AccessToken::generate()?,
            };
            Ok(Access::beyond_loopback(address.port(), token))
        }
    }

    /// The access of a studio on port `port` beyond loopback: any host name, `token` needed by
    /// every request, at most [`DEFAULT_SESSIONS_PER_MINUTE`] new sessions a minute per client
    /// address.
    pub fn beyond_loopback(port: u16, token: AccessToken) -> Access {
        Access::open(HostCheck::Any)
            .with_token(token, port)
            .with_sessions_per_minute(
                NonZeroU32::new(DEFAULT_SESSIONS_PER_MINUTE).unwrap_or(NonZeroU32::MIN),
            )
    }

    /// The same, needing `token` from every request. The cookie that carries it is named after
    /// `port`: browsers share cookies between the ports of one host, and two studios on one
    /// machine must not overwrite each other's.
    pub fn with_token(mut self, token: AccessToken, port: u16) -> Access {
        self.token = Some(token);
        self.cookie = format!("amend_studio_{port}");
        self
    }

    /// The same, with at most `limit` new sessions a minute per client address.
    pub fn with_sessions_per_minute(mut self, limit: NonZeroU32) -> Access {
        self.sessions_per_minute = Some(limit);
        self
    }

    /// The host names accepted.
    pub fn hosts(&self) -> &HostCheck {
        &self.hosts
    }

    /// The token every request needs, if any.
    pub fn token(&self) -> Option<&AccessToken> {
        self.token.as_ref()
    }

    /// The limit on new sessions a minute per client address, if any.
    pub fn sessions_per_minute(&self) -> Option<NonZeroU32> {
        self.sessions_per_minute
    }

    /// The link to open the studio at `shown` with: `http://ADDR:PORT/`, with `?token=...`
    /// when one is needed.
    pub fn url(&self, shown: SocketAddr) -> String {
        match &self.token {
            Some(token) => format!("http://{shown}/?token={}", token.as_str()),
            None => format!("http://{shown}/"),
        }
    }
}

/// The rules of [`Access`] with the state they need: the sessions each client started.
#[derive(Debug)]
pub(crate) struct Guard {
    access: Access,
    started: Mutex<HashMap<IpAddr, VecDeque<Instant>>>,
}

impl Guard {
    pub(crate) fn new(access: Access) -> Guard {
        Guard {
            access,
            started: Mutex::new(HashMap::new()),
        }
    }

    /// Reserves one of `client`'s new sessions at `now`, or says in how long one frees up.
    fn reserve(&self, client: IpAddr, now: Instant, limit: NonZeroU32) -> Result<(), Duration> {
        let mut started = self.started.lock().unwrap_or_else(|p| p.into_inner());
        // Forget what left the window (and the clients with nothing in it).
        started.retain(|_, times| {
            while times
                .front()
                .is_some_and(|t| now.saturating_duration_since(*t) >= WINDOW)
            {
                times.pop_front();
            }
            !times.is_empty()
        });
        let times = started.entry(client).or_default();
        if times.len() >= limit.get() as usize {
            let oldest = times.front().copied().unwrap_or(now);
            return Err(WINDOW.saturating_sub(now.saturating_duration_since(oldest)));
        }
        times.push_back(now);
        Ok(())
    }

    /// Gives back a reservation made at `at` (the request did not start a session).
    fn release(&self, client: IpAddr, at: Instant) {
        let mut started = self.started.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(times) = started.get_mut(&client)
            && let Some(k) = times.iter().rposition(|t| *t == at)
        {
            times.remove(k);
        }
    }

    /// The tokens `request` presents: in the query (`?token=`), as a bearer token, in the
    /// cookie.
    fn presented<'a>(&self, request: &'a Request) -> Presented<'a> {
        let query = request.uri().query().and_then(|q| {
            q.split('&')
                .filter_map(|pair| pair.split_once('='))
                .find(|(key, _)| *key == "token")
                .map(|(_, value)| value)
        });
        let bearer = request
            .headers()
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| {
                let (scheme, token) = v.trim().split_once(' ')?;
                scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
            });
        Presented {
            query,
            bearer,
            cookies: cookies(request.headers(), &self.access.cookie),
        }
    }
}

struct Presented<'a> {
    query: Option<&'a str>,
    bearer: Option<&'a str>,
    cookies: Vec<&'a str>,
}

impl Presented<'_> {
    fn any(&self) -> bool {
        self.query.is_some() || self.bearer.is_some() || !self.cookies.is_empty()
    }
}

/// The values of the cookies called `name`.
fn cookies<'a>(headers: &'a HeaderMap, name: &str) -> Vec<&'a str> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|pair| pair.trim().split_once('='))
        .filter(|(key, _)| *key == name)
        .map(|(_, value)| value.trim_matches('"'))
        .collect()
}

/// The middleware: the host check, then the token, then the limit on new sessions.
pub(crate) async fn check(guard: &Guard, request: Request, next: Next) -> Response {
    let access = &guard.access;
    if let HostCheck::Only(allowed) = &access.hosts {
        let host = request
            .headers()
            .get(header::HOST)
            .and_then(|h| h.to_str().ok());
        if let Some(host) = host
            && !allowed.iter().any(|a| a.eq_ignore_ascii_case(host))
        {
            return (
                StatusCode::MISDIRECTED_REQUEST,
                axum::Json(serde_json::json!({
                    "error": format!(
                        "host '{}' is not this studio's address (open it at http://{})",
                        host.chars().take(80).collect::<String>(),
                        allowed[0]
                    )
                })),
            )
                .into_response();
        }
    }
    let mut set_cookie = None;
    if let Some(token) = &access.token {
        let presented = guard.presented(&request);
        let from_query = presented.query.is_some_and(|t| token.matches(t));
        let granted = from_query
            || presented.bearer.is_some_and(|t| token.matches(t))
            || presented.cookies.iter().any(|t| token.matches(t));
        if !granted {
            let host = request
                .headers()
                .get(header::HOST)
                .and_then(|h| h.to_str().ok())
                .map(|h| h.chars().take(80).collect::<String>());
            return refuse_access(presented.any(), host.as_deref());
        }
        if from_query {
            set_cookie = Some(format!(
                "{}={}; Path=/; HttpOnly; SameSite=Strict",
                access.cookie,
                token.as_str()
            ));
        }
    }
    let creates = request.method() == Method::POST && request.uri().path() == "/api/sessions";
    let reserved = match access.sessions_per_minute {
        Some(limit) if creates => {
            let client = request
                .extensions()
                .get::<ConnectInfo<SocketAddr>>()
                .map_or(IpAddr::V4(Ipv4Addr::UNSPECIFIED), |c| c.0.ip());
            let now = Instant::now();
            match guard.reserve(client, now, limit) {
                Ok(()) => Some((client, now)),
                Err(wait) => return too_many(client, limit, wait),
            }
        }
        _ => None,
    };
    let mut response = next.run(request).await;
    if let Some((client, at)) = reserved
        && response.status() != StatusCode::CREATED
    {
        guard.release(client, at);
    }
    if let Some(cookie) = set_cookie
        && let Ok(value) = HeaderValue::from_str(&cookie)
    {
        response.headers_mut().append(header::SET_COOKIE, value);
    }
    response
}

/// 401, saying how to get in: the printed link (its host is `host`, the one the request was
/// sent to, when known).
fn refuse_access(presented: bool, host: Option<&str>) -> Response {
    let host = host.unwrap_or("ADDRESS:PORT");
    let how = format!(
        "open the link that amend studio printed when it started (http://{host}/?token=...) in this browser"
    );
    let message = if presented {
        format!(
            "This access code is not this studio's (without --token the studio makes a new one each time it starts): {how}"
        )
    } else {
        format!(
            "This page needs the link with its access code from the experimenter's screen: {how}"
        )
    };
    let mut response = StudioError::Unauthorized(message).into_response();
    let headers = response.headers_mut();
    headers.insert(
        header::WWW_AUTHENTICATE,
        HeaderValue::from_static("Bearer realm=\"amend studio\""),
    );
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    response
}

fn too_many(client: IpAddr, limit: NonZeroU32, wait: Duration) -> Response {
    let seconds = wait.as_secs() + u64::from(wait.subsec_nanos() > 0);
    let seconds = seconds.max(1);
    let mut response = StudioError::TooManyRequests(format!(
        "too many new sessions from {client}: at most {limit} a minute (amend studio --sessions-per-minute); try again in {seconds} s"
    ))
    .into_response();
    if let Ok(value) = HeaderValue::from_str(&seconds.to_string()) {
        response.headers_mut().insert(header::RETRY_AFTER, value);
    }
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limit(n: u32) -> NonZeroU32 {
        NonZeroU32::new(n).unwrap()
    }

    #[test]
    fn a_non_loopback_address_needs_a_token() {
        for address in [
            "192.168.1.5:8765",
            "0.0.0.0:8765",
            "[fe80::1]:8765",
            "[::]:0",
        ] {
            let address: SocketAddr = address.parse().unwrap();
            let access = Access::for_address(address, None).unwrap();
            assert!(access.token().is_some(), "{address} needs a token");
            assert_eq!(access.hosts(), &HostCheck::Any, "{address}");
            assert_eq!(
                access.sessions_per_minute(),
                Some(limit(DEFAULT_SESSIONS_PER_MINUTE))
            );
            let token = access.token().unwrap().as_str();
            assert_eq!(token.len(), 32);
            assert!(token.bytes().all(|b| b.is_ascii_hexdigit()));
            assert_eq!(
                access.url(address),
                format!("http://{address}/?token={token}")
            );
        }
        let given = AccessToken::parse(&"x".repeat(40)).unwrap();
        let access = Access::for_address("10.0.0.2:80".parse().unwrap(), Some(given.clone()));
        assert_eq!(access.unwrap().token(), Some(&given));
    }

    #[test]
    fn loopback_needs_no_token_unless_given_one() {
        for address in ["127.0.0.1:8765", "[::1]:8765"] {
            let address: SocketAddr = address.parse().unwrap();
            let access = Access::for_address(address, None).unwrap();
            assert!(access.token().is_none());
            assert_eq!(access.hosts(), &HostCheck::loopback(8765));
            assert_eq!(access.sessions_per_minute(), None);
            assert_eq!(access.url(address), format!("http://{address}/"));
            let given = AccessToken::parse(&"a1".repeat(16)).unwrap();
            let access = Access::for_address(address, Some(given.clone())).unwrap();
            assert_eq!(access.token(), Some(&given));
            assert_eq!(
                access.hosts(),
                &HostCheck::loopback(8765),
                "the host check stays"
            );
        }
    }

    #[test]
    fn generated_tokens_differ() {
        let a = AccessToken::generate().unwrap();
        let b = AccessToken::generate().unwrap();
        assert_ne!(a, b);
        assert!(a.matches(a.as_str()));
        assert!(!a.matches(b.as_str()));
        assert!(!a.matches(&a.as_str()[..31]));
        assert!(!a.matches(""));
        assert_eq!(format!("{a:?}"), "AccessToken(..)", "Debug keeps it secret");
    }

    #[test]
    fn a_given_token_is_checked_and_the_refusal_says_what_is_expected() {
        for good in ["0123456789abcdef0123456789abcdef", &"A-_.~z9".repeat(18)] {
            assert!(AccessToken::parse(good).is_ok(), "{good}");
        }
        let short = AccessToken::parse("secret").unwrap_err().to_string();
        assert!(
            short.contains("has 6 characters: expected 32 to 128"),
            "{short}"
        );
        let long = AccessToken::parse(&"a".repeat(129))
            .unwrap_err()
            .to_string();
        assert!(long.contains("has 129 characters"), "{long}");
        let bad = format!("{}/{}", "a".repeat(20), "b".repeat(20));
        let message = AccessToken::parse(&bad).unwrap_err().to_string();
        assert!(
            message.contains("character 21 of the access token is not allowed: expected"),
            "{message}"
        );
        assert!(!message.contains(&bad), "the token is not repeated");
        let space = AccessToken::parse(&format!("{} ", "c".repeat(40))).unwrap_err();
        assert!(space.to_string().contains("character 41"), "{space}");
    }

    #[test]
    fn the_session_limit_is_a_sliding_minute_per_client() {
        let guard = Guard::new(Access::open(HostCheck::Any));
        let a: IpAddr = "10.0.0.1".parse().unwrap();
        let b: IpAddr = "10.0.0.2".parse().unwrap();
        let t0 = Instant::now();
        let at = |s: u64| t0 + Duration::from_secs(s);
        assert!(guard.reserve(a, at(0), limit(2)).is_ok());
        assert!(guard.reserve(a, at(10), limit(2)).is_ok());
        assert_eq!(
            guard.reserve(a, at(20), limit(2)),
            Err(Duration::from_secs(40))
        );
        assert!(
            guard.reserve(b, at(20), limit(2)).is_ok(),
            "another client has its own"
        );
        // A released reservation (a refused request) frees its place.
        guard.release(a, at(10));
        assert!(guard.reserve(a, at(30), limit(2)).is_ok());
        assert_eq!(
            guard.reserve(a, at(59), limit(2)),
            Err(Duration::from_secs(1))
        );
        // The first leaves the window a minute after it.
        assert!(guard.reserve(a, at(60), limit(2)).is_ok());
        assert!(guard.reserve(a, at(61), limit(2)).is_err());
        // Clients idle for a minute are forgotten.
        assert!(guard.reserve(a, at(200), limit(2)).is_ok());
        let started = guard.started.lock().unwrap();
        assert_eq!(started.len(), 1);
        assert_eq!(started[&a].len(), 1);
    }

    #[test]
    fn cookies_are_found_by_name() {
        let mut headers = HeaderMap::new();
        headers.append(
            header::COOKIE,
            HeaderValue::from_static("other=1; amend_studio_8765=abc ;x=y"),
        );
        headers.append(
            header::COOKIE,
            HeaderValue::from_static("amend_studio_8765=\"def\""),
        );
        assert_eq!(cookies(&headers, "amend_studio_8765"), vec!["abc", "def"]);
        assert!(cookies(&headers, "amend_studio_9000").is_empty());
    }
}
