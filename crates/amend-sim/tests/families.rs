//! The environment families and the learner's seeds (issue 13, items 2 and 3): detour
//! environments sit on the path with positive weights, their optima leave it, the paper's
//! family has re-timings, and a learner planning from xi*'s seeds reaches xi* exactly.

use amend_sim::config::Family;
use amend_sim::optima::{optima, shares};
use amend_sim::robot_world::RobotWorld;
use amend_sim::sweep::World;
use amend_sim::{ExperimentConfig, Reference, Task};

fn detour(environments: usize) -> ExperimentConfig {
    let mut config = ExperimentConfig::from_toml_str(
        include_str!("../../../experiments/ablations/detour.toml"),
        "detour.toml",
    )
    .unwrap();
    config.environments = environments;
    config
}

#[test]
fn detour_objects_sit_on_the_straight_path_and_every_weight_is_positive() {
    let config = detour(1);
    assert_eq!(config.family, Family::Detour);
    let world = RobotWorld::new(&config).unwrap();
    let robot = world.robot();
    for seed in 0..20u64 {
        let (scene, truth) = world.random_scene(5, 3, seed).unwrap();
        let [lo, hi] = config.weight_magnitude;
        assert!(
            truth.iter().all(|&w| (lo..=hi).contains(&w)),
            "seed {seed}: weights {truth:?}, expected all in [{lo}, {hi}]"
        );
        // The straight line's tip path, finely sampled: every object's centre is within 2 cm
        // per axis of some point of it (more above the table, which lifts a low box).
        let path: Vec<_> = (0..=400)
            .map(|i| {
                let s = i as f64 / 400.0;
                let q: Vec<f64> = scene
                    .start()
                    .iter()
                    .zip(scene.goal())
                    .map(|(a, b)| a + s * (b - a))
                    .collect();
                robot.tip_pose(&q).unwrap().translation.vector
            })
            .collect();
        for object in scene.objects() {
            let c = object.shape.centre;
            let near = path.iter().any(|p| {
                (c.x - p.x).abs() <= 0.0201 && (c.y - p.y).abs() <= 0.0201 && c.z - p.z >= -0.0201
            });
            assert!(
                near,
                "seed {seed}: {} at {c:?} is off the path",
                object.label
            );
        }
    }
}

#[test]
fn detour_optima_leave_the_path_and_the_papers_often_do_not() {
    let config = detour(3);
    let found = optima(&RobotWorld::new(&config).unwrap(), &config).unwrap();
    assert_eq!(found.len(), 27);
    let detours = found.iter().filter(|o| o.kind == "detour").count();
    // Measured on the full family: 218 of 225 (every optimum of the cluttered cells).
    assert!(detours >= 24, "{detours} of 27 detour optima");
    for o in &found {
        assert!(o.departure.sideways.is_finite() && o.departure.along.is_finite());
    }

    let mut paper = ExperimentConfig {
        environments: 6,
        types: vec![1],
        instances: vec![1],
        ..ExperimentConfig::default()
    };
    paper.study.enabled = false;
    let found = optima(&RobotWorld::new(&paper).unwrap(), &paper).unwrap();
    let cell = &shares(&found)[0];
    // Measured on the full cell: 16 re-timings of 25.
    assert!(cell.retimings >= 2, "{cell:?}");
}

#[test]
fn a_learner_with_the_optimums_seeds_plans_xi_star_itself() {
    let mut config = detour(1);
    let world = RobotWorld::new(&config).unwrap();
    config.planner.learner_restarts = 0;
    let straight_only = RobotWorld::new(&config).unwrap();
    let mut differs = 0;
    for seed in 0..6u64 {
        let (task, truth) = world.random(1, 2, 0, seed).unwrap();
        let reference = Reference::new(&task, &truth);
        // The same seeds as xi* (no warm start): the same plan, to the bit.
        let planned = task.plan(&truth, None);
        assert_eq!(
            planned.trajectory, reference.optimal,
            "seed {seed}: the learner's plan with w* is not xi*"
        );
        let (alone, _) = straight_only.random(1, 2, 0, seed).unwrap();
        let from_straight = alone.plan(&truth, None);
        if from_straight.trajectory != reference.optimal {
            differs += 1;
        }
    }
    // Without the via-point seeds the straight line's plan stays on the path in some of them.
    assert!(
        differs > 0,
        "the seeds made no difference in 6 environments"
    );
}
