//! `amend features`: the feature values of a trajectory in a scene.

use std::path::PathBuf;
use std::sync::Arc;

use amend_core::Trajectory;
use amend_robot::FeatureSet;
use anyhow::{Context, Result};
use serde::Serialize;

use super::robot_arg::RobotArgs;

/// Print every feature's value for a trajectory in a scene.
///
/// The trajectory file is JSON, {"waypoints": [[q...], ...]}. Features: efficiency, table,
/// over_table, laptop and human (if the scene has them), cup, proximity:<type> per object type.
/// Example: amend features --scene scenes/study_wide.toml --trajectory xi.json
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A built-in scene (study-wide, study-conflict, prior-art, practice, study-wide-taught,
    /// study-conflict-taught) or a scene TOML file.
    #[arg(long, value_name = "NAME|FILE")]
    scene: String,

    /// The trajectory JSON file.
    #[arg(long, value_name = "FILE")]
    trajectory: PathBuf,

    #[command(flatten)]
    robot: RobotArgs,

    /// Print JSON: {"features": [{"name", "value", "scale"}, ...]}.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Value<'a> {
    name: &'a str,
    value: f64,
    scale: f64,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let robot = Arc::new(args.robot.load()?);
    let scene = super::scene_arg::load_scene(&args.scene, &robot)?;
    let text = std::fs::read_to_string(&args.trajectory).with_context(|| {
        format!(
            "cannot read the trajectory file {}",
            args.trajectory.display()
        )
    })?;
    let xi: Trajectory = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a trajectory {{\"waypoints\": [[...], ...]}}",
            args.trajectory.display()
        )
    })?;
    for (t, q) in xi.waypoints().enumerate() {
        robot
            .check_configuration(q)
            .with_context(|| format!("waypoint {t} of {}", args.trajectory.display()))?;
    }
    let features = FeatureSet::from_scene(robot, &scene);
    let values = features.evaluate(&xi)?;
    let rows: Vec<Value> = features
        .names()
        .into_iter()
        .zip(values)
        .zip(features.scales())
        .map(|((name, value), scale)| Value { name, value, scale })
        .collect();
    let text = if args.json {
        serde_json::to_string(&serde_json::json!({ "features": rows }))?
    } else {
        let mut out = format!("{:<20} {:>14} {:>10}\n", "feature", "value", "scale");
        for r in &rows {
            out.push_str(&format!(
                "{:<20} {:>14.8} {:>10.4}\n",
                r.name, r.value, r.scale
            ));
        }
        out.push_str(
            "\nvalue: phi_k(xi), raw and unweighted (integrated over the trajectory's time);\n\
             scale: the feature's typical magnitude (the top of its range where it has one),\n\
             what the prior art's normalised updates divide by (docs/ROBOT.md, Features).\n",
        );
        out
    };
    super::print_all(&text)
}
