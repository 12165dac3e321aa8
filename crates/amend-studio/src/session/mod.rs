//! A session: one person's run through the studio, in memory and in the database.
//!
//! A study session walks through its blocks (one norm each, in the assigned order):
//!
//! ```text
//! goal -> correct -> rate -> correct -> rate ... -> statements -> goal (next norm) ... -> done
//! ```
//!
//! `goal` shows the optimal trajectory; `correct` takes drags and one correction; `rate` takes
//! the two ratings of that iteration; after `max_corrections` corrections, or "It's right now",
//! `statements` takes the block's statements. An exploration session stays in `correct`.
//!
//! Every action checks the request and the phase, computes, writes the database, and only
//! then changes the session in memory: memory is never ahead of the database, so a session
//! rebuilt from the database after a restart ([`Session::resume`]) is the session that was.

mod actions;
mod create;
mod view;

use std::sync::{Arc, Mutex};

use amend_core::Trajectory;
use serde::Serialize;

pub use actions::{
    CorrectRequest, DragAnswer, DragRequest, RatingsRequest, ServerTimes, StatementsRequest,
    TimingRequest,
};
pub use create::CreateRequest;
pub use view::SessionView;

use crate::error::{Result, StudioError};
use crate::protocol::{Instruction, NamedNorm, Protocol};
use crate::store::{Store, StoredSession};
use crate::world::SceneWorld;

/// Where a session is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Showing the optimal trajectory before a block's corrections.
    Goal,
    /// Waiting for a correction (or "It's right now").
    Correct,
    /// Waiting for the two ratings of the last correction.
    Rate,
    /// Waiting for the block's statements.
    Statements,
    /// Every block is done.
    Done,
}

/// Study or free exploration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Free exploration: any norm, unlimited corrections, no ratings.
    Explore,
    /// The protocol's study.
    Study,
}

impl Mode {
    /// As stored.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Explore => "explore",
            Mode::Study => "study",
        }
    }
}

/// One norm's part of a session.
#[derive(Debug, Clone)]
struct Block {
    norm: NamedNorm,
    label: String,
}

/// A session in memory.
#[derive(Debug)]
pub struct Session {
    id: i64,
    token: String,
    mode: Mode,
    participant: Option<String>,
    instruction: Option<Instruction>,
    protocol: Arc<Protocol>,
    world: Arc<SceneWorld>,
    blocks: Vec<Block>,
    block: usize,
    phase: Phase,
    iteration: usize,
    plan: Trajectory,
    weights: Vec<f64>,
    corrected: Option<Trajectory>,
}

/// Runs `f` on the store, whatever a panicking holder left behind (every write is a
/// transaction, so the database itself is consistent).
pub(crate) fn with_store<R>(
    store: &Mutex<Store>,
    f: impl FnOnce(&mut Store) -> Result<R>,
) -> Result<R> {
    let mut guard = store
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    f(&mut guard)
}

impl Session {
    /// The session's token.
    pub fn token(&self) -> &str {
        &self.token
    }

    /// Where it is.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Rebuilds a session from the database. `protocol` is the session's own (parsed from
    /// the TOML stored with it) and `world` its scene.
    pub fn resume(
        stored: StoredSession,
        protocol: Arc<Protocol>,
        world: Arc<SceneWorld>,
        store: &Mutex<Store>,
    ) -> Result<Self> {
        let corrupt = |m: String| StudioError::Corrupt(format!("session {}: {m}", stored.token));
        let mode = match stored.mode.as_str() {
            "explore" => Mode::Explore,
            "study" => Mode::Study,
            other => return Err(corrupt(format!("mode '{other}'"))),
        };
        let instruction = stored
            .instruction
            .as_deref()
            .map(|i| i.parse::<Instruction>().map_err(corrupt))
            .transpose()?;
        let blocks = stored
            .blocks
            .iter()
            .map(|b| {
                Ok(Block {
                    norm: NamedNorm {
                        name: b.norm.clone(),
                        norm: b.norm.parse().map_err(|e| corrupt(format!("{e}")))?,
                        beta: b.beta,
                    },
                    label: b.label.clone(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        if blocks.is_empty() {
            return Err(corrupt("no blocks".into()));
        }
        let current = stored.blocks.iter().position(|b| !b.finished);
        let block = current.unwrap_or(blocks.len() - 1);
        let id = stored.id;
        let (latest, rated, corrected) = with_store(store, |s| {
            let latest = s
                .latest_plan(id, block)?
                .ok_or_else(|| corrupt(format!("block {block} has no plan")))?;
            let last = latest.iteration.checked_sub(1);
            let rated = match last {
                Some(i) => s.has_ratings(id, block, i)?,
                None => true,
            };
            let corrected = match last {
                Some(i) if !rated => s.correction(id, block, i)?,
                _ => None,
            };
            Ok((latest, rated, corrected))
        })?;
        let state = &stored.blocks[block];
        let phase = match (mode, current) {
            (Mode::Explore, _) => Phase::Correct,
            (Mode::Study, None) => Phase::Done,
            (Mode::Study, Some(_)) if !state.started => Phase::Goal,
            (Mode::Study, Some(_)) if state.stopped => Phase::Statements,
            (Mode::Study, Some(_)) if !rated => Phase::Rate,
            (Mode::Study, Some(_)) => Phase::Correct,
        };
        if latest.weights.len() != world.feature_names().len() {
            return Err(corrupt(format!(
                "{} weights for {} features",
                latest.weights.len(),
                world.feature_names().len()
            )));
        }
        Ok(Session {
            id,
            token: stored.token,
            mode,
            participant: stored.participant,
            instruction,
            protocol,
            world,
            blocks,
            block,
            phase,
            iteration: latest.iteration,
            plan: latest.trajectory,
            weights: latest.weights,
            corrected: if phase == Phase::Rate {
                corrected
            } else {
                None
            },
        })
    }

    fn expect_phase(&self, wanted: Phase, action: &str) -> Result<()> {
        if self.phase == wanted {
            Ok(())
        } else {
            Err(StudioError::Conflict(format!(
                "cannot {action} now: the session is in phase '{}', expected '{}'",
                phase_name(self.phase),
                phase_name(wanted)
            )))
        }
    }
}

fn phase_name(phase: Phase) -> &'static str {
    match phase {
        Phase::Goal => "goal",
        Phase::Correct => "correct",
        Phase::Rate => "rate",
        Phase::Statements => "statements",
        Phase::Done => "done",
    }
}
