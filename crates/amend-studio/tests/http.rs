//! The studio's HTTP API against its router: a study session from start to end, resuming after
//! a restart, balanced assignment, and every kind of bad request answered with 4xx and a message.

mod common;

use std::sync::Arc;

use amend_core::{Correction, Goal, Norm, Trajectory, extrapolate};
use amend_studio::world::SceneWorld;
use amend_studio::{App, HostCheck, Protocol, StudioConfig, router};
use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use tempfile::TempDir;
use tower::ServiceExt;

/// A short protocol so that the tests stay quick: 11 waypoints, 2 corrections per norm.
const PROTOCOL: &str = "waypoints = 11\nmax_corrections = 2\n";

struct Studio {
    dir: TempDir,
    router: Router,
}

fn config(dir: &TempDir) -> StudioConfig {
    config_with(dir, PROTOCOL)
}

fn config_with(dir: &TempDir, protocol: &str) -> StudioConfig {
    StudioConfig {
        protocol: Protocol::from_toml_str(protocol, "test protocol").unwrap(),
        protocol_dir: None,
        explore_scene: None,
        db: dir.path().join("study.sqlite"),
    }
}

fn studio() -> Studio {
    let dir = TempDir::new().unwrap();
    let app = App::new(config(&dir)).unwrap();
    Studio {
        router: router(Arc::new(app), HostCheck::Any),
        dir,
    }
}

fn studio_with(protocol: &str) -> Studio {
    let dir = TempDir::new().unwrap();
    let app = App::new(config_with(&dir, protocol)).unwrap();
    Studio {
        router: router(Arc::new(app), HostCheck::Any),
        dir,
    }
}

impl Studio {
    /// The same database, a new server (as after a restart).
    fn restart(self) -> Studio {
        self.restart_with(PROTOCOL)
    }

    /// The same database, a new server started with `protocol` (sessions keep their own).
    fn restart_with(self, protocol: &str) -> Studio {
        let app = App::new(config_with(&self.dir, protocol)).unwrap();
        Studio {
            router: router(Arc::new(app), HostCheck::Any),
            dir: self.dir,
        }
    }

    async fn raw(&self, request: Request<Body>) -> (StatusCode, String) {
        let response = self.router.clone().oneshot(request).await.unwrap();
        let status = response.status();
        let bytes = response.into_body().collect().await.unwrap().to_bytes();
        (status, String::from_utf8_lossy(&bytes).into_owned())
    }

    async fn call(&self, method: &str, uri: &str, body: Option<Value>) -> (StatusCode, Value) {
        let mut builder = Request::builder().method(method).uri(uri);
        let body = match body {
            Some(v) => {
                builder = builder.header(header::CONTENT_TYPE, "application/json");
                Body::from(v.to_string())
            }
            None => Body::empty(),
        };
        let (status, text) = self.raw(builder.body(body).unwrap()).await;
        let value = if text.is_empty() {
            Value::Null
        } else {
            serde_json::from_str(&text).unwrap_or_else(|_| panic!("not JSON from {uri}: {text}"))
        };
        (status, value)
    }

    async fn ok(&self, method: &str, uri: &str, body: Option<Value>) -> Value {
        let (status, value) = self.call(method, uri, body).await;
        assert!(status.is_success(), "{method} {uri}: {status} {value}");
        value
    }

    /// Asserts a 4xx with `status` whose message contains `needle`.
    async fn refused(
        &self,
        method: &str,
        uri: &str,
        body: Option<Value>,
        status: u16,
        needle: &str,
    ) {
        let (got, value) = self.call(method, uri, body).await;
        let message = value["error"].as_str().unwrap_or_default();
        assert_eq!(got.as_u16(), status, "{method} {uri}: {value}");
        assert!(
            message.contains(needle),
            "{method} {uri}: {message:?} lacks {needle:?}"
        );
    }
}

fn trajectory(rows: &Value) -> Trajectory {
    serde_json::from_value(json!({ "waypoints": rows })).unwrap()
}

/// A cup target 6 cm below the plan's cup at `waypoint`.
fn lowered_cup(view: &Value, waypoint: usize) -> Value {
    let tip = &view["plan"]["tips"][waypoint];
    json!([tip[0], tip[1], tip[2].as_f64().unwrap() - 0.06])
}

async fn new_study(studio: &Studio, participant: &str) -> Value {
    let (status, view) = studio
        .call(
            "POST",
            "/api/sessions",
            Some(json!({"mode": "study", "participant": participant})),
        )
        .await;
    assert_eq!(status, StatusCode::CREATED, "{view}");
    view
}

/// The norm the database says block `position` of session `token` uses.
fn stored_norm(studio: &Studio, token: &str, position: usize) -> String {
    let conn = rusqlite::Connection::open(studio.dir.path().join("study.sqlite")).unwrap();
    conn.query_row(
        "SELECT b.norm FROM blocks b JOIN sessions s ON s.id = b.session_id WHERE s.token = ?1 AND b.position = ?2",
        rusqlite::params![token, position],
        |r| r.get(0),
    )
    .unwrap()
}

#[tokio::test]
async fn a_study_session_from_goal_to_done() {
    let studio = studio();
    let view = new_study(&studio, "P01").await;
    let token = view["token"].as_str().unwrap().to_string();
    let at = |action: &str| format!("/api/sessions/{token}/{action}");
    assert_eq!(view["phase"], "goal");
    assert_eq!(view["block"]["label"], "A");
    assert!(view["goal"]["tips"].is_array(), "the goal is shown first");
    assert!(
        view["weights"].is_null(),
        "participants do not see weights by default"
    );
    let text = view.to_string().to_lowercase();
    assert!(
        !text.contains("euclidean") && !text.contains("velocity"),
        "a norm name leaked"
    );

    studio
        .refused(
            "POST",
            &at("drag"),
            Some(json!({"waypoint": 5, "cup": [0, 0, 0.3]})),
            409,
            "phase 'goal'",
        )
        .await;
    let view = studio.ok("POST", &at("begin"), None).await;
    assert_eq!(view["phase"], "correct");

    for position in 0..2 {
        let norm: Norm = stored_norm(&studio, &token, position).parse().unwrap();
        let mut view = view.clone();
        if position == 1 {
            view = studio.ok("POST", &at("begin"), None).await;
        }
        for correction in 0..2 {
            let plan = trajectory(&view["plan"]["waypoints"]);
            let waypoint = 3 + correction;
            let answer = studio
                .ok(
                    "POST",
                    &at("drag"),
                    Some(json!({"waypoint": waypoint, "cup": lowered_cup(&view, waypoint)})),
                )
                .await;
            // The extrapolation is the library's answer for the configuration IK found.
            let q: Vec<f64> = serde_json::from_value(answer["q"].clone()).unwrap();
            let expected = extrapolate(
                &plan,
                &[Correction::new(waypoint, q.clone())],
                &norm,
                Goal::Fixed,
            )
            .unwrap();
            let got: Trajectory = serde_json::from_value(answer["corrected"].clone()).unwrap();
            assert_eq!(got, expected);
            let reached = answer["pose"]["tip"].clone();
            let target = lowered_cup(&view, waypoint);
            for k in 0..3 {
                let (r, t) = (reached[k].as_f64().unwrap(), target[k].as_f64().unwrap());
                assert!(
                    (r - t).abs() < 1e-6,
                    "the cup is at {reached}, not {target}"
                );
            }
            view = studio
                .ok(
                    "POST",
                    &at("correct"),
                    Some(json!({"waypoint": waypoint, "q": q})),
                )
                .await;
            assert_eq!(view["phase"], "rate");
            assert_eq!(view["iteration"], correction + 1);
            assert_eq!(trajectory(&view["corrected"]["waypoints"]), expected);
            studio
                .refused(
                    "POST",
                    &at("ratings"),
                    Some(json!({"corrected": 8, "planned": 3})),
                    400,
                    "corrected is 8",
                )
                .await;
            studio
                .refused(
                    "POST",
                    &at("ratings"),
                    Some(json!({"corrected": 0, "planned": 3})),
                    400,
                    "from 1 to 7",
                )
                .await;
            view = studio
                .ok(
                    "POST",
                    &at("ratings"),
                    Some(json!({"corrected": 5, "planned": 4})),
                )
                .await;
        }
        // Two corrections is this protocol's limit: the statements come next.
        assert_eq!(view["phase"], "statements");
        studio
            .refused(
                "POST",
                &at("statements"),
                Some(json!({"answers": [4, 4]})),
                400,
                "expected 6",
            )
            .await;
        view = studio
            .ok(
                "POST",
                &at("statements"),
                Some(json!({"answers": [1, 2, 3, 4, 5, 6]})),
            )
            .await;
        if position == 0 {
            assert_eq!(view["phase"], "goal");
            assert_eq!(view["block"]["label"], "B");
            assert_eq!(view["iteration"], 0);
        } else {
            assert_eq!(view["phase"], "done");
        }
    }
    let norms = [
        stored_norm(&studio, &token, 0),
        stored_norm(&studio, &token, 1),
    ];
    assert!(norms.contains(&"euclidean".into()) && norms.contains(&"velocity".into()));

    // Everything is in the database, and the export has it.
    let conn =
        amend_study::study_data::open_existing(&studio.dir.path().join("study.sqlite")).unwrap();
    let data = amend_study::study_data::load(&conn).unwrap();
    assert_eq!(data.len(), 1);
    assert!(data[0].finished());
    for block in &data[0].blocks {
        assert_eq!(block.ratings, [(5, 4), (5, 4)]);
        assert_eq!(block.statements, [1, 2, 3, 4, 5, 6]);
        assert_eq!(block.costs.len(), 3);
        assert_eq!(block.waypoints, [3, 4]);
        assert!(!block.stopped_early);
    }
    let mut csv = Vec::new();
    let rows = amend_study::export::write_csv(&data, &mut csv).unwrap();
    let csv = String::from_utf8(csv).unwrap();
    assert_eq!(csv.lines().count(), rows + 1);
    assert!(csv.starts_with("participant,session,protocol,scene,instruction,cell,position,label,norm,iteration,measure,value,participant_status,part_status,keying\n"));
    assert!(
        csv.contains(",1,rating_corrected,5,finished,finished,\n"),
        "{csv}"
    );
    assert!(
        csv.contains(",,statement_6,6,finished,finished,forward\n"),
        "{csv}"
    );
}

#[tokio::test]
async fn it_is_right_now_ends_a_part_early() {
    let studio = studio();
    let view = new_study(&studio, "P02").await;
    let token = view["token"].as_str().unwrap();
    studio
        .refused(
            "POST",
            &format!("/api/sessions/{token}/stop"),
            None,
            409,
            "phase 'goal'",
        )
        .await;
    studio
        .ok("POST", &format!("/api/sessions/{token}/begin"), None)
        .await;
    let view = studio
        .ok("POST", &format!("/api/sessions/{token}/stop"), None)
        .await;
    assert_eq!(view["phase"], "statements");
    let conn = rusqlite::Connection::open(studio.dir.path().join("study.sqlite")).unwrap();
    let reason: String = conn
        .query_row(
            "SELECT stop_reason FROM blocks WHERE position = 0",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(reason, "right-now");
}

#[tokio::test]
async fn a_restarted_server_resumes_every_phase() {
    let studio = studio();
    let view = new_study(&studio, "P03").await;
    let token = view["token"].as_str().unwrap().to_string();
    let at = |action: &str| {
        if action.is_empty() {
            format!("/api/sessions/{token}")
        } else {
            format!("/api/sessions/{token}/{action}")
        }
    };
    let studio = studio.restart();
    assert_eq!(studio.ok("GET", &at(""), None).await["phase"], "goal");
    let view = studio.ok("POST", &at("begin"), None).await;
    let studio = studio.restart();
    assert_eq!(studio.ok("GET", &at(""), None).await["phase"], "correct");
    let answer = studio
        .ok(
            "POST",
            &at("drag"),
            Some(json!({"waypoint": 5, "cup": lowered_cup(&view, 5)})),
        )
        .await;
    let committed = studio
        .ok(
            "POST",
            &at("correct"),
            Some(json!({"waypoint": 5, "q": answer["q"]})),
        )
        .await;
    let studio = studio.restart();
    let resumed = studio.ok("GET", &at(""), None).await;
    assert_eq!(resumed["phase"], "rate");
    assert_eq!(resumed["iteration"], 1);
    assert_eq!(resumed["plan"]["waypoints"], committed["plan"]["waypoints"]);
    assert_eq!(
        resumed["corrected"]["waypoints"],
        committed["corrected"]["waypoints"]
    );
    studio
        .ok(
            "POST",
            &at("ratings"),
            Some(json!({"corrected": 6, "planned": 2})),
        )
        .await;
    let studio = studio.restart();
    let resumed = studio.ok("GET", &at(""), None).await;
    assert_eq!(resumed["phase"], "correct");
    assert_eq!(resumed["iteration"], 1);
    assert!(resumed["corrected"].is_null());
}

/// The session's learner lives for the whole part: a learner with a belief (kalman) narrows it
/// with every correction, and a restarted server rebuilds any learner from the database
/// (replaying the stored corrections, with the geometry recomputed for the learners that read
/// it), so the next correction lands exactly where it would have without the restart.
#[tokio::test]
async fn a_learners_state_survives_a_restart() {
    for learner in ["gradient", "kalman", "one-feature", "confidence"] {
        let protocol = format!("waypoints = 11\nmax_corrections = 2\nlearner = \"{learner}\"\n");
        let mut studio = studio_with(&protocol);
        let mut finals = Vec::new();
        for restart in [false, true] {
            let (_, view) = studio
                .call("POST", "/api/sessions", Some(json!({"mode": "explore"})))
                .await;
            let token = view["token"].as_str().unwrap().to_string();
            assert_eq!(
                view["weights"]["sd"].is_null(),
                learner != "kalman",
                "{learner}"
            );
            let mut q: Vec<f64> =
                serde_json::from_value(view["plan"]["waypoints"][4].clone()).unwrap();
            q[1] += 0.2;
            let correct = |q: Vec<f64>| json!({"waypoint": 4, "q": q, "norm": "velocity"});
            let at = format!("/api/sessions/{token}/correct");
            let first = studio.ok("POST", &at, Some(correct(q.clone()))).await;
            if learner == "kalman" {
                let prior: Vec<f64> =
                    serde_json::from_value(view["weights"]["sd"].clone()).unwrap();
                let after: Vec<f64> =
                    serde_json::from_value(first["weights"]["sd"].clone()).unwrap();
                assert!(
                    after.iter().zip(&prior).any(|(a, p)| a < p),
                    "a correction narrows the belief: {prior:?} -> {after:?}"
                );
            }
            if restart {
                studio = studio.restart_with(&protocol);
                let resumed = studio
                    .ok("GET", &format!("/api/sessions/{token}"), None)
                    .await;
                assert_eq!(resumed["weights"], first["weights"], "{learner}: restored");
            }
            q[2] -= 0.15;
            let second = studio.ok("POST", &at, Some(correct(q))).await;
            finals.push(second["weights"].clone());
        }
        assert_eq!(finals[0], finals[1], "{learner}: a restart changes nothing");
        let moved = finals[0]["values"].as_array().unwrap();
        assert!(
            moved.iter().any(|w| w.as_f64().unwrap() != 0.0),
            "{learner}: {moved:?}"
        );
    }
}

#[tokio::test]
async fn participants_are_assigned_to_balanced_conditions() {
    let studio = studio();
    let mut conditions = Vec::new();
    for k in 0..8 {
        let view = new_study(&studio, &format!("P{k}")).await;
        let token = view["token"].as_str().unwrap().to_string();
        conditions.push((
            view["scene"]["name"].as_str().unwrap().to_string(),
            view["text"]["instruction"].as_str().unwrap().to_string(),
            stored_norm(&studio, &token, 0),
        ));
    }
    conditions.sort();
    conditions.dedup();
    assert_eq!(
        conditions.len(),
        8,
        "eight participants fill the eight cells: {conditions:?}"
    );
    studio
        .refused(
            "POST",
            "/api/sessions",
            Some(json!({"mode": "study", "participant": "P3"})),
            409,
            "already has a session",
        )
        .await;
}

#[tokio::test]
async fn exploring_compares_norms_on_one_correction() {
    let studio = studio();
    let (status, view) = studio
        .call("POST", "/api/sessions", Some(json!({"mode": "explore"})))
        .await;
    assert_eq!(status, StatusCode::CREATED);
    assert_eq!(view["phase"], "correct");
    assert!(view["weights"]["names"].is_array());
    let token = view["token"].as_str().unwrap();
    let at = |action: &str| format!("/api/sessions/{token}/{action}");
    let plan = trajectory(&view["plan"]["waypoints"]);
    let q = view["plan"]["waypoints"][4].clone();
    let mut q: Vec<f64> = serde_json::from_value(q).unwrap();
    q[1] += 0.2;
    let mut shapes = Vec::new();
    for name in ["euclidean", "velocity", "acceleration", "rbf:3"] {
        let answer = studio
            .ok(
                "POST",
                &at("drag"),
                Some(json!({"waypoint": 4, "q": q, "norm": name})),
            )
            .await;
        let got: Trajectory = serde_json::from_value(answer["corrected"].clone()).unwrap();
        let norm: Norm = name.parse().unwrap();
        assert_eq!(
            got,
            extrapolate(&plan, &[Correction::new(4, q.clone())], &norm, Goal::Fixed).unwrap()
        );
        shapes.push(got);
    }
    assert_ne!(shapes[0], shapes[1]);
    studio
        .refused(
            "POST",
            &at("drag"),
            Some(json!({"waypoint": 4, "q": q})),
            400,
            "norm is missing",
        )
        .await;
    let view = studio
        .ok(
            "POST",
            &at("correct"),
            Some(json!({"waypoint": 4, "q": q, "norm": "velocity"})),
        )
        .await;
    assert_eq!(view["phase"], "correct");
    assert_eq!(view["iteration"], 1);
    assert!(view["plan_ms"].as_f64().unwrap() >= 0.0);
    let weights = &view["weights"]["values"];
    assert!(
        weights
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_f64().unwrap() != 0.0),
        "{weights}"
    );
    studio
        .refused("POST", &at("stop"), None, 409, "no parts to stop")
        .await;
}

#[tokio::test]
async fn bad_requests_get_4xx_and_a_message() {
    let studio = studio();
    let (_, explore) = studio
        .call("POST", "/api/sessions", Some(json!({"mode": "explore"})))
        .await;
    let explore = explore["token"].as_str().unwrap().to_string();
    let study = new_study(&studio, "P09").await;
    let study = study["token"].as_str().unwrap().to_string();
    studio
        .ok("POST", &format!("/api/sessions/{study}/begin"), None)
        .await;
    let e = |action: &str| format!("/api/sessions/{explore}/{action}");
    let s = |action: &str| format!("/api/sessions/{study}/{action}");
    let q_ok = vec![4.5, 3.2, 0.0, 1.5, 0.0, 3.0, 0.0];
    let cases: Vec<(&str, String, Option<Value>, u16, &str)> = vec![
        (
            "GET",
            "/api/sessions/0123456789abcdef0123456789abcdef".into(),
            None,
            404,
            "no session",
        ),
        (
            "GET",
            "/api/sessions/not-a-token".into(),
            None,
            404,
            "32 hex digits",
        ),
        (
            "POST",
            "/api/sessions".into(),
            Some(json!({"mode": "lurk"})),
            400,
            "mode 'lurk' is unknown",
        ),
        (
            "POST",
            "/api/sessions".into(),
            Some(json!({"mode": "study"})),
            400,
            "participant is missing",
        ),
        (
            "POST",
            "/api/sessions".into(),
            Some(json!({"mode": "study", "participant": "a/b"})),
            400,
            "'a/b' is not a valid label",
        ),
        (
            "POST",
            "/api/sessions".into(),
            Some(json!({"mode": "explore", "participant": "x"})),
            400,
            "no participant",
        ),
        (
            "POST",
            "/api/sessions".into(),
            Some(json!({"mode": "explore", "admin": true})),
            400,
            "unknown field `admin`",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": 0, "q": q_ok, "norm": "velocity"})),
            400,
            "waypoint 0 cannot be corrected",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": 10, "q": q_ok, "norm": "velocity"})),
            400,
            "interior waypoint 1 to 9",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": -1, "q": q_ok, "norm": "velocity"})),
            400,
            "invalid value: integer `-1`",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": 4, "q": [1.0, 2.0], "norm": "velocity"})),
            400,
            "2 joint values",
        ),
        (
            "POST",
            e("drag"),
            Some(
                json!({"waypoint": 4, "q": [0.0, 0.1, 0.0, 1.5, 0.0, 3.0, 0.0], "norm": "velocity"}),
            ),
            400,
            "j2s7s300_joint_2",
        ),
        (
            "POST",
            e("drag"),
            Some(
                json!({"waypoint": 4, "q": [1e200, 3.2, 0.0, 1.5, 0.0, 3.0, 0.0], "norm": "velocity"}),
            ),
            400,
            "expected |q| <= 100",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": 4, "cup": [1e300, 0.0, 0.3], "norm": "velocity"})),
            400,
            "cup[0] is 1",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": 4, "cup": [0.0, 0.0], "norm": "velocity"})),
            400,
            "expected an array of length 3",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": 4, "cup": [2.5, 2.5, 1.0], "norm": "velocity"})),
            422,
            "cannot bring the cup",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": 4, "cup": [-0.4, 0.0, -0.3], "norm": "velocity"})),
            422,
            "inside the table",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": 4, "q": q_ok, "cup": [0.0, 0.0, 0.3], "norm": "velocity"})),
            400,
            "exactly one of cup",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": 4, "norm": "velocity"})),
            400,
            "exactly one of cup",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": 4, "q": q_ok, "norm": "manhattan"})),
            400,
            "unknown norm 'manhattan'",
        ),
        (
            "POST",
            e("drag"),
            Some(json!({"waypoint": 4, "q": q_ok, "norm": "jerk"})),
            400,
            "expected one of: euclidean",
        ),
        (
            "POST",
            s("drag"),
            Some(json!({"waypoint": 4, "q": q_ok, "norm": "velocity"})),
            400,
            "set by the protocol",
        ),
        (
            "POST",
            s("ratings"),
            Some(json!({"corrected": 3, "planned": 3})),
            409,
            "phase 'correct', expected 'rate'",
        ),
        (
            "POST",
            s("statements"),
            Some(json!({"answers": []})),
            409,
            "expected 'statements'",
        ),
        (
            "POST",
            e("timings"),
            Some(json!({"kind": "render", "ms": 3.0})),
            400,
            "kind 'render' is unknown",
        ),
        (
            "POST",
            e("timings"),
            Some(json!({"kind": "drag", "ms": -3.0})),
            400,
            "ms is -3",
        ),
        (
            "POST",
            e("ratings"),
            Some(json!({"corrected": 3})),
            400,
            "missing field `planned`",
        ),
        ("GET", e("drag"), None, 405, "does not take that method"),
        ("GET", "/api/nothing".into(), None, 404, "no such page"),
        (
            "GET",
            "/assets/nothing.js".into(),
            None,
            404,
            "no file 'nothing.js'",
        ),
        (
            "GET",
            "/assets/..%2F..%2FCargo.toml".into(),
            None,
            404,
            "no file '../../Cargo.toml'",
        ),
    ];
    for (method, uri, body, status, needle) in cases {
        studio.refused(method, &uri, body, status, needle).await;
    }
    // Not JSON, no content type, too large.
    let post = |uri: &str, content_type: Option<&str>, body: String| {
        let mut b = Request::builder().method("POST").uri(uri);
        if let Some(t) = content_type {
            b = b.header(header::CONTENT_TYPE, t);
        }
        b.body(Body::from(body)).unwrap()
    };
    let (status, text) = studio
        .raw(post(
            &e("drag"),
            Some("application/json"),
            "{not json".into(),
        ))
        .await;
    assert_eq!(status, StatusCode::BAD_REQUEST);
    assert!(text.contains("not the expected JSON"), "{text}");
    let (status, text) = studio.raw(post(&e("drag"), None, "{}".into())).await;
    assert_eq!(status, StatusCode::BAD_REQUEST);
    assert!(text.contains("Content-Type: application/json"), "{text}");
    let huge = format!("{{\"waypoint\": 4, \"norm\": \"{}\"}}", "x".repeat(20_000));
    let (status, text) = studio
        .raw(post(&e("drag"), Some("application/json"), huge))
        .await;
    assert_eq!(status, StatusCode::PAYLOAD_TOO_LARGE);
    assert!(text.contains("16384 byte limit"), "{text}");
    // The sessions still work after all that.
    let view = studio
        .ok("GET", &format!("/api/sessions/{explore}"), None)
        .await;
    assert_eq!(view["iteration"], 0);
}

#[tokio::test]
async fn only_the_embedded_page_is_served() {
    let studio = studio();
    let get = |uri: &str| Request::builder().uri(uri).body(Body::empty()).unwrap();
    let response = studio.router.clone().oneshot(get("/")).await.unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    let headers = response.headers();
    assert!(
        headers[header::CONTENT_TYPE]
            .to_str()
            .unwrap()
            .starts_with("text/html")
    );
    assert!(
        headers[header::CONTENT_SECURITY_POLICY]
            .to_str()
            .unwrap()
            .contains("default-src 'self'")
    );
    for name in ["main.js", "renderer.js", "studio.css"] {
        let (status, text) = studio.raw(get(&format!("/assets/{name}"))).await;
        assert_eq!(status, StatusCode::OK, "{name}");
        assert_eq!(text, amend_studio::assets::find(name).unwrap().1);
    }
    // Every module the page imports is embedded.
    for (name, _) in [
        "main.js",
        "renderer.js",
        "camera.js",
        "panels.js",
        "messages.js",
        "meshes.js",
        "api.js",
        "math.js",
    ]
    .iter()
    .map(|n| (n, ()))
    {
        let text = amend_studio::assets::find(name).unwrap().1;
        for line in text.lines().filter(|l| l.starts_with("import ")) {
            let file = line
                .split("\"./")
                .nth(1)
                .and_then(|r| r.split('"').next())
                .unwrap();
            assert!(
                amend_studio::assets::find(file).is_some(),
                "{name} imports {file}, which is not embedded"
            );
        }
    }
    assert!(
        !amend_studio::assets::find("index.html")
            .unwrap()
            .1
            .contains("http"),
        "the page names no other origin"
    );
}

#[tokio::test]
async fn other_host_names_are_refused_on_loopback() {
    let dir = TempDir::new().unwrap();
    let app = App::new(config(&dir)).unwrap();
    let router = router(Arc::new(app), HostCheck::loopback(8765));
    let get = |host: &str| {
        Request::builder()
            .uri("/api/info")
            .header(header::HOST, host)
            .body(Body::empty())
            .unwrap()
    };
    let response = router.clone().oneshot(get("127.0.0.1:8765")).await.unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    let response = router.clone().oneshot(get("localhost:8765")).await.unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    let response = router
        .clone()
        .oneshot(get("attacker.example:8765"))
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::MISDIRECTED_REQUEST);
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    assert!(
        String::from_utf8_lossy(&bytes)
            .contains("'attacker.example:8765' is not this studio's address")
    );
}

#[test]
fn the_drawn_path_is_the_cup_path_of_the_library() {
    // What the page draws as the cup's path is forward kinematics of each waypoint.
    let world = SceneWorld::load(
        "study-wide",
        amend_studio::world::builtin_scene("study-wide").unwrap(),
        11,
    )
    .unwrap();
    let goal = world.goal().unwrap();
    let robot = amend_robot::Robot::jaco2();
    for (tip, q) in world.tip_path(goal).unwrap().iter().zip(goal.waypoints()) {
        let p = robot.tip_pose(q).unwrap().translation.vector;
        assert_eq!(tip, &[p.x, p.y, p.z]);
    }
}

// ---- the adaptive interpretation and its queries ---------------------------------------------

/// A study of one adaptive part over three named candidates, asking after every correction, in
/// one cell (so that two participants correct the same scene).
const ADAPTIVE: &str = "waypoints = 11\nmax_corrections = 3\nscenes = [\"study-wide\"]\ninstructions = [\"anywhere\"]\nnorms = [\"adaptive:euclidean,velocity,rbf:3\"]\nask = true\n\n[beta]\n\"adaptive:euclidean,velocity,rbf:3\" = 200.0\n";

fn database(studio: &Studio) -> rusqlite::Connection {
    rusqlite::Connection::open(studio.dir.path().join("study.sqlite")).unwrap()
}

/// Every row of every table, as text: what a refused request must leave as it was.
fn dump(studio: &Studio) -> Vec<String> {
    common::table_rows(&database(studio), &[])
}

fn parse<T: serde::de::DeserializeOwned>(text: &str) -> T {
    serde_json::from_str(text).unwrap()
}

/// A stored query: (norms shown, choice, belief when asked, belief after).
type StoredQuery = ([String; 2], Option<u8>, Vec<f64>, Option<Vec<f64>>);

/// A query as (chosen, over, belief when asked, belief after).
type Answered = (String, String, Vec<f64>, Option<Vec<f64>>);

/// The stored belief after each correction of session `token`, and its queries, in order.
fn stored_beliefs(studio: &Studio, token: &str) -> (Vec<Vec<f64>>, Vec<StoredQuery>) {
    let conn = database(studio);
    let beliefs = conn
        .prepare(
            "SELECT c.probabilities FROM corrections c JOIN sessions s ON s.id = c.session_id
             WHERE s.token = ?1 ORDER BY c.block, c.iteration",
        )
        .unwrap()
        .query_map([token], |r| r.get::<_, String>(0))
        .unwrap()
        .map(|t| parse(&t.unwrap()))
        .collect();
    let queries = conn
        .prepare(
            "SELECT q.norm_0, q.norm_1, q.choice, q.probabilities, q.probabilities_after
             FROM queries q JOIN sessions s ON s.id = q.session_id
             WHERE s.token = ?1 ORDER BY q.block, q.iteration",
        )
        .unwrap()
        .query_map([token], |r| {
            Ok((
                [r.get(0)?, r.get(1)?],
                r.get(2)?,
                parse(&r.get::<_, String>(3)?),
                r.get::<_, Option<String>>(4)?.map(|t| parse(&t)),
            ))
        })
        .unwrap()
        .map(Result::unwrap)
        .collect();
    (beliefs, queries)
}

/// The configuration of `view`'s plan at `waypoint`, moved by `by` on joint 2.
fn moved(view: &Value, waypoint: usize, by: f64) -> Vec<f64> {
    let mut q: Vec<f64> =
        serde_json::from_value(view["plan"]["waypoints"][waypoint].clone()).unwrap();
    q[1] += by;
    q
}

/// Checks an answer's update against the rule by hand: the chosen candidate's probability
/// times 2r, the other shown one's times 2(1 - r), the rest unchanged, renormalised.
fn check_answer_rule(before: &[f64], after: &[f64], chosen: usize, over: usize, r: f64) {
    let scaled: Vec<f64> = (0..before.len())
        .map(|k| {
            before[k]
                * if k == chosen {
                    2.0 * r
                } else if k == over {
                    2.0 * (1.0 - r)
                } else {
                    1.0
                }
        })
        .collect();
    let total: f64 = scaled.iter().sum();
    for (a, s) in after.iter().zip(&scaled) {
        assert!(
            (a - s / total).abs() < 1e-12,
            "{after:?} vs {scaled:?} / {total}"
        );
    }
}

/// An adaptive study part that asks: the preview is the belief's mixture and leaves the belief
/// as it was; the query comes after the ratings, names no norm, is stored with the correction
/// and answered into the belief by the stated rule; refused answers change nothing; and a
/// restarted server, in every phase of it, resumes with the identical belief (the part ends
/// where it would have without the restarts). Export and analysis have the answers.
#[tokio::test]
async fn an_adaptive_part_asks_and_resumes_with_the_same_belief() {
    let candidates = ["euclidean", "velocity", "rbf:3"];
    let mut studio = studio_with(ADAPTIVE);
    let mut runs = Vec::new();
    for restart in [false, true] {
        let participant = format!("P{}", u8::from(restart));
        let view = new_study(&studio, &participant).await;
        let token = view["token"].as_str().unwrap().to_string();
        let at = |action: &str| {
            format!("/api/sessions/{token}/{action}")
                .trim_end_matches('/')
                .to_string()
        };
        let mut view = studio.ok("POST", &at("begin"), None).await;
        for (k, waypoint) in [3usize, 6, 5].into_iter().enumerate() {
            let q = moved(&view, waypoint, 0.15 + 0.05 * k as f64);
            let drag = json!({"waypoint": waypoint, "q": q});
            let preview = studio.ok("POST", &at("drag"), Some(drag.clone())).await;
            let again = studio.ok("POST", &at("drag"), Some(drag)).await;
            assert_eq!(
                preview["corrected"], again["corrected"],
                "a preview changes no belief"
            );
            if k == 0 {
                // One corrected point is no evidence of shape: the mixture is the plain mean of
                // the candidates' extrapolations.
                let plan = trajectory(&view["plan"]["waypoints"]);
                let c = [Correction::new(waypoint, q.clone())];
                let each: Vec<Trajectory> = candidates
                    .iter()
                    .map(|n| {
                        extrapolate(&plan, &c, &n.parse::<Norm>().unwrap(), Goal::Fixed).unwrap()
                    })
                    .collect();
                let got: Trajectory = serde_json::from_value(preview["corrected"].clone()).unwrap();
                for (i, v) in got.as_flat().iter().enumerate() {
                    let mean: f64 = each.iter().map(|x| x.as_flat()[i] / 3.0).sum();
                    assert!((v - mean).abs() < 1e-12, "{v} vs {mean}");
                }
            }
            view = studio
                .ok(
                    "POST",
                    &at("correct"),
                    Some(json!({"waypoint": waypoint, "q": q})),
                )
                .await;
            assert_eq!(view["phase"], "rate", "the ratings come before the query");
            assert_eq!(
                trajectory(&view["corrected"]["waypoints"]),
                serde_json::from_value::<Trajectory>(preview["corrected"].clone()).unwrap(),
                "the correction learns from what the preview showed"
            );
            if restart && k == 1 {
                studio = studio.restart_with(ADAPTIVE);
                assert_eq!(studio.ok("GET", &at(""), None).await["phase"], "rate");
            }
            let asked = studio
                .ok(
                    "POST",
                    &at("ratings"),
                    Some(json!({"corrected": 5, "planned": 4})),
                )
                .await;
            assert_eq!(asked["phase"], "ask");
            let text = asked.to_string().to_lowercase();
            for leak in ["euclidean", "velocity", "rbf", "adaptive"] {
                assert!(!text.contains(leak), "'{leak}' shown to a participant");
            }
            let query = &asked["query"];
            assert_eq!(query["correction"], k + 1);
            assert_eq!(query["waypoint"], waypoint);
            assert!(query["norms"].is_null());
            // Refused requests while asking change nothing.
            let before = dump(&studio);
            studio
                .refused(
                    "POST",
                    &at("answer"),
                    Some(json!({"choice": 2})),
                    400,
                    "choice is 2, expected 0 or 1",
                )
                .await;
            studio
                .refused(
                    "POST",
                    &at("answer"),
                    Some(json!({"choice": -1})),
                    400,
                    "invalid value",
                )
                .await;
            studio
                .refused(
                    "POST",
                    &at("answer"),
                    Some(json!({"pick": 0})),
                    400,
                    "unknown field `pick`",
                )
                .await;
            studio
                .refused(
                    "POST",
                    &at("ratings"),
                    Some(json!({"corrected": 5, "planned": 4})),
                    409,
                    "phase 'ask'",
                )
                .await;
            studio
                .refused(
                    "POST",
                    &at("drag"),
                    Some(json!({"waypoint": 4, "q": q})),
                    409,
                    "phase 'ask', expected 'correct'",
                )
                .await;
            studio
                .refused(
                    "POST",
                    &at("correct"),
                    Some(json!({"waypoint": 4, "q": q, "ask": true})),
                    409,
                    "phase 'ask'",
                )
                .await;
            studio
                .refused("POST", &at("stop"), None, 409, "phase 'ask'")
                .await;
            assert_eq!(dump(&studio), before, "a refused request wrote nothing");
            if restart {
                studio = studio.restart_with(ADAPTIVE);
                let resumed = studio.ok("GET", &at(""), None).await;
                assert_eq!(resumed["phase"], "ask");
                assert_eq!(
                    resumed["query"], asked["query"],
                    "the same query after a restart"
                );
            }
            // Answer by norm, not by position (the order shown is random): velocity if shown.
            let (_, queries) = stored_beliefs(&studio, &token);
            let (shown, choice, _, _) = &queries[k];
            assert_eq!(*choice, None);
            let pick = u8::from(shown[1] == "velocity");
            view = studio
                .ok("POST", &at("answer"), Some(json!({"choice": pick})))
                .await;
            assert_eq!(view["phase"], if k < 2 { "correct" } else { "statements" });
            assert!(view["query"].is_null());
            studio
                .refused(
                    "POST",
                    &at("answer"),
                    Some(json!({"choice": 0})),
                    409,
                    "expected 'ask'",
                )
                .await;
            if restart && k == 0 {
                studio = studio.restart_with(ADAPTIVE);
                view = studio.ok("GET", &at(""), None).await;
                assert_eq!(view["phase"], "correct");
            }
        }
        let (beliefs, queries) = stored_beliefs(&studio, &token);
        assert_eq!((beliefs.len(), queries.len()), (3, 3));
        assert_eq!(beliefs[0], [1.0 / 3.0; 3], "one point: the prior");
        for (k, (shown, choice, asked, after)) in queries.iter().enumerate() {
            assert_eq!(
                asked, &beliefs[k],
                "asked of the belief after its correction"
            );
            let index = |n: &str| candidates.iter().position(|c| *c == n).unwrap();
            let choice = usize::from(choice.unwrap());
            let (chosen, over) = (index(&shown[choice]), index(&shown[1 - choice]));
            check_answer_rule(asked, after.as_ref().unwrap(), chosen, over, 0.9);
            // The two shown are the two most probable when asked.
            let mut order: Vec<usize> = (0..3).collect();
            order.sort_by(|&a, &b| asked[b].total_cmp(&asked[a]).then(a.cmp(&b)));
            let mut pair = [chosen, over];
            pair.sort();
            let mut top = [order[0], order[1]];
            top.sort();
            assert_eq!(pair, top, "{asked:?}: shown {shown:?}");
        }
        // The order shown is random; what was chosen over what is not.
        let answers: Vec<Answered> = queries
            .iter()
            .map(|(shown, choice, asked, after)| {
                let c = usize::from(choice.unwrap());
                (
                    shown[c].clone(),
                    shown[1 - c].clone(),
                    asked.clone(),
                    after.clone(),
                )
            })
            .collect();
        runs.push((beliefs, answers, stored_weights(&studio, &token)));
        if !restart {
            // Export and analysis: the part's statements, then its beliefs and answers.
            studio
                .ok(
                    "POST",
                    &at("statements"),
                    Some(json!({"answers": [4, 4, 4, 4, 4, 4]})),
                )
                .await;
            let conn =
                amend_study::study_data::open_existing(&studio.dir.path().join("study.sqlite"))
                    .unwrap();
            let data = amend_study::study_data::load(&conn).unwrap();
            let block = &data[0].blocks[0];
            assert_eq!(block.beliefs.len(), 3);
            assert_eq!(block.answers.len(), 3);
            let mut csv = Vec::new();
            amend_study::export::write_csv(&data, &mut csv).unwrap();
            let csv = String::from_utf8(csv).unwrap();
            let (chosen, over, _, after) = &runs[0].1[0];
            let after_first = after.as_ref().unwrap()[1];
            assert!(
                csv.contains(&format!(",1,belief:velocity,{after_first},")),
                "{csv}"
            );
            assert!(csv.contains(&format!(",1,chose:{chosen},1,")), "{csv}");
            assert!(csv.contains(&format!(",1,chose:{over},0,")), "{csv}");
            let text = amend_study::analysis::analyze(&data).to_string();
            assert!(
                text.contains("queries: which interpretation participants meant, 3 answers"),
                "{text}"
            );
        }
    }
    assert_eq!(
        runs[0], runs[1],
        "restarts change neither the belief nor the weights"
    );
}

fn stored_weights(studio: &Studio, token: &str) -> Vec<String> {
    database(studio)
        .prepare(
            "SELECT c.weights_after FROM corrections c JOIN sessions s ON s.id = c.session_id
             WHERE s.token = ?1 ORDER BY c.block, c.iteration",
        )
        .unwrap()
        .query_map([token], |r| r.get(0))
        .unwrap()
        .map(Result::unwrap)
        .collect()
}

/// Exploring with adaptive: the page offers it, its candidates are the page's fixed norms, the
/// belief is in the view, a query is asked only when asked for (and only under adaptive), an
/// answer moves the belief by the rule, a restart restores the belief bit for bit, and a stored
/// belief that does not replay is refused as corrupt.
#[tokio::test]
async fn exploring_with_adaptive_shows_the_belief_and_asks_when_told() {
    let mut studio = studio();
    let (_, view) = studio
        .call("POST", "/api/sessions", Some(json!({"mode": "explore"})))
        .await;
    let token = view["token"].as_str().unwrap().to_string();
    let at = |action: &str| {
        format!("/api/sessions/{token}/{action}")
            .trim_end_matches('/')
            .to_string()
    };
    assert_eq!(
        view["norms"],
        json!(["euclidean", "velocity", "acceleration", "rbf:3", "adaptive"])
    );
    assert!(
        view["belief"].is_null(),
        "no belief before an adaptive correction"
    );
    let q = moved(&view, 4, 0.2);
    let before = dump(&studio);
    studio
        .refused(
            "POST",
            &at("correct"),
            Some(json!({"waypoint": 4, "q": q, "norm": "velocity", "ask": true})),
            400,
            "ask is true but the norm 'velocity' is fixed",
        )
        .await;
    studio
        .refused(
            "POST",
            &at("answer"),
            Some(json!({"choice": 0})),
            409,
            "phase 'correct', expected 'ask'",
        )
        .await;
    assert_eq!(dump(&studio), before, "refused requests wrote nothing");
    let view = studio
        .ok(
            "POST",
            &at("correct"),
            Some(json!({"waypoint": 4, "q": q, "norm": "adaptive", "ask": true})),
        )
        .await;
    assert_eq!(view["phase"], "ask");
    let belief = &view["belief"];
    assert_eq!(
        belief["candidates"],
        json!(["euclidean", "velocity", "acceleration", "rbf:3"])
    );
    assert_eq!(belief["probabilities"], json!([0.25, 0.25, 0.25, 0.25]));
    // Uniform: the two shown are the first two candidates, in either order.
    let shown: Vec<String> = serde_json::from_value(view["query"]["norms"].clone()).unwrap();
    let mut sorted = shown.clone();
    sorted.sort();
    assert_eq!(sorted, ["euclidean", "velocity"]);
    let plan: Trajectory = trajectory(&view["plan"]["waypoints"]);
    assert_eq!(view["query"]["options"][0]["waypoints"][4], json!(q));
    assert_ne!(
        plan.to_rows()[4],
        q,
        "the new plan is not the corrected one"
    );
    let pick = shown.iter().position(|n| n == "velocity").unwrap();
    let view = studio
        .ok("POST", &at("answer"), Some(json!({"choice": pick})))
        .await;
    assert_eq!(view["phase"], "correct");
    // By hand: 1/4 each, velocity x 1.8, Euclidean x 0.2: (0.05, 0.45, 0.25, 0.25).
    let p: Vec<f64> = serde_json::from_value(view["belief"]["probabilities"].clone()).unwrap();
    for (got, expected) in p.iter().zip([0.05, 0.45, 0.25, 0.25]) {
        assert!((got - expected).abs() < 1e-15, "{p:?}");
    }
    assert_eq!(view["belief"]["mode"], "velocity");
    // A second adaptive correction without a query: evidence, then no question.
    let q2 = moved(&view, 7, -0.15);
    let view = studio
        .ok(
            "POST",
            &at("correct"),
            Some(json!({"waypoint": 7, "q": q2, "norm": "adaptive"})),
        )
        .await;
    assert_eq!(view["phase"], "correct");
    assert!(view["query"].is_null());
    assert_ne!(
        view["belief"]["probabilities"],
        json!(p),
        "two points are evidence"
    );
    studio = studio.restart();
    let resumed = studio.ok("GET", &at(""), None).await;
    assert_eq!(
        resumed["belief"], view["belief"],
        "the belief replays bit for bit"
    );
    assert_eq!(resumed["weights"], view["weights"]);
    // Previews under adaptive now show the belief's mixture, and leave it alone.
    let drag = json!({"waypoint": 5, "q": moved(&view, 5, 0.1), "norm": "adaptive"});
    studio.ok("POST", &at("drag"), Some(drag)).await;
    assert_eq!(
        studio.ok("GET", &at(""), None).await["belief"],
        view["belief"]
    );

    // A stored belief that does not replay is refused as corrupt, as weights are.
    let conn = database(&studio);
    let stored: String = conn
        .query_row(
            "SELECT probabilities FROM corrections WHERE iteration = 1",
            [],
            |r| r.get(0),
        )
        .unwrap();
    let mut tampered: Vec<f64> = parse(&stored);
    tampered[0] = f64::from_bits(tampered[0].to_bits() + 1);
    conn.execute(
        "UPDATE corrections SET probabilities = ?1 WHERE iteration = 1",
        [serde_json::to_string(&tampered).unwrap()],
    )
    .unwrap();
    drop(conn);
    let studio = studio.restart();
    studio
        .refused("GET", &at(""), None, 500, "database holds unexpected data")
        .await;
    let (_, body) = studio.call("GET", &at(""), None).await;
    assert!(body["error"].as_str().unwrap().contains("belief"), "{body}");
}

/// A database of schema version 1 (before the adaptive interpretation) is migrated when opened,
/// and its sessions resume; a newer version than this studio's is refused.
#[tokio::test]
async fn a_version_1_database_is_migrated() {
    let studio = studio();
    let (_, view) = studio
        .call("POST", "/api/sessions", Some(json!({"mode": "explore"})))
        .await;
    let token = view["token"].as_str().unwrap().to_string();
    let q = moved(&view, 4, 0.2);
    let corrected = studio
        .ok(
            "POST",
            &format!("/api/sessions/{token}/correct"),
            Some(json!({"waypoint": 4, "q": q, "norm": "velocity"})),
        )
        .await;
    // Back to version 1: what versions 5, 4, 3 and 2 added, removed.
    let conn = database(&studio);
    conn.execute_batch(common::UNDO_VERSION_5).unwrap();
    conn.execute_batch(
        "DROP TABLE intake;
         DROP TABLE notes;
         DROP INDEX sessions_participant_nocase;
         ALTER TABLE sessions DROP COLUMN voided_at;
         ALTER TABLE sessions DROP COLUMN void_reason;
         DROP TABLE queries;
         ALTER TABLE corrections DROP COLUMN candidates;
         ALTER TABLE corrections DROP COLUMN probabilities;
         PRAGMA user_version = 1;",
    )
    .unwrap();
    drop(conn);
    let studio = studio.restart();
    let resumed = studio
        .ok("GET", &format!("/api/sessions/{token}"), None)
        .await;
    assert_eq!(resumed["weights"], corrected["weights"]);
    let conn = database(&studio);
    let version: i64 = conn
        .query_row("PRAGMA user_version", [], |r| r.get(0))
        .unwrap();
    assert_eq!(version, amend_study::store::SCHEMA_VERSION);
    let columns: Vec<String> = conn
        .prepare("SELECT name FROM pragma_table_info('corrections')")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert!(
        columns.ends_with(&["candidates".to_string(), "probabilities".to_string()]),
        "{columns:?}"
    );
    let queries: i64 = conn
        .query_row("SELECT count(*) FROM queries", [], |r| r.get(0))
        .unwrap();
    assert_eq!(queries, 0);
    conn.execute_batch("PRAGMA user_version = 9;").unwrap();
    drop(conn);
    let err = App::new(config(&studio.dir)).unwrap_err().to_string();
    assert!(
        err.contains(&format!(
            "has schema version 9, this studio reads version {}",
            amend_study::store::SCHEMA_VERSION
        )),
        "{err}"
    );
}
