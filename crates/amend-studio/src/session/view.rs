//! What the page is told about a session. A study participant's view never names a norm and
//! shows weights only if the protocol says so.

use amend_core::Trajectory;
use serde::Serialize;

use super::{Mode, Phase, Session};
use crate::error::Result;
use crate::world::{ArmPose, Geometry, PlanScore};

/// Configurations drawn per segment when the arm moves along a trajectory.
pub const ANIMATION_SUBSTEPS: usize = 4;

/// A trajectory as the page draws it.
#[derive(Debug, Clone, Serialize)]
pub struct PathView {
    /// The waypoints' joint values.
    pub waypoints: Vec<Vec<f64>>,
    /// The cup's position at every waypoint.
    pub tips: Vec<[f64; 3]>,
    /// The arm at every waypoint and between them: waypoint t is pose `t * substeps`.
    pub poses: Vec<ArmPose>,
    /// Poses per segment.
    pub substeps: usize,
}

/// The learned weights, as bars.
#[derive(Debug, Clone, Serialize)]
pub struct WeightsView {
    /// Feature names.
    pub names: Vec<String>,
    /// Current weights.
    pub values: Vec<f64>,
    /// The weights being taught, if known.
    pub truth: Option<Vec<f64>>,
    /// The standard deviation of each weight, for a learner with a belief (kalman): drawn
    /// as a band around each bar.
    pub sd: Option<Vec<f64>>,
}

/// "Which one did you mean?": two interpretations of the last correction.
#[derive(Debug, Clone, Serialize)]
pub struct QueryView {
    /// The correction's number in the part (1-based).
    pub correction: usize,
    /// The corrected waypoint.
    pub waypoint: usize,
    /// The two interpretations, in the order shown (answer 0 or 1).
    pub options: [PathView; 2],
    /// The norm of each (exploration only).
    pub norms: Option<[String; 2]>,
}

/// The current part of a study.
#[derive(Debug, Clone, Serialize)]
pub struct BlockView {
    /// 0-based position among the session's blocks (the practice round, if any, is 0).
    pub position: usize,
    /// Number of blocks.
    pub count: usize,
    /// The participant-facing name ("A", "B"; "practice"); empty when exploring.
    pub label: String,
    /// Whether this is the practice round.
    pub practice: bool,
    /// The part's number among the study's parts, 1-based (0 in the practice round).
    pub part: usize,
    /// Number of the study's parts (the practice round not counted).
    pub parts: usize,
}

/// What participants read and rate.
#[derive(Debug, Clone, Serialize)]
pub struct TextView {
    /// The task.
    pub task: String,
    /// Shown with the goal.
    pub goal: String,
    /// The location instruction (study only).
    pub instruction: Option<String>,
    /// The two per-iteration ratings.
    pub ratings: [String; 2],
    /// The block statements.
    pub statements: Vec<String>,
    /// Scale anchors.
    pub disagree: String,
    /// Scale anchors.
    pub agree: String,
    /// Shown when the practice round is over (in its `statements` phase).
    pub practice_done: Option<String>,
}

/// `GET /api/sessions/{token}` and the answer to every action but drag.
#[derive(Debug, Clone, Serialize)]
pub struct SessionView {
    /// The session's token.
    pub token: String,
    /// "explore" or "study".
    pub mode: &'static str,
    /// The participant.
    pub participant: Option<String>,
    /// Where the session is.
    pub phase: Phase,
    /// The current part.
    pub block: BlockView,
    /// Corrections so far in this part (the plan shown is iteration `iteration`).
    pub iteration: usize,
    /// Corrections allowed per part (study), or none.
    pub max_corrections: Option<usize>,
    /// Points of the rating scales.
    pub scale: u8,
    /// Texts.
    pub text: TextView,
    /// The static scene.
    pub scene: Geometry,
    /// The current plan.
    pub plan: PathView,
    /// The optimal trajectory, if the scene has one.
    pub goal: Option<PathView>,
    /// The last correction's extrapolated trajectory (while rating; after a correction when
    /// exploring).
    pub corrected: Option<PathView>,
    /// The weights, when shown.
    pub weights: Option<WeightsView>,
    /// The adaptive interpretation's belief (exploration only, when the last correction was
    /// under an adaptive norm).
    pub belief: Option<amend_learn::BeliefState>,
    /// The question waiting for an answer (phase `ask`).
    pub query: Option<QueryView>,
    /// The norms to choose from (exploration only).
    pub norms: Option<Vec<String>>,
    /// The plan's cost by the taught weights (exploration only).
    pub score: Option<PlanScore>,
    /// Milliseconds spent planning, when this answers a correction.
    pub plan_ms: Option<f64>,
    /// The consent and demographics to give before the first part, while they are pending.
    pub intake: Option<crate::intake::IntakeView>,
    /// When a drag's interpretation is drawn: "live" (while dragging) or "on-release".
    pub preview: &'static str,
}

impl Session {
    fn path(&self, xi: &Trajectory) -> Result<PathView> {
        let poses = self.world().animation(xi, ANIMATION_SUBSTEPS)?;
        // Waypoint t is pose t * substeps, so the poses hold the tips already.
        let tips = poses
            .iter()
            .step_by(ANIMATION_SUBSTEPS)
            .map(|p| p.tip)
            .collect();
        Ok(PathView {
            waypoints: xi.to_rows(),
            tips,
            poses,
            substeps: ANIMATION_SUBSTEPS,
        })
    }

    /// The session as the page sees it.
    pub fn view(&self) -> Result<SessionView> {
        let exploring = self.mode == Mode::Explore;
        let text = &self.protocol.text;
        let block = &self.blocks[self.block];
        let practice = self.protocol.practice.as_ref().filter(|_| block.practice);
        let offset = usize::from(self.blocks.first().is_some_and(|b| b.practice));
        let weights = (exploring || self.protocol.show_weights).then(|| WeightsView {
            names: self.world().feature_names().to_vec(),
            values: self.weights.clone(),
            truth: self.world().truth().map(<[f64]>::to_vec),
            sd: self
                .learner
                .learner
                .covariance()
                .map(|c| (0..c.nrows()).map(|k| c[(k, k)].max(0.0).sqrt()).collect()),
        });
        Ok(SessionView {
            token: self.token.clone(),
            mode: self.mode.as_str(),
            participant: self.participant.clone(),
            phase: self.phase,
            block: BlockView {
                position: self.block,
                count: self.blocks.len(),
                label: block.label.clone(),
                practice: block.practice,
                part: if block.practice {
                    0
                } else {
                    self.block + 1 - offset
                },
                parts: self.blocks.len() - offset,
            },
            iteration: self.iteration,
            max_corrections: (!exploring).then(|| self.max_corrections()),
            scale: self.protocol.scale,
            text: TextView {
                task: practice.map_or(&text.task, |p| &p.task).clone(),
                goal: text.goal.clone(),
                instruction: self
                    .instruction
                    .map(|i| self.protocol.instruction_text(i).to_string()),
                ratings: [text.corrected.clone(), text.planned.clone()],
                statements: if practice.is_some() {
                    Vec::new()
                } else {
                    text.statements.clone()
                },
                disagree: text.disagree.clone(),
                agree: text.agree.clone(),
                practice_done: practice.map(|p| p.done.clone()),
            },
            scene: self.world().geometry().clone(),
            plan: self.path(&self.plan)?,
            goal: self.world().goal().map(|g| self.path(g)).transpose()?,
            corrected: self.corrected.as_ref().map(|c| self.path(c)).transpose()?,
            weights,
            belief: self
                .learner
                .interpreter
                .belief()
                .filter(|_| exploring)
                .map(amend_learn::BeliefState::of),
            query: self
                .query
                .as_ref()
                .filter(|_| self.phase == Phase::Ask)
                .map(|q| -> Result<QueryView> {
                    Ok(QueryView {
                        correction: q.iteration + 1,
                        waypoint: q.waypoint,
                        options: [self.path(&q.corrected[0])?, self.path(&q.corrected[1])?],
                        norms: exploring.then(|| q.norms.clone()),
                    })
                })
                .transpose()?,
            norms: exploring.then(|| {
                self.protocol
                    .explore_norms
                    .iter()
                    .map(|n| n.name.clone())
                    .collect()
            }),
            score: if exploring {
                self.world().score(&self.weights, &self.plan)
            } else {
                None
            },
            plan_ms: None,
            intake: self.pending_intake(),
            preview: if exploring {
                "live"
            } else {
                self.protocol.preview.as_str()
            },
        })
    }
}
