//! `amend study analyze` and `amend study export` on a study database this test writes: the
//! text names the factorial design and says which design the data cannot support, `--json`
//! is everything the library computes (compared value for value), and the export lists the
//! per-correction durations and drags.

use std::path::Path;

use amend_study::analysis::analyze;
use amend_study::store::Store;
use amend_study::study_data::{load, open_existing};
use assert_cmd::Command;
use rusqlite::{Connection, params};

fn stdout(args: &[&str]) -> String {
    let out = Command::cargo_bin("amend")
        .unwrap()
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Eight participants, two per scene x instruction cell, both norms finished, plans 0..5, one
/// correction with two drags for the first participant; irregular values from an LCG.
fn write_study(path: &Path) {
    drop(Store::open(path).unwrap());
    let c = Connection::open(path).unwrap();
    let mut seed: u64 = 5;
    let mut noise = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut id = 0i64;
    for scene in ["study-wide", "study-conflict"] {
        for instruction in ["anywhere", "largest"] {
            for k in 0..2 {
                id += 1;
                c.execute(
                    "INSERT INTO sessions (id, token, mode, participant, protocol, protocol_toml,
                                           scene, scene_toml, instruction, cell, waypoints, features)
                     VALUES (?1, ?2, 'study', ?3, 'paper', '', ?4, '', ?5, 0, 21, '[]')",
                    params![id, format!("{id:032x}"), format!("P{id}"), scene, instruction],
                )
                .unwrap();
                let order = [["euclidean", "velocity"], ["velocity", "euclidean"]][k];
                for (position, norm) in order.iter().enumerate() {
                    c.execute(
                        "INSERT INTO blocks (session_id, position, norm, label, beta, started_at, finished_at)
                         VALUES (?1, ?2, ?3, 'A', 1.0, '2026-12-01T10:00:00.000Z', '2026-12-01T10:09:00.000Z')",
                        params![id, position as i64, norm],
                    )
                    .unwrap();
                    for t in 0..=5i64 {
                        let cost = if t == 0 { 1.0 } else { 0.5 + noise() };
                        c.execute(
                            "INSERT INTO plans (session_id, block, iteration, weights, trajectory, success,
                                                status, normalized_cost, plan_ms, created_at)
                             VALUES (?1, ?2, ?3, '[]', '{}', 1, 'converged', ?4, 1.0, '2026-12-01T10:00:30.000Z')",
                            params![id, position as i64, t, cost],
                        )
                        .unwrap();
                    }
                    for item in 1..=6i64 {
                        c.execute(
                            "INSERT INTO statements (session_id, block, item, statement, rating)
                             VALUES (?1, ?2, ?3, 'text', ?4)",
                            params![id, position as i64, item, 1 + (noise() * 7.0) as i64],
                        )
                        .unwrap();
                    }
                }
            }
        }
    }
    for cup in ["[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.1]"] {
        c.execute(
            "INSERT INTO previews (session_id, block, iteration, waypoint, source, cup, q,
                                   orientation_kept, norm, corrected, ik_ms, extrapolate_ms, total_ms)
             VALUES (1, 0, 0, 4, 'cup', ?1, '[0.0]', 1, 'euclidean', '{}', 1.0, 1.0, 2.0)",
            [cup],
        )
        .unwrap();
    }
    c.execute(
        "INSERT INTO corrections (session_id, block, iteration, waypoint, q, norm, beta, corrected,
                                  phi_planned, phi_corrected, weights_before, weights_after, created_at)
         VALUES (1, 0, 0, 4, '[]', 'euclidean', 1.0, '{}', '[]', '[]', '[]', '[]', '2026-12-01T10:00:30.000Z')",
        [],
    )
    .unwrap();
}

#[test]
fn analyze_prints_the_factorial_design_and_json_holds_all_of_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("study.sqlite");
    write_study(&path);
    let db = path.to_str().unwrap();

    let text = stdout(&["study", "analyze", "--db", db]);
    assert!(
        text.contains("factorial ANOVA, 8 participants; between: scene (2) x instruction (2); within: norm (2) x time (6)"),
        "{text}"
    );
    assert!(text.contains("scene x norm"), "{text}");
    assert!(text.contains("partial eta^2"), "{text}");
    assert!(
        text.contains("Tukey HSD in study-wide (4 participants)"),
        "{text}"
    );
    // Two per cell leaves one per cell once the order is a factor too: said, not computed.
    assert!(
        text.contains("order term: not run: the between-subjects cell"),
        "{text}"
    );

    let json: serde_json::Value =
        serde_json::from_str(&stdout(&["study", "analyze", "--db", db, "--json"])).unwrap();
    let library = analyze(&load(&open_existing(&path).unwrap()).unwrap()).to_json();
    assert_eq!(
        json, library,
        "--json is the library's analysis, value for value"
    );
    let cost = &json["results"][0];
    assert_eq!(cost["measure"], "cost");
    assert_eq!(cost["factorial"]["design"]["status"], "done");
    let effects = cost["factorial"]["design"]["result"]["effects"]
        .as_array()
        .unwrap();
    assert_eq!(effects.len(), 15);
    let time = effects.iter().find(|e| e["name"] == "time").unwrap();
    assert_eq!(
        (time["df"].as_f64(), time["df_error"].as_f64()),
        (Some(5.0), Some(20.0))
    );

    let csv = stdout(&["study", "export", "--db", db]);
    let rows: Vec<&str> = csv
        .lines()
        .filter(|l| l.starts_with("P1,") && l.contains(",euclidean,1,"))
        .collect();
    // The correction: from the part's start (10:00:00) to its commit (10:00:30), two drags
    // 0.1 m apart.
    assert!(
        rows.iter().any(|r| r.contains(",correction_ms,30000,")),
        "{rows:?}"
    );
    assert!(rows.iter().any(|r| r.contains(",drags,2,")), "{rows:?}");
    assert!(
        rows.iter().any(|r| r.contains(",drag_distance_m,0.1,")),
        "{rows:?}"
    );
    assert!(
        rows.iter().any(|r| r.contains(",drag_distance_rad,0,")),
        "{rows:?}"
    );
}

/// `amend study ARGS`'s exit status, stdout and stderr.
fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::cargo_bin("amend")
        .unwrap()
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Every file in `dir` with its bytes.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let path = e.unwrap().path();
            (
                path.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&path).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

#[test]
fn reading_commands_leave_every_file_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    // An amend database (closed: no -wal beside it), a foreign SQLite file in the default
    // journal mode, an empty file, and an amend database of an older schema version.
    let amend = dir.path().join("study.sqlite");
    write_study(&amend);
    let foreign = dir.path().join("foreign.sqlite");
    Connection::open(&foreign)
        .unwrap()
        .execute_batch("CREATE TABLE t (x); INSERT INTO t VALUES (1);")
        .unwrap();
    let empty = dir.path().join("empty.sqlite");
    std::fs::write(&empty, b"").unwrap();
    let old = dir.path().join("old.sqlite");
    write_study(&old);
    Connection::open(&old)
        .unwrap()
        .execute_batch("PRAGMA user_version = 4;")
        .unwrap();
    let text = dir.path().join("notes.txt");
    std::fs::write(
        &text,
        "not a database at all, but long enough to have a header\n",
    )
    .unwrap();
    let missing = dir.path().join("missing.sqlite");
    let before = snapshot(dir.path());

    let cases: [(&Path, Option<&str>); 6] = [
        (&amend, None),
        (&foreign, Some("holds 1 tables of something else")),
        (&empty, Some("is empty: expected a study database")),
        (&old, Some("schema version 4; this amend reads version 5")),
        (&text, Some("is not an SQLite database")),
        (&missing, Some("no study database at")),
    ];
    for (path, refusal) in cases {
        let db = path.to_str().unwrap();
        for command in [
            vec!["study", "analyze", "--db", db],
            vec!["study", "analyze", "--db", db, "--json"],
            vec!["study", "export", "--db", db],
        ] {
            let (ok, _, stderr) = run(&command);
            match refusal {
                None => assert!(ok, "{command:?}: {stderr}"),
                Some(message) => {
                    assert!(!ok, "{command:?} succeeded");
                    assert!(stderr.contains(message), "{command:?}: {stderr}");
                }
            }
        }
    }
    let (_, _, stderr) = run(&["study", "export", "--db", old.to_str().unwrap()]);
    assert!(
        stderr.contains("amend studio --db migrated.sqlite"),
        "the refusal names the command that migrates: {stderr}"
    );
    assert_eq!(
        snapshot(dir.path()),
        before,
        "the reading commands changed, made or removed a file"
    );
    let mode: String = Connection::open(&foreign)
        .unwrap()
        .query_row("PRAGMA journal_mode", [], |r| r.get(0))
        .unwrap();
    assert_eq!(
        mode, "delete",
        "the foreign file's journal mode was switched"
    );
}

#[test]
fn a_running_studio_s_database_is_read_through_its_write_ahead_log() {
    // A studio holds the database open (its -wal file beside it, the latest rows only there):
    // the reading commands see those rows and leave the database file itself untouched.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("study.sqlite");
    write_study(&path);
    let studio = Store::open(&path).unwrap();
    let writer = Connection::open(&path).unwrap();
    writer
        .execute(
            "UPDATE sessions SET participant = 'P1-live' WHERE id = 1",
            [],
        )
        .unwrap();
    assert!(dir.path().join("study.sqlite-wal").exists());
    let main_before = std::fs::read(&path).unwrap();
    let (ok, csv, stderr) = run(&["study", "export", "--db", path.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert!(csv.lines().any(|l| l.starts_with("P1-live,")), "{csv}");
    assert_eq!(std::fs::read(&path).unwrap(), main_before);
    drop((writer, studio));
}

/// Participant `id`'s rows of the export.
fn rows_of<'a>(csv: &'a str, label: &str) -> Vec<&'a str> {
    csv.lines()
        .filter(|l| l.starts_with(&format!("{label},")))
        .collect()
}

#[test]
fn the_export_says_where_each_session_and_part_ended_and_how_statements_are_keyed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("study.sqlite");
    write_study(&path);
    let c = Connection::open(&path).unwrap();
    c.execute_batch(
        "UPDATE sessions SET protocol_toml = '[text]
reverse = [3]' WHERE id = 1;
         UPDATE sessions SET voided_at = '2026-12-01T11:00:00.000Z', void_reason = 'pilot' WHERE id = 2;
         UPDATE blocks SET finished_at = NULL WHERE session_id = 3 AND position = 1;
         DELETE FROM statements WHERE session_id = 3 AND block = 1;
         UPDATE blocks SET started_at = NULL, finished_at = NULL WHERE session_id = 4;
         DELETE FROM statements WHERE session_id = 4;
         UPDATE blocks SET stop_reason = 'right-now' WHERE session_id = 5 AND position = 0;",
    )
    .unwrap();
    drop(c);
    let (ok, csv, stderr) = run(&["study", "export", "--db", path.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert!(
        csv.starts_with(
            "participant,session,protocol,scene,instruction,cell,position,label,norm,iteration,measure,value,participant_status,part_status,keying\n"
        ),
        "{csv}"
    );
    let every = |label: &str, tail: &str| {
        let rows = rows_of(&csv, label);
        assert!(!rows.is_empty(), "{label} exported");
        rows.iter()
            .all(|r| r.contains(&format!(",{tail},")) || r.ends_with(&format!(",{tail}")))
    };
    assert!(every("P1", "finished,finished"));
    assert!(
        every("P2", "voided,finished"),
        "a voided session is exported, marked"
    );
    assert!(every("P4", "not-started,not-started"));
    let p3 = rows_of(&csv, "P3");
    assert!(
        p3.iter()
            .any(|r| r.contains(",0,A,") && r.contains(",interrupted,finished,"))
    );
    assert!(
        p3.iter()
            .any(|r| r.contains(",1,A,") && r.contains(",interrupted,interrupted,")),
        "{p3:?}"
    );
    assert!(
        rows_of(&csv, "P5")
            .iter()
            .any(|r| r.ends_with(",,stopped_early,1,finished,stopped-early,")),
        "{csv}"
    );
    // Keying: P1's protocol reverses statement 3; the value stays the rating as given.
    let keyed = |label: &str, item: usize| -> Vec<String> {
        rows_of(&csv, label)
            .iter()
            .filter(|r| r.contains(&format!(",,statement_{item},")))
            .map(|r| r.rsplit(',').next().unwrap().to_string())
            .collect()
    };
    assert_eq!(keyed("P1", 3), ["reverse", "reverse"]);
    assert_eq!(keyed("P1", 2), ["forward", "forward"]);
    assert_eq!(keyed("P6", 3), ["forward", "forward"]);
    // Other rows leave keying empty.
    assert!(
        rows_of(&csv, "P1")
            .iter()
            .filter(|r| r.contains(",normalized_cost,"))
            .all(|r| r.ends_with(",finished,finished,"))
    );
    // The analysis leaves the voided session out.
    let (ok, text, _) = run(&["study", "analyze", "--db", path.to_str().unwrap()]);
    assert!(ok);
    assert!(text.starts_with("7 study participants"), "{text}");
}

#[test]
fn an_export_read_by_head_stops_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("study.sqlite");
    write_study(&path);
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("amend"))
        .args(["study", "export", "--db", path.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The reader goes away before the export is written: every write meets a closed pipe.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{:?}", out.status);
    assert_eq!(String::from_utf8_lossy(&out.stderr), "");
}

#[test]
fn messages_name_participants_and_say_how_to_analyse_mixed_protocols() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("study.sqlite");
    write_study(&path);
    let db = path.to_str().unwrap();
    // P3 ran with eleven corrections per norm: 12 plans where the others have 6.
    Connection::open(&path)
        .unwrap()
        .execute(
            "UPDATE sessions SET protocol_toml = 'max_corrections = 11' WHERE id = 3",
            [],
        )
        .unwrap();
    let text = stdout(&["study", "analyze", "--db", db]);
    assert!(
        text.contains(
            "the sessions differ in the corrections allowed per norm: P3 (12 plan(s) per norm"
        ),
        "{text}"
    );
    assert!(text.contains("--exclude P3"), "{text}");
    // Left out, the others make one design again (here too small in P3's cell, which the
    // analysis then says).
    let text = stdout(&["study", "analyze", "--db", db, "--exclude", "P3"]);
    assert!(text.starts_with("7 study participants"), "{text}");
    assert!(!text.contains("differ in the corrections"), "{text}");
    assert!(
        text.contains(
            "the between-subjects cell scene=study-wide, instruction=largest has 1 participant(s)"
        ),
        "{text}"
    );
    let (ok, _, stderr) = run(&["study", "analyze", "--db", db, "--exclude", "P99"]);
    assert!(
        !ok && stderr.contains("--exclude P99: no such participant"),
        "{stderr}"
    );
    let (ok, _, stderr) = run(&["study", "analyze", "--db", db, "--protocol", "other"]);
    assert!(
        !ok && stderr.contains("--protocol other: no study session ran it"),
        "{stderr}"
    );
}

#[test]
fn values_no_test_can_use_are_reported_by_participant_or_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("study.sqlite");
    write_study(&path);
    let db = path.to_str().unwrap();
    let c = Connection::open(&path).unwrap();
    // A cost of 1e308: printed in scientific notation, and no test squares it.
    c.execute(
        "UPDATE plans SET normalized_cost = 1e308 WHERE session_id = 2 AND block = 0 AND iteration = 3",
        [],
    )
    .unwrap();
    let text = stdout(&["study", "analyze", "--db", db]);
    assert!(
        !text.contains("000000000000"),
        "a number printed in full: {text}"
    );
    // P2's first part is velocity's (its order is velocity, euclidean): plans 1..5 average
    // 2e307.
    assert!(
        text.contains("participant P2's cost under velocity is 2.000e307, too large to square"),
        "{text}"
    );
    assert!(!text.contains("NaN"), "{text}");
    // An infinite cost: why no test is run, not F = NaN.
    c.execute(
        "UPDATE plans SET normalized_cost = ?1 WHERE session_id = 2 AND block = 0 AND iteration = 3",
        [f64::INFINITY],
    )
    .unwrap();
    let text = stdout(&["study", "analyze", "--db", db]);
    assert!(
        text.contains("participant P2's cost under velocity is inf, not a finite number"),
        "{text}"
    );
    assert!(!text.contains("NaN"), "{text}");
    // A rating off the scale: refused by both commands, naming it.
    c.execute(
        "UPDATE statements SET rating = 9 WHERE session_id = 6 AND block = 1 AND item = 2",
        [],
    )
    .unwrap();
    for command in ["analyze", "export"] {
        let (ok, _, stderr) = run(&["study", command, "--db", db]);
        assert!(!ok, "{command} read a rating of 9 on a 7-point scale");
        assert!(
            stderr.contains("participant P6")
                && stderr.contains("statement 2 is 9, outside the protocol's scale 1..7"),
            "{command}: {stderr}"
        );
    }
}

#[test]
fn the_paper_s_model_is_an_option_beside_the_split_plot() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("study.sqlite");
    write_study(&path);
    let db = path.to_str().unwrap();
    let text = stdout(&["study", "analyze", "--db", db, "--model", "paper"]);
    // 8 participants x 2 norms x 6 plans.
    assert!(
        text.contains("the paper's model (96 observations of 8 participants"),
        "{text}"
    );
    assert!(
        text.contains("factorial ANOVA, 8 participants"),
        "the split-plot stays: {text}"
    );
    let json: serde_json::Value = serde_json::from_str(&stdout(&[
        "study", "analyze", "--db", db, "--model", "paper", "--json",
    ]))
    .unwrap();
    let paper = &json["results"][0]["factorial"]["paper_model"];
    assert_eq!(paper["status"], "done", "{paper}");
    let effects = paper["result"]["effects"].as_array().unwrap();
    // Within: 96 observations less 8 participants less 9 df of within effects (norm, its
    // interactions with scene, instruction and both, time's 5); between: 8 - 4 groups.
    let of = |name: &str| effects.iter().find(|e| e["name"] == name).unwrap();
    assert_eq!(of("norm")["df_error"].as_f64(), Some(96.0 - 8.0 - 9.0));
    assert_eq!(of("norm")["error"], "pooled within-participant residual");
    assert_eq!(of("time")["df"].as_f64(), Some(5.0));
    assert_eq!(of("scene")["df_error"].as_f64(), Some(4.0));
    assert_eq!(of("scene")["error"], "participants within groups");
    // Without the option, no pooled table.
    let json: serde_json::Value =
        serde_json::from_str(&stdout(&["study", "analyze", "--db", db, "--json"])).unwrap();
    assert!(json["results"][0]["factorial"].get("paper_model").is_none());
}
