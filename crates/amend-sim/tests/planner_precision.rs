//! The precise planner on its benchmark set (experiments/planning.toml): from the default
//! seeds, every problem ends within 1e-5 relative of a converged reference of the same basin
//! (the trust-region QP method, exact on the constraints, run on from its answer to a
//! tolerance of 1e-14), and a plan the buffer held off an obstacle is brought to the margin.

use amend_plan::{Method, Problem, Settings, Solution, default_seeds, plan, plan_multistart};
use amend_sim::ExperimentConfig;
use amend_sim::planning_set::{PLANNING_SET, WAYPOINTS, planning_set};
use amend_sim::robot_world::RobotWorld;

/// The goal of issue 13, item 8.
const GOAL: f64 = 1e-5;

/// `from` polished to convergence, or `from` itself if that finds nothing admissible and
/// cheaper.
fn reference<P: Problem>(problem: &P, from: &Solution) -> Solution {
    let converged = Settings {
        method: Method::TrustRegionQp,
        max_iterations: 5_000,
        tolerance: 1e-14,
        feasibility_tolerance: 1e-7,
        ..Settings::default()
    };
    let polished = plan(problem, &from.trajectory, &converged);
    let admissible = polished.min_constraint.is_none_or(|g| g >= -1e-6);
    if polished.status.is_success() && admissible && polished.cost.total < from.cost.total {
        polished
    } else {
        from.clone()
    }
}

#[test]
fn the_precise_planner_ends_within_1e_5_of_a_converged_plan_on_every_problem() {
    let world = RobotWorld::new(&ExperimentConfig::default()).unwrap();
    let problems = planning_set(PLANNING_SET, &world).unwrap();
    assert_eq!(problems.len(), 36);
    let (precise, default) = (Settings::precise(), Settings::default());
    let mut report = String::new();
    let mut over = Vec::new();
    let mut default_over = 0;
    let mut held_off = 0;
    for p in &problems {
        let problem = p.task.problem(&p.weights).unwrap();
        let seeds = default_seeds(&problem, WAYPOINTS).unwrap();
        let got = plan_multistart(&problem, &seeds, &precise).unwrap();
        assert!(got.status.is_success(), "{}: {:?}", p.label, got.status);
        let closest = got.min_constraint.unwrap_or(f64::INFINITY);
        assert!(
            closest >= -1e-4,
            "{}: margin violated by {}",
            p.label,
            -closest
        );
        let best = reference(&problem, &got);
        let gap = (got.cost.total - best.cost.total) / best.cost.total.abs().max(1e-9);
        if gap > GOAL {
            over.push(p.label.clone());
        }
        // The default, for the record (and the polish's work: a plan the buffer held off).
        let plain = plan_multistart(&problem, &seeds, &default).unwrap();
        let plain_gap = (plain.cost.total - best.cost.total) / best.cost.total.abs().max(1e-9);
        if plain_gap > GOAL {
            default_over += 1;
        }
        let held = plain
            .min_constraint
            .is_some_and(|g| g < default.buffer && g > 1e-3);
        if held {
            held_off += 1;
            assert!(
                closest < 1e-4,
                "{}: the default stops {} m from the margin and the polish leaves it at {closest}",
                p.label,
                plain.min_constraint.unwrap()
            );
        }
        report.push_str(&format!(
            "{:<24} precise {:>10.6} gap {:>9.2e} | default {:>10.6} gap {:>9.2e}\n",
            p.label, got.cost.total, gap, plain.cost.total, plain_gap
        ));
    }
    println!("{report}default over {GOAL:e}: {default_over} of 36");
    assert!(
        over.is_empty(),
        "over {GOAL:e} relative: {over:?}\n{report}"
    );
    assert!(
        held_off >= 2,
        "{held_off} problems the buffer holds off an obstacle: the polish is not exercised"
    );
}
