//! The study's results as read back from the database: per participant and norm, the plans'
//! costs, the ratings and the statements. Export and analysis both start here.

pub mod effort;

use std::collections::BTreeMap;
use std::path::Path;

use rusqlite::{Connection, params};

use crate::error::{Result, StudyError};
use crate::protocol::Protocol;
use crate::store::{SCHEMA_VERSION, from_json};

/// One norm's part of one participant's session.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockData {
    /// Presentation position among the study's parts, 0-based (the practice round, which
    /// is left out, not counted).
    pub position: usize,
    /// The norm's name.
    pub norm: String,
    /// What the participant saw ("A", "B").
    pub label: String,
    /// Normalised cost of plan 0, 1, ... (None when the scene has no true weights).
    pub costs: Vec<Option<f64>>,
    /// True cost of plan 0, 1, ...
    pub true_costs: Vec<Option<f64>>,
    /// Cosine distance of the weights of plan 0, 1, ... to the truth.
    pub weight_errors: Vec<Option<f64>>,
    /// The waypoint of correction 1, 2, ...
    pub waypoints: Vec<usize>,
    /// (corrected, planned) ratings after correction 1, 2, ...
    pub ratings: Vec<(u8, u8)>,
    /// The statements' ratings, in order.
    pub statements: Vec<u8>,
    /// Under an adaptive norm, the belief after correction 1, 2, ... (and after its query's
    /// answer, if one was given): each candidate with its probability. Empty under a fixed
    /// norm.
    pub beliefs: Vec<Vec<(String, f64)>>,
    /// The answered queries, in order.
    pub answers: Vec<Answer>,
    /// Whether the participant said "It's right now" before the last allowed correction.
    pub stopped_early: bool,
    /// Whether the part began (its optimal trajectory was shown and the participant went on).
    pub started: bool,
    /// Whether the statements are in.
    pub finished: bool,
    /// What each correction and rating took: durations, drags, distance dragged.
    pub effort: effort::BlockEffort,
}

/// Where one part of a participant's session ended, as the export's `part_status` says it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PartStatus {
    /// Every correction allowed given (or the statements in after them) and the statements in.
    Finished,
    /// Ended by "It's right now" before the last allowed correction, the statements in.
    StoppedEarly,
    /// Begun, the statements not in: the participant left during it (or is still in it).
    Interrupted,
    /// Never begun: the session ended before it.
    NotStarted,
}

impl PartStatus {
    /// The name the export writes.
    pub fn name(self) -> &'static str {
        match self {
            PartStatus::Finished => "finished",
            PartStatus::StoppedEarly => "stopped-early",
            PartStatus::Interrupted => "interrupted",
            PartStatus::NotStarted => "not-started",
        }
    }
}

impl BlockData {
    /// Where this part ended.
    pub fn status(&self) -> PartStatus {
        match (self.finished, self.started) {
            (true, _) if self.stopped_early => PartStatus::StoppedEarly,
            (true, _) => PartStatus::Finished,
            (false, true) => PartStatus::Interrupted,
            (false, false) => PartStatus::NotStarted,
        }
    }
}

/// Where a participant's session ended, as the export's `participant_status` says it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParticipantStatus {
    /// Every part finished (some maybe stopped early).
    Finished,
    /// At least one part begun, not every part finished.
    Interrupted,
    /// No part begun (the participant left at the intake, the practice round or the first
    /// part's goal).
    NotStarted,
    /// Voided by the experimenter: kept in the database and the export, left out of the
    /// analysis.
    Voided,
}

impl ParticipantStatus {
    /// The name the export writes.
    pub fn name(self) -> &'static str {
        match self {
            ParticipantStatus::Finished => "finished",
            ParticipantStatus::Interrupted => "interrupted",
            ParticipantStatus::NotStarted => "not-started",
            ParticipantStatus::Voided => "voided",
        }
    }
}

/// An answer to "which one did you mean?".
#[derive(Debug, Clone, PartialEq)]
pub struct Answer {
    /// The correction it was about (1-based).
    pub correction: usize,
    /// The two candidate norms shown, in the order shown.
    pub shown: [String; 2],
    /// The one chosen: 0 or 1.
    pub choice: u8,
}

impl Answer {
    /// The norm chosen.
    pub fn chosen(&self) -> &str {
        &self.shown[usize::from(self.choice.min(1))]
    }
}

/// One participant.
#[derive(Debug, Clone, PartialEq)]
pub struct ParticipantData {
    /// The label.
    pub participant: String,
    /// The session token.
    pub session: String,
    /// The protocol's name.
    pub protocol: String,
    /// The scene.
    pub scene: String,
    /// The location instruction.
    pub instruction: String,
    /// The assignment cell.
    pub cell: Option<i64>,
    /// Corrections allowed per norm.
    pub max_corrections: usize,
    /// Points of the scales.
    pub scale: u8,
    /// The statements the protocol declares reverse-keyed (1-based).
    pub reverse: Vec<usize>,
    /// Whether the protocol drew a drag's interpretation while dragging (`preview = "live"`).
    pub preview_live: bool,
    /// The blocks in presentation order.
    pub blocks: Vec<BlockData>,
    /// The consent and demographics given before the first part, if any were.
    pub intake: Option<Intake>,
    /// Whether the experimenter voided the session (only [`load_with_voided`] returns those).
    pub voided: bool,
}

/// A participant's consent and demographics answers.
#[derive(Debug, Clone, PartialEq)]
pub struct Intake {
    /// Whether a consent text was acknowledged (false when the protocol asked none).
    pub consented: bool,
    /// The answers by question id, in id order: numbers as written, choices and text as
    /// given.
    pub answers: Vec<(String, String)>,
}

/// Session `id`'s intake from the database (`intake`, schema version 4).
fn load_intake(conn: &Connection, id: i64, token: &str) -> Result<Option<Intake>> {
    let rows = query(
        conn,
        "SELECT consent IS NOT NULL, answers FROM intake WHERE session_id = ?1",
        id,
        |r| Ok((r.get::<_, bool>(0)?, r.get::<_, String>(1)?)),
    )?;
    let Some((consented, answers)) = rows.into_iter().next() else {
        return Ok(None);
    };
    let answers: BTreeMap<String, serde_json::Value> =
        from_json(&answers, &format!("intake.answers of session {token}"))?;
    let answers = answers
        .into_iter()
        .map(|(id, v)| {
            let text = match v {
                serde_json::Value::String(s) => s,
                other => other.to_string(),
            };
            (id, text)
        })
        .collect();
    Ok(Some(Intake { consented, answers }))
}

impl ParticipantData {
    /// Whether every block's statements are in.
    pub fn finished(&self) -> bool {
        !self.blocks.is_empty() && self.blocks.iter().all(|b| b.finished)
    }

    /// Where the session ended.
    pub fn status(&self) -> ParticipantStatus {
        if self.voided {
            ParticipantStatus::Voided
        } else if self.finished() {
            ParticipantStatus::Finished
        } else if self.blocks.iter().any(|b| b.started) {
            ParticipantStatus::Interrupted
        } else {
            ParticipantStatus::NotStarted
        }
    }
}

/// Opens the study database at `path` for reading, and only for reading: export and analysis
/// never change the file they are given. The connection is SQLite's read-only one with
/// `query_only` set; nothing is created (a missing or empty file is an error, not a new
/// database), nothing is migrated (an older schema is refused with the command that migrates
/// it), and a file that is not the studio's is refused before its journal mode is touched.
///
/// A database without a `-wal` file beside it (no studio has it open) is opened `immutable`,
/// so that SQLite makes no `-wal` or `-shm` file of its own beside it either, and a file on
/// read-only media reads as well; with a `-wal` file (a studio is running, or stopped without
/// closing it) the read-only connection reads through the studio's write-ahead log.
pub fn open_existing(path: &Path) -> Result<Connection> {
    use rusqlite::OpenFlags;

    let io = |context: String, source: std::io::Error| StudyError::Io { context, source };
    let metadata = std::fs::metadata(path)
        .map_err(|source| io(format!("no study database at {}", path.display()), source))?;
    if !metadata.is_file() {
        return Err(StudyError::BadRequest(format!(
            "{} is not a file: expected a study database (amend studio --db FILE writes one)",
            path.display()
        )));
    }
    if metadata.len() == 0 {
        return Err(StudyError::BadRequest(format!(
            "{} is empty: expected a study database (amend studio --db FILE writes one)",
            path.display()
        )));
    }
    let mut header = [0u8; 16];
    {
        use std::io::Read;
        let mut file = std::fs::File::open(path)
            .map_err(|source| io(format!("cannot read {}", path.display()), source))?;
        let read = file
            .read(&mut header)
            .map_err(|source| io(format!("cannot read {}", path.display()), source))?;
        if read < header.len() || &header != b"SQLite format 3\0" {
            return Err(StudyError::BadRequest(format!(
                "{} is not an SQLite database: expected a study database (amend studio --db FILE writes one)",
                path.display()
            )));
        }
    }

    let mut wal = path.as_os_str().to_owned();
    wal.push("-wal");
    let live = Path::new(&wal).exists();
    let flags = OpenFlags::SQLITE_OPEN_READ_ONLY
        | OpenFlags::SQLITE_OPEN_URI
        | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    let uri = format!(
        "file:{}?mode=ro{}",
        uri_path(path),
        if live { "" } else { "&immutable=1" }
    );
    let conn = Connection::open_with_flags(&uri, flags).map_err(StudyError::db(format!(
        "open {} for reading",
        path.display()
    )))?;
    conn.pragma_update(None, "query_only", true)
        .map_err(StudyError::db("set query_only"))?;
    if live {
        conn.busy_timeout(std::time::Duration::from_secs(5))
            .map_err(StudyError::db("set busy timeout"))?;
    }
    let version: i64 = conn
        .pragma_query_value(None, "user_version", |row| row.get(0))
        .map_err(|e| match e {
            rusqlite::Error::SqliteFailure(f, _) if f.code == rusqlite::ErrorCode::NotADatabase => {
                StudyError::BadRequest(format!(
                    "{} is not an SQLite database: expected a study database",
                    path.display()
                ))
            }
            other => StudyError::Database {
                context: "read the schema version".into(),
                source: other,
            },
        })?;
    match version {
        SCHEMA_VERSION => Ok(conn),
        0 => {
            let tables: i64 = conn
                .query_row("SELECT count(*) FROM sqlite_master", [], |r| r.get(0))
                .map_err(StudyError::db("inspect the schema"))?;
            Err(StudyError::BadRequest(if tables == 0 {
                format!(
                    "{} is an empty SQLite database, not a study database (amend studio --db FILE writes one)",
                    path.display()
                )
            } else {
                format!(
                    "{} holds {tables} tables of something else (no studio schema version): not a study database",
                    path.display()
                )
            }))
        }
        older @ 1..SCHEMA_VERSION => Err(StudyError::BadRequest(format!(
            "{} has the studio's schema version {older}; this amend reads version {SCHEMA_VERSION} \
             and reading commands never migrate. Migrate a copy first: cp {0} migrated.sqlite, \
             then `amend studio --db migrated.sqlite` (which migrates it when it opens it; stop \
             it with Ctrl-C) and read migrated.sqlite",
            path.display()
        ))),
        other => Err(StudyError::BadRequest(format!(
            "{} has schema version {other}, newer than the version {SCHEMA_VERSION} this amend reads: use a newer amend",
            path.display()
        ))),
    }
}

/// `path` as the path part of an SQLite URI: absolute, with `%`, `?` and `#` escaped.
fn uri_path(path: &Path) -> String {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut out = String::new();
    for c in absolute.to_string_lossy().chars() {
        match c {
            '%' => out.push_str("%25"),
            '?' => out.push_str("%3f"),
            '#' => out.push_str("%23"),
            c => out.push(c),
        }
    }
    out
}

fn query<T>(
    conn: &Connection,
    sql: &str,
    id: i64,
    row: impl FnMut(&rusqlite::Row<'_>) -> rusqlite::Result<T>,
) -> Result<Vec<T>> {
    let mut stmt = conn.prepare(sql).map_err(StudyError::db("read results"))?;
    let rows = stmt
        .query_map(params![id], row)
        .map_err(StudyError::db("read results"))?;
    rows.collect::<rusqlite::Result<Vec<_>>>()
        .map_err(StudyError::db("read results"))
}

/// Every study session in the database that the analysis reads, oldest first: voided ones (the
/// experimenter's view) are left out.
pub fn load(conn: &Connection) -> Result<Vec<ParticipantData>> {
    load_sessions(conn, false)
}

/// Every study session in the database, voided ones too (marked `voided`), oldest first: what
/// the export writes.
pub fn load_with_voided(conn: &Connection) -> Result<Vec<ParticipantData>> {
    load_sessions(conn, true)
}

fn load_sessions(conn: &Connection, with_voided: bool) -> Result<Vec<ParticipantData>> {
    type SessionRow = (
        i64,
        String,
        String,
        String,
        String,
        String,
        Option<i64>,
        String,
        bool,
    );
    let mut stmt = conn
        .prepare(
            "SELECT id, COALESCE(participant, ''), token, protocol, scene, COALESCE(instruction, ''),
                    cell, protocol_toml, voided_at IS NOT NULL
             FROM sessions WHERE mode = 'study' AND (?1 OR voided_at IS NULL) ORDER BY id",
        )
        .map_err(StudyError::db("read sessions"))?;
    let sessions: Vec<SessionRow> = stmt
        .query_map(params![with_voided], |r| {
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
            ))
        })
        .map_err(StudyError::db("read sessions"))?
        .collect::<rusqlite::Result<Vec<_>>>()
        .map_err(StudyError::db("read sessions"))?;
    let mut protocols: BTreeMap<String, (usize, u8, Vec<usize>, bool)> = BTreeMap::new();
    let mut out = Vec::new();
    for (id, participant, token, protocol, scene, instruction, cell, toml, voided) in sessions {
        let (max_corrections, scale, reverse, preview_live) = match protocols.get(&toml) {
            Some(v) => v.clone(),
            None => {
                let p = Protocol::from_toml_str(&toml, &format!("stored with session {token}"))?;
                let v = (
                    p.max_corrections,
                    p.scale,
                    p.text.reverse.clone(),
                    p.preview == crate::protocol::Preview::Live,
                );
                protocols.insert(toml.clone(), v.clone());
                v
            }
        };
        // The practice round is not analysed: its rows are passed over, and the parts are
        // numbered from 0 without it.
        let practice: Vec<i64> = query(
            conn,
            "SELECT position FROM blocks WHERE session_id = ?1 AND practice = 1",
            id,
            |r| r.get(0),
        )?;
        let mut blocks: Vec<BlockData> = query(
            conn,
            "SELECT position, norm, label, COALESCE(stop_reason, ''), finished_at IS NOT NULL,
                    started_at IS NOT NULL
             FROM blocks WHERE session_id = ?1 AND practice = 0 ORDER BY position",
            id,
            |r| {
                Ok(BlockData {
                    position: r.get::<_, i64>(0)? as usize,
                    norm: r.get(1)?,
                    label: r.get(2)?,
                    stopped_early: r.get::<_, String>(3)? == "right-now",
                    finished: r.get(4)?,
                    started: r.get(5)?,
                    costs: Vec::new(),
                    true_costs: Vec::new(),
                    weight_errors: Vec::new(),
                    waypoints: Vec::new(),
                    ratings: Vec::new(),
                    statements: Vec::new(),
                    beliefs: Vec::new(),
                    answers: Vec::new(),
                    effort: effort::BlockEffort::default(),
                })
            },
        )?;
        for b in &mut blocks {
            b.effort = effort::load(conn, id, b.position as i64)?;
        }
        type PlanRow = (i64, Option<f64>, Option<f64>, Option<f64>);
        let plans: Vec<PlanRow> = query(
            conn,
            "SELECT block, normalized_cost, true_cost, weight_error FROM plans
             WHERE session_id = ?1 ORDER BY block, iteration",
            id,
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
        )?;
        type CorrectionRow = (i64, i64, i64, Option<String>, Option<String>);
        let corrections: Vec<CorrectionRow> = query(
            conn,
            "SELECT block, iteration, waypoint, candidates, probabilities FROM corrections
             WHERE session_id = ?1 ORDER BY block, iteration",
            id,
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)),
        )?;
        type QueryRow = (i64, i64, String, String, Option<u8>, Option<String>);
        let queries: Vec<QueryRow> = query(
            conn,
            "SELECT block, iteration, norm_0, norm_1, choice, probabilities_after FROM queries
             WHERE session_id = ?1 ORDER BY block, iteration",
            id,
            |r| {
                Ok((
                    r.get(0)?,
                    r.get(1)?,
                    r.get(2)?,
                    r.get(3)?,
                    r.get(4)?,
                    r.get(5)?,
                ))
            },
        )?;
        let ratings: Vec<(i64, u8, u8)> = query(
            conn,
            "SELECT block, corrected, planned FROM ratings WHERE session_id = ?1 ORDER BY block, iteration",
            id,
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
        )?;
        let statements: Vec<(i64, u8)> = query(
            conn,
            "SELECT block, rating FROM statements WHERE session_id = ?1 ORDER BY block, item",
            id,
            |r| Ok((r.get(0)?, r.get(1)?)),
        )?;
        // The index of block `k` among `blocks`, None for the practice round's rows.
        let block_at = |blocks: &mut Vec<BlockData>, k: i64| -> Result<Option<usize>> {
            if practice.contains(&k) {
                return Ok(None);
            }
            blocks
                .iter()
                .position(|b| b.position as i64 == k)
                .map(Some)
                .ok_or_else(|| {
                    StudyError::Corrupt(format!(
                        "session {token}: rows of block {k}, which does not exist"
                    ))
                })
        };
        for (k, cost, true_cost, error) in plans {
            let Some(b) = block_at(&mut blocks, k)? else {
                continue;
            };
            blocks[b].costs.push(cost);
            blocks[b].true_costs.push(true_cost);
            blocks[b].weight_errors.push(error);
        }
        for (k, iteration, waypoint, candidates, probabilities) in corrections {
            let Some(b) = block_at(&mut blocks, k)? else {
                continue;
            };
            blocks[b].waypoints.push(waypoint as usize);
            if let (Some(candidates), Some(probabilities)) = (candidates, probabilities) {
                let names: Vec<String> = from_json(&candidates, "corrections.candidates")?;
                let mut p: Vec<f64> = from_json(&probabilities, "corrections.probabilities")?;
                let answered = queries
                    .iter()
                    .find(|q| (q.0, q.1) == (k, iteration))
                    .and_then(|q| q.5.as_deref());
                if let Some(after) = answered {
                    p = from_json(after, "queries.probabilities_after")?;
                }
                if names.len() != p.len() {
                    return Err(StudyError::Corrupt(format!(
                        "session {token}: correction {} of block {k} has {} candidates and {} probabilities",
                        iteration + 1,
                        names.len(),
                        p.len()
                    )));
                }
                blocks[b].beliefs.push(names.into_iter().zip(p).collect());
            }
        }
        for (k, iteration, first, second, choice, _) in queries {
            let Some(choice) = choice else { continue };
            let Some(b) = block_at(&mut blocks, k)? else {
                continue;
            };
            blocks[b].answers.push(Answer {
                correction: iteration as usize + 1,
                shown: [first, second],
                choice,
            });
        }
        for (k, corrected, planned) in ratings {
            let Some(b) = block_at(&mut blocks, k)? else {
                continue;
            };
            blocks[b].ratings.push((corrected, planned));
        }
        for (k, rating) in statements {
            let Some(b) = block_at(&mut blocks, k)? else {
                continue;
            };
            blocks[b].statements.push(rating);
        }
        for (k, b) in blocks.iter_mut().enumerate() {
            b.position = k;
        }
        // The studio refuses ratings off the scale; one here was written by something else.
        let off_scale = |r: u8| r < 1 || r > scale;
        for b in &blocks {
            let ratings = b.ratings.iter().enumerate().flat_map(|(i, (c, p))| {
                [
                    (
                        format!("the corrected-trajectory rating of correction {}", i + 1),
                        *c,
                    ),
                    (
                        format!("the planned-trajectory rating of correction {}", i + 1),
                        *p,
                    ),
                ]
            });
            let statements = (b.statements.iter().enumerate())
                .map(|(i, r)| (format!("statement {}", i + 1), *r));
            if let Some((what, r)) = ratings.chain(statements).find(|(_, r)| off_scale(*r)) {
                return Err(StudyError::Corrupt(format!(
                    "participant {participant} (session {token}), part {} ({}): {what} is {r}, outside the protocol's scale 1..{scale} (the studio refuses such ratings: was the database edited?)",
                    b.position + 1,
                    b.norm
                )));
            }
        }
        let intake = load_intake(conn, id, &token)?;
        out.push(ParticipantData {
            participant,
            session: token,
            protocol,
            scene,
            instruction,
            cell,
            max_corrections,
            scale,
            reverse,
            preview_live,
            blocks,
            intake,
            voided,
        });
    }
    Ok(out)
}
