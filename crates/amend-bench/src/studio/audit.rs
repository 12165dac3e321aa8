//! Lost events: what the server acknowledged to a participant, looked up in the database after
//! the server has stopped.
//!
//! An event is acknowledged when the server answered its request with success: the session
//! (201), a drag's preview (its row id), a correction (the view after it), an answer to a query
//! and a posted latency (204). Each must then be in SQLite as the studio documents it
//! (docs/STUDIO.md, "The database"): the session's row by its token; the preview's row by its id,
//! for that session, waypoint and iteration; the correction in `corrections` at its iteration,
//! with its waypoint, norm and configuration; the answer's choice in `queries`; and at least as
//! many `timings` rows as latencies acknowledged. Whatever is missing or differs is lost.

use std::path::Path;

use anyhow::{Context, Result};
use rusqlite::{Connection, OpenFlags, OptionalExtension, params};
use serde::Serialize;

/// A correction's configuration as stored may differ from the one sent by JSON's float parsing
/// (serde_json's default parser is within an ulp or so), never by more.
const SAME_Q: f64 = 1e-12;

/// What the server acknowledged in one session.
#[derive(Debug, Clone)]
pub struct SessionAcks {
    pub token: String,
    previews: Vec<(i64, usize, usize)>,
    corrections: Vec<Correction>,
    answers: Vec<(usize, u8)>,
    pub timings: usize,
}

#[derive(Debug, Clone)]
struct Correction {
    iteration: usize,
    waypoint: usize,
    q: Vec<f64>,
    norm: String,
}

impl SessionAcks {
    pub fn new(token: String) -> Self {
        SessionAcks {
            token,
            previews: Vec::new(),
            corrections: Vec::new(),
            answers: Vec::new(),
            timings: 0,
        }
    }

    /// A drag answered with preview `id`, at `waypoint`, while the plan was `iteration`.
    pub fn preview(&mut self, id: i64, waypoint: usize, iteration: usize) {
        self.previews.push((id, waypoint, iteration));
    }

    /// A correction of the plan `iteration` (it made plan `iteration + 1`).
    pub fn correction(&mut self, iteration: usize, waypoint: usize, q: &[f64], norm: &str) {
        self.corrections.push(Correction {
            iteration,
            waypoint,
            q: q.to_vec(),
            norm: norm.to_string(),
        });
    }

    /// The answer `choice` to the query about the correction of plan `iteration`.
    pub fn answer(&mut self, iteration: usize, choice: u8) {
        self.answers.push((iteration, choice));
    }
}

/// Counts per kind of event.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Events {
    pub sessions: usize,
    pub previews: usize,
    pub corrections: usize,
    pub answers: usize,
    pub timings: usize,
}

impl Events {
    pub fn total(&self) -> usize {
        self.sessions + self.previews + self.corrections + self.answers + self.timings
    }

    fn of(acks: &[SessionAcks]) -> Self {
        let mut e = Events {
            sessions: acks.len(),
            ..Events::default()
        };
        for a in acks {
            e.previews += a.previews.len();
            e.corrections += a.corrections.len();
            e.answers += a.answers.len();
            e.timings += a.timings;
        }
        e
    }
}

impl std::ops::AddAssign for Events {
    fn add_assign(&mut self, other: Events) {
        self.sessions += other.sessions;
        self.previews += other.previews;
        self.corrections += other.corrections;
        self.answers += other.answers;
        self.timings += other.timings;
    }
}

/// The audit's outcome: what was acknowledged, and what of it the database lacks.
#[derive(Debug, Clone, Serialize)]
pub struct Audit {
    pub acknowledged: Events,
    pub lost: Events,
}

/// Looks every acknowledged event up in the database at `db` (opened read-only).
pub fn check(db: &Path, acks: &[SessionAcks]) -> Result<Audit> {
    let conn = Connection::open_with_flags(db, OpenFlags::SQLITE_OPEN_READ_ONLY)
        .with_context(|| format!("cannot open {} to check it", db.display()))?;
    let mut lost = Events::default();
    for session in acks {
        let id: Option<i64> = conn
            .query_row(
                "SELECT id FROM sessions WHERE token = ?1",
                [&session.token],
                |r| r.get(0),
            )
            .optional()?;
        let Some(id) = id else {
            // Nothing of a session missing from the database is there.
            lost += Events::of(std::slice::from_ref(session));
            continue;
        };
        lost.previews += lost_previews(&conn, id, &session.previews)?;
        lost.corrections += lost_corrections(&conn, id, &session.corrections)?;
        lost.answers += lost_answers(&conn, id, &session.answers)?;
        let timings: usize = conn.query_row(
            "SELECT COUNT(*) FROM timings WHERE session_id = ?1",
            [id],
            |r| r.get(0),
        )?;
        lost.timings += session.timings.saturating_sub(timings);
    }
    Ok(Audit {
        acknowledged: Events::of(acks),
        lost,
    })
}

fn lost_previews(
    conn: &Connection,
    session: i64,
    previews: &[(i64, usize, usize)],
) -> Result<usize> {
    let mut find = conn.prepare_cached(
        "SELECT session_id, waypoint, iteration FROM previews WHERE id = ?1 AND block = 0",
    )?;
    let mut lost = 0;
    for &(id, waypoint, iteration) in previews {
        let row: Option<(i64, usize, usize)> = find
            .query_row([id], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
            .optional()?;
        if row != Some((session, waypoint, iteration)) {
            lost += 1;
        }
    }
    Ok(lost)
}

fn lost_corrections(conn: &Connection, session: i64, corrections: &[Correction]) -> Result<usize> {
    let mut find = conn.prepare_cached(
        "SELECT waypoint, q, norm FROM corrections WHERE session_id = ?1 AND block = 0 AND iteration = ?2",
    )?;
    let mut lost = 0;
    for c in corrections {
        let row: Option<(usize, String, String)> = find
            .query_row(params![session, c.iteration], |r| {
                Ok((r.get(0)?, r.get(1)?, r.get(2)?))
            })
            .optional()?;
        let same = row.is_some_and(|(waypoint, q, norm)| {
            let q: Vec<f64> = serde_json::from_str(&q).unwrap_or_default();
            waypoint == c.waypoint
                && norm == c.norm
                && q.len() == c.q.len()
                && q.iter()
                    .zip(&c.q)
                    .all(|(a, b)| (a - b).abs() <= SAME_Q * b.abs().max(1.0))
        });
        if !same {
            lost += 1;
        }
    }
    Ok(lost)
}

fn lost_answers(conn: &Connection, session: i64, answers: &[(usize, u8)]) -> Result<usize> {
    let mut find = conn.prepare_cached(
        "SELECT choice FROM queries WHERE session_id = ?1 AND block = 0 AND iteration = ?2",
    )?;
    let mut lost = 0;
    for &(iteration, choice) in answers {
        let stored: Option<Option<u8>> = find
            .query_row(params![session, iteration], |r| r.get(0))
            .optional()?;
        if stored != Some(Some(choice)) {
            lost += 1;
        }
    }
    Ok(lost)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A database in the studio's schema with one session ("t1"): preview 10 at waypoint 5,
    /// the correction of plan 0 at waypoint 5, its query answered 1, and two timings.
    fn database(dir: &Path) -> std::path::PathBuf {
        let path = dir.join("studio.sqlite");
        let conn = Connection::open(&path).unwrap();
        conn.execute_batch(amend_study::store::SCHEMA).unwrap();
        for (_, migration) in amend_study::store::MIGRATIONS {
            conn.execute_batch(migration).unwrap();
        }
        conn.execute_batch(
            r#"
            INSERT INTO sessions (id, token, mode, protocol, protocol_toml, scene, scene_toml, waypoints, features)
                VALUES (1, 't1', 'explore', 'paper', '', 'study-wide', '', 21, '[]');
            INSERT INTO previews (id, session_id, block, iteration, waypoint, source, q, orientation_kept, norm, corrected, ik_ms, extrapolate_ms, total_ms)
                VALUES (10, 1, 0, 0, 5, 'cup', '[0.1,0.2]', 1, 'velocity', '{}', 0, 0, 0);
            INSERT INTO corrections (session_id, block, iteration, waypoint, q, norm, beta, corrected, phi_planned, phi_corrected, weights_before, weights_after)
                VALUES (1, 0, 0, 5, '[0.1,0.2]', 'velocity', 100, '{}', '[]', '[]', '[]', '[]');
            INSERT INTO queries (session_id, block, iteration, waypoint, candidate_0, candidate_1, norm_0, norm_1, corrected_0, corrected_1, probabilities, reliability, choice)
                VALUES (1, 0, 0, 5, 0, 1, 'euclidean', 'velocity', '{}', '{}', '[0.5,0.5]', 0.9, 1);
            INSERT INTO timings (session_id, kind, ms) VALUES (1, 'drag', 1.0), (1, 'commit', 2.0);
            "#,
        )
        .unwrap();
        path
    }

    #[test]
    fn what_the_database_lacks_or_holds_otherwise_is_lost() {
        let dir = tempfile::tempdir().unwrap();
        let db = database(dir.path());

        let mut found = SessionAcks::new("t1".into());
        found.preview(10, 5, 0);
        found.correction(0, 5, &[0.1, 0.2], "velocity");
        found.answer(0, 1);
        found.timings = 2;
        let audit = check(&db, std::slice::from_ref(&found)).unwrap();
        assert_eq!(audit.lost.total(), 0, "{:?}", audit.lost);
        assert_eq!(audit.acknowledged.total(), 1 + 1 + 1 + 1 + 2);

        let mut wrong = found.clone();
        wrong.preview(11, 5, 0); // no such row
        wrong.preview(10, 6, 0); // another waypoint
        wrong.correction(0, 5, &[0.1, 0.3], "velocity"); // another configuration
        wrong.correction(1, 5, &[0.1, 0.2], "velocity"); // no such iteration
        wrong.answer(0, 0); // the other choice
        wrong.timings = 3;
        let mut missing = SessionAcks::new("t2".into());
        missing.preview(12, 3, 0);
        missing.timings = 1;
        let audit = check(&db, &[wrong, missing]).unwrap();
        let lost = audit.lost;
        assert_eq!(
            (
                lost.sessions,
                lost.previews,
                lost.corrections,
                lost.answers,
                lost.timings
            ),
            (1, 3, 2, 1, 2)
        );
    }
}
