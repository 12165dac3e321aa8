//! The study database read back for export and analysis: the export's durations, drags and
//! distances against values computed by hand from rows this test writes, and the analysis of
//! a whole (small) study: the factorial design, Tukey's HSD per scene, the order term, the
//! reverse-keyed statements, and what it says when the data cannot support a design.

use std::path::{Path, PathBuf};

use amend_study::analysis::factorial::Outcome;
use amend_study::analysis::{MeasureResult, analyze};
use amend_study::export::write_csv;
use amend_study::store::Store;
use amend_study::study_data::{load, open_existing};
use rusqlite::{Connection, params};

/// A database with the studio's schema (every migration run) and nothing in it.
fn empty_db() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("study.sqlite");
    drop(Store::open(&path).unwrap());
    (dir, path)
}

fn connect(path: &Path) -> Connection {
    Connection::open(path).unwrap()
}

/// A study session; `protocol` is its protocol TOML (empty: the paper's).
fn session(c: &Connection, id: i64, scene: &str, instruction: &str, protocol: &str) {
    c.execute(
        "INSERT INTO sessions (id, token, mode, participant, protocol, protocol_toml, scene,
                               scene_toml, instruction, cell, waypoints, features)
         VALUES (?1, ?2, 'study', ?3, 'paper', ?4, ?5, '', ?6, 0, 21, '[]')",
        params![
            id,
            format!("{id:032x}"),
            format!("P{id}"),
            protocol,
            scene,
            instruction
        ],
    )
    .unwrap();
}

fn block(c: &Connection, session: i64, position: i64, norm: &str, started: &str, finished: bool) {
    c.execute(
        "INSERT INTO blocks (session_id, position, norm, label, beta, started_at, finished_at)
         VALUES (?1, ?2, ?3, ?4, 1.0, ?5, ?6)",
        params![
            session,
            position,
            norm,
            ["A", "B"][position as usize],
            started,
            finished.then_some("2026-12-01T11:00:00.000Z")
        ],
    )
    .unwrap();
}

fn plan(c: &Connection, session: i64, block: i64, iteration: i64, cost: f64, at: &str) {
    c.execute(
        "INSERT INTO plans (session_id, block, iteration, weights, trajectory, success, status,
                            true_cost, normalized_cost, weight_error, plan_ms, created_at)
         VALUES (?1, ?2, ?3, '[]', '{}', 1, 'converged', ?4, ?4, 0.5, 1.0, ?5)",
        params![session, block, iteration, cost, at],
    )
    .unwrap();
}

fn correction(c: &Connection, session: i64, block: i64, iteration: i64, at: &str) {
    c.execute(
        "INSERT INTO corrections (session_id, block, iteration, waypoint, q, norm, beta, corrected,
                                  phi_planned, phi_corrected, weights_before, weights_after,
                                  created_at)
         VALUES (?1, ?2, ?3, 5, '[]', 'euclidean', 1.0, '{}', '[]', '[]', '[]', '[]', ?4)",
        params![session, block, iteration, at],
    )
    .unwrap();
}

fn preview(
    c: &Connection,
    session: i64,
    iteration: i64,
    waypoint: i64,
    cup: Option<[f64; 3]>,
    q: &[f64],
) {
    c.execute(
        "INSERT INTO previews (session_id, block, iteration, waypoint, source, cup, q,
                               orientation_kept, norm, corrected, ik_ms, extrapolate_ms, total_ms)
         VALUES (?1, 0, ?2, ?3, ?4, ?5, ?6, 1, 'euclidean', '{}', 1.0, 1.0, 2.0)",
        params![
            session,
            iteration,
            waypoint,
            if cup.is_some() { "cup" } else { "joints" },
            cup.map(|p| serde_json::to_string(&p).unwrap()),
            serde_json::to_string(q).unwrap()
        ],
    )
    .unwrap();
}

fn rating(c: &Connection, session: i64, block: i64, iteration: i64, at: &str) {
    c.execute(
        "INSERT INTO ratings (session_id, block, iteration, corrected, planned, created_at)
         VALUES (?1, ?2, ?3, 5, 4, ?4)",
        params![session, block, iteration, at],
    )
    .unwrap();
}

fn statements(c: &Connection, session: i64, block: i64, ratings: &[u8]) {
    for (k, r) in ratings.iter().enumerate() {
        c.execute(
            "INSERT INTO statements (session_id, block, item, statement, rating)
             VALUES (?1, ?2, ?3, 'text', ?4)",
            params![session, block, k as i64 + 1, r],
        )
        .unwrap();
    }
}

/// The export's rows of `measure`: (iteration, value).
fn measure(csv: &str, name: &str) -> Vec<(usize, f64)> {
    let mut reader = csv::Reader::from_reader(csv.as_bytes());
    reader
        .records()
        .map(Result::unwrap)
        .filter(|r| &r[10] == name)
        .map(|r| (r[9].parse().unwrap(), r[11].parse().unwrap()))
        .collect()
}

#[test]
fn durations_drags_and_distances_by_hand() {
    let (_dir, path) = empty_db();
    let c = connect(&path);
    session(&c, 1, "study-wide", "anywhere", "");
    block(&c, 1, 0, "euclidean", "2026-12-01T10:00:00.000Z", false);
    plan(&c, 1, 0, 0, 1.0, "2026-12-01T09:59:00.000Z");
    // Before correction 1: three cup moves at waypoint 5, two at waypoint 7 (a new path),
    // two joint-slider moves at 7 (a new path again).
    preview(&c, 1, 0, 5, Some([0.0, 0.0, 0.0]), &[9.0]);
    preview(&c, 1, 0, 5, Some([0.3, 0.4, 0.0]), &[9.0]);
    preview(&c, 1, 0, 5, Some([0.3, 0.4, 0.12]), &[9.0]);
    preview(&c, 1, 0, 7, Some([1.0, 1.0, 1.0]), &[9.0]);
    preview(&c, 1, 0, 7, Some([1.0, 1.0, 1.25]), &[9.0]);
    preview(&c, 1, 0, 7, None, &[0.0, 0.0, 0.0]);
    preview(&c, 1, 0, 7, None, &[0.3, 0.0, 0.4]);
    correction(&c, 1, 0, 0, "2026-12-01T10:00:12.345Z");
    plan(&c, 1, 0, 1, 0.5, "2026-12-01T10:00:12.345Z");
    rating(&c, 1, 0, 0, "2026-12-01T10:00:20.000Z");
    // The query about correction 1, answered after its ratings.
    c.execute(
        "INSERT INTO queries (session_id, block, iteration, waypoint, candidate_0, candidate_1,
                              norm_0, norm_1, corrected_0, corrected_1, probabilities,
                              reliability, choice, chosen, answered_at)
         VALUES (1, 0, 0, 5, 0, 1, 'euclidean', 'velocity', '{}', '{}', '[0.5, 0.5]', 0.9,
                 0, 'euclidean', '2026-12-01T10:00:25.500Z')",
        [],
    )
    .unwrap();
    // Correction 2, one drag, committed across a minute boundary; not yet rated.
    preview(&c, 1, 1, 3, Some([0.0, 0.0, 0.0]), &[9.0]);
    correction(&c, 1, 0, 1, "2026-12-01T10:01:00.000Z");
    plan(&c, 1, 0, 2, 0.25, "2026-12-01T10:01:00.000Z");
    // A drag after the last correction belongs to no correction.
    preview(&c, 1, 2, 3, Some([5.0, 0.0, 0.0]), &[9.0]);
    drop(c);

    let participants = load(&open_existing(&path).unwrap()).unwrap();
    let mut out = Vec::new();
    write_csv(&participants, &mut out).unwrap();
    let csv = String::from_utf8(out).unwrap();
    // Correction 1: 10:00:00.000 (the part's start) to 10:00:12.345. Correction 2: from the
    // latest of plan 1 (12.345), its ratings (20.000) and the answer (25.500) to 10:01:00.000.
    assert_eq!(
        measure(&csv, "correction_ms"),
        [(1, 12_345.0), (2, 34_500.0)]
    );
    // The rating: 10:00:12.345 to 10:00:20.000; correction 2 has none yet.
    assert_eq!(measure(&csv, "rating_ms"), [(1, 7_655.0)]);
    assert_eq!(measure(&csv, "drags"), [(1, 7.0), (2, 1.0)]);
    // Cup: |(0.3, 0.4, 0)| + 0.12 at waypoint 5, then 0.25 at waypoint 7: 0.87 m.
    let cup = measure(&csv, "drag_distance_m");
    assert_eq!(cup.len(), 2);
    assert!((cup[0].1 - 0.87).abs() < 1e-12, "{cup:?}");
    assert_eq!(cup[1], (2, 0.0));
    // Joints: |(0.3, 0, 0.4)| = 0.5 rad.
    let joints = measure(&csv, "drag_distance_rad");
    assert!((joints[0].1 - 0.5).abs() < 1e-12, "{joints:?}");
    assert_eq!(joints[1], (2, 0.0));
}

/// Deterministic, irregular values (a linear congruential generator).
fn noise(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

/// A study of `per_cell` participants in each scene x instruction cell, half of each cell in
/// each order of the two norms; participant 3 stops after 3 corrections under velocity. The
/// protocol declares statement 3 reverse-keyed. Returns each participant's
/// (scene, costs by norm: plans 0..=5 as shown, statement 3's rating per norm).
type Person = (String, [Vec<f64>; 2], [u8; 2]);

fn study(path: &Path, per_cell: usize) -> Vec<Person> {
    let c = connect(path);
    let norms = ["euclidean", "velocity"];
    let mut seed = 11;
    let mut people = Vec::new();
    let mut id = 0;
    for scene in ["study-conflict", "study-wide"] {
        for instruction in ["anywhere", "largest"] {
            for k in 0..per_cell {
                id += 1;
                session(&c, id, scene, instruction, "[text]\nreverse = [3]\n");
                let mut costs: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
                let mut third = [0u8; 2];
                for (position, n) in [[0, 1], [1, 0]][k % 2].into_iter().enumerate() {
                    let position = position as i64;
                    block(&c, id, position, norms[n], "2026-12-01T10:00:00.000Z", true);
                    let stop = if id == 3 && n == 1 { 3 } else { 5 };
                    for t in 0..=stop {
                        let cost = if t == 0 {
                            1.0
                        } else {
                            0.8f64.powi(t)
                                * (1.0 + 0.3 * n as f64 + 0.2 * f64::from(scene == "study-wide"))
                                + 0.1 * noise(&mut seed)
                        };
                        plan(
                            &c,
                            id,
                            position,
                            i64::from(t),
                            cost,
                            "2026-12-01T10:00:00.000Z",
                        );
                        costs[n].push(cost);
                    }
                    let answers: Vec<u8> =
                        (0..6).map(|_| 1 + (noise(&mut seed) * 7.0) as u8).collect();
                    third[n] = answers[2];
                    statements(&c, id, position, &answers);
                }
                people.push((scene.to_string(), costs, third));
            }
        }
    }
    people
}

fn result<'a>(results: &'a [MeasureResult], name: &str) -> &'a MeasureResult {
    results.iter().find(|r| r.measure.name == name).unwrap()
}

#[test]
fn a_whole_study_analysed() {
    let (_dir, path) = empty_db();
    let people = study(&path, 4);
    let participants = load(&open_existing(&path).unwrap()).unwrap();
    let a = analyze(&participants);
    let cost = result(&a.results, "cost");
    let Outcome::Done { result: table } = &cost.factorial.design else {
        panic!("{:?}", cost.factorial.design)
    };
    // 16 participants in 4 cells: between effects on 16 - 4 = 12 df, time on 5 x 12.
    assert_eq!(table.participants, 16);
    let df = |name: &str| {
        let e = table.effect(name).unwrap();
        (e.df, e.df_error)
    };
    assert_eq!(df("scene"), (1.0, 12.0));
    assert_eq!(df("scene x norm"), (1.0, 12.0));
    assert_eq!(df("time"), (5.0, 60.0));
    assert_eq!(df("scene x instruction x norm x time"), (5.0, 60.0));
    assert_eq!(table.effects.len(), 15);
    // Tukey per scene: each norm's mean over the scene's participants and plans 0..5, the
    // stopped participant's last plan carried forward, computed here from what was written.
    assert_eq!(cost.factorial.tukey.len(), 2);
    for scene in &cost.factorial.tukey {
        let members: Vec<&Person> = people.iter().filter(|p| p.0 == scene.scene).collect();
        assert_eq!(scene.participants, members.len());
        for (n, (name, value)) in scene.means.iter().enumerate() {
            assert_eq!(name, ["euclidean", "velocity"][n]);
            let total: f64 = members
                .iter()
                .map(|p| {
                    let c = &p.1[n];
                    (0..6)
                        .map(|t| *c.get(t).unwrap_or(c.last().unwrap()))
                        .sum::<f64>()
                })
                .sum();
            let by_hand = total / (members.len() * 6) as f64;
            assert!(
                (value - by_hand).abs() < 1e-12,
                "{name}: {value} vs {by_hand}"
            );
        }
        let norm = table.effect("norm").unwrap();
        let mse = norm.ss_error / norm.df_error;
        let c = &scene.comparisons[0];
        let n = (members.len() * 6) as f64;
        let q = (scene.means[1].1 - scene.means[0].1).abs() / (mse / n).sqrt();
        assert!((c.q - q).abs() < 1e-9 * q, "{} vs {q}", c.q);
        assert_eq!(c.df, 12.0);
    }
    // The order term: 8 cells of 2, order x norm on 16 - 8 = 8 df.
    let Outcome::Done { result: order } = &cost.factorial.order else {
        panic!("{:?}", cost.factorial.order)
    };
    let position = order.iter().find(|e| e.name == "order x norm").unwrap();
    assert_eq!((position.df, position.df_error), (1.0, 8.0));
    assert!(order.iter().all(|e| e.between.iter().any(|b| b == "order")));
    // Statement 3 is reverse-keyed: its values are 8 - rating, and it says so.
    let third = result(&a.results, "statement_3");
    assert!(third.reversed && !result(&a.results, "statement_2").reversed);
    let cell = &third.means[&("study-conflict".to_string(), "anywhere".to_string())];
    let by_hand = people[..4]
        .iter()
        .map(|p| 8.0 - f64::from(p.2[0]))
        .sum::<f64>()
        / 4.0;
    assert!((cell["euclidean"].mean - by_hand).abs() < 1e-12);
    let text = a.to_string();
    assert!(
        text.contains("statement_3: agreement with statement 3 [reverse-keyed"),
        "{text}"
    );
    assert!(text.contains("scene x norm"), "{text}");
    assert!(text.contains("Tukey HSD in study-wide"), "{text}");
    assert!(text.contains("order x norm"), "{text}");
    // The JSON carries every effect with its error term.
    let json = a.to_json();
    let effects = &json["results"][0]["factorial"]["design"]["result"]["effects"];
    assert_eq!(effects.as_array().unwrap().len(), 15);
    for key in [
        "ss",
        "df",
        "ss_error",
        "df_error",
        "f",
        "p",
        "partial_eta_squared",
        "error",
    ] {
        assert!(!effects[0][key].is_null(), "{key}: {}", effects[0]);
    }
    let by_name = |name: &str| {
        json["results"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["measure"] == name)
            .unwrap()
            .clone()
    };
    assert_eq!(by_name("statement_3")["reverse_keyed"], true);
    assert_eq!(by_name("statement_2")["reverse_keyed"], false);
}

#[test]
fn a_study_too_small_for_a_design_says_so() {
    let (_dir, path) = empty_db();
    // 8 participants: 2 per cell, so the order's 8 cells have 1 each.
    study(&path, 2);
    let a = analyze(&load(&open_existing(&path).unwrap()).unwrap());
    let cost = result(&a.results, "cost");
    assert!(cost.factorial.design.done().is_some());
    let Outcome::Unsupported { message, .. } = &cost.factorial.order else {
        panic!("{:?}", cost.factorial.order)
    };
    assert!(
        message.contains("has 1 participant(s)") && message.contains("at least 2"),
        "{message}"
    );
    assert!(
        a.to_string()
            .contains("order term: not run: the between-subjects cell")
    );
    let json = a.to_json();
    assert_eq!(
        json["results"][0]["factorial"]["order"]["status"],
        "unsupported"
    );
    assert_eq!(
        json["results"][0]["factorial"]["order"]["why"]["reason"],
        "small_cell"
    );
}
