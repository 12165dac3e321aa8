//! Every JSON body the studio takes (the experimenter's view's too), fed mutated copies of valid bodies over a real socket
//! (docs/RELIABILITY.md): the server never fails (no 500, no dropped connection), answers
//! each input within a bound (a hang detector, not a timing), every refusal (4xx) is JSON
//! with a message, and a refused request leaves the database exactly as it was.
//!
//! CI runs 256 cases per endpoint; `PROPTEST_CASES=N` runs N, `FUZZ_SECONDS=S` runs each
//! endpoint for S seconds (tests/common/mutation.rs). `FUZZ_ONLY=6,7,8` fuzzes only those
//! targets (numbered 1.. in the order they run, printed with each): the others are sent their
//! seeds once, so that the sessions reach the same states as in a full run, and a long
//! campaign can be split over processes or resumed where it stopped.

use std::time::Instant;

use proptest::test_runner::TestCaseError;
use serde_json::{Value, json};

mod common;
use common::http::{RunningStudio, create_session, request_raw};
use common::mutation::{HANG, run};

/// Every table's rows, as text: equal before and after a refused request.
fn snapshot(db: &std::path::Path) -> String {
    let conn =
        rusqlite::Connection::open_with_flags(db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
            .expect("the database opens");
    let tables: Vec<String> = conn
        .prepare("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    let mut out = String::new();
    for table in tables {
        let mut stmt = conn.prepare(&format!("SELECT * FROM \"{table}\"")).unwrap();
        let columns = stmt.column_count();
        let mut rows = stmt.query([]).unwrap();
        while let Some(row) = rows.next().unwrap() {
            out.push_str(&table);
            for c in 0..columns {
                let v: rusqlite::types::Value = row.get(c).unwrap();
                out.push_str(&format!("|{v:?}"));
            }
            out.push('\n');
        }
    }
    out
}

/// Checks that every seed is accepted as it is (so that the mutations start from valid
/// bodies), then fuzzes `path` with them.
fn fuzz_valid(
    studio: &RunningStudio,
    db: &std::path::Path,
    path: &str,
    seeds: &'static [&'static str],
) {
    for seed in seeds {
        let (status, text) = request_raw(studio.port, "POST", path, seed).unwrap();
        assert!(
            status < 300,
            "the seed {seed} is refused ({status}): {text}"
        );
    }
    fuzz(studio, db, path, seeds);
}

/// The targets run so far, to number them for `FUZZ_ONLY`.
static TARGETS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Whether target `number` is to be fuzzed: every one unless `FUZZ_ONLY` lists others.
fn selected(number: usize) -> bool {
    match std::env::var("FUZZ_ONLY") {
        Err(_) => true,
        Ok(list) => list.split(',').any(|n| {
            n.trim().parse::<usize>().unwrap_or_else(|_| {
                panic!("FUZZ_ONLY is {list:?}, expected target numbers such as 6,7,8")
            }) == number
        }),
    }
}

/// Runs mutated bodies through `path`: the properties above.
fn fuzz(studio: &RunningStudio, db: &std::path::Path, path: &str, seeds: &'static [&'static str]) {
    let port = studio.port;
    let number = TARGETS.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
    if !selected(number) {
        for seed in seeds {
            request_raw(port, "POST", path, seed).expect("the studio answers a seed");
        }
        eprintln!("target {number} {path}: not fuzzed (FUZZ_ONLY), its seeds sent once");
        return;
    }
    eprintln!("target {number} {path}");
    let answered = std::cell::RefCell::new([0usize; 2]);
    run(path, seeds, |body| {
        let before = snapshot(db);
        let started = Instant::now();
        let (status, text) = request_raw(port, "POST", path, &body)
            .map_err(|e| TestCaseError::fail(format!("the server dropped the request: {e}")))?;
        if started.elapsed() > HANG {
            return Err(TestCaseError::fail(format!(
                "{:?} to answer",
                started.elapsed()
            )));
        }
        if status >= 500 {
            return Err(TestCaseError::fail(format!("answered {status}: {text}")));
        }
        answered.borrow_mut()[usize::from(status >= 400)] += 1;
        if (400..500).contains(&status) {
            let message = serde_json::from_str::<Value>(&text)
                .ok()
                .and_then(|v| v["error"].as_str().map(str::to_string))
                .unwrap_or_default();
            if message.trim().is_empty() {
                return Err(TestCaseError::fail(format!(
                    "{status} without a message: {text}"
                )));
            }
            if snapshot(db) != before {
                return Err(TestCaseError::fail(format!(
                    "a refused request ({status}: {message}) changed the database"
                )));
            }
        }
        Ok(())
    });
    let [accepted, refused] = *answered.borrow();
    eprintln!("{path}: {accepted} accepted, {refused} refused");
}

#[test]
fn every_body_of_the_studio_api() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("fuzz.sqlite");
    let studio = RunningStudio::start(&db);
    let port = studio.port;
    let explore = create_session(port, &json!({"mode": "explore"}));
    let study = create_session(port, &json!({"mode": "study", "participant": "F1"}));
    let at = |token: &str, what: &str| format!("/api/sessions/{token}/{what}");

    fuzz_valid(
        &studio,
        &db,
        "/api/sessions",
        &[
            r#"{"mode": "explore"}"#,
            r#"{"mode": "study", "participant": "P 01"}"#,
        ],
    );
    const DRAGS: &[&str] = &[
        r#"{"waypoint": 5, "q": [5.6, 3.3, -0.24, 1.08, -3.13, 3.77, 3.16], "norm": "velocity"}"#,
        r#"{"waypoint": 3, "cup": [-0.4, -0.3, 0.45], "norm": "rbf:3"}"#,
        r#"{"waypoint": 9, "q": [6.2, 3.1, -0.2, 1.2, -3.1, 3.7, 3.1], "norm": "adaptive"}"#,
    ];
    fuzz(&studio, &db, &at(&explore, "drag"), DRAGS);
    fuzz(
        &studio,
        &db,
        &at(&explore, "correct"),
        &[
            r#"{"waypoint": 5, "q": [5.6, 3.3, -0.24, 1.08, -3.13, 3.77, 3.16], "norm": "velocity"}"#,
            r#"{"waypoint": 4, "q": [5.9, 3.2, -0.24, 1.1, -3.1, 3.77, 3.16], "norm": "adaptive", "ask": true}"#,
        ],
    );
    fuzz(
        &studio,
        &db,
        &at(&explore, "answer"),
        &[r#"{"choice": 0}"#, r#"{"choice": 1}"#],
    );
    fuzz(
        &studio,
        &db,
        &at(&explore, "timings"),
        &[
            r#"{"kind": "drag", "ms": 12.5}"#,
            r#"{"kind": "commit", "ms": 250}"#,
            r#"{"kind": "drag", "ms": 12.5, "presented_ms": 30.25}"#,
            r#"{"kind": "drag", "ms": 12.5, "presented_ms": 30.25, "preview": 1}"#,
        ],
    );
    // The consent and demographics, asked once per session: each seed accepted by a session
    // of its own, then the mutations on the study session's (before it begins).
    const INTAKES: &[&str] = &[
        r#"{"consent": true, "answers": {"age": 34, "robots": "never"}}"#,
        r#"{"consent": true, "answers": {"age": 18.5, "gender": "prefer not to say", "robots": "a few times"}}"#,
    ];
    for (k, seed) in INTAKES.iter().enumerate() {
        let own = create_session(
            port,
            &json!({"mode": "study", "participant": format!("I{k}")}),
        );
        let (status, text) = request_raw(port, "POST", &at(&own, "intake"), seed).unwrap();
        assert!(
            status < 300,
            "the seed {seed} is refused ({status}): {text}"
        );
    }
    fuzz(&studio, &db, &at(&study, "intake"), INTAKES);
    // The study session's steps, in and out of their phase.
    fuzz(&studio, &db, &at(&study, "begin"), &["{}", ""]);
    fuzz(&studio, &db, &at(&study, "drag"), DRAGS);
    fuzz(
        &studio,
        &db,
        &at(&study, "ratings"),
        &[r#"{"corrected": 5, "planned": 3}"#],
    );
    fuzz(&studio, &db, &at(&study, "stop"), &["{}", ""]);
    fuzz(
        &studio,
        &db,
        &at(&study, "statements"),
        &[r#"{"answers": [1, 2, 3, 4, 5, 6]}"#],
    );
    // The experimenter's view (this socket is loopback, its door): notes, then a void (its
    // mutations then meet a voided session) and a restoration (they meet a restored one).
    let experimenter = |what: &str| format!("/api/experimenter/sessions/{study}/{what}");
    fuzz_valid(
        &studio,
        &db,
        &experimenter("notes"),
        &[
            r#"{"text": "arrived 5 min late"}"#,
            r#"{"text": "asked about \"over the table\"\n\texplained it"}"#,
        ],
    );
    fuzz_valid(
        &studio,
        &db,
        &experimenter("void"),
        &[r#"{"reason": "test run by the experimenter"}"#],
    );
    fuzz_valid(
        &studio,
        &db,
        &experimenter("restore"),
        &[r#"{"reason": "voided by mistake"}"#],
    );
}
