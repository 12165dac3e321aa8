//! The world of the study: amend's JACO2 in random environments (the paper's simulation) and
//! in the two study scenes, planned with [`RobotTask`].

use std::sync::Arc;

use amend_core::{Correction, Goal, Norm, Trajectory, extrapolate, propagation};
use amend_learn::{STUDY_SCENE_NAMES, SceneTask, Task};
use amend_plan::TaskSettings;
use amend_robot::{AxisBox, Robot, Scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{ExperimentConfig, Family};
use crate::error::SimError;
use crate::figures::TipPaths;
use crate::seeds::derive;
use crate::sweep::{Propagation, StudyScene, World};

/// Random environments take their table, start and goal from this built-in scene: the cup
/// carried 0.5 m above a large table from one side of the arm to the other.
const BASE_SCENE: &str = "study-wide";

/// amend's JACO2 in the paper's random environments and in the study scenes.
pub struct RobotWorld {
    robot: Arc<Robot>,
    base: Scene,
    settings: TaskSettings,
    waypoints: usize,
    restarts: usize,
    learner_restarts: usize,
    weight_magnitude: [f64; 2],
    family: Family,
    integration: amend_robot::Integration,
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
        let base = Scene::builtin(BASE_SCENE, &robot)?;
        let settings = TaskSettings {
            smoothness: config.planner.smoothness,
            planner: if config.planner.precise {
                amend_plan::Settings::precise()
            } else {
                amend_plan::Settings::default()
            },
            ..TaskSettings::default()
        };
        Ok(Self {
            robot,
            base,
            settings,
            waypoints: config.waypoints,
            restarts: config.planner.restarts,
            learner_restarts: config.planner.learner_restarts,
            weight_magnitude: config.weight_magnitude,
            family: config.family,
            integration: config.integration.into(),
            seed: config.seed,
        })
    }

    /// A random scene: `types` object types with `instances` boxes each, placed around the tip's
    /// path along the straight line from start to goal (so that they matter), and true weights
    /// with random signs (both present when there are two or more types). Hidden types are
    /// drawn as the last ones (`types` counts them). In the detour family the boxes are
    /// centred on the path (within 2 cm) and every weight is positive.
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
        )?;
        for k in 0..types {
            for _ in 0..instances {
                let s: f64 = rng.random_range(0.15..0.85);
                let q: Vec<f64> = start
                    .iter()
                    .zip(goal)
                    .map(|(a, b)| a + s * (b - a))
                    .collect();
                let tip = self.robot.tip_pose(&q)?.translation.vector;
                let half = [
                    rng.random_range(0.03..0.06),
                    rng.random_range(0.03..0.06),
                    rng.random_range(0.03..0.06),
                ];
                let (across, vertical) = match self.family {
                    Family::Paper => (0.12, 0.08),
                    Family::Detour => (0.02, 0.02),
                };
                let mut centre = [
                    tip.x + rng.random_range(-across..across),
                    tip.y + rng.random_range(-across..across),
                    tip.z + rng.random_range(-vertical..vertical),
                ];
                centre[2] = centre[2].max(table_top + half[2] + 0.01);
                let shape = AxisBox::new(centre, half, "random object")?;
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
        if self.family == Family::Detour {
            truth.iter_mut().for_each(|w| *w = w.abs());
        } else if types >= 2 && (truth.iter().all(|w| *w > 0.0) || truth.iter().all(|w| *w < 0.0)) {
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

    /// `scene` with the configured feature integration.
    fn integrated(&self, scene: Scene) -> Result<Scene, SimError> {
        let settings = amend_robot::FeatureSettings {
            integration: self.integration,
            ..scene.feature_settings().clone()
        };
        Ok(scene.with_feature_settings(settings)?)
    }

    fn task(&self, scene: Scene, learned: &[&str]) -> Result<SceneTask, SimError> {
        let scene = self.integrated(scene)?;
        Ok(SceneTask::new(
            Arc::clone(&self.robot),
            scene,
            learned,
            self.settings.clone(),
            self.waypoints,
            self.restarts,
        )?
        .with_learner_restarts(self.learner_restarts))
    }
}

impl World for RobotWorld {
    type Task = SceneTask;

    fn random(
        &self,
        types: usize,
        instances: usize,
        hidden: usize,
        seed: u64,
    ) -> Result<(SceneTask, Vec<f64>), SimError> {
        let (scene, truth) = self.random_scene(types + hidden, instances, seed)?;
        let names: Vec<String> = (0..types + hidden)
            .map(|k| format!("proximity:{}", type_label(k)))
            .collect();
        let all: Vec<&str> = names.iter().map(String::as_str).collect();
        let task = self.task(scene, &all[..types])?;
        let task = if hidden > 0 {
            task.judged_on(&all)?
        } else {
            task
        };
        Ok((task, truth))
    }

    fn study(&self) -> Result<Vec<StudyScene<SceneTask>>, SimError> {
        STUDY_SCENE_NAMES
            .iter()
            .map(|name| {
                let scene = self.integrated(Scene::builtin(name, &self.robot)?)?;
                let posed = SceneTask::from_preferences(
                    Arc::clone(&self.robot),
                    scene,
                    self.settings.clone(),
                    self.waypoints,
                    self.restarts,
                )?;
                Ok(StudyScene {
                    name: name.to_string(),
                    task: posed.task.with_learner_restarts(self.learner_restarts),
                    truth: posed.truth.unwrap_or_default(),
                })
            })
            .collect()
    }

    fn propagation_curves(&self, norms: &[Norm]) -> Result<Option<Propagation>, SimError> {
        let at = self.waypoints / 2;
        let curves = norms
            .iter()
            .map(|norm| {
                Ok((
                    norm.to_string(),
                    propagation(norm, self.waypoints, at, Goal::Fixed)?,
                ))
            })
            .collect::<Result<Vec<_>, SimError>>()?;
        Ok(Some(Propagation { curves, at }))
    }

    fn example_paths(&self, norms: &[Norm]) -> Result<Option<TipPaths>, SimError> {
        // One random environment with three types; its straight line is corrected at the middle
        // waypoint by moving the cup 15 cm down and 10 cm out (solved by IK), a correction big
        // enough for the norms' different spreads to show.
        let (task, _) = self.random(3, 1, 0, derive(self.seed, "example", &[]))?;
        let xi = task.initial();
        let at = self.waypoints / 2;
        let here = self.robot.tip_pose(xi.waypoint(at))?;
        let target = amend_robot::IkTarget {
            position: here.translation.vector + nalgebra::Vector3::new(-0.1, 0.0, -0.15),
            rotation: Some(here.rotation),
        };
        let moved = self.robot.inverse_kinematics(
            &target,
            xi.waypoint(at),
            &amend_robot::IkSettings::default(),
        )?;
        let correction = Correction::new(at, moved.q);
        let tip = |q: &[f64]| -> Result<[f64; 3], SimError> {
            let p = self.robot.tip_pose(q)?.translation.vector;
            Ok([p.x, p.y, p.z])
        };
        let path = |xi: &Trajectory| xi.waypoints().map(tip).collect::<Result<Vec<_>, _>>();
        let mut paths = vec![("planned".to_string(), path(&xi)?)];
        for norm in norms {
            let xibar = extrapolate(&xi, std::slice::from_ref(&correction), norm, Goal::Fixed)?;
            paths.push((norm.to_string(), path(&xibar)?));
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
