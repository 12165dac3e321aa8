//! Crashes at random instants (issue 17): `amend sim` killed with SIGKILL at seeded random
//! instants and resumed each time must end with the `results.csv` of an uninterrupted run,
//! byte for byte; `amend studio` killed during a burst of writes must come back with an intact
//! database (`PRAGMA integrity_check`) holding every event a client saw acknowledged.
//!
//! CI runs a few kills of each (`AMEND_CRASH_KILLS`, default 5); docs/RELIABILITY.md records
//! the full campaign (`AMEND_CRASH_KILLS=20`).

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;

mod common;
use common::http::{RunningStudio, create_session, request};

fn kills() -> usize {
    std::env::var("AMEND_CRASH_KILLS")
        .ok()
        .map(|s| s.parse().expect("AMEND_CRASH_KILLS is a count"))
        .unwrap_or(5)
}

fn amend() -> Command {
    Command::new(env!("CARGO_BIN_EXE_amend"))
}

fn sigkill(child: &mut Child) {
    let _ = child.kill();
    let _ = child.wait();
}

const SWEEP: &str = "# The quick profile, smaller: two cells of three environments.
seed = 17
waypoints = 11
iterations = 4
environments = 3
types = [1, 3]
instances = [1]
norms = [\"euclidean\", \"velocity\", \"adaptive\"]
users = [\"largest\"]

[tuning]
environments = 1
beta_min = 1.0
beta_max = 1000.0
beta_count = 4

[planner]
restarts = 1

[study]
norms = [\"euclidean\"]
users = [\"largest\"]
participants = 1
iterations = 2
";

fn sweep(config: &Path, out: &Path, resume: bool) -> Command {
    let mut c = amend();
    c.args(["sim", "--threads", "2", "--config"])
        .arg(config)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    if resume {
        c.arg("--resume");
    }
    c
}

#[test]
fn a_sweep_killed_at_random_instants_resumes_to_the_same_results() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("sweep.toml");
    std::fs::write(&config, SWEEP).unwrap();
    let whole = dir.path().join("whole");
    let started = Instant::now();
    assert!(sweep(&config, &whole, false).status().unwrap().success());
    let duration = started.elapsed().as_secs_f64();
    let expected = std::fs::read(whole.join("results.csv")).unwrap();

    // Kill at instants spread over the whole run's length, seeded; resume after each.
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let killed = dir.path().join("killed");
    let mut landed = 0;
    for k in 0..kills() {
        let at = rng.random_range(0.0..duration);
        let mut child = sweep(&config, &killed, k > 0).spawn().unwrap();
        std::thread::sleep(Duration::from_secs_f64(at));
        if child.try_wait().unwrap().is_none() {
            landed += 1;
        }
        sigkill(&mut child);
    }
    let status = sweep(&config, &killed, true).status().unwrap();
    assert!(status.success(), "the last resume failed: {status}");
    let got = std::fs::read(killed.join("results.csv")).unwrap();
    assert!(
        got == expected,
        "the resumed results.csv differs from the uninterrupted one"
    );
    eprintln!(
        "sweep campaign: {} kills ({landed} during the run) over a {duration:.2} s run; results.csv identical ({} bytes)",
        kills(),
        expected.len()
    );
}

#[derive(Default)]
struct Acknowledged {
    previews: Vec<i64>,
    corrections: Vec<(String, usize)>,
}

/// Drags and corrects in `token`'s session until the server stops answering.
fn write_until_gone(port: u16, token: &str, ack: &mut Acknowledged) {
    let at = |what: &str| format!("/api/sessions/{token}/{what}");
    let Ok((200, view)) = request(port, "GET", &format!("/api/sessions/{token}"), None) else {
        return;
    };
    let plan: Vec<Vec<f64>> = serde_json::from_value(view["plan"]["waypoints"].clone()).unwrap();
    let mut iteration = view["iteration"].as_u64().unwrap() as usize;
    for k in 0.. {
        let waypoint = 1 + k % (plan.len() - 2);
        let mut q = plan[waypoint].clone();
        q[1] += 0.03 * (1 + k % 3) as f64;
        let drag = json!({"waypoint": waypoint, "q": q, "norm": "velocity"});
        match request(port, "POST", &at("drag"), Some(&drag)) {
            Ok((200, answer)) => ack.previews.push(answer["preview"].as_i64().unwrap()),
            Ok((status, answer)) => panic!("drag answered {status}: {}", answer["error"]),
            Err(_) => return,
        }
        let correct = json!({"waypoint": waypoint, "q": q, "norm": "velocity"});
        match request(port, "POST", &at("correct"), Some(&correct)) {
            Ok((200, _)) => {
                ack.corrections.push((token.to_string(), iteration));
                iteration += 1;
            }
            Ok((status, answer)) => panic!("correct answered {status}: {}", answer["error"]),
            Err(_) => return,
        }
    }
}

#[test]
fn the_studio_killed_during_writes_keeps_everything_it_acknowledged() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("studio.sqlite");
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut ack = Acknowledged::default();
    let mut tokens: Vec<String> = Vec::new();
    for _ in 0..kills() {
        let mut server = RunningStudio::start(&db);
        let port = server.port;
        // A new session each round, and the previous one resumed.
        tokens.push(create_session(port, &json!({"mode": "explore"})));
        let writing: Vec<String> = tokens.iter().rev().take(2).cloned().collect();
        let delay = rng.random_range(0.2..1.5);
        let handles: Vec<_> = writing
            .into_iter()
            .map(|token| {
                std::thread::spawn(move || {
                    let mut ack = Acknowledged::default();
                    write_until_gone(port, &token, &mut ack);
                    ack
                })
            })
            .collect();
        std::thread::sleep(Duration::from_secs_f64(delay));
        server.kill();
        for h in handles {
            let got = h.join().unwrap();
            ack.previews.extend(got.previews);
            ack.corrections.extend(got.corrections);
        }
    }
    let conn = rusqlite::Connection::open(&db).unwrap();
    let integrity: String = conn
        .query_row("PRAGMA integrity_check", [], |r| r.get(0))
        .unwrap();
    assert_eq!(integrity, "ok");
    let mut missing = 0;
    for id in &ack.previews {
        let n: i64 = conn
            .query_row("SELECT count(*) FROM previews WHERE id = ?1", [id], |r| {
                r.get(0)
            })
            .unwrap();
        missing += usize::from(n != 1);
    }
    for (token, iteration) in &ack.corrections {
        let n: i64 = conn
            .query_row(
                "SELECT count(*) FROM corrections c JOIN sessions s ON s.id = c.session_id
                 WHERE s.token = ?1 AND c.iteration = ?2",
                rusqlite::params![token, *iteration as i64],
                |r| r.get(0),
            )
            .unwrap();
        missing += usize::from(n != 1);
    }
    assert_eq!(missing, 0, "acknowledged events missing from the database");
    assert!(
        !ack.corrections.is_empty(),
        "no correction was acknowledged"
    );
    // The database still opens in the studio, and every session resumes.
    let server = RunningStudio::start(&db);
    for token in &tokens {
        let (status, _) =
            request(server.port, "GET", &format!("/api/sessions/{token}"), None).unwrap();
        assert_eq!(status, 200, "session {token} does not resume");
    }
    drop(server);
    eprintln!(
        "studio campaign: {} kills; {} previews and {} corrections acknowledged, all in the database; integrity ok",
        kills(),
        ack.previews.len(),
        ack.corrections.len()
    );
}
