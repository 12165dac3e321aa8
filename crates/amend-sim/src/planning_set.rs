//! The planner's benchmark set (`experiments/planning.toml`): shipped scenes with explicit
//! weights and random environments with their true weights.

use std::sync::Arc;

use amend_plan::RobotTask;
use amend_robot::Scene;
use serde::Deserialize;

use crate::error::SimError;
use crate::robot_world::RobotWorld;

/// The shipped scenes by the names the set uses.
pub const SCENES: [(&str, &str); 3] = [
    (
        "study_wide",
        include_str!("../../../scenes/study_wide.toml"),
    ),
    (
        "study_conflict",
        include_str!("../../../scenes/study_conflict.toml"),
    ),
    ("prior_art", include_str!("../../../scenes/prior_art.toml")),
];

/// The set shipped in the repository.
pub const PLANNING_SET: &str = include_str!("../../../experiments/planning.toml");

/// Waypoints of every problem of the set.
pub const WAYPOINTS: usize = 21;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SetToml {
    problem: Vec<ProblemToml>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProblemToml {
    scene: Option<String>,
    random: Option<[u64; 3]>,
    #[serde(default)]
    weights: toml::Table,
    scale: Option<f64>,
}

/// One problem: a task and the feature weights to plan with.
pub struct PlanningProblem {
    /// A short name: the scene, or `random K M seed`.
    pub label: String,
    /// The task.
    pub task: RobotTask,
    /// One weight per feature of `task.features()`.
    pub weights: Vec<f64>,
}

/// Parses a set; scenes are looked up in [`SCENES`], random environments made by `world`.
pub fn planning_set(text: &str, world: &RobotWorld) -> Result<Vec<PlanningProblem>, SimError> {
    let set: SetToml = toml::from_str(text).map_err(|e| SimError::ConfigSyntax {
        file: "experiments/planning.toml".into(),
        message: e.to_string(),
    })?;
    let task_error = |e: &dyn std::fmt::Display| SimError::Task(e.to_string());
    set.problem
        .into_iter()
        .enumerate()
        .map(|(i, p)| {
            let robot = Arc::clone(world.robot());
            let (label, scene, mut pairs) = match (&p.scene, p.random) {
                (Some(name), None) => {
                    let (_, text) = SCENES.iter().find(|(n, _)| n == name).ok_or_else(|| {
                        SimError::Task(format!("problem {i}: unknown scene '{name}'"))
                    })?;
                    let scene = Scene::from_toml_str(text, &robot).map_err(|e| task_error(&e))?;
                    (name.clone(), scene, Vec::new())
                }
                (None, Some([types, instances, seed])) => {
                    let (scene, truth) =
                        world.random_scene(types as usize, instances as usize, seed)?;
                    let pairs = truth
                        .iter()
                        .enumerate()
                        .map(|(k, w)| (format!("proximity:kind{k}"), *w))
                        .collect::<Vec<_>>();
                    (format!("random {types} {instances} {seed}"), scene, pairs)
                }
                _ => {
                    return Err(SimError::Task(format!(
                        "problem {i}: give exactly one of `scene` or `random`"
                    )));
                }
            };
            for (name, value) in &p.weights {
                let w = value
                    .as_float()
                    .or_else(|| value.as_integer().map(|v| v as f64))
                    .ok_or_else(|| {
                        SimError::Task(format!(
                            "problem {i}: weight {name} is {value}, expected a number"
                        ))
                    })?;
                pairs.retain(|(n, _)| n != name);
                pairs.push((name.clone(), w));
            }
            let scale = p.scale.unwrap_or(1.0);
            for pair in pairs.iter_mut() {
                pair.1 *= scale;
            }
            let task = RobotTask::new(robot, scene, world.task_settings().clone())
                .map_err(|e| task_error(&e))?;
            let weights = task
                .features()
                .weights(&pairs)
                .map_err(|e| task_error(&e))?;
            Ok(PlanningProblem {
                label,
                task,
                weights,
            })
        })
        .collect()
}
