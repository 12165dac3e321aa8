//! What a person does in a session: drag (preview the extrapolation), correct (learn and
//! replan), rate, answer a query, stop, answer the statements. Each checks its request and the
//! phase first.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use amend_core::{Correction, Goal, Interpreter, Trajectory};
use amend_learn::LearnError;
use serde::{Deserialize, Serialize};

use super::{Mode, Phase, Session, SessionLearner, belief_state, with_store};
use crate::error::{Result, StudioError};
use crate::protocol::NamedNorm;
use crate::store::{CorrectionRow, PlanRow, PreviewRow, QueryRow, Store, StoredQuery, TimingRow};
use crate::world::{ArmPose, plan_ms};

/// `POST /api/sessions/{token}/drag`: a waypoint moved, by its cup or by its joints.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DragRequest {
    /// The waypoint being corrected (interior: 1 to n - 2).
    pub waypoint: usize,
    /// Where the cup should be, metres (drag the cup; IK on the server) ...
    #[serde(default)]
    pub cup: Option<[f64; 3]>,
    /// ... or the waypoint's configuration (joint sliders).
    #[serde(default)]
    pub q: Option<Vec<f64>>,
    /// The norm to extrapolate with (exploration only; a study's norm is fixed).
    #[serde(default)]
    pub norm: Option<String>,
}

/// `POST /api/sessions/{token}/correct`: commit a correction.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorrectRequest {
    /// The corrected waypoint.
    pub waypoint: usize,
    /// Its corrected configuration (as a drag answered it).
    pub q: Vec<f64>,
    /// The norm (exploration only).
    #[serde(default)]
    pub norm: Option<String>,
    /// Ask which of the two most probable interpretations was meant, after the correction
    /// (exploration only, under an adaptive norm; a study's protocol decides).
    #[serde(default)]
    pub ask: Option<bool>,
}

/// `POST /api/sessions/{token}/answer`: which interpretation of the last correction the
/// person meant.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnswerRequest {
    /// The option chosen: 0 (the first shown) or 1 (the second).
    pub choice: u8,
}

/// `POST /api/sessions/{token}/ratings`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RatingsRequest {
    /// "The corrected trajectory matches the trajectory that I had in mind", 1 to scale.
    pub corrected: u8,
    /// "The planned trajectory matches the trajectory that I had in mind", 1 to scale.
    pub planned: u8,
}

/// `POST /api/sessions/{token}/statements`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatementsRequest {
    /// One rating per statement, in order, each 1 to scale.
    pub answers: Vec<u8>,
}

/// `POST /api/sessions/{token}/timings`: a latency the page measured.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingRequest {
    /// "drag" (a move to its extrapolation drawn) or "commit" (Correct to the new plan drawn).
    pub kind: String,
    /// Milliseconds, 0 to 600000.
    pub ms: f64,
    /// From the same start to the browser's next animation frame after the drawn one: when
    /// the frame was presented (milliseconds, at least `ms`).
    #[serde(default)]
    pub presented_ms: Option<f64>,
    /// The preview drawn (a drag's answer's `preview`).
    #[serde(default)]
    pub preview: Option<i64>,
}

/// Server-side time of a drag, milliseconds.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ServerTimes {
    /// Inverse kinematics (0 for joint sliders).
    pub ik: f64,
    /// The extrapolation.
    pub extrapolate: f64,
    /// From the request's arrival in the session to the answer, the database write included.
    pub total: f64,
}

/// The answer to a drag.
#[derive(Debug, Clone, Serialize)]
pub struct DragAnswer {
    /// The preview's row id in the database.
    pub preview: i64,
    /// The waypoint.
    pub waypoint: usize,
    /// The corrected configuration.
    pub q: Vec<f64>,
    /// Whether IK kept the cup's orientation.
    pub orientation_kept: bool,
    /// The arm at `q`.
    pub pose: ArmPose,
    /// The extrapolated trajectory.
    pub corrected: Trajectory,
    /// The cup's path along it.
    pub tips: Vec<[f64; 3]>,
    /// Where the time went.
    pub server_ms: ServerTimes,
}

fn ms_since(clock: Instant) -> f64 {
    clock.elapsed().as_secs_f64() * 1e3
}

impl Session {
    /// The norm a request asks for: its own in exploration, the block's in a study.
    fn norm_for(&self, asked: Option<&str>) -> Result<&NamedNorm> {
        match (self.mode, asked) {
            (Mode::Explore, Some(name)) => Ok(self.protocol.explore_norm(name)?),
            (Mode::Explore, None) => Err(StudioError::BadRequest(format!(
                "norm is missing: name one of {}",
                self.protocol
                    .explore_norms
                    .iter()
                    .map(|n| n.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
            (Mode::Study, None) => Ok(&self.blocks[self.block].norm),
            (Mode::Study, Some(_)) => Err(StudioError::BadRequest(
                "norm: a study session's norm is set by the protocol; leave it out".into(),
            )),
        }
    }

    fn check_waypoint(&self, waypoint: usize) -> Result<()> {
        let last = self.plan.len() - 2;
        if (1..=last).contains(&waypoint) {
            Ok(())
        } else {
            Err(StudioError::BadRequest(format!(
                "waypoint {waypoint} cannot be corrected: expected an interior waypoint 1 to {last} (the start and goal are fixed)"
            )))
        }
    }

    fn check_corrections_left(&self) -> Result<()> {
        if self.mode == Mode::Study && self.iteration >= self.max_corrections() {
            return Err(StudioError::Conflict(format!(
                "this part already has its {} corrections",
                self.max_corrections()
            )));
        }
        Ok(())
    }

    /// The trajectory a correction would be read as: under a fixed norm its extrapolation;
    /// under an adaptive one the mixture of the session's belief once it has taken this
    /// correction as evidence (what Correct would learn from), computed on a copy so that the
    /// session's belief does not change.
    fn interpret(&self, waypoint: usize, q: &[f64], norm: &NamedNorm) -> Result<Trajectory> {
        let correction = Correction::new(waypoint, q.to_vec());
        let mut interpreter = self.learner.interpreter_for(norm)?;
        interpreter
            .interpret(&self.plan, std::slice::from_ref(&correction), Goal::Fixed)
            .map_err(|e| {
                StudioError::Unprocessable(format!("extrapolation under {}: {e}", norm.name))
            })
    }

    /// Whether a correction under `norm` is followed by a query: the protocol's `ask` in a
    /// study (for an adaptive part), the request's `ask` when exploring.
    fn asks(&self, norm: &NamedNorm, asked: Option<bool>) -> Result<bool> {
        match (self.mode, asked) {
            (Mode::Study, None) => {
                Ok(self.protocol.ask && norm.is_adaptive() && !self.practicing())
            }
            (Mode::Study, Some(_)) => Err(StudioError::BadRequest(
                "ask: a study session's queries are set by the protocol; leave it out".into(),
            )),
            (Mode::Explore, Some(true)) if !norm.is_adaptive() => {
                Err(StudioError::BadRequest(format!(
                    "ask is true but the norm '{}' is fixed: only an adaptive norm has interpretations to ask about",
                    norm.name
                )))
            }
            (Mode::Explore, asked) => Ok(asked.unwrap_or(false)),
        }
    }

    /// Previews a correction: the configuration (IK for a cup target), the extrapolated
    /// trajectory under the norm, recorded as a preview.
    pub fn drag(&self, request: &DragRequest, store: &Mutex<Store>) -> Result<DragAnswer> {
        let clock = Instant::now();
        self.expect_phase(Phase::Correct, "drag")?;
        self.check_corrections_left()?;
        self.check_waypoint(request.waypoint)?;
        let norm = self.norm_for(request.norm.as_deref())?;
        let ik_clock = Instant::now();
        let (q, orientation_kept) = match (&request.cup, &request.q) {
            (Some(cup), None) => {
                let solution = self
                    .world()
                    .solve_cup(*cup, self.plan.waypoint(request.waypoint))?;
                (solution.q, solution.orientation_kept)
            }
            (None, Some(q)) => {
                self.world().check_configuration(q)?;
                (q.clone(), true)
            }
            _ => {
                return Err(StudioError::BadRequest(
                    "give exactly one of cup ([x, y, z]) and q (the joint values)".into(),
                ));
            }
        };
        let ik_ms = if request.cup.is_some() {
            ms_since(ik_clock)
        } else {
            0.0
        };
        let extrapolate_clock = Instant::now();
        let corrected = self.interpret(request.waypoint, &q, norm)?;
        let extrapolate_ms = ms_since(extrapolate_clock);
        let tips = self.world().tip_path(&corrected)?;
        let pose = self.world().pose(&q)?;
        let before_write = ms_since(clock);
        let preview = with_store(store, |s| {
            s.insert_preview(
                self.id,
                &PreviewRow {
                    block: self.block,
                    iteration: self.iteration,
                    waypoint: request.waypoint,
                    cup: request.cup,
                    q: &q,
                    orientation_kept,
                    norm: &norm.name,
                    corrected: &corrected,
                    ik_ms,
                    extrapolate_ms,
                    total_ms: before_write,
                },
            )
        })?;
        Ok(DragAnswer {
            preview,
            waypoint: request.waypoint,
            q,
            orientation_kept,
            pose,
            corrected,
            tips,
            server_ms: ServerTimes {
                ik: ik_ms,
                extrapolate: extrapolate_ms,
                total: ms_since(clock),
            },
        })
    }

    /// Commits a correction: one learning step (read it under the norm, an adaptive belief
    /// taking it as evidence; let the session's learner observe it; replan warm-started),
    /// recorded with the new plan, the belief and the query it raises in one transaction; the
    /// session's learner, belief and plan change only once that is written.
    pub fn correct(&mut self, request: &CorrectRequest, store: &Mutex<Store>) -> Result<f64> {
        self.expect_phase(Phase::Correct, "correct")?;
        self.check_corrections_left()?;
        self.check_waypoint(request.waypoint)?;
        self.world().check_configuration(&request.q)?;
        let norm = self.norm_for(request.norm.as_deref())?.clone();
        let ask = self.asks(&norm, request.ask)?;
        let mut learner = match self.learner.for_norm(&self.protocol, &norm)? {
            Some(fresh) => fresh,
            None => self.learner.duplicate(),
        };
        let correction = Correction::new(request.waypoint, request.q.clone());
        let step = amend_learn::step_interpreted(
            self.world().task(),
            &self.plan,
            std::slice::from_ref(&correction),
            &mut learner.interpreter,
            learner.learner.as_mut(),
        )
        .map_err(|e| match e {
            LearnError::Core(e) => {
                StudioError::Unprocessable(format!("the correction under {}: {e}", norm.name))
            }
            other => other.into(),
        })?;
        let belief = belief_state(&learner.interpreter);
        let query = match (&learner.interpreter, ask) {
            (Interpreter::Adaptive(b), true) => {
                self.query(b, &correction, self.protocol.ask_reliability)?
            }
            _ => None,
        };
        let row = CorrectionRow {
            block: self.block,
            iteration: self.iteration,
            waypoint: request.waypoint,
            q: &request.q,
            norm: (&norm.name, norm.beta),
            corrected: &step.corrected,
            phi: (&step.phi, &step.phi_corrected),
            weights: (&step.weights_before, &step.weights),
            belief: belief.as_ref().map(|(c, p)| (c.as_slice(), p.as_slice())),
        };
        let query_row = query.as_ref().map(|q| QueryRow {
            waypoint: q.waypoint,
            candidates: q.candidates,
            norms: [&q.norms[0], &q.norms[1]],
            corrected: [&q.corrected[0], &q.corrected[1]],
            probabilities: &q.probabilities,
            reliability: q.reliability,
        });
        let ms = plan_ms(&step.plan);
        let plan_row = PlanRow {
            block: self.block,
            iteration: self.iteration + 1,
            weights: &step.weights,
            trajectory: &step.plan.trajectory,
            status: &step.plan.status,
            score: self.world().score(&step.weights, &step.plan.trajectory),
            ms,
        };
        with_store(store, |s| {
            s.commit_correction(self.id, &row, &plan_row, query_row.as_ref())
        })?;
        self.iteration += 1;
        self.plan = step.plan.trajectory;
        self.weights = step.weights;
        self.learner = learner;
        self.corrected = Some(step.corrected);
        self.phase = match (self.mode, &query) {
            (Mode::Study, _) => Phase::Rate,
            (Mode::Explore, Some(_)) => Phase::Ask,
            (Mode::Explore, None) => Phase::Correct,
        };
        self.query = query;
        Ok(ms)
    }

    /// The query after `correction` of the current plan under `belief` (which has taken it
    /// as evidence): the two most probable candidates (the more probable first, ties to the
    /// earlier candidate), each with its reading of the plan (its extrapolation through this
    /// correction and the earlier corrected points, `Belief::reading`), shown in random
    /// order. None if the belief has one candidate only.
    fn query(
        &self,
        belief: &amend_core::Belief,
        correction: &Correction,
        reliability: f64,
    ) -> Result<Option<StoredQuery>> {
        let p = belief.probabilities();
        if p.len() < 2 {
            return Ok(None);
        }
        let mut order: Vec<usize> = (0..p.len()).collect();
        order.sort_by(|&a, &b| p[b].total_cmp(&p[a]).then(a.cmp(&b)));
        let mut candidates = [order[0], order[1]];
        if rand::random::<bool>() {
            candidates.swap(0, 1);
        }
        let read = |k: usize| {
            belief
                .reading(k, &self.plan, std::slice::from_ref(correction), Goal::Fixed)
                .map_err(|e| {
                    let norm = &belief.candidates()[k];
                    StudioError::Unprocessable(format!("extrapolation under {norm}: {e}"))
                })
        };
        Ok(Some(StoredQuery {
            iteration: self.iteration,
            waypoint: correction.index,
            candidates,
            norms: candidates.map(|k| belief.candidates()[k].to_string()),
            corrected: [read(candidates[0])?, read(candidates[1])?],
            probabilities: p,
            reliability,
            choice: None,
            probabilities_after: None,
        }))
    }

    /// Records which interpretation of the last correction the person meant: the belief
    /// takes the answer as a comparison of the two candidates shown (`Belief::prefer`, with
    /// the protocol's `ask_reliability`), written before the session's belief changes.
    pub fn answer(&mut self, request: &AnswerRequest, store: &Mutex<Store>) -> Result<()> {
        self.expect_phase(Phase::Ask, "answer a query")?;
        let query = self.query.as_ref().ok_or_else(|| {
            StudioError::Conflict("there is no query to answer: correct first".into())
        })?;
        let (chosen, over) = match request.choice {
            0 => (query.candidates[0], query.candidates[1]),
            1 => (query.candidates[1], query.candidates[0]),
            other => {
                return Err(StudioError::BadRequest(format!(
                    "choice is {other}, expected 0 or 1 (the first or the second interpretation shown)"
                )));
            }
        };
        let mut interpreter = self.learner.interpreter.clone();
        let Interpreter::Adaptive(belief) = &mut interpreter else {
            return Err(StudioError::Corrupt(
                "a query is pending under a fixed norm".into(),
            ));
        };
        belief
            .prefer(chosen, over, query.reliability)
            .map_err(|e| StudioError::Corrupt(format!("the pending query: {e}")))?;
        let after = belief.probabilities();
        let chosen_norm = belief.candidates()[chosen].to_string();
        with_store(store, |s| {
            s.answer_query(
                self.id,
                (self.block, query.iteration),
                request.choice,
                &chosen_norm,
                &after,
            )
        })?;
        self.learner.interpreter = interpreter;
        self.query = None;
        self.phase = match self.mode {
            Mode::Explore => Phase::Correct,
            Mode::Study if self.iteration >= self.max_corrections() => Phase::Statements,
            Mode::Study => Phase::Correct,
        };
        Ok(())
    }

    fn check_rating(&self, what: &str, value: u8) -> Result<()> {
        let scale = self.protocol.scale;
        if (1..=scale).contains(&value) {
            Ok(())
        } else {
            Err(StudioError::BadRequest(format!(
                "{what} is {value}, expected a rating from 1 to {scale}"
            )))
        }
    }

    /// Records the two ratings of the last correction; after the last allowed correction the
    /// block's corrections end.
    pub fn rate(&mut self, request: &RatingsRequest, store: &Mutex<Store>) -> Result<()> {
        self.expect_phase(Phase::Rate, "rate")?;
        self.check_rating("corrected", request.corrected)?;
        self.check_rating("planned", request.planned)?;
        let done = self.iteration >= self.max_corrections();
        with_store(store, |s| {
            s.insert_ratings(
                self.id,
                self.block,
                self.iteration - 1,
                (request.corrected, request.planned),
                done.then_some("limit"),
            )
        })?;
        self.corrected = None;
        self.phase = if self.query.is_some() {
            Phase::Ask
        } else if done {
            Phase::Statements
        } else {
            Phase::Correct
        };
        Ok(())
    }

    /// "It's right now": ends the block's corrections.
    pub fn stop(&mut self, store: &Mutex<Store>) -> Result<()> {
        if self.mode == Mode::Explore {
            return Err(StudioError::Conflict(
                "an exploration session has no parts to stop".into(),
            ));
        }
        self.expect_phase(Phase::Correct, "stop")?;
        with_store(store, |s| s.stop_block(self.id, self.block, "right-now"))?;
        self.phase = Phase::Statements;
        Ok(())
    }

    /// The participant has seen the goal and starts correcting.
    pub fn begin(&mut self, store: &Mutex<Store>) -> Result<()> {
        self.expect_phase(Phase::Goal, "begin")?;
        with_store(store, |s| s.begin_block(self.id, self.block))?;
        self.phase = Phase::Correct;
        Ok(())
    }

    /// Records the block's statements and moves to the next block (its first plan, with
    /// w_0 = 0, recorded with them) or ends the session. The practice round has no statements:
    /// its `answers` are empty, and they end the practice.
    pub fn answer_statements(
        &mut self,
        request: &StatementsRequest,
        store: &Mutex<Store>,
    ) -> Result<()> {
        self.expect_phase(Phase::Statements, "answer the statements")?;
        let statements: &[String] = if self.practicing() {
            &[]
        } else {
            &self.protocol.text.statements
        };
        if request.answers.len() != statements.len() {
            return Err(StudioError::BadRequest(if self.practicing() {
                format!(
                    "answers has {} ratings, expected none: the practice round has no statements",
                    request.answers.len()
                )
            } else {
                format!(
                    "answers has {} ratings, expected {} (one per statement)",
                    request.answers.len(),
                    statements.len()
                )
            }));
        }
        for (k, &a) in request.answers.iter().enumerate() {
            self.check_rating(&format!("answers[{k}]"), a)?;
        }
        let pairs: Vec<(&str, u8)> = statements
            .iter()
            .map(String::as_str)
            .zip(request.answers.iter().copied())
            .collect();
        let next = self.block + 1;
        let next_world = self.blocks.get(next).map(|b| Arc::clone(&b.world));
        let zero = vec![0.0; next_world.as_ref().map_or(0, |w| w.feature_names().len())];
        let first = next_world.as_ref().map(|w| w.first_plan()).transpose()?;
        let row = first
            .as_ref()
            .zip(next_world.as_ref())
            .map(|(p, w)| PlanRow {
                block: next,
                iteration: 0,
                weights: &zero,
                trajectory: &p.trajectory,
                status: &p.status,
                score: w.score(&zero, &p.trajectory),
                ms: plan_ms(p),
            });
        let learner = if next < self.blocks.len() {
            Some(SessionLearner::new(
                &self.protocol,
                &self.blocks[next].norm,
                &zero,
            )?)
        } else {
            None
        };
        with_store(store, |s| {
            s.finish_block(self.id, self.block, &pairs, row.as_ref())
        })?;
        match first {
            Some(plan) => {
                self.block = next;
                self.iteration = 0;
                self.plan = plan.trajectory;
                self.weights = zero;
                if let Some(learner) = learner {
                    self.learner = learner;
                }
                self.phase = Phase::Goal;
            }
            None => self.phase = Phase::Done,
        }
        Ok(())
    }

    /// Records a latency the page measured.
    pub fn record_timing(&self, request: &TimingRequest, store: &Mutex<Store>) -> Result<()> {
        let kind = match request.kind.as_str() {
            "drag" => "drag",
            "commit" => "commit",
            other => {
                return Err(StudioError::BadRequest(format!(
                    "kind '{}' is unknown, expected 'drag' or 'commit'",
                    other.chars().take(60).collect::<String>()
                )));
            }
        };
        if !(request.ms.is_finite() && (0.0..=600_000.0).contains(&request.ms)) {
            return Err(StudioError::BadRequest(format!(
                "ms is {}, expected a duration from 0 to 600000 milliseconds",
                request.ms
            )));
        }
        if let Some(presented) = request.presented_ms
            && !(presented.is_finite() && (request.ms..=600_000.0).contains(&presented))
        {
            return Err(StudioError::BadRequest(format!(
                "presented_ms is {presented}, expected a duration from ms ({}) to 600000 milliseconds: the frame is presented after it is drawn",
                request.ms
            )));
        }
        if request.preview.is_some() && kind != "drag" {
            return Err(StudioError::BadRequest(
                "preview: only a drag's timing names a preview; leave it out".into(),
            ));
        }
        with_store(store, |s| {
            if let Some(id) = request.preview
                && !s.has_preview(self.id, id)?
            {
                return Err(StudioError::BadRequest(format!(
                    "preview {id} is not one of this session's previews"
                )));
            }
            Ok(s.insert_timing(
                self.id,
                &TimingRow {
                    kind,
                    ms: request.ms,
                    presented_ms: request.presented_ms,
                    preview: request.preview,
                },
            )?)
        })
    }
}
