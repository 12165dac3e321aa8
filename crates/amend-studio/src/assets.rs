//! The page's files, compiled into the binary. A request names one of them exactly; no part of
//! a request ever reaches the file system.

use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};

use crate::error::StudioError;

/// Name, content type, content.
const ASSETS: [(&str, &str, &str); 14] = [
    (
        "index.html",
        "text/html; charset=utf-8",
        include_str!("../assets/index.html"),
    ),
    (
        "studio.css",
        "text/css; charset=utf-8",
        include_str!("../assets/studio.css"),
    ),
    (
        "main.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/main.js"),
    ),
    (
        "api.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/api.js"),
    ),
    (
        "math.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/math.js"),
    ),
    (
        "meshes.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/meshes.js"),
    ),
    (
        "renderer.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/renderer.js"),
    ),
    (
        "camera.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/camera.js"),
    ),
    (
        "panels.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/panels.js"),
    ),
    (
        "messages.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/messages.js"),
    ),
    // The experimenter's view (`/experimenter`): its page, scripts and styles. Their code
    // holds no data; the API they call answers loopback only.
    (
        "experimenter.html",
        "text/html; charset=utf-8",
        include_str!("../assets/experimenter.html"),
    ),
    (
        "experimenter.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/experimenter.js"),
    ),
    (
        "experimenter-scene.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/experimenter-scene.js"),
    ),
    (
        "experimenter.css",
        "text/css; charset=utf-8",
        include_str!("../assets/experimenter.css"),
    ),
];

/// Only the studio's own files may load: no other origin is ever contacted.
const CONTENT_SECURITY_POLICY: &str = "default-src 'self'; img-src 'self' data:; object-src 'none'; base-uri 'none'; frame-ancestors 'none'";

/// The embedded file called `name`, if there is one.
pub fn find(name: &str) -> Option<(&'static str, &'static str)> {
    ASSETS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, kind, body)| (*kind, *body))
}

/// Serves the embedded file `name`, or 404.
pub fn serve(name: &str) -> Response {
    let Some((kind, body)) = find(name) else {
        return StudioError::NotFound(format!(
            "no file '{}' (the page's files are: {})",
            name.chars().take(80).collect::<String>(),
            ASSETS.map(|(n, _, _)| n).join(", ")
        ))
        .into_response();
    };
    let mut response = body.into_response();
    let headers = response.headers_mut();
    headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(kind));
    headers.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(CONTENT_SECURITY_POLICY),
    );
    headers.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    response
}
