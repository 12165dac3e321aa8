//! The study's results as read back from the database: per participant and norm, the plans'
//! costs, the ratings and the statements. Export and analysis both start here.

pub mod effort;

use std::collections::BTreeMap;
use std::path::Path;

use rusqlite::{Connection, params};

use crate::error::{Result, StudyError};
use crate::protocol::Protocol;
use crate::store::{from_json, open_connection};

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
    /// Whether the statements are in.
    pub finished: bool,
    /// What each correction and rating took: durations, drags, distance dragged.
    pub effort: effort::BlockEffort,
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
}

/// Opens an existing database (refusing to create one).
pub fn open_existing(path: &Path) -> Result<Connection> {
    if !path.is_file() {
        return Err(StudyError::Io {
            context: format!("no study database at {}", path.display()),
            source: std::io::Error::from(std::io::ErrorKind::NotFound),
        });
    }
    open_connection(path)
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

/// Every study session in the database, oldest first; voided ones (the experimenter's view)
/// are left out of the analysis and the export.
pub fn load(conn: &Connection) -> Result<Vec<ParticipantData>> {
    type SessionRow = (
        i64,
        String,
        String,
        String,
        String,
        String,
        Option<i64>,
        String,
    );
    let mut stmt = conn
        .prepare(
            "SELECT id, COALESCE(participant, ''), token, protocol, scene, COALESCE(instruction, ''),
                    cell, protocol_toml
             FROM sessions WHERE mode = 'study' AND voided_at IS NULL ORDER BY id",
        )
        .map_err(StudyError::db("read sessions"))?;
    let sessions: Vec<SessionRow> = stmt
        .query_map([], |r| {
            Ok((
                r.get(0)?,
                r.get(1)?,
                r.get(2)?,
                r.get(3)?,
                r.get(4)?,
                r.get(5)?,
                r.get(6)?,
                r.get(7)?,
            ))
        })
        .map_err(StudyError::db("read sessions"))?
        .collect::<rusqlite::Result<Vec<_>>>()
        .map_err(StudyError::db("read sessions"))?;
    let mut protocols: BTreeMap<String, (usize, u8, Vec<usize>, bool)> = BTreeMap::new();
    let mut out = Vec::new();
    for (id, participant, token, protocol, scene, instruction, cell, toml) in sessions {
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
            "SELECT position, norm, label, COALESCE(stop_reason, ''), finished_at IS NOT NULL
             FROM blocks WHERE session_id = ?1 AND practice = 0 ORDER BY position",
            id,
            |r| {
                Ok(BlockData {
                    position: r.get::<_, i64>(0)? as usize,
                    norm: r.get(1)?,
                    label: r.get(2)?,
                    stopped_early: r.get::<_, String>(3)? == "right-now",
                    finished: r.get(4)?,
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
        });
    }
    Ok(out)
}
