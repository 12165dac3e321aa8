//! Found by the long fuzzing campaign of the studio's bodies (docs/RELIABILITY.md): a POST to a
//! route that takes no body (`begin`, `stop`) was answered without the body being read, and
//! closing a connection with unread bytes makes the kernel reset it (RST), which can reach the
//! client before it has read the answer: "connection reset" instead of a status. A browser
//! shows that as a failed request. Every request here carries a body the route does not use
//! (or refuses before reading it: an unknown session, an unknown route), large enough that a
//! reset is all but certain when it is left unread. Failed at the third round before the fix.

mod common;

use common::http::{RunningStudio, create_session, request_raw};
use serde_json::json;

#[test]
fn a_body_the_route_does_not_use_is_still_read() {
    let dir = tempfile::tempdir().unwrap();
    let studio = RunningStudio::start(&dir.path().join("db.sqlite"));
    let port = studio.port;
    let body = format!("{{\"padding\": \"{}\"}}", "x".repeat(12_000));
    for round in 0..20 {
        let token = create_session(
            port,
            &json!({"mode": "study", "participant": format!("R{round}")}),
        );
        for (path, expected) in [
            (format!("/api/sessions/{token}/begin"), 200),
            (format!("/api/sessions/{token}/stop"), 200),
            ("/api/sessions/not-a-token/drag".to_string(), 404),
            ("/api/nowhere".to_string(), 404),
        ] {
            match request_raw(port, "POST", &path, &body) {
                Ok((status, _)) => assert_eq!(status, expected, "round {round}, {path}"),
                Err(e) => panic!("round {round}, {path}: no answer, {e}"),
            }
        }
    }
}
