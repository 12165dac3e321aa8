//! What the experimenter's view reads and writes: every study session with its cell and
//! progress, a session's latest events, voiding and restoring a session, and notes.
//!
//! A session's phase is read off its rows here by the rule the studio's `Session::resume`
//! rebuilds a live session with (first unfinished part; goal until started; rate while the
//! last correction lacks its ratings; ask while its query is unanswered; statements once
//! stopped; else correct), so that listing thirty sessions every second resumes none of them.
//! The HTTP tests check the two agree at every step of a session.

use rusqlite::{OptionalExtension, params};
use serde::Serialize;

use super::Store;
use crate::error::{Result, StudyError};
use crate::phase::Phase;

/// A study session as the experimenter sees it.
#[derive(Debug, Clone, Serialize)]
pub struct StudySession {
    /// Its token (what the participant's URL carries).
    pub token: String,
    /// The participant's label.
    pub participant: String,
    /// The protocol's name.
    pub protocol: String,
    /// The scene.
    pub scene: String,
    /// The location instruction.
    pub instruction: Option<String>,
    /// The assignment cell, 0-based (none for sessions made outside the studio's assignment).
    pub cell: Option<usize>,
    /// The norms in the order the participant gets them (the experimenter may see them).
    pub order: Vec<String>,
    /// Where the session is.
    pub progress: Progress,
    /// When it started (UTC, ISO 8601).
    pub created_at: String,
    /// When its last part ended.
    pub finished_at: Option<String>,
    /// Its latest event (the start, if nothing since).
    pub last_activity: String,
    /// Whether it is voided: when and why.
    pub voided: Option<Voided>,
    /// How many notes it has (voids and restorations included).
    pub notes: usize,
}

/// How far a session is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Progress {
    /// The phase, as the participant's page has it.
    pub phase: Phase,
    /// Whether the participant is in the practice round (before the parts).
    pub practice: bool,
    /// The current part, 1-based (the last one once done; 0 in the practice round).
    pub part: usize,
    /// How many parts there are (the practice round not counted).
    pub parts: usize,
    /// Corrections committed in the current part.
    pub corrections: usize,
    /// Whether every part is done.
    pub finished: bool,
}

/// Why and when a session was voided.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Voided {
    /// When (UTC, ISO 8601).
    pub at: String,
    /// The experimenter's reason.
    pub reason: String,
}

/// What a note records.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoteKind {
    /// A note the experimenter wrote.
    Note,
    /// The session was voided; the text is the reason.
    Void,
    /// The session was restored; the text is the reason.
    Restore,
}

impl NoteKind {
    fn as_str(self) -> &'static str {
        match self {
            NoteKind::Note => "note",
            NoteKind::Void => "void",
            NoteKind::Restore => "restore",
        }
    }

    fn parse(text: &str) -> Result<NoteKind> {
        match text {
            "note" => Ok(NoteKind::Note),
            "void" => Ok(NoteKind::Void),
            "restore" => Ok(NoteKind::Restore),
            other => Err(StudyError::Corrupt(format!("a note of kind '{other}'"))),
        }
    }
}

/// One note, as stored.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Note {
    /// What it records.
    pub kind: NoteKind,
    /// Its text.
    pub text: String,
    /// When it was written (UTC, ISO 8601).
    pub created_at: String,
}

/// One thing that happened in a session, for the live view.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// When (UTC, ISO 8601).
    pub at: String,
    /// What: `started`, `part started`, `drag`, `correction`, `ratings`, `query`, `answer`,
    /// `corrections ended`, `statements`, `part finished`, `finished`, or a note's kind.
    pub kind: String,
    /// The part, 1-based, when the event belongs to one (0: the practice round).
    pub part: Option<usize>,
    /// The correction, 1-based, when the event belongs to one.
    pub correction: Option<usize>,
    /// Whether it belongs to the practice round.
    pub practice: bool,
    /// A few words on it ("waypoint 6", "corrected 6, planned 3").
    pub detail: String,
}

/// The participant's latest drag: where they put the cup (or moved the joints) last.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LatestDrag {
    /// Its part, 1-based (0: the practice round).
    pub part: usize,
    /// The correction it would make, 1-based (the plan it corrects has this many before it).
    pub correction: usize,
    /// The waypoint dragged.
    pub waypoint: usize,
    /// The cup's target, when the cup was dragged (none for the joint sliders).
    pub cup: Option<[f64; 3]>,
    /// When (UTC, ISO 8601).
    pub at: String,
}

/// A session's row before its progress is read.
struct Row {
    id: i64,
    token: String,
    participant: String,
    protocol: String,
    scene: String,
    instruction: Option<String>,
    cell: Option<i64>,
    created_at: String,
    finished_at: Option<String>,
    voided_at: Option<String>,
    void_reason: Option<String>,
}

/// A block's state.
struct BlockState {
    norm: String,
    started: bool,
    stopped: bool,
    finished: bool,
    practice: bool,
}

/// The part number (1-based; 0 for the practice round) of the block at `position` of a
/// session with `practice` practice blocks (0 or 1, always first).
fn part_of(position: usize, practice: usize) -> usize {
    (position + 1).saturating_sub(practice)
}

const SESSION_COLUMNS: &str = "id, token, COALESCE(participant, ''), protocol, scene, instruction,
    cell, created_at, finished_at, voided_at, void_reason";

fn row(r: &rusqlite::Row<'_>) -> rusqlite::Result<Row> {
    Ok(Row {
        id: r.get(0)?,
        token: r.get(1)?,
        participant: r.get(2)?,
        protocol: r.get(3)?,
        scene: r.get(4)?,
        instruction: r.get(5)?,
        cell: r.get(6)?,
        created_at: r.get(7)?,
        finished_at: r.get(8)?,
        voided_at: r.get(9)?,
        void_reason: r.get(10)?,
    })
}

/// The events of a session, newest first: one SELECT per kind, each giving
/// (at, kind, block, iteration, detail).
const EVENTS: &str = "
SELECT at, kind, block, iteration, detail FROM (
    SELECT created_at AS at, 'started' AS kind, NULL AS block, NULL AS iteration,
           'cell ' || COALESCE(cell, '-') AS detail, 0 AS rank
        FROM sessions WHERE id = ?1
    UNION ALL SELECT started_at, 'part started', position, NULL, norm, 1
        FROM blocks WHERE session_id = ?1 AND started_at IS NOT NULL
    UNION ALL SELECT created_at, 'drag', block, iteration + 1, 'waypoint ' || waypoint, 2
        FROM previews WHERE session_id = ?1
    UNION ALL SELECT created_at, 'correction', block, iteration + 1, 'waypoint ' || waypoint, 3
        FROM corrections WHERE session_id = ?1
    UNION ALL SELECT created_at, 'query', block, iteration + 1, norm_0 || ' or ' || norm_1, 4
        FROM queries WHERE session_id = ?1
    UNION ALL SELECT created_at, 'ratings', block, iteration + 1,
           'corrected ' || corrected || ', planned ' || planned, 5
        FROM ratings WHERE session_id = ?1
    UNION ALL SELECT answered_at, 'answer', block, iteration + 1, 'chose ' || chosen, 6
        FROM queries WHERE session_id = ?1 AND answered_at IS NOT NULL
    UNION ALL SELECT stopped_at, 'corrections ended', position, NULL,
           CASE stop_reason WHEN 'right-now' THEN 'It''s right now' ELSE 'the limit' END, 7
        FROM blocks WHERE session_id = ?1 AND stopped_at IS NOT NULL
    UNION ALL SELECT max(created_at), 'statements', block, NULL, count(*) || ' answered', 8
        FROM statements WHERE session_id = ?1 GROUP BY block
    UNION ALL SELECT finished_at, 'part finished', position, NULL, norm, 9
        FROM blocks WHERE session_id = ?1 AND finished_at IS NOT NULL
    UNION ALL SELECT finished_at, 'finished', NULL, NULL, '', 10
        FROM sessions WHERE id = ?1 AND finished_at IS NOT NULL
    UNION ALL SELECT created_at, kind, NULL, NULL, text, 11
        FROM notes WHERE session_id = ?1
)
ORDER BY at DESC, rank DESC LIMIT ?2";

/// Where a session with these blocks is: `current` is its first unfinished block, and
/// `awaiting` says whether the correction that led to that block's latest plan still waits
/// for its ratings and for the answer to its query.
fn phase_of(blocks: &[BlockState], current: Option<usize>, awaiting: (bool, bool)) -> Phase {
    let (unrated, unanswered) = awaiting;
    match current {
        None => Phase::Done,
        Some(b) if !blocks[b].started => Phase::Goal,
        Some(_) if unrated => Phase::Rate,
        Some(_) if unanswered => Phase::Ask,
        Some(b) if blocks[b].stopped => Phase::Statements,
        Some(_) => Phase::Correct,
    }
}

impl Store {
    /// Every study session, newest first.
    pub fn study_sessions(&self) -> Result<Vec<StudySession>> {
        let rows = {
            let mut statement = self
                .conn
                .prepare(&format!(
                    "SELECT {SESSION_COLUMNS} FROM sessions WHERE mode = 'study' ORDER BY id DESC"
                ))
                .map_err(StudyError::db("list the study sessions"))?;
            statement
                .query_map([], row)
                .map_err(StudyError::db("list the study sessions"))?
                .collect::<rusqlite::Result<Vec<_>>>()
                .map_err(StudyError::db("list the study sessions"))?
        };
        rows.into_iter().map(|r| self.complete(r)).collect()
    }

    /// The study session with `token`, or 404.
    pub fn study_session(&self, token: &str) -> Result<StudySession> {
        let found = self
            .conn
            .query_row(
                &format!(
                    "SELECT {SESSION_COLUMNS} FROM sessions WHERE mode = 'study' AND token = ?1"
                ),
                [token],
                row,
            )
            .optional()
            .map_err(StudyError::db("load a study session"))?;
        match found {
            Some(r) => self.complete(r),
            None => Err(StudyError::NotFound(format!(
                "no study session '{token}' (exploration sessions are not part of the study)"
            ))),
        }
    }

    fn id_of(&self, token: &str) -> Result<i64> {
        self.conn
            .query_row(
                "SELECT id FROM sessions WHERE mode = 'study' AND token = ?1",
                [token],
                |r| r.get(0),
            )
            .optional()
            .map_err(StudyError::db("look up a study session"))?
            .ok_or_else(|| {
                StudyError::NotFound(format!(
                    "no study session '{token}' (exploration sessions are not part of the study)"
                ))
            })
    }

    /// A session's row with its blocks, progress, latest activity and number of notes.
    fn complete(&self, r: Row) -> Result<StudySession> {
        let db = |what: &'static str| StudyError::db(format!("read the progress of {what}"));
        let blocks = {
            let mut statement = self
                .conn
                .prepare(
                    "SELECT norm, started_at IS NOT NULL, stopped_at IS NOT NULL,
                            finished_at IS NOT NULL, practice
                     FROM blocks WHERE session_id = ?1 ORDER BY position",
                )
                .map_err(db("a session"))?;
            statement
                .query_map([r.id], |b| {
                    Ok(BlockState {
                        norm: b.get(0)?,
                        started: b.get(1)?,
                        stopped: b.get(2)?,
                        finished: b.get(3)?,
                        practice: b.get(4)?,
                    })
                })
                .map_err(db("a session"))?
                .collect::<rusqlite::Result<Vec<_>>>()
                .map_err(db("a session"))?
        };
        if blocks.is_empty() {
            return Err(StudyError::Corrupt(format!(
                "session {} has no parts",
                r.token
            )));
        }
        let current = blocks.iter().position(|b| !b.finished);
        let block = current.unwrap_or(blocks.len() - 1);
        let latest: i64 = self
            .conn
            .query_row(
                "SELECT COALESCE(max(iteration), 0) FROM plans WHERE session_id = ?1 AND block = ?2",
                params![r.id, block],
                |x| x.get(0),
            )
            .map_err(db("a session's plans"))?;
        let awaiting = if latest > 0 {
            self.conn
                .query_row(
                    "SELECT
                        NOT EXISTS (SELECT 1 FROM ratings
                                    WHERE session_id = ?1 AND block = ?2 AND iteration = ?3),
                        EXISTS (SELECT 1 FROM queries WHERE session_id = ?1 AND block = ?2
                                AND iteration = ?3 AND choice IS NULL)",
                    params![r.id, block, latest - 1],
                    |x| Ok((x.get(0)?, x.get(1)?)),
                )
                .map_err(db("a session's last correction"))?
        } else {
            (false, false)
        };
        let (last_activity, notes): (Option<String>, usize) = self
            .conn
            .query_row(
                "SELECT max(at), (SELECT count(*) FROM notes WHERE session_id = ?1) FROM (
                    SELECT max(created_at) AS at FROM previews WHERE session_id = ?1
                    UNION ALL SELECT max(created_at) FROM plans WHERE session_id = ?1
                    UNION ALL SELECT max(created_at) FROM ratings WHERE session_id = ?1
                    UNION ALL SELECT max(answered_at) FROM queries WHERE session_id = ?1
                    UNION ALL SELECT max(created_at) FROM statements WHERE session_id = ?1
                    UNION ALL SELECT max(max(COALESCE(started_at, '')), max(COALESCE(stopped_at, '')))
                        FROM blocks WHERE session_id = ?1)",
                [r.id],
                |x| Ok((x.get(0)?, x.get(1)?)),
            )
            .map_err(db("a session's activity"))?;
        let finished = r.finished_at.is_some();
        let practice = blocks.iter().filter(|b| b.practice).count();
        let progress = Progress {
            phase: phase_of(&blocks, current, awaiting),
            practice: blocks[block].practice,
            part: part_of(block, practice),
            parts: blocks.len() - practice,
            corrections: latest as usize,
            finished,
        };
        let voided = match (r.voided_at, r.void_reason) {
            (Some(at), reason) => Some(Voided {
                at,
                reason: reason.unwrap_or_default(),
            }),
            (None, _) => None,
        };
        Ok(StudySession {
            token: r.token,
            participant: r.participant,
            protocol: r.protocol,
            scene: r.scene,
            instruction: r.instruction,
            cell: r
                .cell
                .map(|c| usize::try_from(c).map_err(|_| StudyError::Corrupt(format!("cell {c}"))))
                .transpose()?,
            order: blocks
                .into_iter()
                .filter(|b| !b.practice)
                .map(|b| b.norm)
                .collect(),
            progress,
            last_activity: last_activity
                .filter(|a| *a > r.created_at)
                .unwrap_or_else(|| r.created_at.clone()),
            created_at: r.created_at,
            finished_at: r.finished_at,
            voided,
            notes,
        })
    }

    /// The latest `limit` events of the study session with `token`, newest first.
    pub fn events(&self, token: &str, limit: usize) -> Result<Vec<Event>> {
        let id = self.id_of(token)?;
        let practice = self.practice_blocks(id)?;
        let mut statement = self
            .conn
            .prepare(EVENTS)
            .map_err(StudyError::db("read a session's events"))?;
        let rows = statement
            .query_map(params![id, limit as i64], |r| {
                let block = r.get::<_, Option<i64>>(2)?.map(|b| b as usize);
                Ok(Event {
                    at: r.get(0)?,
                    kind: r.get(1)?,
                    part: block.map(|b| part_of(b, practice)),
                    correction: r.get::<_, Option<i64>>(3)?.map(|i| i as usize),
                    practice: block.is_some_and(|b| b < practice),
                    detail: r.get(4)?,
                })
            })
            .map_err(StudyError::db("read a session's events"))?;
        rows.collect::<rusqlite::Result<Vec<_>>>()
            .map_err(StudyError::db("read a session's events"))
    }

    /// How many practice blocks the session `id` has (0 or 1, always first).
    fn practice_blocks(&self, id: i64) -> Result<usize> {
        self.conn
            .query_row(
                "SELECT count(*) FROM blocks WHERE session_id = ?1 AND practice = 1",
                [id],
                |r| r.get::<_, i64>(0),
            )
            .map(|n| n as usize)
            .map_err(StudyError::db("count a session's practice rounds"))
    }

    /// The latest drag of the study session with `token`, if it has one.
    pub fn latest_drag(&self, token: &str) -> Result<Option<LatestDrag>> {
        let id = self.id_of(token)?;
        let practice = self.practice_blocks(id)?;
        let row: Option<(i64, i64, i64, Option<String>, String)> = self
            .conn
            .query_row(
                "SELECT block, iteration, waypoint, cup, created_at FROM previews
                 WHERE session_id = ?1 ORDER BY id DESC LIMIT 1",
                [id],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)),
            )
            .optional()
            .map_err(StudyError::db("read a session's latest drag"))?;
        row.map(|(block, iteration, waypoint, cup, at)| {
            Ok(LatestDrag {
                part: part_of(block as usize, practice),
                correction: iteration as usize + 1,
                waypoint: waypoint as usize,
                cup: cup
                    .map(|c| super::from_json(&c, "previews.cup"))
                    .transpose()?,
                at,
            })
        })
        .transpose()
    }

    /// The notes of the study session with `token`, oldest first.
    pub fn notes(&self, token: &str) -> Result<Vec<Note>> {
        let id = self.id_of(token)?;
        let mut statement = self
            .conn
            .prepare("SELECT kind, text, created_at FROM notes WHERE session_id = ?1 ORDER BY id")
            .map_err(StudyError::db("read a session's notes"))?;
        let rows = statement
            .query_map([id], |r| {
                Ok((
                    r.get::<_, String>(0)?,
                    r.get::<_, String>(1)?,
                    r.get::<_, String>(2)?,
                ))
            })
            .map_err(StudyError::db("read a session's notes"))?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(StudyError::db("read a session's notes"))?;
        rows.into_iter()
            .map(|(kind, text, created_at)| {
                Ok(Note {
                    kind: NoteKind::parse(&kind)?,
                    text,
                    created_at,
                })
            })
            .collect()
    }

    /// Adds a note to the study session with `token`.
    pub fn add_note(&mut self, token: &str, text: &str) -> Result<()> {
        let id = self.id_of(token)?;
        self.conn
            .execute(
                "INSERT INTO notes (session_id, kind, text) VALUES (?1, ?2, ?3)",
                params![id, NoteKind::Note.as_str(), text],
            )
            .map_err(StudyError::db("add a note"))?;
        Ok(())
    }

    /// Voids the study session with `token` (it stays, but counts in neither the balance
    /// nor the analysis) for `reason`, with a note saying so; or restores it (`void` false).
    /// Refused (409, nothing written) if it already is in that state.
    pub fn set_voided(&mut self, token: &str, void: bool, reason: &str) -> Result<()> {
        let id = self.id_of(token)?;
        let tx = self.transaction()?;
        let changed = if void {
            tx.execute(
                "UPDATE sessions SET voided_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now'),
                        void_reason = ?2
                 WHERE id = ?1 AND voided_at IS NULL",
                params![id, reason],
            )
        } else {
            tx.execute(
                "UPDATE sessions SET voided_at = NULL, void_reason = NULL
                 WHERE id = ?1 AND voided_at IS NOT NULL",
                [id],
            )
        }
        .map_err(StudyError::db("void or restore a session"))?;
        if changed != 1 {
            let when: Option<String> = tx
                .query_row("SELECT voided_at FROM sessions WHERE id = ?1", [id], |r| {
                    r.get(0)
                })
                .map_err(StudyError::db("look up a void"))?;
            return Err(StudyError::Conflict(match when {
                Some(at) => format!("session {token} is voided already (since {at})"),
                None => format!("session {token} is not voided: there is nothing to restore"),
            }));
        }
        let kind = if void {
            NoteKind::Void
        } else {
            NoteKind::Restore
        };
        tx.execute(
            "INSERT INTO notes (session_id, kind, text) VALUES (?1, ?2, ?3)",
            params![id, kind.as_str(), reason],
        )
        .map_err(StudyError::db("note a void"))?;
        Self::commit(tx, "a void")
    }
}
