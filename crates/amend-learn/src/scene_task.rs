//! A robot in a scene as a learning task: amend-plan's [`RobotTask`] restricted to the
//! features the robot learns (and, for a misspecified task, judged on more).

use std::sync::Arc;

use amend_core::Trajectory;
use amend_plan::{
    RobotTask, Solution, TaskSettings, plan_multistart, straight_line, via_point_seeds,
};
use amend_robot::{FeatureSet, Robot, Scene};

use crate::error::LearnError;
use crate::task::Task;

/// How far the via-point seeds of [`Task::plan_best`] (and of the learner's plans, with
/// [`SceneTask::with_learner_restarts`]) reach (radians per joint).
const SEED_AMPLITUDE: f64 = 0.6;

/// A robot task whose learned features are a subset of the scene's.
pub struct SceneTask {
    task: RobotTask,
    learned: Vec<usize>,
    names: Vec<String>,
    truth: Vec<usize>,
    truth_names: Vec<String>,
    waypoints: usize,
    restarts: usize,
    learner_restarts: usize,
    efficiency: usize,
}

impl std::fmt::Debug for SceneTask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneTask")
            .field("scene", &self.task.scene().name())
            .field("learned", &self.names)
            .field("truth", &self.truth_names)
            .finish_non_exhaustive()
    }
}

/// A scene's task as its `[preferences]` pose it: the task, and the weights a person teaches.
#[derive(Debug)]
pub struct PreferenceTask {
    /// The task, learning the preferred features.
    pub task: SceneTask,
    /// The preferences' weights, if the scene has any.
    pub truth: Option<Vec<f64>>,
}

impl SceneTask {
    /// The task in `scene`, learning the features named in `learned`; the person's weights
    /// apply to the same features (see [`SceneTask::judged_on`]). `waypoints` is the number of
    /// waypoints of every plan, `restarts` the via-point seeds of [`Task::plan_best`].
    pub fn new(
        robot: Arc<Robot>,
        scene: Scene,
        learned: &[&str],
        settings: TaskSettings,
        waypoints: usize,
        restarts: usize,
    ) -> Result<Self, LearnError> {
        let task = RobotTask::new(robot, scene, settings)?;
        let learned_index = indices(task.features(), learned)?;
        let efficiency = task.features().index("efficiency")?;
        let names: Vec<String> = learned.iter().map(|s| s.to_string()).collect();
        Ok(Self {
            truth: learned_index.clone(),
            truth_names: names.clone(),
            names,
            learned: learned_index,
            task,
            waypoints,
            restarts,
            learner_restarts: 0,
            efficiency,
        })
    }

    /// Plans with learned weights ([`Task::plan`]) from `restarts` via-point seeds as well as
    /// the straight line and the warm start (default 0). With the `restarts` of
    /// [`SceneTask::new`], the learner plans from the same seeds as xi*, and can reach the
    /// optimum's basin wherever it lies.
    pub fn with_learner_restarts(mut self, restarts: usize) -> Self {
        self.learner_restarts = restarts;
        self
    }

    /// The task of `scene` as its `[preferences]` pose it: the robot learns the preferred
    /// features, and the preferences' weights are what a person teaches. A scene without
    /// preferences learns every feature but efficiency and has no truth.
    pub fn from_preferences(
        robot: Arc<Robot>,
        scene: Scene,
        settings: TaskSettings,
        waypoints: usize,
        restarts: usize,
    ) -> Result<PreferenceTask, LearnError> {
        let preferences = scene.preferences().to_vec();
        let (names, truth): (Vec<String>, Option<Vec<f64>>) = if preferences.is_empty() {
            let all = FeatureSet::from_scene(Arc::clone(&robot), &scene);
            let names = all
                .names()
                .into_iter()
                .filter(|n| *n != "efficiency")
                .map(String::from)
                .collect();
            (names, None)
        } else {
            (
                preferences.iter().map(|(n, _)| n.clone()).collect(),
                Some(preferences.iter().map(|(_, w)| *w).collect()),
            )
        };
        let learned: Vec<&str> = names.iter().map(String::as_str).collect();
        let task = Self::new(robot, scene, &learned, settings, waypoints, restarts)?;
        Ok(PreferenceTask { task, truth })
    }

    /// Makes the person's weights apply to the features named in `truth` (which must include
    /// every learned feature): a misspecified task when they are more than the learned ones.
    pub fn judged_on(mut self, truth: &[&str]) -> Result<Self, LearnError> {
        if let Some(missing) = self.names.iter().find(|n| !truth.contains(&n.as_str())) {
            return Err(
                amend_plan::TaskError::Robot(amend_robot::RobotError::UnknownFeature {
                    name: missing.clone(),
                    available: truth.join(", "),
                    suggestion: None,
                })
                .into(),
            );
        }
        self.truth = indices(self.task.features(), truth)?;
        self.truth_names = truth.iter().map(|s| s.to_string()).collect();
        Ok(self)
    }

    /// The underlying robot task.
    pub fn robot_task(&self) -> &RobotTask {
        &self.task
    }

    /// The number of waypoints of every plan.
    pub fn waypoints(&self) -> usize {
        self.waypoints
    }

    /// Full feature weights from weights over the features at `which`.
    fn full_weights(&self, which: &[usize], weights: &[f64]) -> Vec<f64> {
        let mut w = vec![0.0; self.task.features().len()];
        for (&k, &v) in which.iter().zip(weights) {
            w[k] = v;
        }
        w
    }

    /// Plans with full weights from the given seeds, keeping the best.
    fn plan_from(&self, weights: &[f64], seeds: &[Trajectory]) -> Solution {
        let problem = self
            .task
            .problem(weights)
            .expect("finite weights, one per feature (checked by the callers)");
        plan_multistart(&problem, seeds, &self.task.settings().planner).expect("at least one seed")
    }

    fn all_features(&self, xi: &Trajectory) -> Vec<f64> {
        self.task
            .features()
            .evaluate(xi)
            .expect("trajectories of this robot")
    }
}

fn indices(features: &FeatureSet, names: &[&str]) -> Result<Vec<usize>, LearnError> {
    names
        .iter()
        .map(|n| features.index(n).map_err(LearnError::from))
        .collect()
}

impl Task for SceneTask {
    fn feature_names(&self) -> &[String] {
        &self.names
    }

    fn features(&self, xi: &Trajectory) -> Vec<f64> {
        let all = self.all_features(xi);
        self.learned.iter().map(|&k| all[k]).collect()
    }

    fn feature_gradients(&self, xi: &Trajectory) -> Vec<Vec<f64>> {
        let set = self.task.features();
        let flat = xi.as_flat().len();
        let mut values = vec![0.0; set.len()];
        let mut gradients = vec![0.0; set.len() * flat];
        set.values_and_gradients(
            xi.as_flat(),
            &mut set.workspace(),
            &mut values,
            &mut gradients,
        )
        .expect("trajectories of this robot");
        self.learned
            .iter()
            .map(|&k| gradients[k * flat..(k + 1) * flat].to_vec())
            .collect()
    }

    fn feature_ranges(&self) -> Vec<f64> {
        let scales = self.task.features().scales();
        self.learned.iter().map(|&k| scales[k]).collect()
    }

    fn truth_feature_names(&self) -> &[String] {
        &self.truth_names
    }

    fn truth_features(&self, xi: &Trajectory) -> Vec<f64> {
        let all = self.all_features(xi);
        self.truth.iter().map(|&k| all[k]).collect()
    }

    fn learned_part(&self, truth: &[f64]) -> Vec<f64> {
        self.learned
            .iter()
            .map(|k| {
                let at = self
                    .truth
                    .iter()
                    .position(|t| t == k)
                    .expect("learned within truth");
                truth[at]
            })
            .collect()
    }

    fn efficiency_cost(&self, xi: &Trajectory) -> f64 {
        self.task.settings().smoothness * self.all_features(xi)[self.efficiency]
    }

    fn plan(&self, weights: &[f64], warm: Option<&Trajectory>) -> Solution {
        let weights = self.full_weights(&self.learned, weights);
        let mut seeds = vec![self.initial()];
        if self.learner_restarts > 0 {
            let problem = self
                .task
                .problem(&weights)
                .expect("finite weights, one per feature (checked by the callers)");
            seeds.extend(
                via_point_seeds(
                    &problem,
                    self.waypoints,
                    self.learner_restarts,
                    SEED_AMPLITUDE,
                )
                .expect("n >= 3"),
            );
        }
        seeds.extend(warm.cloned());
        self.plan_from(&weights, &seeds)
    }

    fn plan_best(&self, truth: &[f64]) -> Solution {
        let weights = self.full_weights(&self.truth, truth);
        let problem = self
            .task
            .problem(&weights)
            .expect("finite weights, one per feature");
        let mut seeds = vec![straight_line(&problem, self.waypoints).expect("n >= 3")];
        seeds.extend(
            via_point_seeds(&problem, self.waypoints, self.restarts, SEED_AMPLITUDE)
                .expect("n >= 3"),
        );
        self.plan_from(&weights, &seeds)
    }

    fn initial(&self) -> Trajectory {
        let scene = self.task.scene();
        Trajectory::straight_line(scene.start(), scene.goal(), self.waypoints).expect("n >= 3")
    }

    fn clip(&self, q: &mut [f64]) {
        self.task.robot().clamp_to_limits(q);
    }
}
