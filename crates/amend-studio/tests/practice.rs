//! The practice round over a real socket: it comes first, on its own scene, norm and number
//! of corrections, ends without statements, survives a restart, shows in the experimenter's
//! view as the practice, and is left out of the export; and the page's frame timings are
//! stored against the preview they drew, every bad one refused.

mod common;

use common::{Server, token_of};
use serde_json::{Value, json};
use tempfile::TempDir;

/// A short study with a practice round of one correction, previews drawn on release.
const PROTOCOL: &str = "waypoints = 11\nmax_corrections = 2\npreview = \"on-release\"\n\
                        [practice]\nscene = \"practice\"\nmax_corrections = 1\n";

fn labels(view: &Value) -> Vec<String> {
    view["scene"]["boxes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["label"].as_str().unwrap().to_string())
        .collect()
}

/// Waypoint `k` of the view's plan with its first joint moved by `by`.
fn moved(view: &Value, k: usize, by: f64) -> Vec<f64> {
    let mut q: Vec<f64> = serde_json::from_value(view["plan"]["waypoints"][k].clone()).unwrap();
    q[0] += by;
    q
}

fn rows(dir: &TempDir, sql: &str) -> Vec<Vec<rusqlite::types::Value>> {
    let conn = rusqlite::Connection::open(dir.path().join("study.sqlite")).unwrap();
    let mut statement = conn.prepare(sql).unwrap();
    let columns = statement.column_count();
    statement
        .query_map([], |r| (0..columns).map(|c| r.get(c)).collect())
        .unwrap()
        .map(Result::unwrap)
        .collect()
}

#[tokio::test]
async fn the_practice_round_comes_first_and_is_not_analysed() {
    let dir = TempDir::new().unwrap();
    let server = Server::start(&dir, PROTOCOL).await;
    let token = token_of(&server.enrol("P1").await);
    let at = |action: &str| format!("/api/sessions/{token}/{action}");
    let view = server
        .ok("GET", &format!("/api/sessions/{token}"), None)
        .await;
    // The practice: first, on its own scene (no laptop), its own limit and task.
    assert_eq!(view["phase"], "goal");
    let block = &view["block"];
    assert_eq!(
        (&block["practice"], &block["part"], &block["parts"]),
        (&json!(true), &json!(0), &json!(2)),
        "{block}"
    );
    assert_eq!(block["label"], "practice");
    assert_eq!(view["max_corrections"], 1);
    assert!(
        view["text"]["task"]
            .as_str()
            .unwrap()
            .starts_with("Practice round")
    );
    assert!(view["text"]["statements"].as_array().unwrap().is_empty());
    assert!(view["text"]["practice_done"].is_string());
    assert_eq!(view["preview"], "on-release");
    assert_eq!(labels(&view), ["table"]);
    assert!(view["goal"].is_object(), "the practice shows a goal");

    server.ok("POST", &at("begin"), None).await;
    let q = moved(&view, 5, 0.1);
    let drag = server
        .ok("POST", &at("drag"), Some(json!({"waypoint": 5, "q": q})))
        .await;
    let preview = drag["preview"].as_i64().unwrap();

    // A restart in the practice: the same practice, its plan and scene.
    drop(server);
    let server = Server::start(&dir, PROTOCOL).await;
    let resumed = server
        .ok("GET", &format!("/api/sessions/{token}"), None)
        .await;
    assert_eq!(resumed["block"], view["block"]);
    assert_eq!(resumed["plan"]["waypoints"], view["plan"]["waypoints"]);
    assert_eq!(labels(&resumed), ["table"]);

    // The experimenter sees the practice, and the parts' norms only.
    let live = server
        .ok("GET", &format!("/api/experimenter/sessions/{token}"), None)
        .await;
    let progress = &live["session"]["progress"];
    assert_eq!(
        (&progress["practice"], &progress["part"], &progress["parts"]),
        (&json!(true), &json!(0), &json!(2)),
        "{progress}"
    );
    let order = live["session"]["order"].as_array().unwrap();
    assert_eq!(order.len(), 2);
    assert!(!order.contains(&json!("rbf:3")), "{order:?}");
    let drag_event = live["events"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["kind"] == "drag")
        .unwrap();
    assert_eq!(
        (&drag_event["practice"], &drag_event["part"]),
        (&json!(true), &json!(0))
    );
    assert_eq!(live["drag"]["part"], 0);

    server
        .ok("POST", &at("correct"), Some(json!({"waypoint": 5, "q": q})))
        .await;
    let rate = server
        .ok(
            "POST",
            &at("ratings"),
            Some(json!({"corrected": 4, "planned": 5})),
        )
        .await;
    assert_eq!(rate["phase"], "statements", "one correction is the limit");
    // The practice asks no statements: an empty list ends it.
    server
        .refused(
            "POST",
            &at("statements"),
            Some(json!({"answers": [4, 4, 4, 4, 4, 4]})),
            400,
            "answers has 6 ratings, expected none: the practice round has no statements",
        )
        .await;
    let part = server
        .ok("POST", &at("statements"), Some(json!({"answers": []})))
        .await;
    assert_eq!(part["phase"], "goal");
    assert_eq!(
        (
            &part["block"]["practice"],
            &part["block"]["part"],
            &part["block"]["label"]
        ),
        (&json!(false), &json!(1), &json!("A"))
    );
    assert_eq!(part["max_corrections"], 2);
    assert!(
        labels(&part).contains(&"laptop".to_string()),
        "the study's scene"
    );
    assert!(
        part["text"]["task"]
            .as_str()
            .unwrap()
            .starts_with("Teach the robot")
    );
    assert_eq!(part["text"]["statements"].as_array().unwrap().len(), 6);
    assert!(part["text"]["practice_done"].is_null());
    assert_eq!(part["weights"], Value::Null);

    // Part A: one correction with its frame timing, then "It's right now".
    server.ok("POST", &at("begin"), None).await;
    let q = moved(&part, 5, 0.1);
    let drag = server
        .ok("POST", &at("drag"), Some(json!({"waypoint": 5, "q": q})))
        .await;
    let part_preview = drag["preview"].as_i64().unwrap();
    for (ms, presented) in [(20.0, 31.0), (10.0, 25.0), (12.0, 40.0)] {
        server
            .ok(
                "POST",
                &at("timings"),
                Some(json!({"kind": "drag", "ms": ms, "presented_ms": presented, "preview": part_preview})),
            )
            .await;
    }
    server
        .ok("POST", &at("correct"), Some(json!({"waypoint": 5, "q": q})))
        .await;
    server
        .ok(
            "POST",
            &at("ratings"),
            Some(json!({"corrected": 6, "planned": 6})),
        )
        .await;

    // The database keeps the practice, marked, on its scene.
    let blocks = rows(
        &dir,
        "SELECT position, practice, norm, scene FROM blocks ORDER BY position",
    );
    use rusqlite::types::Value as Sql;
    assert_eq!(blocks[0][..2], [Sql::Integer(0), Sql::Integer(1)]);
    assert_eq!(blocks[0][2], Sql::Text("rbf:3".into()));
    assert_eq!(blocks[0][3], Sql::Text("practice".into()));
    assert_eq!(
        blocks[1][1..],
        [Sql::Integer(0), blocks[1][2].clone(), Sql::Null][..]
    );
    let corrections = rows(&dir, "SELECT block FROM corrections ORDER BY block");
    assert_eq!(corrections, [[Sql::Integer(0)], [Sql::Integer(1)]]);

    // The export: part A at position 0, nothing of the practice; its frame time the median.
    let conn = amend_study::study_data::open_existing(&dir.path().join("study.sqlite")).unwrap();
    let data = amend_study::study_data::load(&conn).unwrap();
    assert_eq!(data[0].blocks.len(), 2);
    assert_eq!(data[0].blocks[0].position, 0);
    assert_eq!(data[0].blocks[0].label, "A");
    assert_eq!(data[0].blocks[0].waypoints, [5]);
    assert_eq!(data[0].blocks[0].effort.corrections[0].frame_ms, Some(31.0));
    let mut csv = Vec::new();
    amend_study::export::write_csv(&data, &mut csv).unwrap();
    let csv = String::from_utf8(csv).unwrap();
    assert!(!csv.contains("rbf:3") && !csv.contains("practice"), "{csv}");
    let measure = |name: &str| -> Vec<String> {
        csv.lines()
            .filter(|l| l.split(',').nth(10) == Some(name))
            .map(|l| l.split(',').nth(11).unwrap().to_string())
            .collect()
    };
    assert_eq!(measure("frame_ms"), ["31"]);
    assert_eq!(measure("preview_live"), ["0"], "previews drawn on release");
    assert_eq!(measure("corrected_waypoint"), ["5"]);
    let _ = preview;
}

#[tokio::test]
async fn bad_frame_timings_are_refused_and_nothing_is_written() {
    let dir = TempDir::new().unwrap();
    let server = Server::start(&dir, PROTOCOL).await;
    let token = token_of(&server.enrol("P1").await);
    let other = token_of(&server.enrol("P2").await);
    let at = |token: &str, action: &str| format!("/api/sessions/{token}/{action}");
    let view = server
        .ok("GET", &format!("/api/sessions/{token}"), None)
        .await;
    server.ok("POST", &at(&token, "begin"), None).await;
    server.ok("POST", &at(&other, "begin"), None).await;
    let q = moved(&view, 4, 0.05);
    let drag = server
        .ok(
            "POST",
            &at(&token, "drag"),
            Some(json!({"waypoint": 4, "q": q})),
        )
        .await;
    let mine = drag["preview"].as_i64().unwrap();
    let theirs = server
        .ok(
            "POST",
            &at(&other, "drag"),
            Some(json!({"waypoint": 4, "q": q})),
        )
        .await["preview"]
        .as_i64()
        .unwrap();
    let cases = [
        (
            json!({"kind": "drag", "ms": 20.0, "presented_ms": 10.0, "preview": mine}),
            "presented_ms is 10, expected a duration from ms (20) to 600000 milliseconds",
        ),
        (
            json!({"kind": "drag", "ms": 20.0, "presented_ms": 7e5}),
            "presented_ms is 700000",
        ),
        (
            json!({"kind": "drag", "ms": 20.0, "preview": theirs}),
            &format!("preview {theirs} is not one of this session's previews"),
        ),
        (
            json!({"kind": "drag", "ms": 20.0, "preview": 987654}),
            "preview 987654 is not one of this session's previews",
        ),
        (
            json!({"kind": "commit", "ms": 20.0, "preview": mine}),
            "only a drag's timing names a preview",
        ),
        (
            json!({"kind": "drag", "ms": 20.0, "presented": 30.0}),
            "unknown field `presented`",
        ),
    ];
    for (body, needle) in cases {
        server
            .refused("POST", &at(&token, "timings"), Some(body), 400, needle)
            .await;
    }
    assert!(rows(&dir, "SELECT * FROM timings").is_empty());
    // Without a preview or a presented time (an older page, a script): stored as before.
    server
        .ok(
            "POST",
            &at(&token, "timings"),
            Some(json!({"kind": "commit", "ms": 50.0})),
        )
        .await;
    use rusqlite::types::Value as Sql;
    assert_eq!(
        rows(
            &dir,
            "SELECT kind, ms, presented_ms, preview_id FROM timings"
        ),
        [[
            Sql::Text("commit".into()),
            Sql::Real(50.0),
            Sql::Null,
            Sql::Null
        ]]
    );
}
