//! What the bridge learns with: the arm's task in its scene, the interpretation and the
//! learner, the current plan, and the study database the studio reads.
//!
//! A bridge run is recorded as one study session of a protocol named `ros` (mode `study`,
//! participant `log.participant`), with one block (the config's norm), so that `amend study
//! export` and `amend study analyze` read it as they read the studio's: the first plan (all
//! weights zero), then each correction and the plan it led to, committed together. The
//! session's `protocol_toml` is a protocol that parses as the studio's (its norm, beta,
//! learner and correction cap); the bridge's own config is not part of it.

use std::sync::Arc;

use amend_core::{Correction, Interpretation, Interpreter, Learner, LearnerSpec, Trajectory};
use amend_learn::{BeliefState, Reference, SceneTask, Score, Task, step_interpreted};
use amend_plan::{Status, TaskSettings};
use amend_robot::{Robot, Scene};
use amend_study::store::{CorrectionRow, NewBlock, NewSession, PlanRow, Store};
use serde::Serialize;

use crate::config::BridgeConfig;
use crate::error::{BridgeError, Result};

/// Via-point seeds for the optimal trajectory a scene's preferences give, as the studio uses.
const GOAL_RESTARTS: usize = 6;

/// The learning state of one bridge run.
pub struct Teacher {
    robot: Arc<Robot>,
    task: SceneTask,
    reference: Option<Reference>,
    norm_label: String,
    beta: f64,
    interpreter: Interpreter,
    learner: Box<dyn Learner>,
    plan: Trajectory,
    iteration: usize,
    max_corrections: usize,
    record: Option<(Store, i64)>,
}

impl std::fmt::Debug for Teacher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Teacher")
            .field("norm", &self.norm_label)
            .field("iteration", &self.iteration)
            .finish_non_exhaustive()
    }
}

/// What one correction taught.
#[derive(Debug, Clone, Serialize)]
pub struct Learned {
    /// The correction's number (1 for the first).
    pub iteration: usize,
    /// The corrected waypoint.
    pub waypoint: usize,
    /// Its configuration, as the person left the arm (in the planner's branch).
    pub q: Vec<f64>,
    /// The extrapolated trajectory, waypoint after waypoint.
    pub corrected: Vec<Vec<f64>>,
    /// The weights before and after.
    pub weights_before: Vec<f64>,
    /// See `weights_before`.
    pub weights: Vec<f64>,
    /// The new plan.
    pub plan: Vec<Vec<f64>>,
    /// How the planner ended.
    pub status: String,
    /// Planning time, ms.
    pub plan_ms: f64,
    /// Under an adaptive norm, the belief after the correction.
    pub belief: Option<BeliefState>,
}

/// Rows of a trajectory.
pub fn rows(xi: &Trajectory) -> Vec<Vec<f64>> {
    xi.waypoints().map(<[f64]>::to_vec).collect()
}

impl Teacher {
    /// Loads the arm and its scene, plans the first plan (every learned weight zero) and, if
    /// the config logs, opens the database and records the session with that plan.
    pub fn new(config: &BridgeConfig) -> Result<Self> {
        let setup = |m: String| BridgeError::Setup(m);
        let robot = Arc::new(if config.arm.urdf.is_empty() {
            Robot::jaco2()
        } else {
            Robot::from_urdf_file(
                &config.arm.urdf,
                &config.arm.base_link,
                &config.arm.tip_link,
            )
            .map_err(|e| setup(format!("arm.urdf {}: {e}", config.arm.urdf)))?
        });
        if robot.dof() != config.arm.joint_names.len() {
            return Err(setup(format!(
                "arm.joint_names has {} names but the arm has {} joints ({})",
                config.arm.joint_names.len(),
                robot.dof(),
                robot.joint_names().join(", ")
            )));
        }
        let (scene_name, scene_toml) = amend_study::resolve_scene(&config.arm.scene, None)
            .map_err(|e| setup(format!("arm.scene: {e}")))?;
        let scene = Scene::from_toml_str(&scene_toml, &robot)
            .map_err(|e| setup(format!("scene {scene_name}: {e}")))?;
        let posed = SceneTask::from_preferences(
            Arc::clone(&robot),
            scene,
            TaskSettings::default(),
            config.arm.waypoints,
            GOAL_RESTARTS,
        )?;
        let task = posed.task;
        let reference = posed.truth.as_ref().map(|w| Reference::new(&task, w));
        let interpretation: Interpretation = config
            .learning
            .norm
            .parse()
            .map_err(|e| setup(format!("learning.norm: {e}")))?;
        let interpreter = interpretation
            .start(&[])
            .map_err(|e| setup(format!("learning.norm: {e}")))?;
        let spec: LearnerSpec = config
            .learning
            .learner
            .parse()
            .map_err(|e| setup(format!("learning.learner: {e}")))?;
        let features = task.feature_names().len();
        let learner = spec
            .build(features, config.learning.beta, &vec![0.0; features])
            .map_err(|e| setup(format!("learning: {e}")))?;
        let first = task.plan(&vec![0.0; features], None);
        let mut teacher = Self {
            robot,
            task,
            reference,
            norm_label: interpretation.label(),
            beta: config.learning.beta,
            interpreter,
            learner,
            plan: first.trajectory.clone(),
            iteration: 0,
            max_corrections: config.learning.max_corrections,
            record: None,
        };
        if let Some(db) = config.db() {
            let mut store = Store::open(&db)?;
            let participant = if config.log.participant.is_empty() {
                format!("robot-{}", unix_millis())
            } else {
                config.log.participant.clone()
            };
            if store.participant_token("ros", &participant)?.is_some() {
                return Err(setup(format!(
                    "log.participant {participant:?} has a session in {} already: give another label (--participant) or another database (--db)",
                    db.display()
                )));
            }
            let protocol = teacher.protocol_toml(config, &scene_name, &spec.to_string());
            let token = format!("ros-{:x}", unix_millis());
            let weights = vec![0.0; features];
            let goal = teacher.reference.as_ref().map(|r| r.optimal.clone());
            let truth = posed.truth.clone();
            let names = teacher.task.feature_names().to_vec();
            let id = store.create_session(
                &NewSession {
                    token: &token,
                    mode: "study",
                    participant: Some(&participant),
                    protocol: ("ros", &protocol),
                    scene: (&scene_name, &scene_toml),
                    condition: None,
                    waypoints: config.arm.waypoints,
                    features: &names,
                    truth: truth.as_deref(),
                    goal: goal.as_ref(),
                    blocks: vec![NewBlock {
                        norm: &teacher.norm_label,
                        label: "robot",
                        beta: teacher.beta,
                        practice: None,
                    }],
                },
                &PlanRow {
                    block: 0,
                    iteration: 0,
                    weights: &weights,
                    trajectory: &first.trajectory,
                    status: &first.status,
                    score: teacher.score(&weights, &first.trajectory),
                    ms: first.time.as_secs_f64() * 1e3,
                },
            )?;
            store.begin_block(id, 0)?;
            teacher.record = Some((store, id));
        }
        Ok(teacher)
    }

    /// The studio protocol recorded with the session: this run's norm, rate, learner and cap.
    fn protocol_toml(&self, config: &BridgeConfig, scene: &str, learner: &str) -> String {
        let norm = &self.norm_label;
        let quoted = |s: &str| toml::Value::String(s.to_string()).to_string();
        format!(
            "# Recorded by amend ros: one block of physical corrections.\n\
             name = \"ros\"\nwaypoints = {}\nmax_corrections = {}\nnorms = [{n}]\n\
             scenes = [{}]\nlearner = {}\n\n[beta]\n{n} = {:?}\n\n[explore]\nnorms = [{n}]\n",
            config.arm.waypoints,
            config.learning.max_corrections,
            quoted(scene),
            quoted(learner),
            self.beta,
            n = quoted(norm),
        )
    }

    fn score(&self, weights: &[f64], xi: &Trajectory) -> Option<Score> {
        Some(self.reference.as_ref()?.score(&self.task, weights, xi))
    }

    /// The robot.
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// The current plan.
    pub fn plan(&self) -> &Trajectory {
        &self.plan
    }

    /// The learned features' names, in the order of the weights.
    pub fn feature_names(&self) -> &[String] {
        self.task.feature_names()
    }

    /// The current weights.
    pub fn weights(&self) -> &[f64] {
        self.learner.weights()
    }

    /// The interpretation's label.
    pub fn norm(&self) -> &str {
        &self.norm_label
    }

    /// Corrections learned from so far.
    pub fn corrections(&self) -> usize {
        self.iteration
    }

    /// Whether another correction would still be learned from.
    pub fn learning(&self) -> bool {
        self.iteration < self.max_corrections
    }

    /// The scene's start configuration.
    pub fn start(&self) -> &[f64] {
        self.plan.waypoint(0)
    }

    /// The database session's id, if recording.
    pub fn session(&self) -> Option<i64> {
        self.record.as_ref().map(|(_, id)| *id)
    }

    /// Learns from the person moving waypoint `waypoint` of the current plan to `q`: one
    /// `step_interpreted` (extrapolate, learner update, replan warm-started), recorded with
    /// the plan it led to. Nothing changes if it is refused.
    pub fn correct(&mut self, waypoint: usize, q: Vec<f64>) -> Result<Learned> {
        let corrections = [Correction::new(waypoint, q.clone())];
        let mut interpreter = self.interpreter.clone();
        let mut learner = self.learner.clone_box();
        let step = step_interpreted(
            &self.task,
            &self.plan,
            &corrections,
            &mut interpreter,
            learner.as_mut(),
        )?;
        let plan_ms = step.plan.time.as_secs_f64() * 1e3;
        if let Some((store, id)) = self.record.as_mut() {
            let score = self
                .reference
                .as_ref()
                .map(|r| r.score(&self.task, &step.weights, &step.plan.trajectory));
            let belief = step
                .belief
                .as_ref()
                .map(|b| (b.candidates.as_slice(), b.probabilities.as_slice()));
            store.commit_correction(
                *id,
                &CorrectionRow {
                    block: 0,
                    iteration: self.iteration,
                    waypoint,
                    q: &q,
                    norm: (&self.norm_label, self.beta),
                    corrected: &step.corrected,
                    phi: (&step.phi, &step.phi_corrected),
                    weights: (&step.weights_before, &step.weights),
                    belief,
                },
                &PlanRow {
                    block: 0,
                    iteration: self.iteration + 1,
                    weights: &step.weights,
                    trajectory: &step.plan.trajectory,
                    status: &step.plan.status,
                    score,
                    ms: plan_ms,
                },
                None,
            )?;
        }
        // Recorded: the learning state moves with it.
        self.interpreter = interpreter;
        self.learner = learner;
        self.iteration += 1;
        self.plan = step.plan.trajectory.clone();
        Ok(Learned {
            iteration: self.iteration,
            waypoint,
            q,
            corrected: rows(&step.corrected),
            weights_before: step.weights_before,
            weights: step.weights,
            plan: rows(&self.plan),
            status: status_name(&step.plan.status),
            plan_ms,
            belief: step.belief,
        })
    }

    /// Closes the session's block and the session in the database (a clean stop).
    pub fn finish(&mut self) -> Result<()> {
        if let Some((store, id)) = self.record.as_mut() {
            store.finish_block(*id, 0, &[], None)?;
        }
        Ok(())
    }
}

fn status_name(status: &Status) -> String {
    status.name().to_string()
}

fn unix_millis() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis())
        .unwrap_or(0)
}
