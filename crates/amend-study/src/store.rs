//! The study database: every event of every session, written to SQLite as it happens.
//!
//! The database runs in WAL mode with `synchronous = NORMAL`: a transaction is in the log file
//! when its commit returns, so a killed server loses nothing it committed (an operating-system
//! crash or power loss may lose the last few). Each user action is one transaction (a
//! correction and the plan it led to commit together), so a session always resumes from a
//! consistent state. The schema is [`SCHEMA`] (version 1) followed by [`MIGRATIONS`], and is
//! documented in docs/STUDIO.md: a new database runs them all, an older one the migrations it
//! lacks, in one transaction, when the studio opens it. What the experimenter's view reads and
//! writes (progress, voids, notes) is in `store/experimenter.rs`.

use std::path::Path;

use amend_core::Trajectory;
use rusqlite::{Connection, OptionalExtension, Transaction, params};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::checkpoint::{self, Checkpointer, WRITER_PAGES};
use crate::error::{Result, StudyError};
use amend_learn::Score as PlanScore;

mod experimenter;
mod intake;
pub use experimenter::{Event, LatestDrag, Note, NoteKind, Progress, StudySession, Voided};
pub use intake::StoredIntake;

/// The schema version this build writes (`PRAGMA user_version`).
pub const SCHEMA_VERSION: i64 = 5;

/// The migrations from version 1: `(version, SQL)`, each taking the schema from the version
/// before to this one.
///
/// Version 2, the adaptive interpretation: the belief after each correction (`corrections`
/// `candidates` and `probabilities`, NULL under a fixed norm) and the active queries
/// ("which one did you mean?") with their answers (`queries`).
///
/// Version 3, the experimenter's view: a session may be voided (`sessions` `voided_at` and
/// `void_reason`; a voided session stays in the database but counts in neither the balance
/// nor the analysis), and every session has notes (`notes`, append-only: triggers refuse
/// changing or deleting one), the voids and restorations among them. The case-insensitive
/// index on participant labels ([`CASE_INSENSITIVE_LABELS`]) is added by the migration beside
/// it, when no two labels already differ only in case.
///
/// Version 4, a participant's whole session: the consent acknowledged and the demographics
/// answered before the first part (`intake`, one row per session: the consent text as shown,
/// NULL if the protocol asked none, and the answers as a JSON object by question id).
///
/// Version 5, the practice round and what the page presented: a block may be the practice
/// round (`blocks` `practice` = 1, left out of the export and the analysis) on a scene of its
/// own (`scene`, `scene_toml`; NULL: the session's scene), and a timing the page measured may
/// name the preview it drew (`timings` `preview_id`) and when the browser presented that frame
/// (`presented_ms`: from the same start to the next animation frame after the drawn one).
pub const MIGRATIONS: [(i64, &str); 4] = [
    (
        2,
        r#"
ALTER TABLE corrections ADD COLUMN candidates TEXT;
ALTER TABLE corrections ADD COLUMN probabilities TEXT;

CREATE TABLE queries (
    session_id          INTEGER NOT NULL REFERENCES sessions (id),
    block               INTEGER NOT NULL,
    iteration           INTEGER NOT NULL,
    waypoint            INTEGER NOT NULL,
    candidate_0         INTEGER NOT NULL,
    candidate_1         INTEGER NOT NULL,
    norm_0              TEXT NOT NULL,
    norm_1              TEXT NOT NULL,
    corrected_0         TEXT NOT NULL,
    corrected_1         TEXT NOT NULL,
    probabilities       TEXT NOT NULL,
    reliability         REAL NOT NULL,
    choice              INTEGER CHECK (choice IN (0, 1)),
    chosen              TEXT,
    probabilities_after TEXT,
    created_at          TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    answered_at         TEXT,
    PRIMARY KEY (session_id, block, iteration)
);
"#,
    ),
    (
        3,
        r#"
ALTER TABLE sessions ADD COLUMN voided_at TEXT;
ALTER TABLE sessions ADD COLUMN void_reason TEXT;

CREATE TABLE notes (
    id         INTEGER PRIMARY KEY,
    session_id INTEGER NOT NULL REFERENCES sessions (id),
    kind       TEXT NOT NULL CHECK (kind IN ('note', 'void', 'restore')),
    text       TEXT NOT NULL,
    created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE TRIGGER notes_are_not_changed BEFORE UPDATE ON notes
    BEGIN SELECT RAISE(ABORT, 'notes are append-only: add a new note instead'); END;
CREATE TRIGGER notes_are_not_deleted BEFORE DELETE ON notes
    BEGIN SELECT RAISE(ABORT, 'notes are append-only: they are never deleted'); END;
"#,
    ),
    (
        4,
        r#"
CREATE TABLE intake (
    session_id INTEGER PRIMARY KEY REFERENCES sessions (id),
    consent    TEXT,
    answers    TEXT NOT NULL,
    created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
"#,
    ),
    (
        5,
        r#"
ALTER TABLE blocks ADD COLUMN practice INTEGER NOT NULL DEFAULT 0 CHECK (practice IN (0, 1));
ALTER TABLE blocks ADD COLUMN scene TEXT;
ALTER TABLE blocks ADD COLUMN scene_toml TEXT;
ALTER TABLE timings ADD COLUMN preview_id INTEGER;
ALTER TABLE timings ADD COLUMN presented_ms REAL;
"#,
    ),
];

/// The index that makes "P10" and "p10" one participant (SQLite's NOCASE folds ASCII letters,
/// and labels are ASCII). Created by the migration to version 3 unless the database already
/// holds two labels of one study that differ only in case: those stay as they are (both
/// sessions are data), the exact-case index `sessions_participant` keeps guarding them, and
/// the studio refuses every new clash itself ([`Store::participant_session`]); the
/// experimenter's view lists them ([`Store::label_clashes`]).
pub const CASE_INSENSITIVE_LABELS: &str = "CREATE UNIQUE INDEX sessions_participant_nocase
    ON sessions (protocol, participant COLLATE NOCASE) WHERE mode = 'study';";

/// The tables of version 1 (see [`MIGRATIONS`] for what later versions add). Times are UTC, ISO 8601 with milliseconds. JSON columns hold arrays of numbers
/// or trajectories `{"waypoints": [[...], ...]}`; weights and features are in the order of the
/// session's `features`.
pub const SCHEMA: &str = r#"
CREATE TABLE sessions (
    id            INTEGER PRIMARY KEY,
    token         TEXT NOT NULL UNIQUE,
    mode          TEXT NOT NULL CHECK (mode IN ('explore', 'study')),
    participant   TEXT,
    protocol      TEXT NOT NULL,
    protocol_toml TEXT NOT NULL,
    scene         TEXT NOT NULL,
    scene_toml    TEXT NOT NULL,
    instruction   TEXT,
    cell          INTEGER,
    waypoints     INTEGER NOT NULL,
    features      TEXT NOT NULL,
    truth         TEXT,
    goal          TEXT,
    created_at    TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    finished_at   TEXT
);
CREATE UNIQUE INDEX sessions_participant ON sessions (protocol, participant)
    WHERE mode = 'study';

CREATE TABLE blocks (
    session_id  INTEGER NOT NULL REFERENCES sessions (id),
    position    INTEGER NOT NULL,
    norm        TEXT NOT NULL,
    label       TEXT NOT NULL,
    beta        REAL NOT NULL,
    started_at  TEXT,
    stopped_at  TEXT,
    stop_reason TEXT CHECK (stop_reason IN ('right-now', 'limit')),
    finished_at TEXT,
    PRIMARY KEY (session_id, position)
);

CREATE TABLE plans (
    session_id      INTEGER NOT NULL REFERENCES sessions (id),
    block           INTEGER NOT NULL,
    iteration       INTEGER NOT NULL,
    weights         TEXT NOT NULL,
    trajectory      TEXT NOT NULL,
    success         INTEGER NOT NULL,
    status          TEXT NOT NULL,
    true_cost       REAL,
    normalized_cost REAL,
    weight_error    REAL,
    plan_ms         REAL NOT NULL,
    created_at      TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    PRIMARY KEY (session_id, block, iteration)
);

CREATE TABLE previews (
    id               INTEGER PRIMARY KEY,
    session_id       INTEGER NOT NULL REFERENCES sessions (id),
    block            INTEGER NOT NULL,
    iteration        INTEGER NOT NULL,
    waypoint         INTEGER NOT NULL,
    source           TEXT NOT NULL CHECK (source IN ('cup', 'joints')),
    cup              TEXT,
    q                TEXT NOT NULL,
    orientation_kept INTEGER NOT NULL,
    norm             TEXT NOT NULL,
    corrected        TEXT NOT NULL,
    ik_ms            REAL NOT NULL,
    extrapolate_ms   REAL NOT NULL,
    total_ms         REAL NOT NULL,
    created_at       TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);

CREATE TABLE corrections (
    session_id     INTEGER NOT NULL REFERENCES sessions (id),
    block          INTEGER NOT NULL,
    iteration      INTEGER NOT NULL,
    waypoint       INTEGER NOT NULL,
    q              TEXT NOT NULL,
    norm           TEXT NOT NULL,
    beta           REAL NOT NULL,
    corrected      TEXT NOT NULL,
    phi_planned    TEXT NOT NULL,
    phi_corrected  TEXT NOT NULL,
    weights_before TEXT NOT NULL,
    weights_after  TEXT NOT NULL,
    created_at     TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    PRIMARY KEY (session_id, block, iteration)
);

CREATE TABLE ratings (
    session_id INTEGER NOT NULL REFERENCES sessions (id),
    block      INTEGER NOT NULL,
    iteration  INTEGER NOT NULL,
    corrected  INTEGER NOT NULL,
    planned    INTEGER NOT NULL,
    created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    PRIMARY KEY (session_id, block, iteration)
);

CREATE TABLE statements (
    session_id INTEGER NOT NULL REFERENCES sessions (id),
    block      INTEGER NOT NULL,
    item       INTEGER NOT NULL,
    statement  TEXT NOT NULL,
    rating     INTEGER NOT NULL,
    created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    PRIMARY KEY (session_id, block, item)
);

CREATE TABLE timings (
    id         INTEGER PRIMARY KEY,
    session_id INTEGER NOT NULL REFERENCES sessions (id),
    kind       TEXT NOT NULL CHECK (kind IN ('drag', 'commit')),
    ms         REAL NOT NULL,
    created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
"#;

/// A new session's row and its blocks.
#[derive(Debug, Clone)]
pub struct NewSession<'a> {
    /// The session's URL token.
    pub token: &'a str,
    /// "explore" or "study".
    pub mode: &'a str,
    /// The participant's label (study only).
    pub participant: Option<&'a str>,
    /// The protocol's name and its TOML.
    pub protocol: (&'a str, &'a str),
    /// The scene's name and its TOML.
    pub scene: (&'a str, &'a str),
    /// The location instruction and the assignment cell (study only).
    pub condition: Option<(&'a str, usize)>,
    /// Waypoints per trajectory.
    pub waypoints: usize,
    /// The learned features' names.
    pub features: &'a [String],
    /// The true weights, if the scene has them.
    pub truth: Option<&'a [f64]>,
    /// The goal trajectory, if any.
    pub goal: Option<&'a Trajectory>,
    /// The blocks, in order.
    pub blocks: Vec<NewBlock<'a>>,
}

/// A new session's block.
#[derive(Debug, Clone)]
pub struct NewBlock<'a> {
    /// The norm's name.
    pub norm: &'a str,
    /// The participant-facing label.
    pub label: &'a str,
    /// beta.
    pub beta: f64,
    /// For the practice round, its scene's name and TOML (None: a part of the study, on the
    /// session's scene).
    pub practice: Option<(&'a str, &'a str)>,
}

/// A timing the page measured.
#[derive(Debug, Clone, Copy)]
pub struct TimingRow {
    /// "drag" or "commit".
    pub kind: &'static str,
    /// From the move (or Correct) to the frame drawn, ms.
    pub ms: f64,
    /// From the same start to the browser's next animation frame after it, ms.
    pub presented_ms: Option<f64>,
    /// The preview drawn (drags).
    pub preview: Option<i64>,
}

/// A plan to record.
#[derive(Debug, Clone)]
pub struct PlanRow<'a> {
    /// The block's position.
    pub block: usize,
    /// The iteration (0 = planned with w_0 = 0).
    pub iteration: usize,
    /// The weights planned with.
    pub weights: &'a [f64],
    /// The plan.
    pub trajectory: &'a Trajectory,
    /// How the planner ended (stored as its success and its stable name).
    pub status: &'a amend_plan::Status,
    /// Its true cost, if known.
    pub score: Option<PlanScore>,
    /// Planning time, ms.
    pub ms: f64,
}

/// An extrapolation shown while dragging.
#[derive(Debug, Clone)]
pub struct PreviewRow<'a> {
    /// The block's position.
    pub block: usize,
    /// The iteration of the plan being corrected.
    pub iteration: usize,
    /// The corrected waypoint.
    pub waypoint: usize,
    /// The cup target, when the cup was dragged (None for joint sliders).
    pub cup: Option<[f64; 3]>,
    /// The corrected configuration.
    pub q: &'a [f64],
    /// Whether IK kept the cup's orientation.
    pub orientation_kept: bool,
    /// The norm's name.
    pub norm: &'a str,
    /// The extrapolated trajectory.
    pub corrected: &'a Trajectory,
    /// IK time, ms.
    pub ik_ms: f64,
    /// Extrapolation time, ms.
    pub extrapolate_ms: f64,
    /// The request's whole server time before this write, ms.
    pub total_ms: f64,
}

/// A committed correction.
#[derive(Debug, Clone)]
pub struct CorrectionRow<'a> {
    /// The block's position.
    pub block: usize,
    /// The iteration of the plan corrected (the new plan is iteration + 1).
    pub iteration: usize,
    /// The corrected waypoint.
    pub waypoint: usize,
    /// Its corrected configuration.
    pub q: &'a [f64],
    /// The norm's name and beta.
    pub norm: (&'a str, f64),
    /// The extrapolated trajectory xibar.
    pub corrected: &'a Trajectory,
    /// phi(xi) and phi(xibar).
    pub phi: (&'a [f64], &'a [f64]),
    /// The weights before and after the update.
    pub weights: (&'a [f64], &'a [f64]),
    /// Under an adaptive norm, the belief after the correction: the candidates' labels and
    /// their probabilities.
    pub belief: Option<(&'a [String], &'a [f64])>,
}

/// A query put to the person after a correction: which of two candidates' extrapolations of
/// it they meant. Its block and iteration are the correction's.
#[derive(Debug, Clone)]
pub struct QueryRow<'a> {
    /// The corrected waypoint.
    pub waypoint: usize,
    /// The candidates shown as option 0 and option 1, as indices into the belief's.
    pub candidates: [usize; 2],
    /// Their labels.
    pub norms: [&'a str; 2],
    /// Their extrapolations of the correction, as shown.
    pub corrected: [&'a Trajectory; 2],
    /// The belief when asked (after the correction).
    pub probabilities: &'a [f64],
    /// How often an answer is taken to name the interpretation meant.
    pub reliability: f64,
}

/// A query as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredQuery {
    /// The iteration of the correction it asks about.
    pub iteration: usize,
    /// The corrected waypoint.
    pub waypoint: usize,
    /// The candidates shown as option 0 and option 1 (indices into the belief's).
    pub candidates: [usize; 2],
    /// Their labels.
    pub norms: [String; 2],
    /// Their extrapolations, as shown.
    pub corrected: [Trajectory; 2],
    /// The belief when asked.
    pub probabilities: Vec<f64>,
    /// The reliability its answer is taken with.
    pub reliability: f64,
    /// The option chosen (0 or 1), once answered.
    pub choice: Option<u8>,
    /// The belief after the answer, once answered.
    pub probabilities_after: Option<Vec<f64>>,
}

/// A session as stored.
#[derive(Debug, Clone)]
pub struct StoredSession {
    /// Its row id.
    pub id: i64,
    /// Its token.
    pub token: String,
    /// "explore" or "study".
    pub mode: String,
    /// The participant.
    pub participant: Option<String>,
    /// The protocol's TOML.
    pub protocol_toml: String,
    /// The scene's name and TOML.
    pub scene: (String, String),
    /// The location instruction (study).
    pub instruction: Option<String>,
    /// Waypoints per trajectory.
    pub waypoints: usize,
    /// Its blocks, in order.
    pub blocks: Vec<StoredBlock>,
}

/// A block as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredBlock {
    /// The norm's name.
    pub norm: String,
    /// The participant-facing label.
    pub label: String,
    /// beta.
    pub beta: f64,
    /// Whether the participant has left the goal display.
    pub started: bool,
    /// Whether corrections have ended.
    pub stopped: bool,
    /// Whether its statements are in.
    pub finished: bool,
    /// For the practice round, its scene's name and TOML.
    pub practice: Option<(String, String)>,
}

/// A stored plan.
#[derive(Debug, Clone)]
pub struct StoredPlan {
    /// Its iteration.
    pub iteration: usize,
    /// The weights planned with.
    pub weights: Vec<f64>,
    /// The plan.
    pub trajectory: Trajectory,
}

/// A stored correction, as the learner observed it.
#[derive(Debug, Clone)]
pub struct StoredObservation {
    /// Its iteration.
    pub iteration: usize,
    /// The norm's name it was extrapolated under.
    pub norm: String,
    /// The rate it was learned at.
    pub beta: f64,
    /// phi of the plan it corrected.
    pub phi: Vec<f64>,
    /// phi of the extrapolated trajectory.
    pub phi_corrected: Vec<f64>,
    /// The weights after it.
    pub weights_after: Vec<f64>,
    /// The plan it corrected.
    pub plan: Trajectory,
    /// The corrected waypoint and its configuration.
    pub correction: amend_core::Correction,
    /// The extrapolated trajectory.
    pub corrected: Trajectory,
    /// Under an adaptive norm, the belief's candidates and probabilities after it.
    pub belief: Option<(Vec<String>, Vec<f64>)>,
    /// The query asked after it, if one was.
    pub query: Option<StoredQuery>,
}

/// One line of the session list.
#[derive(Debug, Clone, Serialize)]
pub struct SessionSummary {
    /// The token.
    pub token: String,
    /// "explore" or "study".
    pub mode: String,
    /// The participant.
    pub participant: Option<String>,
    /// When it started.
    pub created_at: String,
    /// Whether it is finished.
    pub finished: bool,
}

/// A participant label already in use: the session that has it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TakenLabel {
    /// The session's token.
    pub token: String,
    /// The label as it was stored (its case may differ from the one asked about).
    pub label: String,
    /// Whether that session is voided.
    pub voided: bool,
}

/// The database.
pub struct Store {
    conn: Connection,
    /// Checkpoints the log beside `conn`; dropped after it.
    _checkpointer: Checkpointer,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Store").finish_non_exhaustive()
    }
}

pub(crate) fn to_json<T: Serialize + ?Sized>(value: &T) -> String {
    serde_json::to_string(value).expect("numbers and trajectories serialise")
}

pub(crate) fn from_json<T: DeserializeOwned>(text: &str, what: &str) -> Result<T> {
    serde_json::from_str(text).map_err(|e| StudyError::Corrupt(format!("{what}: {e}")))
}

/// Opens `path` (creating it if absent) with the studio's settings and checks the schema.
pub fn open_connection(path: &Path) -> Result<Connection> {
    let context = || format!("{}", path.display());
    let conn = Connection::open(path).map_err(StudyError::db(format!("open {}", context())))?;
    conn.busy_timeout(std::time::Duration::from_secs(5))
        .map_err(StudyError::db("set busy timeout"))?;
    let mode: String = conn
        .pragma_update_and_check(None, "journal_mode", "WAL", |row| row.get(0))
        .map_err(StudyError::db(format!("switch {} to WAL", context())))?;
    if !mode.eq_ignore_ascii_case("wal") {
        return Err(StudyError::Corrupt(format!(
            "{} did not switch to WAL mode (journal mode {mode})",
            context()
        )));
    }
    conn.pragma_update(None, "synchronous", "NORMAL")
        .map_err(StudyError::db("set synchronous"))?;
    conn.pragma_update(None, "foreign_keys", "ON")
        .map_err(StudyError::db("enable foreign keys"))?;
    let version: i64 = conn
        .pragma_query_value(None, "user_version", |row| row.get(0))
        .map_err(StudyError::db("read the schema version"))?;
    match version {
        0 => {
            let tables: i64 = conn
                .query_row("SELECT count(*) FROM sqlite_master", [], |r| r.get(0))
                .map_err(StudyError::db("inspect the schema"))?;
            if tables > 0 {
                return Err(StudyError::Corrupt(format!(
                    "{} holds {tables} tables of something else (no studio schema version); use another --db file",
                    context()
                )));
            }
            migrate(&conn, SCHEMA, 1).map_err(StudyError::db("create the schema"))?;
        }
        SCHEMA_VERSION => {}
        older @ 1..SCHEMA_VERSION => {
            migrate(&conn, "", older).map_err(StudyError::db(format!(
                "migrate {} from schema version {older} to {SCHEMA_VERSION}",
                context()
            )))?;
        }
        other => {
            return Err(StudyError::Corrupt(format!(
                "{} has schema version {other}, this studio reads version {SCHEMA_VERSION}",
                context()
            )));
        }
    }
    Ok(conn)
}

/// Runs `first` (the version-1 schema for a new database, else nothing) and every migration
/// past `from`, then sets the version, in one transaction: a failure leaves the file as it was.
/// Going past version 2 it adds [`CASE_INSENSITIVE_LABELS`] unless labels already clash.
fn migrate(conn: &Connection, first: &str, from: i64) -> rusqlite::Result<()> {
    let mut script = format!("BEGIN; {first}");
    for (version, sql) in MIGRATIONS {
        if version > from {
            script.push_str(sql);
        }
    }
    let result = conn.execute_batch(&script).and_then(|()| {
        if from < 3 && label_clashes(conn)?.is_empty() {
            conn.execute_batch(CASE_INSENSITIVE_LABELS)?;
        }
        conn.execute_batch(&format!("PRAGMA user_version = {SCHEMA_VERSION}; COMMIT;"))
    });
    if result.is_err() && !conn.is_autocommit() {
        let _ = conn.execute_batch("ROLLBACK;");
    }
    result
}

/// Pairs of participant labels of one study that differ only in case, as stored (the older
/// session's first), oldest pair first.
fn label_clashes(conn: &Connection) -> rusqlite::Result<Vec<[String; 2]>> {
    let mut statement = conn.prepare(
        "SELECT a.participant, b.participant FROM sessions a JOIN sessions b
             ON a.protocol = b.protocol AND a.participant = b.participant COLLATE NOCASE
                AND a.id < b.id
         WHERE a.mode = 'study' AND b.mode = 'study' ORDER BY a.id, b.id",
    )?;
    let rows = statement.query_map([], |r| Ok([r.get(0)?, r.get(1)?]))?;
    rows.collect()
}

fn insert_plan(tx: &Transaction<'_>, session: i64, plan: &PlanRow<'_>) -> Result<()> {
    tx.execute(
        "INSERT INTO plans (session_id, block, iteration, weights, trajectory, success, status,
                            true_cost, normalized_cost, weight_error, plan_ms)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
        params![
            session,
            plan.block,
            plan.iteration,
            to_json(plan.weights),
            to_json(plan.trajectory),
            plan.status.is_success(),
            plan.status.name(),
            plan.score.map(|s| s.true_cost),
            plan.score.map(|s| s.normalized_cost),
            plan.score.map(|s| s.weight_error),
            plan.ms,
        ],
    )
    .map_err(StudyError::db("record a plan"))?;
    Ok(())
}

impl Store {
    /// Opens (or creates) the database at `path`.
    pub fn open(path: &Path) -> Result<Self> {
        let conn = open_connection(path)?;
        conn.pragma_update(None, "wal_autocheckpoint", WRITER_PAGES)
            .map_err(StudyError::db("set the writer's checkpoint threshold"))?;
        Ok(Store {
            conn,
            _checkpointer: Checkpointer::start(path, checkpoint::EVERY)?,
        })
    }

    fn transaction(&mut self) -> Result<Transaction<'_>> {
        self.conn
            .transaction()
            .map_err(StudyError::db("begin a transaction"))
    }

    fn commit(tx: Transaction<'_>, what: &str) -> Result<()> {
        tx.commit()
            .map_err(StudyError::db(format!("commit {what}")))
    }

    /// How many study sessions of protocol `protocol` each cell holds (`counts[cell]`), voided
    /// ones left out: what the balanced assignment counts.
    pub fn cell_counts(&self, protocol: &str) -> Result<Vec<usize>> {
        let mut stmt = self
            .conn
            .prepare(
                "SELECT cell, count(*) FROM sessions
                 WHERE mode = 'study' AND protocol = ?1 AND cell IS NOT NULL AND voided_at IS NULL
                 GROUP BY cell",
            )
            .map_err(StudyError::db("count participants per cell"))?;
        let rows = stmt
            .query_map([protocol], |r| {
                Ok((r.get::<_, i64>(0)?, r.get::<_, i64>(1)?))
            })
            .map_err(StudyError::db("count participants per cell"))?;
        let mut counts = Vec::new();
        for row in rows {
            let (cell, n) = row.map_err(StudyError::db("count participants per cell"))?;
            let cell =
                usize::try_from(cell).map_err(|_| StudyError::Corrupt(format!("cell {cell}")))?;
            if counts.len() <= cell {
                counts.resize(cell + 1, 0);
            }
            counts[cell] = n as usize;
        }
        Ok(counts)
    }

    /// The token of the study session of `participant` under `protocol`, if there is one
    /// (labels differing only in case are one participant).
    pub fn participant_token(&self, protocol: &str, participant: &str) -> Result<Option<String>> {
        Ok(self
            .participant_session(protocol, participant)?
            .map(|taken| taken.token))
    }

    /// The study session under `protocol` whose participant label is `participant` up to
    /// case ("P10" and "p10" are one participant), if there is one; the oldest, should the
    /// database hold two from before labels were compared without case.
    pub fn participant_session(
        &self,
        protocol: &str,
        participant: &str,
    ) -> Result<Option<TakenLabel>> {
        self.conn
            .query_row(
                "SELECT token, participant, voided_at IS NOT NULL FROM sessions
                 WHERE mode = 'study' AND protocol = ?1 AND participant = ?2 COLLATE NOCASE
                 ORDER BY id LIMIT 1",
                [protocol, participant],
                |r| {
                    Ok(TakenLabel {
                        token: r.get(0)?,
                        label: r.get(1)?,
                        voided: r.get(2)?,
                    })
                },
            )
            .optional()
            .map_err(StudyError::db("look up a participant"))
    }

    /// Pairs of participant labels of one study that differ only in case ("P10", "p10"), from
    /// before the studio compared labels without case; oldest first. A new one is never made.
    pub fn label_clashes(&self) -> Result<Vec<[String; 2]>> {
        label_clashes(&self.conn).map_err(StudyError::db("look for labels differing in case"))
    }

    /// Creates a session, its blocks and its first plan in one transaction; returns its id.
    pub fn create_session(&mut self, new: &NewSession<'_>, first: &PlanRow<'_>) -> Result<i64> {
        let tx = self.transaction()?;
        tx.execute(
            "INSERT INTO sessions (token, mode, participant, protocol, protocol_toml, scene,
                                   scene_toml, instruction, cell, waypoints, features, truth, goal)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)",
            params![
                new.token,
                new.mode,
                new.participant,
                new.protocol.0,
                new.protocol.1,
                new.scene.0,
                new.scene.1,
                new.condition.map(|c| c.0),
                new.condition.map(|c| c.1),
                new.waypoints,
                to_json(new.features),
                new.truth.map(to_json),
                new.goal.map(to_json),
            ],
        )
        .map_err(StudyError::db("record a new session"))?;
        let id = tx.last_insert_rowid();
        for (position, b) in new.blocks.iter().enumerate() {
            tx.execute(
                "INSERT INTO blocks (session_id, position, norm, label, beta, practice, scene, scene_toml)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
                params![
                    id,
                    position,
                    b.norm,
                    b.label,
                    b.beta,
                    b.practice.is_some(),
                    b.practice.map(|p| p.0),
                    b.practice.map(|p| p.1),
                ],
            )
            .map_err(StudyError::db("record a block"))?;
        }
        insert_plan(&tx, id, first)?;
        Self::commit(tx, "a new session")?;
        Ok(id)
    }

    /// Marks the start of corrections in a block (the participant has seen the goal).
    pub fn begin_block(&mut self, session: i64, block: usize) -> Result<()> {
        self.conn
            .execute(
                "UPDATE blocks SET started_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
                 WHERE session_id = ?1 AND position = ?2",
                params![session, block],
            )
            .map_err(StudyError::db("record the start of a block"))?;
        Ok(())
    }

    /// Records an extrapolation shown while dragging; returns its id.
    pub fn insert_preview(&mut self, session: i64, p: &PreviewRow<'_>) -> Result<i64> {
        self.conn
            .execute(
                "INSERT INTO previews (session_id, block, iteration, waypoint, source, cup, q,
                                       orientation_kept, norm, corrected, ik_ms, extrapolate_ms, total_ms)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)",
                params![
                    session,
                    p.block,
                    p.iteration,
                    p.waypoint,
                    if p.cup.is_some() { "cup" } else { "joints" },
                    p.cup.as_ref().map(to_json),
                    to_json(p.q),
                    p.orientation_kept,
                    p.norm,
                    to_json(p.corrected),
                    p.ik_ms,
                    p.extrapolate_ms,
                    p.total_ms,
                ],
            )
            .map_err(StudyError::db("record a preview"))?;
        Ok(self.conn.last_insert_rowid())
    }

    /// Records a correction, the plan it led to and the query it raises (if any), together.
    pub fn commit_correction(
        &mut self,
        session: i64,
        c: &CorrectionRow<'_>,
        plan: &PlanRow<'_>,
        query: Option<&QueryRow<'_>>,
    ) -> Result<()> {
        let tx = self.transaction()?;
        tx.execute(
            "INSERT INTO corrections (session_id, block, iteration, waypoint, q, norm, beta, corrected,
                                      phi_planned, phi_corrected, weights_before, weights_after,
                                      candidates, probabilities)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14)",
            params![
                session,
                c.block,
                c.iteration,
                c.waypoint,
                to_json(c.q),
                c.norm.0,
                c.norm.1,
                to_json(c.corrected),
                to_json(c.phi.0),
                to_json(c.phi.1),
                to_json(c.weights.0),
                to_json(c.weights.1),
                c.belief.map(|b| to_json(b.0)),
                c.belief.map(|b| to_json(b.1)),
            ],
        )
        .map_err(StudyError::db("record a correction"))?;
        insert_plan(&tx, session, plan)?;
        if let Some(q) = query {
            tx.execute(
                "INSERT INTO queries (session_id, block, iteration, waypoint, candidate_0, candidate_1,
                                      norm_0, norm_1, corrected_0, corrected_1, probabilities, reliability)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)",
                params![
                    session,
                    c.block,
                    c.iteration,
                    q.waypoint,
                    q.candidates[0],
                    q.candidates[1],
                    q.norms[0],
                    q.norms[1],
                    to_json(q.corrected[0]),
                    to_json(q.corrected[1]),
                    to_json(q.probabilities),
                    q.reliability,
                ],
            )
            .map_err(StudyError::db("record a query"))?;
        }
        Self::commit(tx, "a correction")
    }

    /// Records the answer to the unanswered query of `iteration`: the option chosen, the
    /// candidate it shows and the belief after it. Refused (with nothing written) if that
    /// query does not exist or is answered already.
    pub fn answer_query(
        &mut self,
        session: i64,
        (block, iteration): (usize, usize),
        choice: u8,
        chosen: &str,
        after: &[f64],
    ) -> Result<()> {
        let tx = self.transaction()?;
        let changed = tx
            .execute(
                "UPDATE queries SET choice = ?4, chosen = ?5, probabilities_after = ?6,
                        answered_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
                 WHERE session_id = ?1 AND block = ?2 AND iteration = ?3 AND choice IS NULL",
                params![session, block, iteration, choice, chosen, to_json(after)],
            )
            .map_err(StudyError::db("record an answer"))?;
        if changed != 1 {
            return Err(StudyError::Conflict(format!(
                "there is no unanswered query of correction {} in part {block}",
                iteration + 1
            )));
        }
        Self::commit(tx, "an answer")
    }

    /// The queries of a block, in order of the corrections they ask about.
    pub fn queries(&self, session: i64, block: usize) -> Result<Vec<StoredQuery>> {
        type Row = (
            usize,
            usize,
            usize,
            usize,
            String,
            String,
            String,
            String,
            String,
            f64,
            Option<u8>,
            Option<String>,
        );
        let mut statement = self
            .conn
            .prepare(
                "SELECT iteration, waypoint, candidate_0, candidate_1, norm_0, norm_1, corrected_0,
                        corrected_1, probabilities, reliability, choice, probabilities_after
                 FROM queries WHERE session_id = ?1 AND block = ?2 ORDER BY iteration",
            )
            .map_err(StudyError::db("load the queries"))?;
        let rows: Vec<Row> = statement
            .query_map(params![session, block], |r| {
                Ok((
                    r.get(0)?,
                    r.get(1)?,
                    r.get(2)?,
                    r.get(3)?,
                    r.get(4)?,
                    r.get(5)?,
                    r.get(6)?,
                    r.get(7)?,
                    r.get(8)?,
                    r.get(9)?,
                    r.get(10)?,
                    r.get(11)?,
                ))
            })
            .map_err(StudyError::db("load the queries"))?
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(StudyError::db("load the queries"))?;
        rows.into_iter()
            .map(
                |(iteration, waypoint, c0, c1, n0, n1, x0, x1, p, reliability, choice, after)| {
                    Ok(StoredQuery {
                        iteration,
                        waypoint,
                        candidates: [c0, c1],
                        norms: [n0, n1],
                        corrected: [
                            from_json(&x0, "queries.corrected_0")?,
                            from_json(&x1, "queries.corrected_1")?,
                        ],
                        probabilities: from_json(&p, "queries.probabilities")?,
                        reliability,
                        choice,
                        probabilities_after: after
                            .map(|a| from_json(&a, "queries.probabilities_after"))
                            .transpose()?,
                    })
                },
            )
            .collect()
    }

    /// Records the two ratings of an iteration and, if `stop` says so, the end of the block's
    /// corrections, together.
    pub fn insert_ratings(
        &mut self,
        session: i64,
        block: usize,
        iteration: usize,
        ratings: (u8, u8),
        stop: Option<&str>,
    ) -> Result<()> {
        let tx = self.transaction()?;
        tx.execute(
            "INSERT INTO ratings (session_id, block, iteration, corrected, planned) VALUES (?1, ?2, ?3, ?4, ?5)",
            params![session, block, iteration, ratings.0, ratings.1],
        )
        .map_err(StudyError::db("record ratings"))?;
        if let Some(reason) = stop {
            Self::stop_in(&tx, session, block, reason)?;
        }
        Self::commit(tx, "ratings")
    }

    fn stop_in(tx: &Transaction<'_>, session: i64, block: usize, reason: &str) -> Result<()> {
        tx.execute(
            "UPDATE blocks SET stopped_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now'), stop_reason = ?3
             WHERE session_id = ?1 AND position = ?2",
            params![session, block, reason],
        )
        .map_err(StudyError::db("record the end of corrections"))?;
        Ok(())
    }

    /// Records the end of a block's corrections.
    pub fn stop_block(&mut self, session: i64, block: usize, reason: &str) -> Result<()> {
        let tx = self.transaction()?;
        Self::stop_in(&tx, session, block, reason)?;
        Self::commit(tx, "the end of corrections")
    }

    /// Records a block's statements, closes it, and either records the next block's first
    /// plan or closes the session, together.
    pub fn finish_block(
        &mut self,
        session: i64,
        block: usize,
        statements: &[(&str, u8)],
        next: Option<&PlanRow<'_>>,
    ) -> Result<()> {
        let tx = self.transaction()?;
        for (item, (text, rating)) in statements.iter().enumerate() {
            tx.execute(
                "INSERT INTO statements (session_id, block, item, statement, rating) VALUES (?1, ?2, ?3, ?4, ?5)",
                params![session, block, item + 1, text, rating],
            )
            .map_err(StudyError::db("record statements"))?;
        }
        tx.execute(
            "UPDATE blocks SET finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
             WHERE session_id = ?1 AND position = ?2",
            params![session, block],
        )
        .map_err(StudyError::db("close a block"))?;
        match next {
            Some(plan) => insert_plan(&tx, session, plan)?,
            None => {
                tx.execute(
                    "UPDATE sessions SET finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE id = ?1",
                    [session],
                )
                .map_err(StudyError::db("close a session"))?;
            }
        }
        Self::commit(tx, "statements")
    }

    /// Whether preview `id` is one of `session`'s.
    pub fn has_preview(&self, session: i64, id: i64) -> Result<bool> {
        self.conn
            .query_row(
                "SELECT EXISTS (SELECT 1 FROM previews WHERE id = ?1 AND session_id = ?2)",
                params![id, session],
                |r| r.get(0),
            )
            .map_err(StudyError::db("look up a preview"))
    }

    /// Records a latency the page measured.
    pub fn insert_timing(&mut self, session: i64, t: &TimingRow) -> Result<()> {
        self.conn
            .execute(
                "INSERT INTO timings (session_id, kind, ms, presented_ms, preview_id)
                 VALUES (?1, ?2, ?3, ?4, ?5)",
                params![session, t.kind, t.ms, t.presented_ms, t.preview],
            )
            .map_err(StudyError::db("record a timing"))?;
        Ok(())
    }

    /// Every session but the voided ones, newest first: what the start screen offers to
    /// resume (a voided session is not to be continued by mistake; its URL still opens it).
    pub fn sessions(&self) -> Result<Vec<SessionSummary>> {
        let mut stmt = self
            .conn
            .prepare(
                "SELECT token, mode, participant, created_at, finished_at IS NOT NULL
                 FROM sessions WHERE voided_at IS NULL ORDER BY id DESC",
            )
            .map_err(StudyError::db("list sessions"))?;
        let rows = stmt
            .query_map([], |r| {
                Ok(SessionSummary {
                    token: r.get(0)?,
                    mode: r.get(1)?,
                    participant: r.get(2)?,
                    created_at: r.get(3)?,
                    finished: r.get(4)?,
                })
            })
            .map_err(StudyError::db("list sessions"))?;
        rows.collect::<rusqlite::Result<Vec<_>>>()
            .map_err(StudyError::db("list sessions"))
    }

    /// The session with `token`, if any.
    pub fn load_session(&self, token: &str) -> Result<Option<StoredSession>> {
        let row = self
            .conn
            .query_row(
                "SELECT id, token, mode, participant, protocol_toml, scene, scene_toml, instruction, waypoints
                 FROM sessions WHERE token = ?1",
                [token],
                |r| {
                    Ok(StoredSession {
                        id: r.get(0)?,
                        token: r.get(1)?,
                        mode: r.get(2)?,
                        participant: r.get(3)?,
                        protocol_toml: r.get(4)?,
                        scene: (r.get(5)?, r.get(6)?),
                        instruction: r.get(7)?,
                        waypoints: r.get::<_, i64>(8)? as usize,
                        blocks: Vec::new(),
                    })
                },
            )
            .optional()
            .map_err(StudyError::db("load a session"))?;
        let Some(mut session) = row else {
            return Ok(None);
        };
        let mut stmt = self
            .conn
            .prepare(
                "SELECT norm, label, beta, started_at IS NOT NULL, stopped_at IS NOT NULL,
                        finished_at IS NOT NULL, practice, scene, scene_toml
                 FROM blocks WHERE session_id = ?1 ORDER BY position",
            )
            .map_err(StudyError::db("load blocks"))?;
        session.blocks = stmt
            .query_map([session.id], |r| {
                Ok(StoredBlock {
                    norm: r.get(0)?,
                    label: r.get(1)?,
                    beta: r.get(2)?,
                    started: r.get(3)?,
                    stopped: r.get(4)?,
                    finished: r.get(5)?,
                    practice: match (r.get::<_, bool>(6)?, r.get(7)?, r.get(8)?) {
                        (false, _, _) => None,
                        (true, Some(name), Some(toml)) => Some((name, toml)),
                        // A practice round is always stored with its scene.
                        (true, _, _) => {
                            return Err(rusqlite::Error::InvalidColumnType(
                                7,
                                "scene of a practice block".into(),
                                rusqlite::types::Type::Null,
                            ));
                        }
                    },
                })
            })
            .map_err(StudyError::db("load blocks"))?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(StudyError::db("load blocks"))?;
        Ok(Some(session))
    }

    /// The latest plan of a block.
    pub fn latest_plan(&self, session: i64, block: usize) -> Result<Option<StoredPlan>> {
        let row: Option<(i64, String, String)> = self
            .conn
            .query_row(
                "SELECT iteration, weights, trajectory FROM plans
                 WHERE session_id = ?1 AND block = ?2 ORDER BY iteration DESC LIMIT 1",
                params![session, block],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .optional()
            .map_err(StudyError::db("load the latest plan"))?;
        row.map(|(iteration, weights, trajectory)| {
            Ok(StoredPlan {
                iteration: iteration as usize,
                weights: from_json(&weights, "plans.weights")?,
                trajectory: from_json(&trajectory, "plans.trajectory")?,
            })
        })
        .transpose()
    }

    /// The extrapolated trajectory of the correction of `iteration`, if it was committed.
    pub fn correction(
        &self,
        session: i64,
        block: usize,
        iteration: usize,
    ) -> Result<Option<Trajectory>> {
        let text: Option<String> = self
            .conn
            .query_row(
                "SELECT corrected FROM corrections WHERE session_id = ?1 AND block = ?2 AND iteration = ?3",
                params![session, block, iteration],
                |r| r.get(0),
            )
            .optional()
            .map_err(StudyError::db("load a correction"))?;
        text.map(|t| from_json(&t, "corrections.corrected"))
            .transpose()
    }

    /// Every correction of `block`, in order: what replaying them into a learner needs.
    pub fn observations(&self, session: i64, block: usize) -> Result<Vec<StoredObservation>> {
        let mut statement = self
            .conn
            .prepare(
                "SELECT c.iteration, c.norm, c.beta, c.phi_planned, c.phi_corrected,
                        c.weights_after, p.trajectory, c.waypoint, c.q, c.corrected,
                        c.candidates, c.probabilities
                 FROM corrections c JOIN plans p ON p.session_id = c.session_id
                      AND p.block = c.block AND p.iteration = c.iteration
                 WHERE c.session_id = ?1 AND c.block = ?2 ORDER BY c.iteration",
            )
            .map_err(StudyError::db("load the corrections"))?;
        let rows = statement
            .query_map(params![session, block], |r| {
                Ok((
                    r.get::<_, usize>(0)?,
                    r.get::<_, String>(1)?,
                    r.get::<_, f64>(2)?,
                    r.get::<_, String>(3)?,
                    r.get::<_, String>(4)?,
                    r.get::<_, String>(5)?,
                    r.get::<_, String>(6)?,
                    r.get::<_, usize>(7)?,
                    r.get::<_, String>(8)?,
                    r.get::<_, String>(9)?,
                    r.get::<_, Option<String>>(10)?,
                    r.get::<_, Option<String>>(11)?,
                ))
            })
            .map_err(StudyError::db("load the corrections"))?
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(StudyError::db("load the corrections"))?;
        let mut queries = self.queries(session, block)?.into_iter().peekable();
        rows.into_iter()
            .map(
                |(
                    iteration,
                    norm,
                    beta,
                    phi,
                    phi_corrected,
                    after,
                    plan,
                    waypoint,
                    q,
                    corrected,
                    candidates,
                    probabilities,
                )| {
                    let belief = match (candidates, probabilities) {
                        (Some(c), Some(p)) => Some((
                            from_json(&c, "corrections.candidates")?,
                            from_json(&p, "corrections.probabilities")?,
                        )),
                        (None, None) => None,
                        _ => {
                            return Err(StudyError::Corrupt(format!(
                                "correction {iteration} has candidates or probabilities but not both"
                            )));
                        }
                    };
                    let query = queries.next_if(|q| q.iteration == iteration);
                    Ok(StoredObservation {
                        iteration,
                        norm,
                        beta,
                        phi: from_json(&phi, "corrections.phi_planned")?,
                        phi_corrected: from_json(&phi_corrected, "corrections.phi_corrected")?,
                        weights_after: from_json(&after, "corrections.weights_after")?,
                        plan: from_json(&plan, "plans.trajectory")?,
                        correction: amend_core::Correction::new(
                            waypoint,
                            from_json(&q, "corrections.q")?,
                        ),
                        corrected: from_json(&corrected, "corrections.corrected")?,
                        belief,
                        query,
                    })
                },
            )
            .collect::<Result<Vec<_>>>()
            .and_then(|observations| match queries.next() {
                Some(q) => Err(StudyError::Corrupt(format!(
                    "a query of correction {} in part {block}, which has no such correction",
                    q.iteration
                ))),
                None => Ok(observations),
            })
    }

    /// Whether the ratings of `iteration` are in.
    pub fn has_ratings(&self, session: i64, block: usize, iteration: usize) -> Result<bool> {
        self.conn
            .query_row(
                "SELECT count(*) FROM ratings WHERE session_id = ?1 AND block = ?2 AND iteration = ?3",
                params![session, block, iteration],
                |r| r.get::<_, i64>(0),
            )
            .map(|n| n > 0)
            .map_err(StudyError::db("look up ratings"))
    }
}
