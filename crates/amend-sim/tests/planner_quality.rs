//! The planner on its benchmark set (experiments/planning.toml): the default planner (the
//! straight line and three via-point seeds) against the best plan found by long multi-start runs of both
//! solvers; never a violated limit or margin; reported costs equal recomputed costs.

use amend_plan::{
    Method, Problem, Settings, Solution, default_seeds, plan_multistart, straight_line,
    via_point_seeds,
};
use amend_sim::ExperimentConfig;
use amend_sim::planning_set::{PLANNING_SET, WAYPOINTS, planning_set};
use amend_sim::robot_world::RobotWorld;

/// Long runs: the straight line and 18 via-point seeds at three amplitudes, both solvers.
fn best_known<P: Problem>(problem: &P) -> Solution {
    let mut seeds = vec![straight_line(problem, WAYPOINTS).unwrap()];
    for amplitude in [0.3, 0.6, 1.0] {
        seeds.extend(via_point_seeds(problem, WAYPOINTS, 6, amplitude).unwrap());
    }
    let long = Settings {
        max_iterations: 2000,
        tolerance: 1e-7,
        ..Settings::default()
    };
    let qp = Settings {
        method: Method::TrustRegionQp,
        ..long.clone()
    };
    let a = plan_multistart(problem, &seeds, &long).unwrap();
    let b = plan_multistart(problem, &seeds[..4], &qp).unwrap();
    match (a.status.is_success(), b.status.is_success()) {
        (true, true) if b.cost.total < a.cost.total => b,
        (false, true) => b,
        _ => a,
    }
}

#[test]
fn the_default_planner_is_within_one_percent_of_the_best_known_plan() {
    let world = RobotWorld::new(&ExperimentConfig::default()).unwrap();
    let problems = planning_set(PLANNING_SET, &world).unwrap();
    assert!(
        problems.len() >= 30,
        "the set has {} problems",
        problems.len()
    );
    let mut close = 0;
    let mut report = String::new();
    for p in &problems {
        let problem = p.task.problem(&p.weights).unwrap();
        let default = plan_multistart(
            &problem,
            &default_seeds(&problem, WAYPOINTS).unwrap(),
            &Settings::default(),
        )
        .unwrap();
        let best = best_known(&problem);
        assert!(
            best.status.is_success(),
            "{}: no admissible plan found at all: {:?}",
            p.label,
            best.status
        );

        // Admissible: the planner said so, and it is so.
        assert!(
            default.status.is_success(),
            "{}: {:?}",
            p.label,
            default.status
        );
        // None: nothing near any solid box, so no margin to violate.
        let closest = default.min_constraint.unwrap_or(f64::INFINITY);
        assert!(
            closest >= -1e-4,
            "{}: margin violated by {}",
            p.label,
            -closest
        );
        for q in default.trajectory.waypoints() {
            p.task
                .robot()
                .check_configuration(q)
                .unwrap_or_else(|e| panic!("{}: {e}", p.label));
        }
        // The reported cost is the cost of the trajectory returned.
        let phi = p.task.features().evaluate(&default.trajectory).unwrap();
        let efficiency = p.task.features().index("efficiency").unwrap();
        let recomputed: f64 = phi.iter().zip(&p.weights).map(|(f, w)| f * w).sum::<f64>()
            + p.task.settings().smoothness * phi[efficiency];
        assert!(
            (recomputed - default.cost.total).abs() <= 1e-9 * recomputed.abs().max(1.0),
            "{}: reported {} but the trajectory costs {recomputed}",
            p.label,
            default.cost.total
        );

        let gap = (default.cost.total - best.cost.total) / best.cost.total.abs().max(1e-9);
        if gap <= 0.01 {
            close += 1;
        }
        report.push_str(&format!(
            "{:<24} default {:>10.5} ({:>3} it)  best {:>10.5}  gap {:>7.3}%\n",
            p.label,
            default.cost.total,
            default.iterations,
            best.cost.total,
            100.0 * gap
        ));
    }
    println!("{report}");
    let share = close as f64 / problems.len() as f64;
    assert!(
        share >= 0.95,
        "only {close} of {} problems within 1% of the best known plan:\n{report}",
        problems.len()
    );
}
