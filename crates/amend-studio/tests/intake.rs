//! Consent and demographics over a real socket: the questions in the view while pending, every
//! bad answer refused 400 naming the field with nothing written, the good one stored once (409
//! after), kept across a restart and exported; and a version-3 database migrated to version 5
//! with its rows unchanged.

mod common;

use amend_studio::Protocol;
use amend_study::store::{CASE_INSENSITIVE_LABELS, MIGRATIONS, SCHEMA, SCHEMA_VERSION};
use common::{Server, token_of};
use serde_json::{Value, json};
use tempfile::TempDir;

/// The paper's consent and questions (the defaults), on a short study.
const PROTOCOL: &str = "waypoints = 11\nmax_corrections = 2\n";

async fn serve(dir: &TempDir) -> Server {
    Server::start(dir, PROTOCOL).await
}

fn database(dir: &TempDir) -> rusqlite::Connection {
    rusqlite::Connection::open(dir.path().join("study.sqlite")).unwrap()
}

fn intake_rows(dir: &TempDir) -> Vec<(i64, Option<String>, String)> {
    database(dir)
        .prepare("SELECT session_id, consent, answers FROM intake ORDER BY session_id")
        .unwrap()
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
        .unwrap()
        .map(Result::unwrap)
        .collect()
}

#[tokio::test]
async fn consent_and_demographics_are_checked_stored_once_and_exported() {
    let dir = TempDir::new().unwrap();
    let server = serve(&dir).await;
    let token = token_of(&server.enrol("P1").await);
    let path = format!("/api/sessions/{token}/intake");
    let protocol = Protocol::from_toml_str(PROTOCOL, "test").unwrap();
    // Pending: the protocol's consent and questions in the view, at the first part's goal.
    let view = server
        .ok("GET", &format!("/api/sessions/{token}"), None)
        .await;
    assert_eq!(view["phase"], "goal");
    assert_eq!(view["intake"]["consent"], protocol.consent.text.as_str());
    assert_eq!(
        view["intake"]["acknowledge"],
        protocol.consent.acknowledge.as_str()
    );
    let ids: Vec<&str> = view["intake"]["questions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| q["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, ["age", "gender", "robots"]);

    // Every bad body: 400 naming the field, nothing written, still pending.
    let good = json!({"age": 34, "robots": "never"});
    for (body, needle) in [
        (
            json!({"consent": false, "answers": good}),
            "consent is false",
        ),
        (json!({"answers": good}), "consent is false"),
        (
            json!({"consent": true, "answers": {"robots": "never"}}),
            "answers.age (Your age, in years) is missing",
        ),
        (
            json!({"consent": true, "answers": {"age": 17, "robots": "never"}}),
            "answers.age (Your age, in years) is 17, expected a number from 18 to 120",
        ),
        (
            json!({"consent": true, "answers": {"age": "34", "robots": "never"}}),
            "expected a number",
        ),
        (
            json!({"consent": true, "answers": {"age": 34, "robots": "often"}}),
            "answers.robots (How often have you used or programmed a robot?) is \"often\", expected one of: never, a few times, regularly",
        ),
        (
            json!({"consent": true, "answers": {"age": 34, "robots": "never", "gender": 3}}),
            "answers.gender (Your gender) is 3",
        ),
        (
            json!({"consent": true, "answers": {"age": 34, "robots": "never", "shoe": 44}}),
            "answers.shoe: no such question",
        ),
        (
            json!({"consent": true, "answers": good, "name": "Ada"}),
            "unknown field `name`",
        ),
    ] {
        let (status, answer) = server.call("POST", &path, Some(body.clone())).await;
        let message = answer["error"].as_str().unwrap_or_default();
        assert_eq!(status, 400, "{body}: {answer}");
        assert!(
            message.contains(needle),
            "{body}: {message:?} lacks {needle:?}"
        );
        assert!(intake_rows(&dir).is_empty(), "{body} wrote something");
    }
    let still = server
        .ok("GET", &format!("/api/sessions/{token}"), None)
        .await;
    assert!(still["intake"].is_object());

    // The good answers: stored as given (the unanswered optional one left out), once.
    let given = server
        .ok(
            "POST",
            &path,
            Some(
                json!({"consent": true, "answers": {"age": 34, "robots": "never", "gender": null}}),
            ),
        )
        .await;
    assert!(given["intake"].is_null());
    assert_eq!(given["phase"], "goal");
    let rows = intake_rows(&dir);
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].1.as_deref(), Some(protocol.consent.text.as_str()));
    let stored: Value = serde_json::from_str(&rows[0].2).unwrap();
    assert_eq!(stored, json!({"age": 34, "robots": "never"}));
    let (status, again) = server
        .call(
            "POST",
            &path,
            Some(json!({"consent": true, "answers": good})),
        )
        .await;
    assert_eq!(status, 409, "{again}");
    assert_eq!(intake_rows(&dir), rows);

    // Not asked once the first part has begun, nor when exploring.
    let late = token_of(&server.enrol("P2").await);
    server
        .ok("POST", &format!("/api/sessions/{late}/begin"), None)
        .await;
    let view = server
        .ok("GET", &format!("/api/sessions/{late}"), None)
        .await;
    assert!(view["intake"].is_null());
    let (status, _) = server
        .call(
            "POST",
            &format!("/api/sessions/{late}/intake"),
            Some(json!({"consent": true, "answers": good})),
        )
        .await;
    assert_eq!(status, 409);
    let explore = server
        .ok("POST", "/api/sessions", Some(json!({"mode": "explore"})))
        .await;
    assert!(explore["intake"].is_null());
    let (status, _) = server
        .call(
            "POST",
            &format!(
                "/api/sessions/{}/intake",
                explore["token"].as_str().unwrap()
            ),
            Some(json!({"consent": true, "answers": good})),
        )
        .await;
    assert_eq!(status, 409);
    assert_eq!(intake_rows(&dir), rows, "refusals wrote nothing");

    // After a restart the session knows it was given.
    drop(server);
    let server = serve(&dir).await;
    let resumed = server
        .ok("GET", &format!("/api/sessions/{token}"), None)
        .await;
    assert!(resumed["intake"].is_null());

    // The export: per participant, consented and one row per answer, block columns empty.
    let conn = amend_study::study_data::open_existing(&dir.path().join("study.sqlite")).unwrap();
    let people = amend_study::study_data::load(&conn).unwrap();
    let mut csv = Vec::new();
    amend_study::export::write_csv(&people, &mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    let intake_lines: Vec<&str> = text
        .lines()
        .filter(|l| l.contains(",consented,") || l.contains(",demographic:"))
        .collect();
    let head = format!("P1,{token},paper,");
    assert_eq!(intake_lines.len(), 3, "{text}");
    // Then the participant's status; the part's status and the keying are empty.
    for (line, tail) in intake_lines.iter().zip([
        ",,,,,consented,1,",
        ",,,,,demographic:age,34,",
        ",,,,,demographic:robots,never,",
    ]) {
        assert!(line.starts_with(&head) && line.contains(tail), "{line}");
        assert!(line.ends_with(",not-started,,"), "{line}");
    }
}

/// Every table and index's SQL, by name.
fn schema(conn: &rusqlite::Connection) -> Vec<(String, String, Option<String>)> {
    conn.prepare("SELECT type, name, sql FROM sqlite_master ORDER BY type, name")
        .unwrap()
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
        .unwrap()
        .map(Result::unwrap)
        .collect()
}

/// Every row of every table but `intake`, as text.
fn rows(conn: &rusqlite::Connection) -> Vec<String> {
    common::table_rows(conn, &["intake"])
}

#[tokio::test]
async fn a_version_3_database_is_migrated() {
    let dir = TempDir::new().unwrap();
    let server = serve(&dir).await;
    let token = token_of(&server.enrol("M1").await);
    drop(server);
    // Back to version 3: what versions 5 and 4 added, removed; checked against version 3
    // built from scratch (the version-1 tables, migrations 2 and 3, the case-insensitive
    // index).
    let conn = database(&dir);
    conn.execute_batch(common::UNDO_VERSION_5).unwrap();
    conn.execute_batch("DROP TABLE intake; PRAGMA user_version = 3;")
        .unwrap();
    let scratch = rusqlite::Connection::open_in_memory().unwrap();
    scratch.execute_batch(SCHEMA).unwrap();
    for (version, sql) in MIGRATIONS {
        if version <= 3 {
            scratch.execute_batch(sql).unwrap();
        }
    }
    scratch.execute_batch(CASE_INSENSITIVE_LABELS).unwrap();
    assert_eq!(schema(&conn), schema(&scratch));
    let before = rows(&conn);
    drop(conn);

    let server = serve(&dir).await;
    let conn = database(&dir);
    let version: i64 = conn
        .query_row("PRAGMA user_version", [], |r| r.get(0))
        .unwrap();
    assert_eq!((version, SCHEMA_VERSION), (5, 5));
    assert_eq!(
        rows(&conn),
        common::with_version_5_columns(before),
        "every row as it was, the new columns empty"
    );
    assert!(intake_rows(&dir).is_empty());
    // The session at its goal is asked, as a new one is.
    let view = server
        .ok("GET", &format!("/api/sessions/{token}"), None)
        .await;
    assert!(view["intake"].is_object());
    server
        .ok(
            "POST",
            &format!("/api/sessions/{token}/intake"),
            Some(json!({"consent": true, "answers": {"age": 50, "robots": "regularly"}})),
        )
        .await;
    assert_eq!(intake_rows(&dir).len(), 1);
}
