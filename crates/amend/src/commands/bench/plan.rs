//! `amend bench plan`: the planner's speed on the study task, how it grows with the waypoint
//! count, and the two solvers compared on the benchmark set.

use std::sync::Arc;

use amend_plan::{
    Method, RobotTask, Settings, TaskSettings, default_seeds, plan, plan_multistart, straight_line,
};
use amend_robot::{Robot, Scene};
use amend_sim::ExperimentConfig;
use amend_sim::planning_set::{PLANNING_SET, WAYPOINTS, planning_set};
use amend_sim::robot_world::RobotWorld;
use anyhow::Result;
use serde::Serialize;

use crate::timing::{Measurement, measure};
use amend_sim::machine::Machine;

/// Time the planner: the study task at several waypoint counts, and both solvers on the set.
///
/// The study task: the JACO2 in scenes/study_wide.toml with its three preferred features
/// (table, over_table, laptop), planned from the straight line, one thread. Then every problem
/// of experiments/planning.toml with the default planner (straight line plus three via-point
/// seeds) under each solver, and the precise planner (`Settings::precise`): time, iterations
/// and cost side by side. Takes about 20 seconds.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    timing: super::TimingArgs,
}

#[derive(Serialize)]
struct Growth {
    method: String,
    waypoints: usize,
    time: Measurement,
    iterations: usize,
    cost: f64,
    status: String,
}

#[derive(Serialize)]
struct SetRow {
    problem: String,
    method: String,
    milliseconds: f64,
    iterations: usize,
    cost: f64,
    success: bool,
}

#[derive(Serialize)]
struct Report {
    benchmark: &'static str,
    machine: Machine,
    study_task: Vec<Growth>,
    set: Vec<SetRow>,
}

/// The planners compared: the two solvers at their defaults, and the precise planner.
fn planners() -> [(&'static str, Settings); 3] {
    [
        ("penalty-gauss-newton", Settings::default()),
        ("precise", Settings::precise()),
        (
            "trust-region-qp",
            Settings {
                method: Method::TrustRegionQp,
                ..Settings::default()
            },
        ),
    ]
}

/// Runs the benchmark.
pub fn run(args: Args) -> Result<()> {
    let budget = args.timing.budget(1.0)?;

    let robot = Arc::new(Robot::jaco2());
    let scene = Scene::builtin("study-wide", &robot)?;
    let task = RobotTask::new(Arc::clone(&robot), scene.clone(), TaskSettings::default())?;
    let weights = task.features().weights(scene.preferences())?;
    let problem = task.problem(&weights)?;
    let mut study_task = Vec::new();
    for (name, settings) in planners() {
        for n in [11, 21, 41, 81] {
            let init = straight_line(&problem, n)?;
            let once = plan(&problem, &init, &settings);
            let time = measure(budget, || plan(&problem, &init, &settings));
            study_task.push(Growth {
                method: name.into(),
                waypoints: n,
                time,
                iterations: once.iterations,
                cost: once.cost.total,
                status: once.status.name().to_string(),
            });
        }
    }

    let world = RobotWorld::new(&ExperimentConfig::default())?;
    let problems = planning_set(PLANNING_SET, &world)?;
    let mut set = Vec::new();
    for p in &problems {
        let problem = p.task.problem(&p.weights)?;
        let seeds = default_seeds(&problem, WAYPOINTS)?;
        for (name, settings) in planners() {
            let solution = plan_multistart(&problem, &seeds, &settings).expect("seeds");
            set.push(SetRow {
                problem: p.label.clone(),
                method: name.into(),
                milliseconds: solution.time.as_secs_f64() * 1e3,
                iterations: solution.iterations,
                cost: solution.cost.total,
                success: solution.status.is_success(),
            });
        }
    }

    let report = Report {
        benchmark: "plan",
        machine: Machine::this(),
        study_task,
        set,
    };
    if args.timing.json {
        return super::print_json(&report);
    }
    let mut text = format!(
        "{}\nstudy task (study_wide, table + over_table + laptop), straight-line start, one thread\n\n{:<22} {:>5} {:>12} {:>6} {:>10}  status\n",
        report.machine.line(),
        "method",
        "n",
        "median ms",
        "iters",
        "cost"
    );
    for g in &report.study_task {
        text.push_str(&format!(
            "{:<22} {:>5} {:>12.3} {:>6} {:>10.5}  {}\n",
            g.method,
            g.waypoints,
            g.time.median_ns / 1e6,
            g.iterations,
            g.cost,
            g.status
        ));
    }
    text.push_str(&format!(
        "\nbenchmark set: {} problems, default planner (straight line + {} via-point seeds), n = {WAYPOINTS}\n",
        problems.len(),
        amend_plan::DEFAULT_RESTARTS
    ));
    let (mut faster, mut cheaper, mut costlier) = (0, 0, 0);
    let mut totals = [0.0f64; 3];
    let mut failures = [0usize; 3];
    for row in report.set.chunks(3) {
        for (k, r) in row.iter().enumerate() {
            totals[k] += r.milliseconds;
            failures[k] += usize::from(!r.success);
        }
        // The default penalty Gauss-Newton against the QP method.
        let (a, b) = (&row[0], &row[2]);
        if a.milliseconds < b.milliseconds {
            faster += 1;
        }
        let scale = b.cost.abs().max(1e-9);
        if a.cost < b.cost - 1e-3 * scale {
            cheaper += 1;
        } else if a.cost > b.cost + 1e-3 * scale {
            costlier += 1;
        }
    }
    let n = report.set.len() / 3;
    text.push_str(&format!(
        "  penalty-gauss-newton: {:.1} ms per problem, {} failures\n  precise:              {:.1} ms per problem, {} failures\n  trust-region-qp:      {:.1} ms per problem, {} failures\n  penalty-gauss-newton faster than trust-region-qp on {faster} of {n}; cheaper by > 0.1% on {cheaper}, costlier by > 0.1% on {costlier}\n",
        totals[0] / n as f64,
        failures[0],
        totals[1] / n as f64,
        failures[1],
        totals[2] / n as f64,
        failures[2]
    ));
    crate::commands::print_all(&text)
}
