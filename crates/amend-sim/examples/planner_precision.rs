//! The planner's precision on its benchmark set (experiments/planning.toml): for every problem,
//! the planner with the settings given (default: `Settings::default()`, from the default seeds)
//! against a converged reference polished from its own answer (the same basin): both solvers
//! run on to tight tolerances from it, the cheaper admissible result kept.
//!
//! ```sh
//! cargo run --release -p amend-sim --example planner_precision -- [--tolerance T] [--buffer B] [--polish]
//! ```

use amend_plan::{Method, Problem, Settings, Solution, default_seeds, plan, plan_multistart};
use amend_sim::ExperimentConfig;
use amend_sim::planning_set::{PLANNING_SET, WAYPOINTS, planning_set};
use amend_sim::robot_world::RobotWorld;

/// Polishes `from`: both solvers run on from its trajectory to tight tolerances.
fn reference<P: Problem>(problem: &P, from: &Solution) -> Solution {
    let gn = Settings {
        max_iterations: 20_000,
        tolerance: 1e-14,
        buffer: 0.0,
        max_penalty_increases: 8,
        ..Settings::default()
    };
    let qp = Settings {
        method: Method::TrustRegionQp,
        max_iterations: 5_000,
        tolerance: 1e-14,
        feasibility_tolerance: 1e-7,
        ..Settings::default()
    };
    let candidates = [
        plan(problem, &from.trajectory, &gn),
        plan(problem, &from.trajectory, &qp),
    ];
    let mut best = from.clone();
    for c in candidates {
        let admissible = c.min_constraint.is_none_or(|g| g >= -1e-6);
        if c.status.is_success() && admissible && c.cost.total < best.cost.total {
            best = c;
        }
    }
    best
}

fn main() {
    let mut settings = Settings::default();
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(k) = args.iter().position(|a| a == "--polish") {
        settings.polish = true;
        args.remove(k);
    }
    for pair in args.chunks(2) {
        let value: f64 = pair[1].parse().expect("a number");
        match pair[0].as_str() {
            "--tolerance" => settings.tolerance = value,
            "--buffer" => settings.buffer = value,
            "--iterations" => settings.max_iterations = value as usize,
            other => panic!("unknown option {other}"),
        }
    }
    let world = RobotWorld::new(&ExperimentConfig::default()).unwrap();
    let problems = planning_set(PLANNING_SET, &world).unwrap();
    let mut worst: f64 = 0.0;
    let mut over = 0;
    for p in &problems {
        let problem = p.task.problem(&p.weights).unwrap();
        let seeds = default_seeds(&problem, WAYPOINTS).unwrap();
        let got = plan_multistart(&problem, &seeds, &settings).unwrap();
        let reference = reference(&problem, &got);
        let gap = (got.cost.total - reference.cost.total) / reference.cost.total.abs().max(1e-9);
        worst = worst.max(gap);
        if gap > 1e-5 {
            over += 1;
        }
        println!(
            "{:<28} {:>12.6} ({:>4} it, {:>7.2} ms) ref {:>12.6} gap {:>9.2e} min g {:>9.2e} ref min g {:>9.2e}",
            p.label,
            got.cost.total,
            got.iterations,
            got.time.as_secs_f64() * 1e3,
            reference.cost.total,
            gap,
            got.min_constraint.unwrap_or(f64::NAN),
            reference.min_constraint.unwrap_or(f64::NAN),
        );
    }
    println!(
        "{over} of {} problems over 1e-5 relative; worst {worst:.2e}",
        problems.len()
    );
}
