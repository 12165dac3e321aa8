//! The TOML form of a scene (documented field by field in `docs/ROBOT.md`).

use std::path::Path;

use nalgebra::{Rotation3, Vector3};
use serde::Deserialize;

use crate::error::{Result, RobotError};
use crate::geometry::AxisBox;
use crate::ik::{IkSettings, IkTarget};
use crate::robot::Robot;
use crate::scene::{FeatureSettings, HumanShape, Scene, check_radius};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneToml {
    name: Option<String>,
    #[allow(dead_code)]
    description: Option<String>,
    table: BoxToml,
    #[serde(default)]
    objects: Vec<ObjectToml>,
    laptop: Option<LaptopToml>,
    human: Option<HumanToml>,
    start: ConfigurationToml,
    goal: ConfigurationToml,
    features: Option<FeaturesToml>,
    preferences: Option<PreferencesToml>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PreferencesToml {
    /// Feature name -> weight.
    weights: toml::Table,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxToml {
    centre: [f64; 3],
    half_extents: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectToml {
    #[serde(rename = "type")]
    label: String,
    centre: [f64; 3],
    half_extents: [f64; 3],
    #[serde(default)]
    solid: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LaptopToml {
    centre: [f64; 3],
    half_extents: [f64; 3],
    #[serde(default = "laptop_radius")]
    radius: f64,
    #[serde(default)]
    solid: bool,
}

fn laptop_radius() -> f64 {
    0.3
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HumanToml {
    point: Option<[f64; 3]>,
    capsule: Option<CapsuleToml>,
    #[serde(default = "human_radius")]
    radius: f64,
}

fn human_radius() -> f64 {
    0.4
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CapsuleToml {
    a: [f64; 3],
    b: [f64; 3],
    radius: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigurationToml {
    q: Option<Vec<f64>>,
    position: Option<[f64; 3]>,
    rpy: Option<[f64; 3]>,
    seed: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FeaturesToml {
    substeps: Option<usize>,
    proximity_sigma: Option<f64>,
    cup_axis: Option<[f64; 3]>,
}

impl Scene {
    /// Parses a scene from TOML text for `robot`, solving tip-pose starts and goals by IK.
    pub fn from_toml_str(text: &str, robot: &Robot) -> Result<Self> {
        Self::parse(text, "scene text", robot)
    }

    /// Reads and parses a scene file.
    pub fn from_file(path: impl AsRef<Path>, robot: &Robot) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| RobotError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::parse(&text, &path.display().to_string(), robot)
    }

    fn parse(text: &str, source_name: &str, robot: &Robot) -> Result<Self> {
        let scene_error = |message: String| RobotError::Scene {
            source_name: source_name.to_string(),
            message,
        };
        // Every semantic error gets the file's name in front.
        let named = |e: RobotError| match e {
            RobotError::Scene { message, .. } => scene_error(message),
            other => scene_error(other.to_string()),
        };
        let raw: SceneToml = toml::from_str(text).map_err(|e| scene_error(e.to_string()))?;
        let table =
            AxisBox::new(raw.table.centre, raw.table.half_extents, "table").map_err(named)?;
        let start = configuration(&raw.start, "start", robot).map_err(named)?;
        let goal = configuration(&raw.goal, "goal", robot).map_err(named)?;
        let name = raw.name.unwrap_or_else(|| source_name.to_string());
        let mut scene = Scene::new(robot, &name, table, &start, &goal).map_err(named)?;
        for (i, object) in raw.objects.iter().enumerate() {
            let what = format!("objects[{i}] ({})", object.label);
            if object.label.trim().is_empty() {
                return Err(scene_error(format!("objects[{i}] has an empty type label")));
            }
            let shape = AxisBox::new(object.centre, object.half_extents, &what).map_err(named)?;
            scene = scene.with_object(&object.label, shape, object.solid);
        }
        if let Some(laptop) = &raw.laptop {
            let shape =
                AxisBox::new(laptop.centre, laptop.half_extents, "laptop").map_err(named)?;
            scene = scene
                .with_laptop(shape, laptop.radius, laptop.solid)
                .map_err(named)?;
        }
        if let Some(human) = &raw.human {
            let shape = match (&human.point, &human.capsule) {
                (Some(p), None) => HumanShape::Point(Vector3::from(*p)),
                (None, Some(c)) => HumanShape::Capsule {
                    a: Vector3::from(c.a),
                    b: Vector3::from(c.b),
                    radius: check_radius("human.capsule.radius", c.radius).map_err(named)?,
                },
                _ => {
                    return Err(scene_error(
                        "[human] needs exactly one of `point = [x, y, z]` or `capsule = { a, b, radius }`"
                            .into(),
                    ));
                }
            };
            scene = scene.with_human(shape, human.radius).map_err(named)?;
        }
        if let Some(features) = &raw.features {
            let defaults = FeatureSettings::default();
            let settings = FeatureSettings {
                substeps: features.substeps.unwrap_or(defaults.substeps),
                proximity_sigma: features.proximity_sigma.unwrap_or(defaults.proximity_sigma),
                cup_axis: features.cup_axis.map_or(defaults.cup_axis, Vector3::from),
                integration: defaults.integration,
            };
            scene = scene.with_feature_settings(settings).map_err(named)?;
        }
        if let Some(preferences) = &raw.preferences {
            let mut pairs = Vec::new();
            for (name, value) in &preferences.weights {
                let w = value
                    .as_float()
                    .or_else(|| value.as_integer().map(|i| i as f64))
                    .ok_or_else(|| {
                        scene_error(format!(
                            "preferences.weights.{name} is {value}, expected a number"
                        ))
                    })?;
                pairs.push((name.clone(), w));
            }
            scene = scene.with_preferences(pairs).map_err(named)?;
        }
        Ok(scene)
    }
}

/// A start or goal: joint angles, or a tip pose solved by IK from a seed.
fn configuration(raw: &ConfigurationToml, what: &str, robot: &Robot) -> Result<Vec<f64>> {
    let scene_error = |message: String| RobotError::Scene {
        source_name: String::new(),
        message: format!("{what}: {message}"),
    };
    match (&raw.q, &raw.position) {
        (Some(q), None) => {
            if raw.rpy.is_some() || raw.seed.is_some() {
                return Err(scene_error(
                    "`rpy` and `seed` go with `position`, not with `q`".into(),
                ));
            }
            robot.check_configuration(q).map_err(|e| scene_error(e.to_string()))?;
            Ok(q.clone())
        }
        (None, Some(position)) => {
            let seed = raw.seed.clone().unwrap_or_else(|| robot.middle_configuration());
            robot
                .check_configuration(&seed)
                .map_err(|e| scene_error(format!("seed: {e}")))?;
            let target = IkTarget {
                position: Vector3::from(*position),
                rotation: raw.rpy.map(|[r, p, y]| Rotation3::from_euler_angles(r, p, y)),
            };
            let solution = robot
                .inverse_kinematics(&target, &seed, &IkSettings::default())
                .map_err(|e| scene_error(format!("tip pose {position:?}: {e}")))?;
            Ok(solution.q)
        }
        _ => Err(scene_error(
            "give exactly one of `q = [joint angles]` or `position = [x, y, z]` (with optional `rpy` and `seed`)"
                .into(),
        )),
    }
}
