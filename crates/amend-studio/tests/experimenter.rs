//! The experimenter's view over real sockets: the sessions with their cells and progress (the
//! phase checked against the participant's own view at every step), the balance per cell,
//! voiding (a reason needed, the cell freed for the next participant, the analysis leaving it
//! out), notes kept in order, participant labels compared without case, the migration from a
//! version-2 database (with and without labels that already clash), and the door: only a
//! loopback peer gets in, whatever access code it holds.

mod common;

use std::net::{IpAddr, SocketAddr, UdpSocket};

use amend_studio::routes::experimenter::may_enter;
use amend_studio::{Access, AccessToken, Protocol};
use amend_study::assignment;
use amend_study::store::{MIGRATIONS, SCHEMA, SCHEMA_VERSION};
use common::{Server, app, send, serve, token_of};
use serde_json::{Value, json};
use tempfile::TempDir;
use tokio::net::TcpListener;

/// A short protocol of the paper's design (2 scenes x 2 instructions x 2 orders).
const PROTOCOL: &str = "waypoints = 11\nmax_corrections = 2\n";

/// One scene, one instruction, an adaptive norm that asks: every phase, `ask` included.
const ADAPTIVE: &str = "waypoints = 11\nmax_corrections = 2\nscenes = [\"study-wide\"]\ninstructions = [\"anywhere\"]\nnorms = [\"adaptive:euclidean,velocity,rbf:3\"]\nask = true\n\n[beta]\n\"adaptive:euclidean,velocity,rbf:3\" = 200.0\n";

fn db_path(dir: &TempDir) -> std::path::PathBuf {
    dir.path().join("study.sqlite")
}

/// A loopback studio on `dir`'s database, as `amend studio` serves it by default.
async fn loopback(dir: &TempDir, protocol: &str) -> Server {
    Server::start(dir, protocol).await
}

/// The experimenter's two views of the study.
impl Server {
    async fn overview(&self) -> Value {
        self.ok("GET", "/api/experimenter/study", None).await
    }

    async fn live(&self, token: &str) -> Value {
        self.ok("GET", &format!("/api/experimenter/sessions/{token}"), None)
            .await
    }
}

fn database(dir: &TempDir) -> rusqlite::Connection {
    rusqlite::Connection::open(db_path(dir)).unwrap()
}

/// Every row of every table, as text.
fn dump(dir: &TempDir) -> Vec<String> {
    common::table_rows(&database(dir), &[])
}

/// The cell of each session and whether it is voided, read straight from the database.
fn stored_cells(dir: &TempDir) -> Vec<(String, usize, bool)> {
    database(dir)
        .prepare(
            "SELECT participant, cell, voided_at IS NOT NULL FROM sessions
             WHERE mode = 'study' ORDER BY id",
        )
        .unwrap()
        .query_map([], |r| {
            Ok((r.get(0)?, r.get::<_, i64>(1)? as usize, r.get(2)?))
        })
        .unwrap()
        .map(Result::unwrap)
        .collect()
}

/// Participants per cell, counted here from the database rows, voided ones left out.
fn counts_without_voided(dir: &TempDir, cells: usize) -> Vec<usize> {
    let mut counts = vec![0; cells];
    for (_, cell, voided) in stored_cells(dir) {
        if !voided {
            counts[cell] += 1;
        }
    }
    counts
}

fn moved(view: &Value, waypoint: usize, by: f64) -> Vec<f64> {
    let mut q: Vec<f64> =
        serde_json::from_value(view["plan"]["waypoints"][waypoint].clone()).unwrap();
    q[1] += by;
    q
}

/// Checks the experimenter's progress of `token` against the participant's own `view`.
async fn same_progress(server: &Server, token: &str, view: &Value) {
    let live = server.live(token).await;
    let progress = &live["session"]["progress"];
    let step = format!("participant's view {} / {}", view["phase"], progress);
    assert_eq!(progress["phase"], view["phase"], "{step}");
    assert_eq!(
        progress["part"].as_u64().unwrap(),
        view["block"]["position"].as_u64().unwrap() + 1,
        "{step}"
    );
    assert_eq!(progress["parts"], view["block"]["count"], "{step}");
    assert_eq!(progress["corrections"], view["iteration"], "{step}");
    assert_eq!(progress["finished"], view["phase"] == "done", "{step}");
}

#[tokio::test]
async fn the_progress_is_the_participants_own_at_every_step() {
    let dir = TempDir::new().unwrap();
    let server = loopback(&dir, ADAPTIVE).await;
    let view = server.enrol("A1").await;
    let token = token_of(&view);
    let at = |action: &str| format!("/api/sessions/{token}/{action}");
    same_progress(&server, &token, &view).await;
    let mut view = server.ok("POST", &at("begin"), None).await;
    let mut phases = vec![view["phase"].clone()];
    same_progress(&server, &token, &view).await;
    for (k, waypoint) in [3usize, 6].into_iter().enumerate() {
        let q = moved(&view, waypoint, 0.2);
        server
            .ok(
                "POST",
                &at("drag"),
                Some(json!({"waypoint": waypoint, "q": q})),
            )
            .await;
        let drag = &server.live(&token).await["drag"];
        let expected = json!({"part": 1, "correction": k + 1, "waypoint": waypoint, "cup": null});
        for field in ["part", "correction", "waypoint", "cup"] {
            assert_eq!(drag[field], expected[field], "{drag}");
        }
        view = server
            .ok(
                "POST",
                &at("correct"),
                Some(json!({"waypoint": waypoint, "q": q})),
            )
            .await;
        same_progress(&server, &token, &view).await;
        phases.push(view["phase"].clone());
        view = server
            .ok(
                "POST",
                &at("ratings"),
                Some(json!({"corrected": 5, "planned": 3})),
            )
            .await;
        same_progress(&server, &token, &view).await;
        phases.push(view["phase"].clone());
        if view["phase"] == "ask" {
            view = server
                .ok("POST", &at("answer"), Some(json!({"choice": 0})))
                .await;
            same_progress(&server, &token, &view).await;
            phases.push(view["phase"].clone());
        }
    }
    assert_eq!(view["phase"], "statements");
    let view = server
        .ok(
            "POST",
            &at("statements"),
            Some(json!({"answers": [1, 2, 3, 4, 5, 6]})),
        )
        .await;
    same_progress(&server, &token, &view).await;
    phases.push(view["phase"].clone());
    for phase in ["correct", "rate", "ask", "statements", "done"] {
        assert!(
            phases.contains(&json!(phase)),
            "{phase} was checked: {phases:?}"
        );
    }
    // The live view's events, newest first, name what happened.
    let live = server.live(&token).await;
    let kinds: Vec<&str> = live["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds.first(), Some(&"finished"), "{kinds:?}");
    assert_eq!(kinds.last(), Some(&"started"), "{kinds:?}");
    for kind in [
        "drag",
        "correction",
        "ratings",
        "query",
        "answer",
        "statements",
    ] {
        assert!(kinds.contains(&kind), "{kind} in {kinds:?}");
    }
    let times: Vec<&str> = live["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["at"].as_str().unwrap())
        .collect();
    assert!(
        times.windows(2).all(|w| w[0] >= w[1]),
        "newest first: {times:?}"
    );
}

#[tokio::test]
async fn the_sessions_and_the_balance_are_listed() {
    let dir = TempDir::new().unwrap();
    let server = loopback(&dir, PROTOCOL).await;
    let protocol = Protocol::from_toml_str(PROTOCOL, "t").unwrap();
    let cells = assignment::cells(&protocol);
    let explore = server
        .ok("POST", "/api/sessions", Some(json!({"mode": "explore"})))
        .await;
    let mut tokens = Vec::new();
    for label in ["P01", "P02", "P03"] {
        tokens.push(token_of(&server.enrol(label).await));
    }
    // The first participant drags the cup: the live view has where they put it.
    let view = server
        .ok("POST", &format!("/api/sessions/{}/begin", tokens[0]), None)
        .await;
    let tip = &view["plan"]["tips"][4];
    let target = json!([tip[0], tip[1], tip[2].as_f64().unwrap() - 0.05]);
    server
        .ok(
            "POST",
            &format!("/api/sessions/{}/drag", tokens[0]),
            Some(json!({"waypoint": 4, "cup": target})),
        )
        .await;
    let live = server.live(&tokens[0]).await;
    assert_eq!(live["drag"]["cup"], target, "the target as sent, exactly");
    assert_eq!(live["drag"]["waypoint"], 4);
    assert_eq!(live["session"]["progress"]["phase"], "correct");
    let overview = server.overview().await;
    assert_eq!(overview["protocol"], "paper");
    let sessions = overview["sessions"].as_array().unwrap();
    let listed: Vec<&str> = sessions
        .iter()
        .map(|s| s["participant"].as_str().unwrap())
        .collect();
    assert_eq!(
        listed,
        ["P03", "P02", "P01"],
        "study sessions only, newest first"
    );
    assert!(
        !overview
            .to_string()
            .contains(explore["token"].as_str().unwrap())
    );
    let stored = stored_cells(&dir);
    for s in sessions {
        let (_, cell, _) = stored
            .iter()
            .find(|(p, _, _)| p == s["participant"].as_str().unwrap())
            .unwrap();
        let condition = &cells[*cell];
        assert_eq!(s["cell"], *cell);
        assert_eq!(s["scene"], protocol.scenes[condition.scene].as_str());
        assert_eq!(s["instruction"], condition.instruction.to_string());
        let order: Vec<&str> = condition
            .order
            .iter()
            .map(|&k| protocol.norms[k].name.as_str())
            .collect();
        assert_eq!(s["order"], json!(order));
        let phase = if s["participant"] == "P01" {
            "correct"
        } else {
            "goal"
        };
        assert_eq!(s["progress"]["phase"], phase);
        assert_eq!(s["voided"], Value::Null);
    }
    let counts = counts_without_voided(&dir, cells.len());
    let balance = overview["balance"].as_array().unwrap();
    assert_eq!(balance.len(), cells.len());
    for (c, row) in balance.iter().enumerate() {
        assert_eq!(row["cell"], c);
        assert_eq!(row["participants"], counts[c], "cell {c}");
        assert_eq!(row["voided"], 0);
    }
    assert_eq!(
        overview["next_cell"],
        assignment::next(&protocol, &counts).cell
    );
    // A session that is not a study session's is not found.
    let explore = explore["token"].as_str().unwrap();
    server
        .refused(
            "GET",
            &format!("/api/experimenter/sessions/{explore}"),
            None,
            404,
            "exploration sessions are not part of the study",
        )
        .await;
    server
        .refused(
            "GET",
            "/api/experimenter/sessions/not-a-token",
            None,
            404,
            "32 hex digits",
        )
        .await;
}

#[tokio::test]
async fn a_voided_session_leaves_the_balance_and_its_cell_goes_to_the_next() {
    let dir = TempDir::new().unwrap();
    let server = loopback(&dir, PROTOCOL).await;
    let protocol = Protocol::from_toml_str(PROTOCOL, "t").unwrap();
    let cells = assignment::cells(&protocol).len();
    let mut tokens = Vec::new();
    for label in ["V1", "V2"] {
        tokens.push(token_of(&server.enrol(label).await));
    }
    let void = format!("/api/experimenter/sessions/{}/void", tokens[1]);
    let restore = format!("/api/experimenter/sessions/{}/restore", tokens[1]);
    // Refused, and nothing written.
    let before = dump(&dir);
    for (body, status, needle) in [
        (
            json!({"reason": ""}),
            400,
            "the reason for voiding is empty",
        ),
        (
            json!({"reason": " \n\t "}),
            400,
            "the reason for voiding is empty",
        ),
        (json!({}), 400, "missing field `reason`"),
        (
            json!({"reason": "x", "by": "me"}),
            400,
            "unknown field `by`",
        ),
        (
            json!({"reason": "x".repeat(501)}),
            400,
            "has 501 characters: at most 500",
        ),
        (
            json!({"reason": "a\u{0}b"}),
            400,
            "control character U+0000",
        ),
    ] {
        server
            .refused("POST", &void, Some(body), status, needle)
            .await;
    }
    server
        .refused(
            "POST",
            &restore,
            Some(json!({"reason": "x"})),
            409,
            "is not voided",
        )
        .await;
    server
        .refused(
            "POST",
            &format!("/api/experimenter/sessions/{}/void", "0".repeat(32)),
            Some(json!({"reason": "x"})),
            404,
            "no study session",
        )
        .await;
    assert_eq!(dump(&dir), before, "a refused request writes nothing");

    let voided_cell = stored_cells(&dir)[1].1;
    let resumable = |list: &Value| -> Vec<String> {
        list.as_array()
            .unwrap()
            .iter()
            .map(|s| s["token"].as_str().unwrap().to_string())
            .collect()
    };
    let listed = resumable(&server.ok("GET", "/api/sessions", None).await);
    assert_eq!(listed, [tokens[1].clone(), tokens[0].clone()]);
    let live = server
        .ok(
            "POST",
            &void,
            Some(json!({"reason": "  test run by the experimenter \n"})),
        )
        .await;
    assert_eq!(
        live["session"]["voided"]["reason"],
        "test run by the experimenter"
    );
    assert_eq!(live["notes"][0]["kind"], "void");
    assert_eq!(live["notes"][0]["text"], "test run by the experimenter");
    let again = server
        .refused(
            "POST",
            &void,
            Some(json!({"reason": "twice"})),
            409,
            "voided already",
        )
        .await;
    assert!(again.contains(&tokens[1]), "{again}");
    // The start screen no longer offers it for Resume; its URL still opens it.
    let listed = resumable(&server.ok("GET", "/api/sessions", None).await);
    assert_eq!(listed, [tokens[0].clone()]);
    let opened = server
        .ok("GET", &format!("/api/sessions/{}", tokens[1]), None)
        .await;
    assert_eq!(opened["phase"], "goal");
    // The balance leaves it out, and counts it as voided in its cell.
    let counts = counts_without_voided(&dir, cells);
    let overview = server.overview().await;
    let row = &overview["balance"][voided_cell];
    assert_eq!(row["participants"], counts[voided_cell]);
    assert_eq!(row["voided"], 1);
    // The next participant gets the cell the assignment gives for these counts: the freed one.
    let expected = assignment::next(&protocol, &counts).cell;
    assert_eq!(overview["next_cell"], expected);
    assert_eq!(
        expected, voided_cell,
        "with {counts:?} the freed cell is the emptiest"
    );
    server.enrol("V3").await;
    let stored = stored_cells(&dir);
    assert_eq!(stored[2].0, "V3");
    assert_eq!(stored[2].1, voided_cell);
    // The analysis leaves it out (the export keeps it, marked voided); the database keeps it.
    let conn = amend_study::study_data::open_existing(&db_path(&dir)).unwrap();
    let analysed: Vec<String> = amend_study::study_data::load(&conn)
        .unwrap()
        .into_iter()
        .map(|p| p.participant)
        .collect();
    assert_eq!(analysed, ["V1", "V3"]);
    assert_eq!(stored.len(), 3);
    // Restored (a reason needed too), it counts again.
    server
        .refused(
            "POST",
            &restore,
            Some(json!({"reason": ""})),
            400,
            "the reason for restoring is empty",
        )
        .await;
    let live = server
        .ok(
            "POST",
            &restore,
            Some(json!({"reason": "voided by mistake"})),
        )
        .await;
    assert_eq!(live["session"]["voided"], Value::Null);
    let listed = resumable(&server.ok("GET", "/api/sessions", None).await);
    assert_eq!(listed.len(), 3, "listed again once restored: {listed:?}");
    let kinds: Vec<&str> = live["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds, ["void", "restore"]);
    let overview = server.overview().await;
    assert_eq!(
        overview["balance"][voided_cell]["participants"],
        counts_without_voided(&dir, cells)[voided_cell]
    );
    assert_eq!(overview["balance"][voided_cell]["voided"], 0);
}

#[tokio::test]
async fn notes_are_kept_in_order_and_never_changed() {
    let dir = TempDir::new().unwrap();
    let server = loopback(&dir, PROTOCOL).await;
    let token = token_of(&server.enrol("N1").await);
    let notes = format!("/api/experimenter/sessions/{token}/notes");
    let before = dump(&dir);
    server
        .refused(
            "POST",
            &notes,
            Some(json!({"text": "  "})),
            400,
            "the note is empty",
        )
        .await;
    server
        .refused(
            "POST",
            &notes,
            Some(json!({"note": "x"})),
            400,
            "unknown field `note`",
        )
        .await;
    server
        .refused(
            "POST",
            &notes,
            Some(json!({"text": "x".repeat(2001)})),
            400,
            "at most 2000",
        )
        .await;
    assert_eq!(dump(&dir), before);
    let texts = [
        "arrived 5 min late",
        "asked what \"over the table\" means\nexplained it",
        "done, seemed tired",
    ];
    for (k, text) in texts.iter().enumerate() {
        let (status, live) = server
            .call("POST", &notes, Some(json!({"text": text})))
            .await;
        assert_eq!(status, 201, "{live}");
        assert_eq!(live["notes"].as_array().unwrap().len(), k + 1);
    }
    server
        .ok(
            "POST",
            &format!("/api/experimenter/sessions/{token}/void"),
            Some(json!({"reason": "left before the end"})),
        )
        .await;
    let live = server.live(&token).await;
    let got: Vec<(&str, &str)> = live["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| (n["kind"].as_str().unwrap(), n["text"].as_str().unwrap()))
        .collect();
    assert_eq!(
        got,
        [
            ("note", texts[0]),
            ("note", texts[1]),
            ("note", texts[2]),
            ("void", "left before the end"),
        ]
    );
    let times: Vec<&str> = live["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["created_at"].as_str().unwrap())
        .collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
    assert_eq!(live["session"]["notes"], 4);
    // The database itself refuses changing or deleting a note.
    let conn = database(&dir);
    let change = conn
        .execute("UPDATE notes SET text = 'edited'", [])
        .unwrap_err();
    assert!(
        change.to_string().contains("notes are append-only"),
        "{change}"
    );
    let delete = conn.execute("DELETE FROM notes", []).unwrap_err();
    assert!(delete.to_string().contains("never deleted"), "{delete}");
}

#[tokio::test]
async fn labels_differing_in_case_are_one_participant() {
    let dir = TempDir::new().unwrap();
    let server = loopback(&dir, PROTOCOL).await;
    let token = token_of(&server.enrol("  P10 ").await);
    let before = dump(&dir);
    for label in ["P10", "p10", " p10", "P10\t"] {
        let message = server
            .refused(
                "POST",
                "/api/sessions",
                Some(json!({"mode": "study", "participant": label})),
                409,
                "is taken",
            )
            .await;
        assert!(
            message.contains(&format!("'{}'", label.trim())),
            "{message}"
        );
        assert!(message.contains("Resume next to 'P10'"), "{message}");
        if label.trim() != "P10" {
            assert!(message.contains("the same as 'P10'"), "{message}");
        }
    }
    assert_eq!(dump(&dir), before, "a refused label writes nothing");
    assert_eq!(stored_cells(&dir).len(), 1);
    assert_eq!(stored_cells(&dir)[0].0, "P10", "stored trimmed, as typed");
    // Voided, the label stays taken (its data stay under it); the message says what to do.
    server
        .ok(
            "POST",
            &format!("/api/experimenter/sessions/{token}/void"),
            Some(json!({"reason": "test"})),
        )
        .await;
    let message = server
        .refused(
            "POST",
            "/api/sessions",
            Some(json!({"mode": "study", "participant": "p10"})),
            409,
            "was voided",
        )
        .await;
    assert!(message.contains("'p10-2'"), "{message}");
    server.enrol("p10-2").await;
    // The database refuses a clash too (the index), not only the studio.
    let conn = database(&dir);
    let clash = conn
        .execute(
            "INSERT INTO sessions (token, mode, participant, protocol, protocol_toml, scene, scene_toml, waypoints, features)
             SELECT 'x', mode, 'P10-2', protocol, protocol_toml, scene, scene_toml, waypoints, features
             FROM sessions WHERE participant = 'P10'",
            [],
        )
        .unwrap_err();
    assert!(clash.to_string().contains("UNIQUE"), "{clash}");
}

/// Every table's columns (name, type, not null, default, primary key) and every index's name:
/// a schema to compare.
fn schema_of(conn: &rusqlite::Connection) -> Vec<String> {
    let names: Vec<(String, String)> = conn
        .prepare(
            "SELECT type, name FROM sqlite_master WHERE name NOT LIKE 'sqlite_%' ORDER BY type, name",
        )
        .unwrap()
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?)))
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let mut out = Vec::new();
    for (kind, name) in names {
        out.push(format!("{kind} {name}"));
        if kind == "table" {
            let mut statement = conn
                .prepare(&format!("SELECT name, type, \"notnull\", dflt_value, pk FROM pragma_table_info('{name}')"))
                .unwrap();
            let columns = statement
                .query_map([], |r| {
                    Ok(format!(
                        "  {}.{} {} {} {:?} {}",
                        name,
                        r.get::<_, String>(0)?,
                        r.get::<_, String>(1)?,
                        r.get::<_, i64>(2)?,
                        r.get::<_, Option<String>>(3)?,
                        r.get::<_, i64>(4)?
                    ))
                })
                .unwrap()
                .map(Result::unwrap);
            out.extend(columns);
        }
    }
    out
}

/// The schema of version 2, built from the version-1 tables and migration 2.
fn version_2_schema() -> Vec<String> {
    let conn = rusqlite::Connection::open_in_memory().unwrap();
    conn.execute_batch(SCHEMA).unwrap();
    for (version, sql) in MIGRATIONS {
        if version <= 2 {
            conn.execute_batch(sql).unwrap();
        }
    }
    schema_of(&conn)
}

/// Takes the studio's database back to version 2 (what versions 5, 4 and 3 added, removed),
/// checked against the version-2 schema built from scratch.
fn back_to_version_2(dir: &TempDir) {
    let conn = database(dir);
    conn.execute_batch(common::UNDO_VERSION_5).unwrap();
    conn.execute_batch(
        "DROP TABLE intake;
         DROP TABLE notes;
         DROP INDEX sessions_participant_nocase;
         ALTER TABLE sessions DROP COLUMN voided_at;
         ALTER TABLE sessions DROP COLUMN void_reason;
         PRAGMA user_version = 2;",
    )
    .unwrap();
    assert_eq!(schema_of(&conn), version_2_schema());
}

/// A copy of `from`'s session (its row, blocks and first plan) under the label `label`.
fn copy_session(dir: &TempDir, from: &str, label: &str, token: &str) {
    database(dir)
        .execute_batch(&format!(
            "INSERT INTO sessions (token, mode, participant, protocol, protocol_toml, scene, scene_toml,
                                   instruction, cell, waypoints, features, truth, goal)
             SELECT '{token}', mode, '{label}', protocol, protocol_toml, scene, scene_toml,
                    instruction, cell, waypoints, features, truth, goal
             FROM sessions WHERE participant = '{from}';
             INSERT INTO blocks (session_id, position, norm, label, beta)
             SELECT (SELECT id FROM sessions WHERE token = '{token}'), position, norm, label, beta
             FROM blocks WHERE session_id = (SELECT id FROM sessions WHERE participant = '{from}');
             INSERT INTO plans (session_id, block, iteration, weights, trajectory, success, status,
                                true_cost, normalized_cost, weight_error, plan_ms)
             SELECT (SELECT id FROM sessions WHERE token = '{token}'), block, iteration, weights,
                    trajectory, success, status, true_cost, normalized_cost, weight_error, plan_ms
             FROM plans WHERE session_id = (SELECT id FROM sessions WHERE participant = '{from}');"
        ))
        .unwrap();
}

fn has_index(dir: &TempDir, name: &str) -> bool {
    database(dir)
        .query_row(
            "SELECT count(*) FROM sqlite_master WHERE type = 'index' AND name = ?1",
            [name],
            |r| r.get::<_, i64>(0),
        )
        .unwrap()
        == 1
}

#[tokio::test]
async fn a_version_2_database_is_migrated() {
    let dir = TempDir::new().unwrap();
    let server = loopback(&dir, PROTOCOL).await;
    let token = token_of(&server.enrol("M1").await);
    drop(server);
    back_to_version_2(&dir);
    let rows = dump(&dir);
    let server = loopback(&dir, PROTOCOL).await;
    let version: i64 = database(&dir)
        .query_row("PRAGMA user_version", [], |r| r.get(0))
        .unwrap();
    assert_eq!(version, SCHEMA_VERSION);
    assert_eq!(SCHEMA_VERSION, 5);
    assert!(has_index(&dir, "sessions_participant_nocase"));
    assert!(
        has_index(&dir, "sessions_participant"),
        "the old index stays"
    );
    // Every row as it was, the new columns empty.
    let migrated: Vec<String> = dump(&dir)
        .into_iter()
        .map(|r| {
            r.strip_suffix("|Null|Null")
                .filter(|_| r.starts_with("sessions|"))
                .map_or(r.clone(), str::to_string)
        })
        .collect();
    assert_eq!(migrated, common::with_version_5_columns(rows));
    let view = server
        .ok("GET", &format!("/api/sessions/{token}"), None)
        .await;
    assert_eq!(view["phase"], "goal");
    server
        .refused(
            "POST",
            "/api/sessions",
            Some(json!({"mode": "study", "participant": "m1"})),
            409,
            "the same as 'M1'",
        )
        .await;
    server
        .ok(
            "POST",
            &format!("/api/experimenter/sessions/{token}/void"),
            Some(json!({"reason": "migrated and voided"})),
        )
        .await;
}

#[tokio::test]
async fn a_version_2_database_with_labels_differing_in_case_still_opens() {
    let dir = TempDir::new().unwrap();
    let server = loopback(&dir, PROTOCOL).await;
    let first = token_of(&server.enrol("P10").await);
    drop(server);
    back_to_version_2(&dir);
    // Version 2 compared labels exactly: "p10" was another participant.
    let second = "abcdef0123456789abcdef0123456789";
    copy_session(&dir, "P10", "p10", second);
    let server = loopback(&dir, PROTOCOL).await;
    assert!(
        !has_index(&dir, "sessions_participant_nocase"),
        "the clash keeps the case-insensitive index out"
    );
    assert!(
        has_index(&dir, "sessions_participant"),
        "the exact one stays"
    );
    for token in [first.as_str(), second] {
        let view = server
            .ok("GET", &format!("/api/sessions/{token}"), None)
            .await;
        assert_eq!(view["phase"], "goal", "both sessions resume");
    }
    let overview = server.overview().await;
    assert_eq!(overview["label_clashes"], json!([["P10", "p10"]]));
    // No new clash, though the index is missing: the studio refuses it itself.
    for label in ["P10", "p10", "P10 "] {
        server
            .refused(
                "POST",
                "/api/sessions",
                Some(json!({"mode": "study", "participant": label})),
                409,
                "is taken",
            )
            .await;
    }
    server.enrol("Q1").await;
    server
        .refused(
            "POST",
            "/api/sessions",
            Some(json!({"mode": "study", "participant": "q1"})),
            409,
            "the same as 'Q1'",
        )
        .await;
    assert_eq!(
        server.overview().await["label_clashes"],
        json!([["P10", "p10"]]),
        "no new one"
    );
}

/// This machine's address on its default route, if it has one (a UDP `connect` sends nothing).
fn non_loopback_address() -> Option<IpAddr> {
    let socket = UdpSocket::bind("0.0.0.0:0").ok()?;
    socket.connect("203.0.113.1:9").ok()?;
    let ip = socket.local_addr().ok()?.ip();
    (!ip.is_loopback() && !ip.is_unspecified()).then_some(ip)
}

/// The experimenter's routes, each with a body where it takes one.
fn experimenter_routes(token: &str) -> Vec<(&'static str, String, Option<Value>)> {
    let at = |what: &str| format!("/api/experimenter/sessions/{token}{what}");
    vec![
        ("GET", "/experimenter".into(), None),
        ("GET", "/api/experimenter/study".into(), None),
        ("GET", at(""), None),
        ("POST", at("/void"), Some(json!({"reason": "from afar"}))),
        ("POST", at("/restore"), Some(json!({"reason": "from afar"}))),
        ("POST", at("/notes"), Some(json!({"text": "from afar"}))),
    ]
}

#[tokio::test]
async fn the_experimenter_refuses_a_peer_beyond_loopback_whatever_its_code() {
    // The decision itself, for every kind of address.
    assert!(may_enter(Some("127.0.0.1:1".parse().unwrap())).is_ok());
    assert!(may_enter(Some("10.1.2.3:1".parse().unwrap())).is_err());
    assert!(may_enter(None).is_err());
    let Some(ip) = non_loopback_address() else {
        eprintln!("this machine has no non-loopback address: the test over one is skipped");
        return;
    };
    // As `amend studio --host 0.0.0.0` serves it: a code needed everywhere, the experimenter
    // reaching it on 127.0.0.1, a participant's browser on the network address.
    let dir = TempDir::new().unwrap();
    let listener = TcpListener::bind("0.0.0.0:0").await.unwrap();
    let port = listener.local_addr().unwrap().port();
    let code = AccessToken::generate().unwrap();
    let access = Access::for_address(listener.local_addr().unwrap(), Some(code.clone())).unwrap();
    let server = serve(listener, app(&dir, PROTOCOL).unwrap(), access);
    let experimenter = SocketAddr::new("127.0.0.1".parse().unwrap(), port);
    let participant = SocketAddr::new(ip, port);
    let code = Some(code.as_str());
    let (status, view) = send(
        participant,
        "POST",
        "/api/sessions",
        Some(json!({"mode": "study", "participant": "R1"})),
        code,
    )
    .await;
    assert_eq!(
        status, 201,
        "the participant's door is open to the code: {view}"
    );
    let token = token_of(&view);
    let before = dump(&dir);
    for (method, path, body) in experimenter_routes(&token) {
        let (status, answer) = send(participant, method, &path, body.clone(), code).await;
        assert_eq!(status, 403, "{method} {path} from {ip}: {answer}");
        let message = answer["error"].as_str().unwrap();
        assert!(
            message.contains("opens only on the computer amend studio runs on")
                && message.contains(&format!("came from {ip}")),
            "{message}"
        );
        // Without the code the access check answers first, as for every route.
        let (status, _) = send(participant, method, &path, body, None).await;
        assert_eq!(status, 401, "{method} {path} without the code");
    }
    assert_eq!(dump(&dir), before, "nothing written from beyond loopback");
    // The participant's own routes still answer there.
    let (status, _) = send(
        participant,
        "GET",
        &format!("/api/sessions/{token}"),
        None,
        code,
    )
    .await;
    assert_eq!(status, 200);
    // On loopback, with the code, the experimenter's view answers.
    let (status, page) = send(experimenter, "GET", "/api/experimenter/study", None, code).await;
    assert_eq!(status, 200, "{page}");
    assert_eq!(page["sessions"][0]["participant"], "R1");
    let (status, _) = send(
        experimenter,
        "POST",
        &format!("/api/experimenter/sessions/{token}/notes"),
        Some(json!({"text": "on loopback"})),
        code,
    )
    .await;
    assert_eq!(status, 201);
    drop(server);
}

/// A router served without the peer's address (as the API tests drive it, `oneshot` on the
/// router) does not know who asks: the experimenter's routes refuse, the participant's answer.
#[tokio::test]
async fn without_the_peers_address_the_experimenter_refuses() {
    use tower::ServiceExt;
    let dir = TempDir::new().unwrap();
    let router = amend_studio::router(
        std::sync::Arc::new(app(&dir, PROTOCOL).unwrap()),
        amend_studio::HostCheck::Any,
    );
    let ask = |path: &str| {
        axum::http::Request::builder()
            .uri(path)
            .body(axum::body::Body::empty())
            .unwrap()
    };
    let refused = router
        .clone()
        .oneshot(ask("/api/experimenter/study"))
        .await
        .unwrap();
    assert_eq!(refused.status(), 403);
    let bytes = http_body_util::BodyExt::collect(refused.into_body())
        .await
        .unwrap()
        .to_bytes();
    let message: Value = serde_json::from_slice(&bytes).unwrap();
    assert!(
        message["error"]
            .as_str()
            .unwrap()
            .contains("this request's address is unknown"),
        "{message}"
    );
    let answered = router.oneshot(ask("/api/info")).await.unwrap();
    assert_eq!(answered.status(), 200);
}
