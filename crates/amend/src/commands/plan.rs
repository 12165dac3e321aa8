//! `amend plan`: plan a trajectory for weighted features in a scene.

use std::path::PathBuf;
use std::sync::Arc;

use amend_core::Trajectory;
use amend_plan::{
    Method, RobotTask, Solution, Status, TaskSettings, plan_multistart, via_point_seeds,
};

use anyhow::{Context, Result, bail};
use serde::Serialize;

use super::robot_arg::RobotArgs;

/// Plan a trajectory minimising lambda * efficiency + sum of weighted features.
///
/// The start and goal come from the scene; every link keeps --margin from the table and other
/// solid boxes at every waypoint and between waypoints. Exits non-zero, writing nothing, when
/// no admissible plan is found (the message says why: start or goal infeasible, constraints
/// violated, iteration limit).
///
/// Example: amend plan --scene scenes/study_wide.toml --weights table=1,laptop=5 --waypoints 21
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, allow_negative_numbers = true)]
pub struct Args {
    /// A built-in scene (study-wide, study-conflict, prior-art, practice, study-wide-taught,
    /// study-conflict-taught) or a scene TOML file.
    #[arg(long, value_name = "NAME|FILE")]
    scene: String,

    #[command(flatten)]
    robot: RobotArgs,

    /// Feature weights as name=value pairs, comma separated (features not named get 0).
    /// Names: efficiency, table, over_table, laptop, human, cup, proximity:<type>.
    #[arg(long, value_name = "NAME=W,...", default_value = "")]
    weights: String,

    /// Waypoints n (at least 3).
    #[arg(long, value_name = "N", default_value_t = 21, value_parser = super::numbers::waypoints)]
    waypoints: usize,

    /// Start from this trajectory (JSON {"waypoints": ...}) instead of the straight line.
    #[arg(long, value_name = "FILE")]
    init: Option<PathBuf>,

    /// Also try this many via-point seeds and keep the cheapest plan (TrajOpt's multi-init).
    #[arg(long, value_name = "K", default_value_t = amend_plan::DEFAULT_RESTARTS, value_parser = super::numbers::whole)]
    restarts: usize,

    /// The solver.
    #[arg(long, value_enum, default_value_t = MethodArg::PenaltyGaussNewton)]
    method: MethodArg,

    /// The precise planner: tolerance 1e-6 instead of 1e-4, and a polish of plans the
    /// constraint buffer held off an obstacle (within 1e-5 of a converged plan; docs/PLANNER.md,
    /// "Precision"). Penalty Gauss-Newton only.
    #[arg(long)]
    precise: bool,

    /// lambda, the weight of the efficiency term (an `efficiency` weight adds to it).
    #[arg(long, default_value_t = 1.0)]
    smoothness: f64,

    /// Clearance from solid boxes, metres.
    #[arg(long, default_value_t = 0.02)]
    margin: f64,

    /// The trajectory's duration in seconds: bounds every joint's speed by its URDF velocity
    /// limit, |q_{t+1} - q_t| <= v duration / (n - 1). Without it, no velocity limits.
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,

    /// Write the trajectory here (JSON) as well.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,

    /// Print JSON: status, cost, iterations, time, trajectory (the same as --format json).
    #[arg(long, conflicts_with = "format")]
    json: bool,

    /// What to print: text (a summary), json (the report; with --duration also the plan as a
    /// trajectory_msgs/JointTrajectory, `joint_trajectory`), or csv (the timed plan: time,
    /// positions and velocities per waypoint; needs --duration). Velocities are central
    /// differences, 0 at the start and goal.
    #[arg(long, value_enum, default_value_t = PlanFormat::Text)]
    format: PlanFormat,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum PlanFormat {
    /// A summary for people: weighted cost terms, the closest constraint.
    Text,
    /// The report as JSON.
    Json,
    /// The timed plan as CSV (needs --duration).
    Csv,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum MethodArg {
    /// Levenberg-Marquardt with a quadratic penalty on band systems (fast; the default).
    PenaltyGaussNewton,
    /// TrajOpt's sequential convex optimisation with QP subproblems (Clarabel).
    TrustRegionQp,
}

/// `name=value,name=value` into pairs, each value a finite number.
pub fn parse_weights(text: &str) -> Result<Vec<(String, f64)>> {
    let mut pairs = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (name, value) = item
            .split_once('=')
            .with_context(|| format!("weight '{item}' is not of the form name=value"))?;
        let value: f64 = value.trim().parse().with_context(|| {
            format!(
                "the weight of {} is '{}', expected a number",
                name.trim(),
                value.trim()
            )
        })?;
        if !value.is_finite() {
            bail!(
                "the weight of {} is {value}, expected a finite number",
                name.trim()
            );
        }
        pairs.push((name.trim().to_string(), value));
    }
    Ok(pairs)
}

#[derive(Serialize)]
struct Report<'a> {
    #[serde(flatten)]
    solution: &'a Solution,
    features: Vec<&'a str>,
    weights: &'a [f64],
    /// The plan over --duration, as a trajectory_msgs/JointTrajectory.
    #[serde(skip_serializing_if = "Option::is_none")]
    joint_trajectory: Option<super::timed::JointTrajectory>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let format = if args.json {
        PlanFormat::Json
    } else {
        args.format
    };
    if format == PlanFormat::Csv && args.duration.is_none() {
        bail!("--format csv writes the timed plan: give its --duration SECONDS");
    }
    let robot = Arc::new(args.robot.load()?);
    let scene = super::scene_arg::load_scene(&args.scene, &robot)?;
    let mut settings = TaskSettings {
        smoothness: args.smoothness,
        margin: args.margin,
        duration: args.duration,
        ..TaskSettings::default()
    };
    if args.precise {
        if args.method != MethodArg::PenaltyGaussNewton {
            bail!(
                "--precise refines the penalty Gauss-Newton planner; leave out --method trust-region-qp"
            );
        }
        settings.planner = amend_plan::Settings::precise();
    }
    settings.planner.method = match args.method {
        MethodArg::PenaltyGaussNewton => Method::PenaltyGaussNewton,
        MethodArg::TrustRegionQp => Method::TrustRegionQp,
    };
    let task = RobotTask::new(robot, scene, settings)?;
    let weights = task.features().weights(&parse_weights(&args.weights)?)?;
    let problem = task.problem(&weights)?;

    let init = match &args.init {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| {
                format!("cannot read the initial trajectory {}", path.display())
            })?;
            let xi: Trajectory = serde_json::from_str(&text).with_context(|| {
                format!(
                    "{} is not a trajectory {{\"waypoints\": [[...], ...]}}",
                    path.display()
                )
            })?;
            if xi.dof() != task.robot().dof() {
                bail!(
                    "{} has {} joints per waypoint, the robot {}",
                    path.display(),
                    xi.dof(),
                    task.robot().dof()
                );
            }
            xi
        }
        None => amend_plan::straight_line(&problem, args.waypoints)?,
    };
    let mut seeds = vec![init];
    seeds.extend(via_point_seeds(
        &problem,
        seeds[0].len(),
        args.restarts,
        0.6,
    )?);
    let solution =
        plan_multistart(&problem, &seeds, &task.settings().planner).expect("at least one seed");
    match &solution.status {
        Status::Converged => {}
        Status::InfeasibleStart(why) => bail!("the scene's start is not admissible: {why}"),
        Status::InfeasibleGoal(why) => bail!("the scene's goal is not admissible: {why}"),
        Status::Infeasible => bail!(
            "no admissible plan found: the closest plan still comes {:.4} m inside the margin (try --restarts 4, or other weights)",
            -solution.min_constraint.unwrap_or(0.0)
        ),
        Status::IterationLimit => bail!(
            "the planner hit its iteration limit after {} iterations without converging",
            solution.iterations
        ),
        Status::NumericalFailure(why) => bail!("the planner failed numerically: {why}"),
    }

    if let Some(path) = &args.out {
        let text = serde_json::to_string(&solution.trajectory)?;
        std::fs::write(path, text + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let timed = args
        .duration
        .map(|d| super::timed::timed(&solution.trajectory, d, &task.robot().joint_names()));
    let text = if format == PlanFormat::Csv {
        super::timed::csv(timed.as_ref().expect("checked: --duration is given"))
    } else if format == PlanFormat::Json {
        serde_json::to_string(&Report {
            solution: &solution,
            features: task.features().names(),
            weights: &weights,
            joint_trajectory: timed,
        })?
    } else {
        let mut out = format!(
            "status: converged in {} iterations, {:.2} ms\ncost: {:.6} (smoothness {:.6})\n",
            solution.iterations,
            solution.time.as_secs_f64() * 1e3,
            solution.cost.total,
            solution.cost.smoothness
        );
        let names = task.features().names();
        let phi = task.features().evaluate(&solution.trajectory)?;
        out.push_str("weighted cost terms, w x phi (phi raw, as `amend features` prints it):\n");
        for (name, value) in &solution.cost.terms {
            match names.iter().position(|n| n == name) {
                Some(k) => out.push_str(&format!(
                    "  {name:<18} {value:>12.6} = {:>8.3} x {:>12.6}\n",
                    weights[k], phi[k]
                )),
                None => out.push_str(&format!("  {name:<18} {value:>12.6}\n")),
            }
        }
        // The rows are collision distances beyond the margin (m) and, with a duration,
        // velocity slacks (rad); None when none is within the reporting horizon.
        let unit = if args.duration.is_some() {
            "m beyond the margin to a solid box, or rad/segment under a velocity limit, whichever is closer"
        } else {
            "m beyond the margin to a solid box"
        };
        match solution.min_constraint {
            Some(closest) => {
                out.push_str(&format!("closest constraint: {closest:.4} ({unit})\n"))
            }
            None => out.push_str(&format!(
                "closest constraint: none within {} of its bound (no part of the arm within {} m of a solid box beyond the margin)\n",
                amend_plan::REPORT_HORIZON,
                amend_plan::REPORT_HORIZON
            )),
        }
        if args.out.is_none() {
            out.push_str(&format!(
                "trajectory: {}\n",
                serde_json::to_string(&solution.trajectory)?
            ));
        }
        out
    };
    super::print_all(&text)
}
