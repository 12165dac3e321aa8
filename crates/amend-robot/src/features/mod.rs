//! Task features phi(xi) with exact gradients, and the set of them a planner evaluates.
//!
//! Every feature but efficiency integrates a function of the tip pose along the path (see
//! [`TipSamples`] for the samples and weights); its gradient with respect to waypoint t comes
//! through the tip Jacobian at each sample, shared between the two waypoints of its segment.
//! [`FeatureSet`] computes the samples once per trajectory and evaluates all features on them.

mod cup;
mod efficiency;
mod keep_away;
mod over_table;
mod proximity;
mod samples;
mod table;

use std::sync::Arc;

pub use crate::integration::Integration;
pub use cup::CupTilt;
pub use efficiency::Efficiency;
pub use keep_away::{KeepAway, KeepAwayFrom};
pub use over_table::OverTable;
pub use proximity::Proximity;
pub use samples::TipSamples;
pub use table::TableHeight;

use amend_core::Trajectory;

use crate::error::{Result, RobotError};
use crate::robot::Robot;
use crate::scene::Scene;

/// One feature phi of a trajectory.
pub trait Feature: Send + Sync {
    /// Its name, as `--weights` spells it.
    fn name(&self) -> &str;

    /// A typical magnitude (the top of its range where it has one), for normalising.
    fn scale(&self) -> f64;

    /// The value at the trajectory `waypoints` (n * dof values, as `Trajectory::as_flat`)
    /// whose tip samples are `tips`; if `grad` is given (n * dof values) the gradient with
    /// respect to every waypoint value is written into it (overwriting it).
    fn value_and_gradient(
        &self,
        waypoints: &[f64],
        tips: &TipSamples,
        grad: Option<&mut [f64]>,
    ) -> f64;
}

/// Scratch space for [`FeatureSet`]; one per thread.
#[derive(Debug, Clone)]
pub struct FeatureWorkspace {
    tips: TipSamples,
}

impl FeatureWorkspace {
    /// The tip samples of the last evaluation.
    pub fn tips(&self) -> &TipSamples {
        &self.tips
    }
}

/// The features of a scene, in a stable order, evaluated together.
pub struct FeatureSet {
    robot: Arc<Robot>,
    features: Vec<Box<dyn Feature>>,
    substeps: usize,
    integration: Integration,
}

impl std::fmt::Debug for FeatureSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FeatureSet")
            .field("names", &self.names())
            .field("substeps", &self.substeps)
            .finish()
    }
}

impl FeatureSet {
    /// A set of features sampled with `substeps` samples per segment; names must be unique.
    pub fn new(
        robot: Arc<Robot>,
        features: Vec<Box<dyn Feature>>,
        substeps: usize,
    ) -> Result<Self> {
        if substeps == 0 {
            return Err(RobotError::InvalidSetting {
                what: "substeps".into(),
                value: 0.0,
                expected: "an integer >= 1 (samples per segment)",
            });
        }
        for (i, feature) in features.iter().enumerate() {
            if features[..i].iter().any(|f| f.name() == feature.name()) {
                return Err(RobotError::DuplicateFeature {
                    name: feature.name().to_string(),
                });
            }
        }
        Ok(FeatureSet {
            robot,
            features,
            substeps,
            integration: Integration::Time,
        })
    }

    /// The scene's features: `efficiency`, `table`, `over_table`, `laptop` (if the scene has
    /// one), `human` (if it has one), `cup`, then `proximity:<type>` for each object type in
    /// sorted order.
    ///
    /// # Examples
    /// ```
    /// use std::sync::Arc;
    /// use amend_robot::{FeatureSet, Robot, Scene};
    /// let robot = Arc::new(Robot::jaco2());
    /// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/study_wide.toml");
    /// let scene = Scene::from_file(path, &robot).unwrap();
    /// let features = FeatureSet::from_scene(robot, &scene);
    /// assert_eq!(features.names(), ["efficiency", "table", "over_table", "laptop", "cup"]);
    /// let xi = amend_core::Trajectory::straight_line(scene.start(), scene.goal(), 41).unwrap();
    /// let phi = features.evaluate(&xi).unwrap();
    /// assert!((phi[1] - 0.5).abs() < 0.01); // the cup stays 0.5 m above the table
    /// ```
    pub fn from_scene(robot: Arc<Robot>, scene: &Scene) -> Self {
        let settings = scene.feature_settings();
        let reach = robot.reach();
        let mut features: Vec<Box<dyn Feature>> = vec![
            Box::new(Efficiency::new(scene.start(), scene.goal())),
            Box::new(TableHeight::new(scene.table().top(), reach)),
            Box::new(OverTable::new(*scene.table(), reach)),
        ];
        if let Some(laptop) = scene.laptop() {
            let centre = KeepAwayFrom::Point(laptop.shape.centre);
            features.push(Box::new(KeepAway::new("laptop", centre, laptop.radius)));
        }
        if let Some(human) = scene.human() {
            let from = KeepAwayFrom::from(&human.shape);
            features.push(Box::new(KeepAway::new("human", from, human.radius)));
        }
        features.push(Box::new(CupTilt::new(settings.cup_axis)));
        for label in scene.object_types() {
            let boxes = scene
                .objects()
                .iter()
                .filter(|o| o.label == label)
                .map(|o| o.shape)
                .collect();
            features.push(Box::new(Proximity::new(
                label,
                boxes,
                settings.proximity_sigma,
            )));
        }
        FeatureSet {
            robot,
            features,
            substeps: settings.substeps,
            integration: settings.integration,
        }
    }

    /// The robot the features are computed for.
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// The number of features.
    pub fn len(&self) -> usize {
        self.features.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.features.is_empty()
    }

    /// The feature names, in order.
    pub fn names(&self) -> Vec<&str> {
        self.features.iter().map(|f| f.name()).collect()
    }

    /// The features' scales, in order.
    pub fn scales(&self) -> Vec<f64> {
        self.features.iter().map(|f| f.scale()).collect()
    }

    /// The index of the feature called `name`.
    pub fn index(&self, name: &str) -> Result<usize> {
        self.features
            .iter()
            .position(|f| f.name() == name)
            .ok_or_else(|| RobotError::UnknownFeature {
                name: name.to_string(),
                available: self.names().join(", "),
                suggestion: amend_core::closest(name, &self.names()).map(String::from),
            })
    }

    /// Samples per segment.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// A workspace for evaluations.
    pub fn workspace(&self) -> FeatureWorkspace {
        FeatureWorkspace {
            tips: TipSamples::new(&self.robot, self.substeps, self.integration),
        }
    }

    fn check(&self, waypoints: &[f64], values: &[f64], gradients: Option<&[f64]>) -> Result<()> {
        let dof = self.robot.dof();
        if waypoints.len() < 2 * dof || !waypoints.len().is_multiple_of(dof) {
            return Err(RobotError::TrajectoryShape {
                len: waypoints.len(),
                dof,
            });
        }
        if values.len() != self.len() {
            return Err(RobotError::BufferSize {
                what: "the feature values buffer",
                len: values.len(),
                expected: self.len(),
            });
        }
        if let Some(g) = gradients
            && g.len() != self.len() * waypoints.len()
        {
            return Err(RobotError::BufferSize {
                what: "the feature gradients buffer (features x n x dof)",
                len: g.len(),
                expected: self.len() * waypoints.len(),
            });
        }
        Ok(())
    }

    /// Every feature's value at `waypoints` (n * dof values) into `values`.
    pub fn values(
        &self,
        waypoints: &[f64],
        ws: &mut FeatureWorkspace,
        values: &mut [f64],
    ) -> Result<()> {
        self.check(waypoints, values, None)?;
        ws.tips.compute(&self.robot, waypoints, false);
        for (feature, value) in self.features.iter().zip(values) {
            *value = feature.value_and_gradient(waypoints, &ws.tips, None);
        }
        Ok(())
    }

    /// Every feature's value and gradient: `gradients` holds one n * dof block per feature, in
    /// the features' order, each laid out as `Trajectory::as_flat`.
    pub fn values_and_gradients(
        &self,
        waypoints: &[f64],
        ws: &mut FeatureWorkspace,
        values: &mut [f64],
        gradients: &mut [f64],
    ) -> Result<()> {
        self.check(waypoints, values, Some(gradients))?;
        ws.tips.compute(&self.robot, waypoints, true);
        let blocks = gradients.chunks_exact_mut(waypoints.len());
        for ((feature, value), grad) in self.features.iter().zip(values).zip(blocks) {
            *value = feature.value_and_gradient(waypoints, &ws.tips, Some(grad));
        }
        Ok(())
    }

    /// The values at a trajectory (allocates; for the command line and tests).
    pub fn evaluate(&self, xi: &Trajectory) -> Result<Vec<f64>> {
        let mut values = vec![0.0; self.len()];
        self.values(xi.as_flat(), &mut self.workspace(), &mut values)?;
        Ok(values)
    }

    /// A weight vector in this set's order from `name=value` pairs; unnamed features get 0.
    pub fn weights(&self, pairs: &[(String, f64)]) -> Result<Vec<f64>> {
        let mut weights = vec![0.0; self.len()];
        for (name, value) in pairs {
            if !value.is_finite() {
                return Err(RobotError::InvalidSetting {
                    what: format!("the weight of {name}"),
                    value: *value,
                    expected: "a finite number",
                });
            }
            weights[self.index(name)?] = *value;
        }
        Ok(weights)
    }
}
