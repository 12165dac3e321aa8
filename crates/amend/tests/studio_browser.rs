//! `amend studio` in a real browser: crates/amend-studio/e2e/studio.test.mjs drives Debian's
//! Chromium through the page (pick a waypoint, drag the cup, switch the norm, correct, correct
//! under the adaptive interpretation and answer its query; place the cup on study-conflict: a
//! drag back to its press point kept as a drag, the drag-plane toggle and Shift, the inset, the
//! top and side views, shadows; run a study session, rate, kill the server with SIGKILL,
//! restart it and resume; then a studio that asks for an access code:
//! refused without the printed link, let in by it, the page's message when the code is lost).
//! This test runs that script on the `amend` binary under test and checks what the page drew
//! against the database and against `amend extrapolate` on the same plan and correction.
//!
//! Needs Chromium at /usr/bin/chromium (or $CHROMIUM) and `npm ci` in crates/amend-studio/e2e;
//! `scripts/test` (and so `.ci/run`) installs both. Set AMEND_E2E=0 to skip it. AMEND_SCREENSHOTS=DIR keeps the
//! page's screenshots (docs/img holds the ones in the docs).

use std::path::{Path, PathBuf};
use std::process::Command;

use rusqlite::{Connection, OpenFlags, OptionalExtension};
use serde_json::{Value, json};

/// How close the drawn extrapolation must be to the library's (the page gets the server's
/// JSON, which round-trips f64 exactly; the tolerance only allows for the CLI's own run).
const TOLERANCE: f64 = 1e-9;

fn matrix(value: &Value) -> Vec<Vec<f64>> {
    serde_json::from_value(value.clone()).expect("a list of rows of numbers")
}

fn largest_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    assert_eq!(a.len(), b.len(), "waypoint counts differ");
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| {
            assert_eq!(x.len(), y.len(), "joint counts differ");
            x.iter().zip(y).map(|(p, q)| (p - q).abs())
        })
        .fold(0.0, f64::max)
}

/// `amend extrapolate --norm NORM` on the plan and one correction.
fn library_extrapolation(
    plan: &[Vec<f64>],
    waypoint: usize,
    q: &[f64],
    norm: &str,
) -> Vec<Vec<f64>> {
    let request = json!({
        "trajectory": {"waypoints": plan},
        "corrections": [{"index": waypoint, "q": q}],
    });
    let mut child = Command::new(env!("CARGO_BIN_EXE_amend"))
        .args(["extrapolate", "--norm", norm])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    serde_json::to_writer(child.stdin.take().unwrap(), &request).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "amend extrapolate failed");
    let answer: Value = serde_json::from_slice(&out.stdout).unwrap();
    matrix(&answer["trajectory"]["waypoints"])
}

fn session_id(db: &Connection, token: &str) -> i64 {
    db.query_row("SELECT id FROM sessions WHERE token = ?1", [token], |r| {
        r.get(0)
    })
    .unwrap_or_else(|e| panic!("no session {token} in the database: {e}"))
}

/// Checks one preview the page drew: the database has it as drawn, it extrapolates the
/// plan the database has for its iteration, and the library gives the same trajectory (under
/// `adaptive` with no correction before it, the plain mean of the `candidates`' extrapolations:
/// one corrected point is no evidence, so the belief is uniform).
fn check_preview(
    db: &Connection,
    session: i64,
    preview: &Value,
    norm: Option<&str>,
    candidates: &[String],
) -> Vec<Vec<f64>> {
    let id = preview["id"].as_i64().unwrap();
    let (stored_session, block, iteration, waypoint, q, stored_norm, corrected): (
        i64,
        i64,
        i64,
        i64,
        String,
        String,
        String,
    ) = db
        .query_row(
            "SELECT session_id, block, iteration, waypoint, q, norm, corrected FROM previews WHERE id = ?1",
            [id],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?, r.get(6)?)),
        )
        .unwrap_or_else(|e| panic!("preview {id} is not in the database: {e}"));
    assert_eq!(stored_session, session);
    assert_eq!(waypoint, preview["waypoint"].as_i64().unwrap());
    if let Some(norm) = norm {
        assert_eq!(stored_norm, norm, "the preview's norm");
    }
    let q: Vec<f64> = serde_json::from_str(&q).unwrap();
    let drawn_q: Vec<f64> = serde_json::from_value(preview["q"].clone()).unwrap();
    assert_eq!(q, drawn_q, "the stored correction is the one the page drew");
    let stored: Value = serde_json::from_str(&corrected).unwrap();
    let stored = matrix(&stored["waypoints"]);
    let drawn = matrix(&preview["drawn"]);
    assert_eq!(
        stored, drawn,
        "the page drew the stored extrapolation exactly"
    );
    let plan: String = db
        .query_row(
            "SELECT trajectory FROM plans WHERE session_id = ?1 AND block = ?2 AND iteration = ?3",
            [session, block, iteration],
            |r| r.get(0),
        )
        .unwrap();
    let plan: Value = serde_json::from_str(&plan).unwrap();
    let plan = matrix(&plan["waypoints"]);
    assert_eq!(
        plan,
        matrix(&preview["plan"]),
        "the page's plan is the stored one"
    );
    let library = if stored_norm == "adaptive" {
        assert!(!candidates.is_empty(), "adaptive needs its candidates");
        let each: Vec<Vec<Vec<f64>>> = candidates
            .iter()
            .map(|c| library_extrapolation(&plan, waypoint as usize, &q, c))
            .collect();
        let share = 1.0 / each.len() as f64;
        (0..plan.len())
            .map(|t| {
                (0..q.len())
                    .map(|j| each.iter().map(|x| share * x[t][j]).sum())
                    .collect()
            })
            .collect()
    } else {
        library_extrapolation(&plan, waypoint as usize, &q, &stored_norm)
    };
    let difference = largest_difference(&drawn, &library);
    assert!(
        difference <= TOLERANCE,
        "drawn vs amend extrapolate --norm {stored_norm} ({candidates:?}): largest difference {difference:e}"
    );
    // The correction is where the person put it.
    assert!(largest_difference(&[drawn[waypoint as usize].clone()], &[q]) <= TOLERANCE);
    drawn
}

fn median(values: &Value) -> f64 {
    let mut v: Vec<f64> = serde_json::from_value(values.clone()).unwrap();
    assert!(!v.is_empty());
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        (v[m - 1] + v[m]) / 2.0
    }
}

#[test]
fn the_studio_in_a_real_browser() {
    if std::env::var("AMEND_E2E").as_deref() == Ok("0") {
        eprintln!("the studio's browser test is skipped: AMEND_E2E=0");
        return;
    }
    let e2e = Path::new(env!("CARGO_MANIFEST_DIR")).join("../amend-studio/e2e");
    assert!(
        e2e.join("node_modules/playwright-core").is_dir(),
        "the browser test needs its driver: run `npm ci` in {} (scripts/test does), or set AMEND_E2E=0 to skip it",
        e2e.display()
    );
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    assert!(
        Path::new(&chromium).exists(),
        "the browser test needs Chromium at {chromium} (apt-get install chromium; scripts/test does), or set AMEND_E2E=0 to skip it"
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("result.json");
    let mut node = Command::new("node");
    node.arg("studio.test.mjs")
        .current_dir(&e2e)
        .env("AMEND_BIN", env!("CARGO_BIN_EXE_amend"))
        .env("AMEND_E2E_DIR", dir.path().join("run"))
        .env("AMEND_E2E_OUT", &out)
        .env("CHROMIUM", &chromium);
    if let Ok(shots) = std::env::var("AMEND_SCREENSHOTS") {
        node.env("AMEND_SCREENSHOTS", PathBuf::from(shots));
    }
    let status = node.status().expect("node runs");
    assert!(
        status.success(),
        "the browser script failed (its output is above)"
    );

    let result: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let db = Connection::open_with_flags(
        result["db"].as_str().unwrap(),
        OpenFlags::SQLITE_OPEN_READ_ONLY,
    )
    .unwrap();
    let journal: String = db
        .query_row("PRAGMA journal_mode", [], |r| r.get(0))
        .unwrap();
    assert_eq!(journal, "wal");

    // Exploring: the same correction under two norms, both as the library has them.
    let explore = &result["explore"];
    let session = session_id(&db, explore["token"].as_str().unwrap());
    let previews = explore["previews"].as_array().unwrap();
    let first = check_preview(
        &db,
        session,
        &previews[0],
        previews[0]["norm"].as_str(),
        &[],
    );
    let second = check_preview(
        &db,
        session,
        &previews[1],
        previews[1]["norm"].as_str(),
        &[],
    );
    assert!(
        largest_difference(&first, &second) > 1e-6,
        "two norms spread the same correction differently"
    );
    let corrections: i64 = db
        .query_row(
            "SELECT COUNT(*) FROM corrections WHERE session_id = ?1",
            [session],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(corrections, explore["iterations"].as_i64().unwrap());
    // Each correction's weights follow the paper's rule w' = w - beta (phi(xibar) - phi(xi)).
    let mut rows = db
        .prepare(
            "SELECT beta, phi_planned, phi_corrected, weights_before, weights_after FROM corrections
             WHERE session_id = ?1 ORDER BY iteration",
        )
        .unwrap();
    let updates = rows
        .query_map([session], |r| {
            Ok((
                r.get::<_, f64>(0)?,
                r.get::<_, String>(1)?,
                r.get::<_, String>(2)?,
                r.get::<_, String>(3)?,
                r.get::<_, String>(4)?,
            ))
        })
        .unwrap();
    for update in updates {
        let (beta, phi, phi_bar, before, after) = update.unwrap();
        let parse = |s: &str| serde_json::from_str::<Vec<f64>>(s).unwrap();
        let (phi, phi_bar, before, after) =
            (parse(&phi), parse(&phi_bar), parse(&before), parse(&after));
        for k in 0..before.len() {
            let expected = before[k] - beta * (phi_bar[k] - phi[k]);
            assert!((after[k] - expected).abs() <= 1e-12 * expected.abs().max(1.0));
        }
    }

    // Exploring under adaptive: the preview was the candidates' mixture, and the answer to the
    // query is stored and moved the belief by the rule (reliability 0.9: the chosen
    // candidate's probability x 1.8, the other shown one's x 0.2, renormalised).
    let adaptive = &result["adaptive"];
    let candidates: Vec<String> =
        serde_json::from_value(adaptive["asked"]["candidates"].clone()).unwrap();
    check_preview(
        &db,
        session,
        &adaptive["preview"],
        Some("adaptive"),
        &candidates,
    );
    let (norms, choice, chosen, asked, after): (String, i64, String, String, String) = db
        .query_row(
            "SELECT norm_0 || ',' || norm_1, choice, chosen, probabilities, probabilities_after
             FROM queries WHERE session_id = ?1",
            [session],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)),
        )
        .unwrap();
    let shown: Vec<String> = serde_json::from_value(adaptive["norms"].clone()).unwrap();
    assert_eq!(norms, shown.join(","), "the query shown is the stored one");
    assert_eq!(choice, adaptive["choice"].as_i64().unwrap());
    assert_eq!(chosen, shown[choice as usize]);
    let asked: Vec<f64> = serde_json::from_str(&asked).unwrap();
    let after: Vec<f64> = serde_json::from_str(&after).unwrap();
    let page_asked: Vec<f64> =
        serde_json::from_value(adaptive["asked"]["probabilities"].clone()).unwrap();
    let page_after: Vec<f64> =
        serde_json::from_value(adaptive["answered"]["probabilities"].clone()).unwrap();
    assert_eq!(asked, page_asked, "the page showed the stored belief");
    assert_eq!(
        after, page_after,
        "the page shows the belief after the answer"
    );
    let index = |n: &str| candidates.iter().position(|c| c == n).unwrap();
    let (c, o) = (
        index(&shown[choice as usize]),
        index(&shown[1 - choice as usize]),
    );
    let scaled: Vec<f64> = (0..asked.len())
        .map(|k| {
            asked[k]
                * if k == c {
                    1.8
                } else if k == o {
                    0.2
                } else {
                    1.0
                }
        })
        .collect();
    let total: f64 = scaled.iter().sum();
    for (a, s) in after.iter().zip(&scaled) {
        assert!((a - s / total).abs() < 1e-12, "{after:?} vs {scaled:?}");
    }

    // Placing the cup precisely, on study-conflict: the drags of the drag-plane toggle are stored
    // with the cup targets the page sent, along the table at the cup's height and up and down
    // over its place on the table.
    let placing = &result["placing"];
    let conflict = Connection::open_with_flags(
        placing["db"].as_str().unwrap(),
        OpenFlags::SQLITE_OPEN_READ_ONLY,
    )
    .unwrap();
    let token = placing["token"].as_str().unwrap();
    let scene: String = conflict
        .query_row(
            "SELECT scene FROM sessions WHERE token = ?1",
            [token],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(scene, "study-conflict");
    let vector = |v: &Value| -> Vec<f64> { serde_json::from_value(v.clone()).unwrap() };
    for name in ["along", "vertical"] {
        let drag = &placing["toggle"][name];
        let (source, cup): (String, String) = conflict
            .query_row(
                "SELECT source, cup FROM previews WHERE id = ?1",
                [drag["preview"].as_i64().unwrap()],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .unwrap();
        let cup: Vec<f64> = serde_json::from_str(&cup).unwrap();
        let (from, target) = (vector(&drag["from"]), vector(&drag["target"]));
        assert_eq!(source, "cup");
        assert_eq!(cup, target, "{name}: the stored target is the page's");
        if name == "along" {
            assert_eq!(cup[2], from[2], "along the table the height is kept");
            assert!((cup[0] - from[0]).hypot(cup[1] - from[1]) > 0.02);
        } else {
            assert_eq!(cup[..2], from[..2], "up and down the place is kept");
            assert!(cup[2] > from[2] + 0.02);
        }
    }

    // The study: the preview, the ratings and statements as submitted, resumed after SIGKILL.
    let study = &result["study"];
    let session = session_id(&db, study["token"].as_str().unwrap());
    check_preview(&db, session, &study["preview"], None, &[]);
    // The practice round came first (block 0, on its own scene, one correction rated); the
    // parts follow it.
    let practice: (i64, String, i64, i64) = db
        .query_row(
            "SELECT practice, scene, (SELECT COUNT(*) FROM corrections WHERE session_id = ?1 AND block = 0),
                    (SELECT COUNT(*) FROM ratings WHERE session_id = ?1 AND block = 0)
             FROM blocks WHERE session_id = ?1 AND position = 0",
            [session],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
        )
        .unwrap();
    assert_eq!(practice, (1, "practice".into(), 1, 1));
    assert_eq!(result["practice"]["token"], study["token"]);
    let first: i64 = db
        .query_row(
            "SELECT min(position) FROM blocks WHERE session_id = ?1 AND practice = 0",
            [session],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(first, 1, "part 1 is block 1");
    let ratings: (i64, i64) = db
        .query_row(
            "SELECT corrected, planned FROM ratings WHERE session_id = ?1 AND block = ?2 AND iteration = 0",
            [session, first],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    assert_eq!(ratings, (6, 3));
    let mut rows = db
        .prepare("SELECT rating FROM statements WHERE session_id = ?1 AND block = ?2 ORDER BY item")
        .unwrap();
    let statements: Vec<i64> = rows
        .query_map([session, first], |r| r.get(0))
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let submitted: Vec<i64> = serde_json::from_value(study["statements"].clone()).unwrap();
    assert_eq!(statements.len(), 6, "the paper's six statements");
    assert_eq!(statements, submitted);
    let reason: Option<String> = db
        .query_row(
            "SELECT stop_reason FROM blocks WHERE session_id = ?1 AND position = ?2",
            [session, first],
            |r| r.get(0),
        )
        .optional()
        .unwrap()
        .flatten();
    assert_eq!(reason.as_deref(), Some("right-now"));
    assert_eq!(study["resumed"]["phase"], "correct");
    assert_eq!(study["resumed"]["iteration"], 1);
    // A participant's whole session: the cup the arm could not reach was refused and stored
    // nowhere; the drag made while the server was down arrived once it was back; "It's right
    // now" with no correction, answered No, stopped nothing (part 1 stopped after its
    // correction), answered Yes in part 2, stopped it with none.
    let cups: Vec<Vec<f64>> = db
        .prepare("SELECT cup FROM previews WHERE session_id = ?1 AND cup IS NOT NULL")
        .unwrap()
        .query_map([session], |r| r.get::<_, String>(0))
        .unwrap()
        .map(|c| serde_json::from_str(&c.unwrap()).unwrap())
        .collect();
    let (consent, answers): (Option<String>, String) = db
        .query_row(
            "SELECT consent, answers FROM intake WHERE session_id = ?1",
            [session],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    assert_eq!(
        consent.as_deref(),
        Some(amend_studio::Protocol::paper().consent.text.as_str()),
        "the consent acknowledged is the protocol's"
    );
    assert_eq!(
        serde_json::from_str::<Value>(&answers).unwrap(),
        study["intake"],
        "the demographics as answered on the page"
    );
    let refused: Vec<Vec<f64>> = serde_json::from_value(study["refused"].clone()).unwrap();
    assert_eq!(refused.len(), 1, "one move out of reach");
    assert!(
        !cups.contains(&refused[0]),
        "the refused target {:?} was stored",
        refused[0]
    );
    let lost: Vec<f64> = serde_json::from_value(study["lost_target"].clone()).unwrap();
    assert!(
        cups.contains(&lost),
        "the drag made while the server was down, {lost:?}, is stored"
    );
    let stopped_after_correction: bool = db
        .query_row(
            "SELECT b.stopped_at > c.created_at FROM blocks b JOIN corrections c
             ON c.session_id = b.session_id AND c.block = b.position
             WHERE b.session_id = ?1 AND b.position = ?2 AND c.iteration = 0",
            [session, first],
            |r| r.get(0),
        )
        .unwrap();
    assert!(
        stopped_after_correction,
        "No, go back stopped nothing: part 1 stopped after its correction"
    );
    let (second_reason, second_corrections): (Option<String>, i64) = db
        .query_row(
            "SELECT stop_reason, (SELECT COUNT(*) FROM corrections WHERE session_id = ?1 AND block = ?2)
             FROM blocks WHERE session_id = ?1 AND position = ?2",
            [session, first + 1],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    assert_eq!(
        (second_reason.as_deref(), second_corrections),
        (Some("right-now"), 0),
        "Yes stopped part 2 with no correction"
    );
    // The page posted its measurements.
    let timings: i64 = db
        .query_row("SELECT COUNT(*) FROM timings", [], |r| r.get(0))
        .unwrap();
    assert!(timings > 0, "the page recorded its latencies");
    // Every drag's timing names a preview of its own session and a frame presented after it
    // was drawn; every commit's names none.
    let (drags, named, presented, commits, bare): (i64, i64, i64, i64, i64) = db
        .query_row(
            "SELECT COUNT(*) FILTER (WHERE t.kind = 'drag'),
                    COUNT(*) FILTER (WHERE t.kind = 'drag' AND p.session_id = t.session_id),
                    COUNT(*) FILTER (WHERE t.presented_ms >= t.ms),
                    COUNT(*) FILTER (WHERE t.kind = 'commit'),
                    COUNT(*) FILTER (WHERE t.kind = 'commit' AND t.preview_id IS NULL)
             FROM timings t LEFT JOIN previews p ON p.id = t.preview_id",
            [],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)),
        )
        .unwrap();
    assert!(drags > 0 && commits > 0, "{drags} drags, {commits} commits");
    assert_eq!(
        (named, presented, bare),
        (drags, drags + commits, commits),
        "timings: every drag's names its preview, every frame presented after it was drawn"
    );

    // On release: the held moves are stored (previewed on the server) like live ones, and the
    // timing of the last names the preview drawn on release.
    let release = &result["release"];
    let release_db = Connection::open_with_flags(
        release["db"].as_str().unwrap(),
        OpenFlags::SQLITE_OPEN_READ_ONLY,
    )
    .unwrap();
    let (stored, timed): (i64, i64) = release_db
        .query_row(
            "SELECT (SELECT COUNT(*) FROM previews),
                    (SELECT COUNT(*) FROM timings WHERE preview_id = ?1 AND presented_ms IS NOT NULL)",
            [release["preview"].as_i64().unwrap()],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    assert!(stored >= 6, "{stored} previews of the held moves");
    assert_eq!(timed, 1, "the last held move's timing names its preview");

    // `amend study export` and `amend study analyze` read the same database.
    let db_path = result["db"].as_str().unwrap();
    let export = Command::new(env!("CARGO_BIN_EXE_amend"))
        .args(["study", "export", "--db", db_path])
        .output()
        .unwrap();
    assert!(export.status.success());
    let csv = String::from_utf8(export.stdout).unwrap();
    let rows: Vec<&str> = csv.lines().filter(|l| l.starts_with("E2E01,")).collect();
    assert!(
        rows.iter().any(|l| l.contains(",1,rating_corrected,6,")),
        "{csv}"
    );
    assert!(
        rows.iter().any(|l| l.contains(",1,rating_planned,3,")),
        "{csv}"
    );
    assert!(
        rows.iter()
            .any(|l| l.contains(&format!(",,statement_1,{},", submitted[0]))),
        "{csv}"
    );
    assert!(
        rows.iter().any(|l| l.contains(",,stopped_early,1,")),
        "{csv}"
    );
    // The participant finished (every row says so) and the part ended early says that too;
    // the statements carry their keying.
    assert!(
        rows.iter().all(|l| l.contains(",finished,")),
        "participant_status: {csv}"
    );
    assert!(
        rows.iter()
            .any(|l| l.ends_with(",,stopped_early,1,finished,stopped-early,")),
        "part_status: {csv}"
    );
    assert!(
        rows.iter().any(|l| l.contains(",,statement_1,")
            && (l.ends_with(",forward") || l.ends_with(",reverse"))),
        "keying: {csv}"
    );
    assert!(
        !rows.iter().any(|l| l.contains(",rbf:3,")),
        "the practice round is not exported: {csv}"
    );
    assert!(
        rows.iter().any(|l| l.contains(",1,frame_ms,"))
            && rows.iter().any(|l| l.contains(",1,preview_live,1,")),
        "{csv}"
    );
    let analyze = Command::new(env!("CARGO_BIN_EXE_amend"))
        .args(["study", "analyze", "--db", db_path])
        .output()
        .unwrap();
    assert!(analyze.status.success());
    let text = String::from_utf8(analyze.stdout).unwrap();
    assert!(
        text.starts_with("1 study participants, 1 finished"),
        "{text}"
    );
    assert!(text.contains("rating_corrected"), "{text}");

    let latency = &result["latency"];
    eprintln!(
        "studio latency ({} build): drag, move to extrapolation drawn, median {:.2} ms (server {:.2} ms); correct to new plan drawn, median {:.2} ms",
        if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
        median(&latency["drag_ms"]),
        median(&latency["drag_server_ms"]),
        median(&latency["commit_ms"]),
    );
}

/// The browser's prerequisites (the driver and Chromium), or None when AMEND_E2E=0 skips.
fn browser() -> Option<(PathBuf, String)> {
    if std::env::var("AMEND_E2E").as_deref() == Ok("0") {
        eprintln!("the studio's browser test is skipped: AMEND_E2E=0");
        return None;
    }
    let e2e = Path::new(env!("CARGO_MANIFEST_DIR")).join("../amend-studio/e2e");
    assert!(
        e2e.join("node_modules/playwright-core").is_dir(),
        "the browser test needs its driver: run `npm ci` in {} (scripts/test does), or set AMEND_E2E=0 to skip it",
        e2e.display()
    );
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    assert!(
        Path::new(&chromium).exists(),
        "the browser test needs Chromium at {chromium} (apt-get install chromium; scripts/test does), or set AMEND_E2E=0 to skip it"
    );
    Some((e2e, chromium))
}

/// Participants per cell of `protocol` in `db`, voided sessions left out, counted here.
fn counts_without_voided(db: &Connection, protocol: &amend_studio::Protocol) -> Vec<usize> {
    let mut counts = vec![0; amend_study::assignment::cells(protocol).len()];
    let mut rows = db
        .prepare("SELECT cell FROM sessions WHERE mode = 'study' AND voided_at IS NULL")
        .unwrap();
    for cell in rows.query_map([], |r| r.get::<_, i64>(0)).unwrap() {
        counts[cell.unwrap() as usize] += 1;
    }
    counts
}

/// The experimenter's view (crates/amend-studio/e2e/experimenter.test.mjs): the sessions
/// listed, a session followed live (its 3D view showing the dragged cup), voided with a
/// reason after a refusal without one, two notes; checked here against the database.
#[test]
fn the_experimenter_page_in_a_real_browser() {
    let Some((e2e, chromium)) = browser() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("result.json");
    let mut node = Command::new("node");
    node.arg("experimenter.test.mjs")
        .current_dir(&e2e)
        .env("AMEND_BIN", env!("CARGO_BIN_EXE_amend"))
        .env("AMEND_E2E_DIR", dir.path().join("run"))
        .env("AMEND_E2E_OUT", &out)
        .env("CHROMIUM", &chromium);
    if let Ok(shots) = std::env::var("AMEND_SCREENSHOTS") {
        node.env("AMEND_SCREENSHOTS", PathBuf::from(shots));
    }
    let status = node.status().expect("node runs");
    assert!(
        status.success(),
        "the experimenter's browser script failed (its output is above)"
    );
    let result: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let db = Connection::open_with_flags(
        result["db"].as_str().unwrap(),
        OpenFlags::SQLITE_OPEN_READ_ONLY,
    )
    .unwrap();
    let token = |p: &str| result["tokens"][p].as_str().unwrap().to_string();

    // Listed newest first, as the database has them.
    let mut rows = db
        .prepare("SELECT participant FROM sessions WHERE mode = 'study' ORDER BY id DESC")
        .unwrap();
    let stored: Vec<String> = rows
        .query_map([], |r| r.get(0))
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let listed: Vec<String> = serde_json::from_value(result["listed"].clone()).unwrap();
    assert_eq!(listed, stored);
    assert_eq!(
        result["progress"]["E2"], "part 1 of 2 · 1 correction · correcting",
        "E2 corrected once and rated"
    );
    assert_eq!(
        result["progress"]["E3"],
        "part 1 of 2 · 0 corrections · watching the goal"
    );
    assert_eq!(result["live_phases"], json!(["correcting", "rating"]));
    // The 3D view drew the cup where the database has the participant's drag.
    let cup: String = db
        .query_row(
            "SELECT cup FROM previews
             WHERE session_id = (SELECT id FROM sessions WHERE token = ?1) ORDER BY id DESC",
            [token("E1")],
            |r| r.get(0),
        )
        .unwrap();
    let cup: Vec<f64> = serde_json::from_str(&cup).unwrap();
    let drawn: Vec<f64> = serde_json::from_value(result["drawn_drag"]["cup"].clone()).unwrap();
    assert_eq!(drawn, cup, "the drawn cup is the stored target");
    assert!(result["scene_drawn_share"].as_f64().unwrap() > 0.05);

    // Voided with the reason typed, after the refusal without one.
    assert_eq!(
        result["void_refused"],
        "the reason for voiding is empty: write one (1 to 500 characters)"
    );
    let (voided_at, reason): (Option<String>, Option<String>) = db
        .query_row(
            "SELECT voided_at, void_reason FROM sessions WHERE token = ?1",
            [token("E1")],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    assert!(voided_at.is_some());
    assert_eq!(reason.as_deref(), result["reason"].as_str());
    let others: i64 = db
        .query_row(
            "SELECT count(*) FROM sessions WHERE voided_at IS NOT NULL",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(others, 1, "only E1 is voided");

    // The notes, in order: the void's, then the two typed.
    let mut rows = db
        .prepare(
            "SELECT kind, text FROM notes
             WHERE session_id = (SELECT id FROM sessions WHERE token = ?1) ORDER BY id",
        )
        .unwrap();
    let notes: Vec<(String, String)> = rows
        .query_map([token("E1")], |r| Ok((r.get(0)?, r.get(1)?)))
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let typed: Vec<String> = serde_json::from_value(result["notes"].clone()).unwrap();
    let expected = vec![
        ("void".to_string(), reason.clone().unwrap()),
        ("note".to_string(), typed[0].clone()),
        ("note".to_string(), typed[1].clone()),
    ];
    assert_eq!(notes, expected);
    let shown: Vec<(String, String)> = result["shown_notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| {
            (
                n["kind"].as_str().unwrap().to_string(),
                n["text"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(shown, expected, "the page shows the stored notes");

    // The balance as shown: the database's counts without the voided session, its cell
    // marked for the next participant as the assignment gives for them.
    let protocol = amend_studio::Protocol::paper();
    let counts = counts_without_voided(&db, &protocol);
    let next = amend_study::assignment::next(&protocol, &counts).cell;
    let voided_cell: i64 = db
        .query_row(
            "SELECT cell FROM sessions WHERE token = ?1",
            [token("E1")],
            |r| r.get(0),
        )
        .unwrap();
    for (c, row) in result["balance_after"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        assert_eq!(row["cell"], c);
        assert_eq!(row["participants"], counts[c], "cell {c}");
        assert_eq!(
            row["voided"],
            i64::from(c as i64 == voided_cell),
            "cell {c}"
        );
        assert_eq!(row["next"], c == next, "cell {c}");
    }
    let before: usize = result["balance_before"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["participants"].as_u64().unwrap() as usize)
        .sum();
    assert_eq!(before, 4);
    assert_eq!(counts.iter().sum::<usize>(), 3);
}
