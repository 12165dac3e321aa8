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
        rows.iter().any(|r| r.ends_with(",correction_ms,30000")),
        "{rows:?}"
    );
    assert!(rows.iter().any(|r| r.ends_with(",drags,2")), "{rows:?}");
    assert!(
        rows.iter().any(|r| r.ends_with(",drag_distance_m,0.1")),
        "{rows:?}"
    );
    assert!(
        rows.iter().any(|r| r.ends_with(",drag_distance_rad,0")),
        "{rows:?}"
    );
}
