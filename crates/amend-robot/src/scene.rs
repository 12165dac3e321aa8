//! A task scene: the table, objects, an optional laptop and human, the start and the goal.
//!
//! Build one from TOML ([`Scene::from_toml_str`], [`Scene::from_file`]; the format is in
//! `docs/ROBOT.md`) or in code ([`Scene::new`] and the `with_*` methods), as the simulator does
//! for random environments.

use nalgebra::Vector3;

use crate::error::{Result, RobotError};
use crate::geometry::AxisBox;
use crate::robot::Robot;

/// An object in the scene with a type label (the paper's feature types).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    /// The type label; every type gets a `proximity:<label>` feature.
    pub label: String,
    /// Its box.
    pub shape: AxisBox,
    /// Whether the arm must not touch it (a collision obstacle) or may pass through it (only a
    /// feature source).
    pub solid: bool,
}

/// The laptop: a box that the cup should stay away from (horizontally).
#[derive(Debug, Clone, PartialEq)]
pub struct Laptop {
    /// Its box; the feature uses the centre's horizontal position.
    pub shape: AxisBox,
    /// The feature's radius r in max(0, r - d), metres.
    pub radius: f64,
    /// Whether it is also a collision obstacle.
    pub solid: bool,
}

/// Where the human is.
#[derive(Debug, Clone, PartialEq)]
pub enum HumanShape {
    /// A point; the feature uses the horizontal distance to it (as the prior art).
    Point(Vector3<f64>),
    /// A capsule (a standing person, say): the feature uses the distance to its surface.
    Capsule {
        /// One end of the axis.
        a: Vector3<f64>,
        /// The other end.
        b: Vector3<f64>,
        /// The capsule's radius, metres.
        radius: f64,
    },
}

/// The human the cup should stay away from.
#[derive(Debug, Clone, PartialEq)]
pub struct Human {
    /// Point or capsule.
    pub shape: HumanShape,
    /// The feature's radius r in max(0, r - d), metres.
    pub radius: f64,
}

/// Settings shared by the scene's features.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureSettings {
    /// Samples per trajectory segment (1 = waypoints only, the default); the prior art used 4
    /// with trajectories of a few waypoints. At 21 waypoints and more, more samples change no
    /// feature by more than the path's own discretisation does (see `docs/ROBOT.md`).
    pub substeps: usize,
    /// The width sigma of the Gaussian in the proximity features, metres.
    pub proximity_sigma: f64,
    /// The cup's axis in the tip frame (unit); upright means it points along world +z.
    pub cup_axis: Vector3<f64>,
    /// What the path features integrate over: time (the default, the paper's) or the tip's
    /// path length.
    pub integration: crate::integration::Integration,
}

impl Default for FeatureSettings {
    fn default() -> Self {
        FeatureSettings {
            substeps: 1,
            proximity_sigma: 0.1,
            cup_axis: -Vector3::y(),
            integration: crate::integration::Integration::Time,
        }
    }
}

/// A solid box the arm must not touch, with a name for messages.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// "table", "laptop" or "objects[i] (label)".
    pub name: String,
    /// Its box.
    pub shape: AxisBox,
}

/// A checked scene for one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    name: String,
    table: AxisBox,
    objects: Vec<SceneObject>,
    laptop: Option<Laptop>,
    human: Option<Human>,
    start: Vec<f64>,
    goal: Vec<f64>,
    features: FeatureSettings,
    preferences: Vec<(String, f64)>,
}

pub(crate) fn check_radius(what: &str, value: f64) -> Result<f64> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(RobotError::InvalidSetting {
            what: what.to_string(),
            value,
            expected: "a finite number of metres > 0",
        })
    }
}

impl Scene {
    /// A scene with a table and joint-space start and goal, each checked against `robot`.
    ///
    /// # Examples
    /// ```
    /// use amend_robot::{AxisBox, Robot, Scene};
    /// let robot = Robot::jaco2();
    /// let table = AxisBox::new([-0.4, 0.0, -0.05], [0.6, 0.8, 0.05], "table").unwrap();
    /// let start = [4.6, 2.9, 0.0, 1.3, 0.0, 3.0, 0.0];
    /// let goal = [1.6, 2.9, 0.0, 1.3, 0.0, 3.0, 0.0];
    /// let scene = Scene::new(&robot, "two boxes", table, &start, &goal).unwrap()
    ///     .with_object("vase", AxisBox::new([-0.5, 0.0, 0.1], [0.05, 0.05, 0.1], "vase").unwrap(), false)
    ///     .with_object("book", AxisBox::new([-0.3, 0.3, 0.03], [0.1, 0.1, 0.03], "book").unwrap(), true);
    /// assert_eq!(scene.object_types(), vec!["book", "vase"]);
    /// assert_eq!(scene.obstacles().len(), 2); // the table and the book
    /// ```
    pub fn new(
        robot: &Robot,
        name: &str,
        table: AxisBox,
        start: &[f64],
        goal: &[f64],
    ) -> Result<Self> {
        for (what, q) in [("start", start), ("goal", goal)] {
            robot
                .check_configuration(q)
                .map_err(|e| RobotError::Scene {
                    source_name: name.to_string(),
                    message: format!("{what}: {e}"),
                })?;
        }
        Ok(Scene {
            name: name.to_string(),
            table,
            objects: Vec::new(),
            laptop: None,
            human: None,
            start: start.to_vec(),
            goal: goal.to_vec(),
            features: FeatureSettings::default(),
            preferences: Vec::new(),
        })
    }

    /// Sets the feature weights a person in this scene wants (the user study's "optimal
    /// weights"): the features a study learns, and the truth it is judged against. Names are
    /// checked against the scene's features where they are used (`FeatureSet::weights`).
    pub fn with_preferences(mut self, preferences: Vec<(String, f64)>) -> Result<Self> {
        for (name, w) in &preferences {
            if !w.is_finite() {
                return Err(RobotError::InvalidSetting {
                    what: format!("the preferred weight of {name}"),
                    value: *w,
                    expected: "a finite number",
                });
            }
        }
        self.preferences = preferences;
        Ok(self)
    }

    /// The preferred feature weights, as (feature name, weight), sorted by name (empty
    /// when the scene has none).
    pub fn preferences(&self) -> &[(String, f64)] {
        &self.preferences
    }

    /// Adds an object with a type label.
    pub fn with_object(mut self, label: &str, shape: AxisBox, solid: bool) -> Self {
        self.objects.push(SceneObject {
            label: label.to_string(),
            shape,
            solid,
        });
        self
    }

    /// Sets the laptop; `radius` is the feature's r (metres, > 0).
    pub fn with_laptop(mut self, shape: AxisBox, radius: f64, solid: bool) -> Result<Self> {
        let radius = check_radius("laptop radius", radius)?;
        self.laptop = Some(Laptop {
            shape,
            radius,
            solid,
        });
        Ok(self)
    }

    /// Sets the human; `radius` is the feature's r (metres, > 0).
    pub fn with_human(mut self, shape: HumanShape, radius: f64) -> Result<Self> {
        let radius = check_radius("human radius", radius)?;
        match &shape {
            HumanShape::Point(p) if !p.iter().all(|v| v.is_finite()) => {
                return Err(RobotError::InvalidSetting {
                    what: "human point".into(),
                    value: f64::NAN,
                    expected: "three finite numbers",
                });
            }
            HumanShape::Capsule { radius, .. } => {
                check_radius("human capsule radius", *radius)?;
            }
            _ => {}
        }
        self.human = Some(Human { shape, radius });
        Ok(self)
    }

    /// Replaces the feature settings, checking them.
    pub fn with_feature_settings(mut self, features: FeatureSettings) -> Result<Self> {
        if features.substeps == 0 || features.substeps > 64 {
            return Err(RobotError::InvalidSetting {
                what: "features.substeps".into(),
                value: features.substeps as f64,
                expected: "an integer in 1..=64 (samples per segment)",
            });
        }
        check_radius("features.proximity_sigma", features.proximity_sigma)?;
        let norm = features.cup_axis.norm();
        if !(norm > 1e-9 && norm.is_finite()) {
            return Err(RobotError::InvalidSetting {
                what: format!("features.cup_axis {:?}", features.cup_axis.as_slice()),
                value: norm,
                expected: "a non-zero vector (its length)",
            });
        }
        self.features = FeatureSettings {
            cup_axis: features.cup_axis / norm,
            ..features
        };
        Ok(self)
    }

    /// The scene's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The table (always solid).
    pub fn table(&self) -> &AxisBox {
        &self.table
    }

    /// The objects, in the order given.
    pub fn objects(&self) -> &[SceneObject] {
        &self.objects
    }

    /// The laptop, if any.
    pub fn laptop(&self) -> Option<&Laptop> {
        self.laptop.as_ref()
    }

    /// The human, if any.
    pub fn human(&self) -> Option<&Human> {
        self.human.as_ref()
    }

    /// The start configuration.
    pub fn start(&self) -> &[f64] {
        &self.start
    }

    /// The goal configuration.
    pub fn goal(&self) -> &[f64] {
        &self.goal
    }

    /// The feature settings.
    pub fn feature_settings(&self) -> &FeatureSettings {
        &self.features
    }

    /// The distinct object type labels, sorted.
    pub fn object_types(&self) -> Vec<&str> {
        let mut types: Vec<&str> = self.objects.iter().map(|o| o.label.as_str()).collect();
        types.sort_unstable();
        types.dedup();
        types
    }

    /// The solid boxes: the table, the laptop if solid, the solid objects.
    pub fn obstacles(&self) -> Vec<Obstacle> {
        let mut all = vec![Obstacle {
            name: "table".into(),
            shape: self.table,
        }];
        if let Some(laptop) = self.laptop.as_ref().filter(|l| l.solid) {
            all.push(Obstacle {
                name: "laptop".into(),
                shape: laptop.shape,
            });
        }
        for (i, object) in self.objects.iter().enumerate() {
            if object.solid {
                all.push(Obstacle {
                    name: format!("objects[{i}] ({})", object.label),
                    shape: object.shape,
                });
            }
        }
        all
    }
}
