//! `amend step`: one iteration of the paper's Algorithm 1 from a JSON request on stdin.

use std::io::Read;
use std::sync::Arc;

use amend_core::{Correction, Goal, LearnerSpec, Trajectory};
use amend_learn::{Observed, SceneTask, Step, Task, learn, step_interpreted};
use amend_plan::TaskSettings;
use amend_robot::Robot;
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use super::earlier::{Earlier, replay};
use super::norm_arg::NormArgs;

/// One learning step: extrapolate a correction, learn from it, replan (JSON on stdin).
///
/// Reads `{"corrections": [{"index": t, "q": [...]}], "plan": {"waypoints": ...},
/// "history": [...]}` and prints one key per thing: "planned" (xi, the plan corrected),
/// "corrected" (xibar, the extrapolated trajectory), "phi" and "phi_corrected", the weights
/// before and after, what the learner reported in "update" (its change; one-feature's "scores"
/// |d_k| / r_k and the "feature" chosen, with the "ranges" r_k used; the passive-aggressive
/// "loss" and "step_size"; confidence's "confidence"), "covariance_before" and "covariance"
/// (kalman), the new "plan", and the "history" to pass to the next step.
///
/// - `plan` (optional): the trajectory that was corrected; without it, the plan of the current
///   weights from the straight line (the robot's first plan when there is no history).
/// - `history` (optional): every earlier observation as this command printed it. The learner is
///   rebuilt from w_0 = 0 by replaying them, so a learner with a belief (kalman) keeps it from
///   one call to the next; `weights` may be given instead, to start from them with no history.
/// - `earlier` (optional, --norm adaptive only): every earlier correction with the plan it
///   corrected, as this command printed it (`[{"trajectory": ..., "corrections": [...]}]`):
///   the belief over the candidate norms is rebuilt from them (docs/ADAPTIVE.md), and the
///   answer carries it ("belief") and the list for the next call ("earlier").
///
/// The learned features are the scene's [preferences] (or --features); the arm is the JACO2.
/// A correction, or an extrapolated waypoint, outside the arm's joint limits is refused and
/// nothing is learned.
///
/// Example (one step, then the next with the printed history and plan):
///   echo '{"corrections":[{"index":10,"q":[...]}]}' \
///     | amend step --scene study-wide --norm velocity --learner kalman --beta 100 > s1.json
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, allow_negative_numbers = true)]
pub struct Args {
    /// A built-in scene (study-wide, study-conflict, prior-art, practice, study-wide-taught,
    /// study-conflict-taught) or a scene TOML file.
    #[arg(long, value_name = "NAME|FILE")]
    scene: String,

    #[command(flatten)]
    norm: NormArgs,

    /// The learner (docs/LEARNERS.md):
    ///   gradient              w <- w - beta d, the paper's step (Zhang and Dragan 2019)
    ///   kalman[:SETTINGS]     a Gaussian belief over w, updated by a Kalman filter (Losey and
    ///                         O'Malley 2018); SETTINGS: prior=P,noise=R,drift=Q, any of them
    ///                         (Sigma_0 = P I, R = R I, process noise Q I; defaults 1, 1, 0),
    ///                         or a bare number, the drift (kalman:0.01)
    ///   one-feature           only the feature the correction changed most for its range
    ///                         moves (Bajcsy et al. 2018)
    ///   confidence[:TAU]      the step scaled by how well the features explain the correction
    ///                         (Bobu et al. 2018); TAU: the threshold (1)
    ///   passive-aggressive    PA: the smallest step after which the correction is preferred;
    ///                         beta multiplies it, 1 is the plain rule (Crammer et al. 2006)
    ///   passive-aggressive-i  PA-I: the PA step capped at the aggressiveness C = beta
    ///   passive-aggressive-ii PA-II: the PA step shrunk by 1 / (2C), C = beta
    #[arg(
        long,
        value_name = "NAME",
        default_value = "gradient",
        verbatim_doc_comment
    )]
    learner: String,

    /// The learner's rate beta: the step size of gradient and one-feature, PA's multiplier,
    /// PA-I's and PA-II's aggressiveness C (docs/LEARNERS.md says what it means for each).
    #[arg(long, value_name = "BETA", default_value_t = 100.0)]
    beta: f64,

    /// The learned features, comma separated (default: the scene's [preferences], or every
    /// feature but efficiency if it has none).
    #[arg(long, value_name = "NAME,...")]
    features: Option<String>,

    /// Waypoints n of the plans (the given plan's count wins).
    #[arg(long, value_name = "N", default_value_t = 21, value_parser = super::numbers::waypoints)]
    waypoints: usize,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Request {
    corrections: Vec<Correction>,
    #[serde(default)]
    plan: Option<Trajectory>,
    #[serde(default)]
    weights: Option<Vec<f64>>,
    #[serde(default)]
    history: Vec<Observed>,
    /// Earlier corrections with their plans, oldest first, for an adaptive interpretation.
    #[serde(default)]
    earlier: Vec<Earlier>,
}

#[derive(Serialize)]
struct Response<'a> {
    features: &'a [String],
    learner: String,
    beta: f64,
    norm: String,
    #[serde(flatten)]
    step: &'a Step,
    history: Vec<Observed>,
    /// Under an adaptive norm, the corrections so far with their plans, for the next call.
    #[serde(skip_serializing_if = "Option::is_none")]
    earlier: Option<Vec<Earlier>>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let interpretation = args.norm.build_interpretation()?;
    let spec: LearnerSpec = args.learner.parse()?;
    let mut text = String::new();
    std::io::stdin()
        .read_to_string(&mut text)
        .context("cannot read the request from stdin")?;
    let request: Request =
        serde_json::from_str(&text).context("the request on stdin is not valid")?;

    let robot = Arc::new(Robot::jaco2());
    let scene = super::scene_arg::load_scene(&args.scene, &robot)?;
    let waypoints = request
        .plan
        .as_ref()
        .map_or(args.waypoints, Trajectory::len);
    let settings = TaskSettings::default();
    let restarts = amend_plan::DEFAULT_RESTARTS;
    let task = match &args.features {
        Some(list) => {
            let names: Vec<&str> = list.split(',').map(str::trim).collect();
            SceneTask::new(
                Arc::clone(&robot),
                scene,
                &names,
                settings,
                waypoints,
                restarts,
            )?
        }
        None => {
            SceneTask::from_preferences(Arc::clone(&robot), scene, settings, waypoints, restarts)?
                .task
        }
    };
    let features = task.feature_names().len();

    let zero = vec![0.0; features];
    let start = match (&request.weights, request.history.is_empty()) {
        (Some(_), false) => {
            bail!("give either weights or history, not both: the history decides the weights")
        }
        (Some(w), true) => w.clone(),
        (None, _) => zero.clone(),
    };
    amend_learn::check_weights(&task, &start)?;
    let mut learner = spec.build(features, args.beta, &start)?;
    for (k, o) in request.history.iter().enumerate() {
        learn(learner.as_mut(), o).with_context(|| format!("replaying history[{k}]"))?;
    }
    let plan = match request.plan {
        Some(plan) => plan,
        None => task.plan(learner.weights(), None).trajectory,
    };
    for (k, c) in request.corrections.iter().enumerate() {
        robot.check_configuration(&c.q).with_context(|| {
            format!(
                "corrections[{k}] (waypoint {}): nothing was learned",
                c.index
            )
        })?;
    }
    let mut interpreter = interpretation.start(&[])?;
    replay(
        &mut interpreter,
        &request.earlier,
        Goal::Fixed,
        "earlier",
        &args.norm.norm,
    )?;
    let outcome = step_interpreted(
        &task,
        &plan,
        &request.corrections,
        &mut interpreter,
        learner.as_mut(),
    )?;
    // The learner here lives for this call only, so refusing after the step loses nothing.
    for (t, q) in outcome.corrected.waypoints().enumerate() {
        robot.check_configuration(q).with_context(|| {
            format!(
                "the extrapolated trajectory xibar leaves the joint limits at waypoint {t} \
                 (a wider norm spreads the correction further): nothing was learned"
            )
        })?;
    }
    let mut history = request.history;
    history.push(outcome.observed());
    let earlier = interpretation.is_adaptive().then(|| {
        let mut earlier = request.earlier;
        earlier.push(Earlier {
            trajectory: plan.clone(),
            corrections: request.corrections.clone(),
        });
        earlier
    });
    let response = Response {
        features: task.feature_names(),
        learner: spec.label(),
        beta: args.beta,
        norm: interpretation.label(),
        step: &outcome,
        history,
        earlier,
    };
    super::print_all(&serde_json::to_string(&response)?)
}
