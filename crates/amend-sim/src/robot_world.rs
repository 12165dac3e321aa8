//! The world of the study: amend's JACO2 in random environments (the paper's simulation) and
//! in the two study scenes, planned with [`RobotTask`].

use std::sync::Arc;

use amend_core::{Correction, Goal, Norm, Trajectory, extrapolate, propagation};
use amend_plan::{RobotTask, TaskSettings, plan_multistart, straight_line, via_point_seeds};
use amend_robot::{AxisBox, Robot, Scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::ExperimentConfig;
use crate::error::SimError;
use crate::figures::TipPaths;
use crate::seeds::derive;
use crate::sweep::{Propagation, StudyScene, World};
use crate::task::{Planned, Task};

/// The study scenes, built into the binary so that `amend sim` runs from anywhere.
pub const STUDY_SCENES: [(&str, &str); 2] = [
    (
        "study-wide",
        include_str!("../../../scenes/study_wide.toml"),
    ),
    (
        "study-conflict",
        include_str!("../../../scenes/study_conflict.toml"),
    ),
];

/// Random environments take their table, start and goal from this scene: the cup carried
/// 0.5 m above a large table from one side of the arm to the other.
const BASE_SCENE: &str = include_str!("../../../scenes/study_wide.toml");

/// A robot task whose learned features are a subset of the scene's.
pub struct RobotSimTask {
    task: RobotTask,
    learned: Vec<usize>,
    names: Vec<String>,
    waypoints: usize,
    restarts: usize,
    efficiency: usize,
}

impl RobotSimTask {
    /// The task in `scene`, learning the features named in `learned`.
    pub fn new(
        robot: Arc<Robot>,
        scene: Scene,
        learned: &[&str],
        settings: TaskSettings,
        waypoints: usize,
        restarts: usize,
    ) -> Result<Self, SimError> {
        let task =
            RobotTask::new(robot, scene, settings).map_err(|e| SimError::Task(e.to_string()))?;
        let index = |name: &str| {
            task.features()
                .index(name)
                .map_err(|e| SimError::Task(e.to_string()))
        };
        let learned_index = learned
            .iter()
            .map(|n| index(n))
            .collect::<Result<Vec<_>, _>>()?;
        let efficiency = index("efficiency")?;
        Ok(Self {
            names: learned.iter().map(|s| s.to_string()).collect(),
            learned: learned_index,
            task,
            waypoints,
            restarts,
            efficiency,
        })
    }

    /// The underlying robot task.
    pub fn robot_task(&self) -> &RobotTask {
        &self.task
    }

    /// Full feature weights from learned ones.
    fn full_weights(&self, learned: &[f64]) -> Vec<f64> {
        let mut w = vec![0.0; self.task.features().len()];
        for (&k, &v) in self.learned.iter().zip(learned) {
            w[k] = v;
        }
        w
    }

    fn planned(solution: amend_plan::Solution) -> Planned {
        Planned {
            success: solution.status.is_success(),
            status: match &solution.status {
                amend_plan::Status::Converged => "converged".into(),
                other => format!("{other:?}").to_lowercase(),
            },
            trajectory: solution.trajectory,
        }
    }

    /// Plans from the given seeds, keeping the best.
    fn plan_from(&self, learned: &[f64], seeds: &[Trajectory]) -> Planned {
        let weights = self.full_weights(learned);
        let problem = self
            .task
            .problem(&weights)
            .expect("finite weights of the right length");
        let best = plan_multistart(&problem, seeds, &self.task.settings().planner)
            .expect("at least one seed");
        Self::planned(best)
    }
}

impl Task for RobotSimTask {
    fn feature_names(&self) -> &[String] {
        &self.names
    }

    fn features(&self, xi: &Trajectory) -> Vec<f64> {
        let all = self
            .task
            .features()
            .evaluate(xi)
            .expect("trajectories of this robot");
        self.learned.iter().map(|&k| all[k]).collect()
    }

    fn efficiency_cost(&self, xi: &Trajectory) -> f64 {
        let all = self
            .task
            .features()
            .evaluate(xi)
            .expect("trajectories of this robot");
        self.task.settings().smoothness * all[self.efficiency]
    }

    fn plan(&self, weights: &[f64], warm: Option<&Trajectory>) -> Planned {
        let mut seeds = vec![self.initial()];
        seeds.extend(warm.cloned());
        self.plan_from(weights, &seeds)
    }

    fn plan_best(&self, weights: &[f64]) -> Planned {
        let weights_full = self.full_weights(weights);
        let problem = self
            .task
            .problem(&weights_full)
            .expect("finite weights of the right length");
        let mut seeds = vec![straight_line(&problem, self.waypoints).expect("n >= 3")];
        seeds
            .extend(via_point_seeds(&problem, self.waypoints, self.restarts, 0.6).expect("n >= 3"));
        self.plan_from(weights, &seeds)
    }

    fn initial(&self) -> Trajectory {
        let scene = self.task.scene();
        Trajectory::straight_line(scene.start(), scene.goal(), self.waypoints).expect("n >= 3")
    }

    fn clip(&self, q: &mut [f64]) {
        self.task.robot().clamp_to_limits(q);
    }
}

/// amend's JACO2 in the paper's random environments and in the study scenes.
pub struct RobotWorld {
    robot: Arc<Robot>,
    base: Scene,
    settings: TaskSettings,
    waypoints: usize,
    restarts: usize,
    weight_magnitude: [f64; 2],
    seed: u64,
}

/// Type labels of the random environments' objects.
fn type_label(k: usize) -> String {
    format!("kind{k}")
}

impl RobotWorld {
    /// The world for `config`.
    pub fn new(config: &ExperimentConfig) -> Result<Self, SimError> {
        let robot = Arc::new(Robot::jaco2());
        let base =
            Scene::from_toml_str(BASE_SCENE, &robot).map_err(|e| SimError::Task(e.to_string()))?;
        let settings = TaskSettings {
            smoothness: config.planner.smoothness,
            ..TaskSettings::default()
        };
        Ok(Self {
            robot,
            base,
            settings,
            waypoints: config.waypoints,
            restarts: config.planner.restarts,
            weight_magnitude: config.weight_magnitude,
            seed: config.seed,
        })
    }

    /// A random scene: `types` object types with `instances` boxes each, placed around the tip's
    /// path along the straight line from start to goal (so that they matter), and true weights
    /// with random signs (both present when there are two or more types).
    pub fn random_scene(
        &self,
        types: usize,
        instances: usize,
        seed: u64,
    ) -> Result<(Scene, Vec<f64>), SimError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (start, goal) = (self.base.start(), self.base.goal());
        let table_top = self.base.table().top();
        let mut scene = Scene::new(
            &self.robot,
            &format!("random K={types} M={instances}"),
            *self.base.table(),
            start,
            goal,
        )
        .map_err(|e| SimError::Task(e.to_string()))?;
        for k in 0..types {
            for _ in 0..instances {
                let s: f64 = rng.random_range(0.15..0.85);
                let q: Vec<f64> = start
                    .iter()
                    .zip(goal)
                    .map(|(a, b)| a + s * (b - a))
                    .collect();
                let tip = self
                    .robot
                    .tip_pose(&q)
                    .map_err(|e| SimError::Task(e.to_string()))?
                    .translation
                    .vector;
                let half = [
                    rng.random_range(0.03..0.06),
                    rng.random_range(0.03..0.06),
                    rng.random_range(0.03..0.06),
                ];
                let mut centre = [
                    tip.x + rng.random_range(-0.12..0.12),
                    tip.y + rng.random_range(-0.12..0.12),
                    tip.z + rng.random_range(-0.08..0.08),
                ];
                centre[2] = centre[2].max(table_top + half[2] + 0.01);
                let shape = AxisBox::new(centre, half, "random object")
                    .map_err(|e| SimError::Task(e.to_string()))?;
                scene = scene.with_object(&type_label(k), shape, false);
            }
        }
        let [lo, hi] = self.weight_magnitude;
        let mut truth: Vec<f64> = (0..types)
            .map(|_| {
                let magnitude = if hi > lo {
                    rng.random_range(lo..hi)
                } else {
                    lo
                };
                if rng.random_bool(0.5) {
                    magnitude
                } else {
                    -magnitude
                }
            })
            .collect();
        if types >= 2 && (truth.iter().all(|w| *w > 0.0) || truth.iter().all(|w| *w < 0.0)) {
            let flip = rng.random_range(0..types);
            truth[flip] = -truth[flip];
        }
        Ok((scene, truth))
    }

    /// The robot.
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// How tasks are posed (lambda, margin, planner).
    pub fn task_settings(&self) -> &TaskSettings {
        &self.settings
    }

    fn task(&self, scene: Scene, learned: &[&str]) -> Result<RobotSimTask, SimError> {
        RobotSimTask::new(
            Arc::clone(&self.robot),
            scene,
            learned,
            self.settings.clone(),
            self.waypoints,
            self.restarts,
        )
    }
}

impl World for RobotWorld {
    type Task = RobotSimTask;

    fn random(
        &self,
        types: usize,
        instances: usize,
        seed: u64,
    ) -> Result<(RobotSimTask, Vec<f64>), SimError> {
        let (scene, truth) = self.random_scene(types, instances, seed)?;
        let names: Vec<String> = (0..types)
            .map(|k| format!("proximity:{}", type_label(k)))
            .collect();
        let learned: Vec<&str> = names.iter().map(String::as_str).collect();
        Ok((self.task(scene, &learned)?, truth))
    }

    fn study(&self) -> Result<Vec<StudyScene<RobotSimTask>>, SimError> {
        STUDY_SCENES
            .iter()
            .map(|(name, text)| {
                let scene = Scene::from_toml_str(text, &self.robot)
                    .map_err(|e| SimError::Task(format!("{name}: {e}")))?;
                let preferences = scene.preferences().to_vec();
                let learned: Vec<&str> = preferences.iter().map(|(n, _)| n.as_str()).collect();
                let truth = preferences.iter().map(|(_, w)| *w).collect();
                Ok(StudyScene {
                    name: name.to_string(),
                    task: self.task(scene.clone(), &learned)?,
                    truth,
                })
            })
            .collect()
    }

    fn propagation_curves(&self, norms: &[String]) -> Result<Option<Propagation>, SimError> {
        let at = self.waypoints / 2;
        let curves = norms
            .iter()
            .map(|label| {
                let norm: Norm = label.parse()?;
                Ok((
                    label.clone(),
                    propagation(&norm, self.waypoints, at, Goal::Fixed)?,
                ))
            })
            .collect::<Result<Vec<_>, SimError>>()?;
        Ok(Some(Propagation { curves, at }))
    }

    fn example_paths(&self, norms: &[String]) -> Result<Option<TipPaths>, SimError> {
        // One random environment with three types; its straight line is corrected at the middle
        // waypoint by moving the cup 15 cm down and 10 cm out (solved by IK), a correction big
        // enough for the norms' different spreads to show.
        let (task, _) = self.random(3, 1, derive(self.seed, "example", &[]))?;
        let xi = task.initial();
        let at = self.waypoints / 2;
        let here = self
            .robot
            .tip_pose(xi.waypoint(at))
            .map_err(|e| SimError::Task(e.to_string()))?;
        let target = amend_robot::IkTarget {
            position: here.translation.vector + nalgebra::Vector3::new(-0.1, 0.0, -0.15),
            rotation: Some(here.rotation),
        };
        let moved = self
            .robot
            .inverse_kinematics(
                &target,
                xi.waypoint(at),
                &amend_robot::IkSettings::default(),
            )
            .map_err(|e| SimError::Task(format!("the example correction: {e}")))?;
        let correction = Correction::new(at, moved.q);
        let tip = |q: &[f64]| -> Result<[f64; 3], SimError> {
            let p = self
                .robot
                .tip_pose(q)
                .map_err(|e| SimError::Task(e.to_string()))?
                .translation
                .vector;
            Ok([p.x, p.y, p.z])
        };
        let path = |xi: &Trajectory| xi.waypoints().map(tip).collect::<Result<Vec<_>, _>>();
        let mut paths = vec![("planned".to_string(), path(&xi)?)];
        for label in norms {
            let norm: Norm = label.parse()?;
            let xibar = extrapolate(&xi, std::slice::from_ref(&correction), &norm, Goal::Fixed)?;
            paths.push((label.clone(), path(&xibar)?));
        }
        let scene = task.robot_task().scene();
        let mut boxes = vec![(
            "table".to_string(),
            scene.table().centre.into(),
            scene.table().half_extents.into(),
        )];
        for o in scene.objects() {
            boxes.push((
                o.label.clone(),
                o.shape.centre.into(),
                o.shape.half_extents.into(),
            ));
        }
        Ok(Some(TipPaths {
            boxes,
            paths,
            corrected: tip(&correction.q)?,
        }))
    }
}
