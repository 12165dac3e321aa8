//! A session: one person's run through the studio, in memory and in the database.
//!
//! A study session walks through its blocks (one norm each, in the assigned order), after a
//! practice block when the protocol has one:
//!
//! ```text
//! goal -> correct -> rate [-> ask] -> correct -> rate [-> ask] ... -> statements -> goal (next norm) ... -> done
//! ```
//!
//! The practice block runs the same way on its own scene, with its own norm and number of
//! corrections; its `statements` phase asks none (the page shows that the practice is over)
//! and its rows are marked as practice, left out of the export and the analysis.
//!
//! `goal` shows the optimal trajectory; `correct` takes drags and one correction; `rate` takes
//! the two ratings of that iteration; `ask` (under an adaptive norm, when the protocol asks)
//! takes the answer to "which one did you mean?"; after `max_corrections` corrections, or
//! "It's right now", `statements` takes the block's statements. An exploration session stays
//! in `correct`, but for `ask` after a correction that asked.
//!
//! Every action checks the request and the phase, computes, writes the database, and only
//! then changes the session in memory: memory is never ahead of the database, so a session
//! rebuilt from the database after a restart ([`Session::resume`]) is the session that was.

mod actions;
mod create;
mod intake;
mod view;

use std::sync::{Arc, Mutex};

use amend_core::{Belief, Goal, Interpreter, Learner, Trajectory};

pub use actions::{
    AnswerRequest, CorrectRequest, DragAnswer, DragRequest, RatingsRequest, ServerTimes,
    StatementsRequest, TimingRequest,
};
pub use create::CreateRequest;
pub use view::SessionView;

use crate::error::{Result, StudioError};
use crate::protocol::{Instruction, NamedNorm, Protocol};
use crate::store::{Store, StoredObservation, StoredQuery, StoredSession};
use crate::world::SceneWorld;
use amend_study::StudyError;

pub use amend_study::Phase;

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

/// One norm's part of a session, or the practice round.
#[derive(Debug, Clone)]
struct Block {
    norm: NamedNorm,
    label: String,
    /// Its scene: the session's, or the practice round's own.
    world: Arc<SceneWorld>,
    /// Whether this is the practice round.
    practice: bool,
}

/// The session's learner and interpreter, and the norm (by name) and rate they learn at.
///
/// A study part keeps one learner through all its corrections, so a learner with a belief
/// (kalman) carries it from one correction to the next; likewise one interpreter, so an
/// adaptive part's belief over norms grows with every correction (and every answer to a
/// query). In exploration the norm may change from one correction to the next, and with it
/// the rate: both are then started afresh, the learner from the current weights at the new
/// norm's rate, the interpreter from a uniform belief.
struct SessionLearner {
    learner: Box<dyn Learner>,
    interpreter: Interpreter,
    norm: String,
}

impl std::fmt::Debug for SessionLearner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SessionLearner")
            .field("norm", &self.norm)
            .field("weights", &self.learner.weights())
            .field(
                "belief",
                &self.interpreter.belief().map(Belief::probabilities),
            )
            .finish_non_exhaustive()
    }
}

/// The belief's labels and probabilities, as stored with a correction.
fn belief_state(interpreter: &Interpreter) -> Option<(Vec<String>, Vec<f64>)> {
    interpreter.belief().map(|b| {
        (
            b.candidates().iter().map(|c| c.to_string()).collect(),
            b.probabilities(),
        )
    })
}

impl SessionLearner {
    /// A learner for `norm` at its rate, starting from `initial`, and a fresh interpreter.
    fn new(protocol: &Protocol, norm: &NamedNorm, initial: &[f64]) -> Result<Self> {
        let learner = protocol
            .learner
            .build(initial.len(), norm.beta, initial)
            .map_err(amend_learn::LearnError::from)?;
        Ok(SessionLearner {
            learner,
            interpreter: norm.start()?,
            norm: norm.name.clone(),
        })
    }

    /// A copy to step with, so that the session's own learner changes only once the step is
    /// recorded.
    fn duplicate(&self) -> Self {
        SessionLearner {
            learner: self.learner.clone_box(),
            interpreter: self.interpreter.clone(),
            norm: self.norm.clone(),
        }
    }

    /// The learner for a correction under `norm`: this one if it learns at that norm, else a
    /// fresh one from the current weights (exploration only).
    fn for_norm(&self, protocol: &Protocol, norm: &NamedNorm) -> Result<Option<SessionLearner>> {
        if self.norm == norm.name {
            return Ok(None);
        }
        Ok(Some(Self::new(protocol, norm, self.learner.weights())?))
    }

    /// The interpreter a correction (or a preview) under `norm` reads with: a copy of this
    /// one if it reads at that norm, else a fresh one.
    fn interpreter_for(&self, norm: &NamedNorm) -> Result<Interpreter> {
        if self.norm == norm.name {
            Ok(self.interpreter.clone())
        } else {
            Ok(norm.start()?)
        }
    }

    /// The learner and interpreter of a part rebuilt from its stored corrections, replayed
    /// in order from w_0 = 0 and a uniform belief through the same steps as when they were
    /// made (each answered query's answer after its correction); the weights, and the
    /// belief after every correction and every answer, must be the stored ones, bit for bit.
    fn replay(
        protocol: &Protocol,
        first: &NamedNorm,
        world: &SceneWorld,
        observations: &[StoredObservation],
        norm_named: impl Fn(&str, f64) -> Result<NamedNorm>,
    ) -> Result<Self> {
        let features = world.feature_names().len();
        let mut current = Self::new(protocol, first, &vec![0.0; features])?;
        for o in observations {
            let correction = o.iteration + 1;
            let norm = norm_named(&o.norm, o.beta)?;
            if let Some(fresh) = current.for_norm(protocol, &norm)? {
                current = fresh;
            }
            // The interpreter reads the stored correction as it did (an adaptive one takes it
            // as evidence) and must give the stored extrapolation.
            if current.interpreter.belief().is_some() {
                let read = current
                    .interpreter
                    .interpret(&o.plan, std::slice::from_ref(&o.correction), Goal::Fixed)
                    .map_err(amend_learn::LearnError::from)?;
                if read != o.corrected {
                    return Err(StudioError::Corrupt(format!(
                        "replaying correction {correction} under {} gives another extrapolation than the stored one",
                        o.norm
                    )));
                }
            }
            let replayed = belief_state(&current.interpreter);
            if replayed != o.belief {
                return Err(StudioError::Corrupt(format!(
                    "replaying correction {correction} under {} gives the belief {replayed:?}, but {:?} is stored",
                    o.norm, o.belief
                )));
            }
            // The geometry is recomputed from the stored plan and correction, by the same code
            // as when the correction was made (in the interpreter's norm: the belief's mode).
            let geometry = amend_learn::geometry_for(
                current.learner.as_ref(),
                world.task(),
                current.interpreter.norm(),
                &o.plan,
                &o.corrected,
                std::slice::from_ref(&o.correction),
            )?;
            let efficiency_change = amend_learn::efficiency_change_for(
                current.learner.as_ref(),
                world.task(),
                &o.plan,
                &o.corrected,
            );
            let observed = amend_learn::Observed {
                phi: o.phi.clone(),
                phi_corrected: o.phi_corrected.clone(),
                geometry,
                efficiency_change,
                ranges: amend_learn::ranges_for(current.learner.as_ref(), world.task()),
            };
            amend_learn::learn(current.learner.as_mut(), &observed)?;
            if current.learner.weights() != o.weights_after.as_slice() {
                return Err(StudioError::Corrupt(format!(
                    "replaying correction {correction} gives weights {:?}, but {:?} are stored",
                    current.learner.weights(),
                    o.weights_after
                )));
            }
            if let Some(query) = &o.query {
                current.replay_query(query, correction)?;
            }
        }
        Ok(current)
    }

    /// Replays a stored query after its correction: it was asked of this belief (the stored
    /// belief when asked is checked above), and an answer moves the belief as it did.
    fn replay_query(&mut self, query: &StoredQuery, correction: usize) -> Result<()> {
        let corrupt = |m: String| {
            StudioError::Corrupt(format!("the query after correction {correction}: {m}"))
        };
        let Interpreter::Adaptive(belief) = &mut self.interpreter else {
            return Err(corrupt("it was asked under a fixed norm".into()));
        };
        if belief.probabilities() != query.probabilities {
            return Err(corrupt(format!(
                "the belief replays to {:?}, but it was asked of {:?}",
                belief.probabilities(),
                query.probabilities
            )));
        }
        let Some(choice) = query.choice else {
            return Ok(());
        };
        let (chosen, over) = match choice {
            0 => (query.candidates[0], query.candidates[1]),
            1 => (query.candidates[1], query.candidates[0]),
            other => return Err(corrupt(format!("choice {other}"))),
        };
        belief
            .prefer(chosen, over, query.reliability)
            .map_err(|e| corrupt(e.to_string()))?;
        if query.probabilities_after.as_deref() != Some(belief.probabilities().as_slice()) {
            return Err(corrupt(format!(
                "the answer replays to the belief {:?}, but {:?} is stored",
                belief.probabilities(),
                query.probabilities_after
            )));
        }
        Ok(())
    }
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
    blocks: Vec<Block>,
    block: usize,
    phase: Phase,
    iteration: usize,
    plan: Trajectory,
    weights: Vec<f64>,
    learner: SessionLearner,
    corrected: Option<Trajectory>,
    /// The query about the last correction, until it is answered.
    query: Option<StoredQuery>,
    /// Whether the consent and demographics are in the database.
    intake_given: bool,
}

/// Runs `f` on the store, whatever a panicking holder left behind (every write is a
/// transaction, so the database itself is consistent).
pub(crate) fn with_store<R, E: Into<StudioError>>(
    store: &Mutex<Store>,
    f: impl FnOnce(&mut Store) -> std::result::Result<R, E>,
) -> Result<R> {
    let mut guard = store
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    f(&mut guard).map_err(Into::into)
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

    /// The current block's scene.
    fn world(&self) -> &Arc<SceneWorld> {
        &self.blocks[self.block].world
    }

    /// Whether the current block is the practice round.
    fn practicing(&self) -> bool {
        self.blocks[self.block].practice
    }

    /// Corrections allowed in the current block.
    fn max_corrections(&self) -> usize {
        match (&self.protocol.practice, self.practicing()) {
            (Some(practice), true) => practice.max_corrections,
            _ => self.protocol.max_corrections,
        }
    }

    /// Rebuilds a session from the database. `protocol` is the session's own (parsed from
    /// the TOML stored with it) and `worlds` the scene of each stored block, in order.
    pub fn resume(
        stored: StoredSession,
        protocol: Arc<Protocol>,
        worlds: Vec<Arc<SceneWorld>>,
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
        let explore = mode == Mode::Explore;
        let norm_named = |name: &str, beta: f64| -> Result<NamedNorm> {
            protocol
                .stored_norm(name, beta, explore)
                .map_err(|e| corrupt(format!("norm '{name}': {e}")))
        };
        if worlds.len() != stored.blocks.len() {
            return Err(corrupt(format!(
                "{} scenes for {} blocks",
                worlds.len(),
                stored.blocks.len()
            )));
        }
        let blocks = stored
            .blocks
            .iter()
            .zip(worlds)
            .map(|(b, world)| {
                Ok(Block {
                    norm: norm_named(&b.norm, b.beta)?,
                    label: b.label.clone(),
                    world,
                    practice: b.practice.is_some(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        if blocks.is_empty() {
            return Err(corrupt("no blocks".into()));
        }
        let current = stored.blocks.iter().position(|b| !b.finished);
        let block = current.unwrap_or(blocks.len() - 1);
        let id = stored.id;
        let (latest, rated, corrected, observations) = with_store(store, |s| {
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
            Ok::<_, StudioError>((latest, rated, corrected, s.observations(id, block)?))
        })?;
        let state = &stored.blocks[block];
        // A query is pending if the latest correction raised one that is not answered.
        let pending = observations
            .last()
            .filter(|o| o.iteration + 1 == latest.iteration)
            .and_then(|o| o.query.clone())
            .filter(|q| q.choice.is_none());
        let phase = match (mode, current) {
            (Mode::Explore, _) if pending.is_some() => Phase::Ask,
            (Mode::Explore, _) => Phase::Correct,
            (Mode::Study, None) => Phase::Done,
            (Mode::Study, Some(_)) if !state.started => Phase::Goal,
            (Mode::Study, Some(_)) if !rated => Phase::Rate,
            (Mode::Study, Some(_)) if pending.is_some() => Phase::Ask,
            (Mode::Study, Some(_)) if state.stopped => Phase::Statements,
            (Mode::Study, Some(_)) => Phase::Correct,
        };
        let world = &blocks[block].world;
        if latest.weights.len() != world.feature_names().len() {
            return Err(corrupt(format!(
                "{} weights for {} features",
                latest.weights.len(),
                world.feature_names().len()
            )));
        }
        let learner = SessionLearner::replay(
            &protocol,
            &blocks[block].norm,
            world,
            &observations,
            norm_named,
        )?;
        if learner.learner.weights() != latest.weights.as_slice() {
            return Err(corrupt(format!(
                "the learner replayed to weights {:?}, but the latest plan has {:?}",
                learner.learner.weights(),
                latest.weights
            )));
        }
        let intake_given = with_store(store, |s| Ok::<_, StudyError>(s.intake(id)?.is_some()))?;
        Ok(Session {
            id,
            token: stored.token,
            mode,
            participant: stored.participant,
            instruction,
            protocol,
            blocks,
            block,
            phase,
            iteration: latest.iteration,
            plan: latest.trajectory,
            weights: latest.weights,
            learner,
            corrected: if phase == Phase::Rate {
                corrected
            } else {
                None
            },
            query: pending,
            intake_given,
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
        Phase::Ask => "ask",
        Phase::Statements => "statements",
        Phase::Done => "done",
    }
}
