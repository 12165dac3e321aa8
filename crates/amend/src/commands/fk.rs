//! `amend fk`: the tip pose of an arm at one configuration.

use anyhow::{Context, Result};
use serde::Serialize;

use super::robot_arg::RobotArgs;

/// Print the tip's position and rotation matrix at a configuration.
///
/// Example: amend fk --robot jaco2 --q 0.5,2.9,0.3,1.3,-2.0,2.5,0.7
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    robot: RobotArgs,

    /// The joint values, base to tip, comma separated (radians, metres for prismatic joints).
    #[arg(long, value_name = "q1,...,qD", allow_hyphen_values = true)]
    q: String,

    /// Print JSON: {"link", "position": [x, y, z], "rotation": [[row], [row], [row]]}.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Pose {
    link: String,
    position: [f64; 3],
    rotation: [[f64; 3]; 3],
}

/// Parses a comma-separated list of numbers.
pub fn parse_list(text: &str, what: &str) -> Result<Vec<f64>> {
    text.split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .with_context(|| format!("{what}: '{}' is not a number", v.trim()))
        })
        .collect()
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let robot = args.robot.load()?;
    let q = parse_list(&args.q, "--q")?;
    robot.check_configuration(&q)?;
    let tip = robot.tip_pose(&q)?;
    let r = tip.rotation.matrix();
    let pose = Pose {
        link: robot.tip_link().to_string(),
        position: tip.translation.vector.into(),
        rotation: [0, 1, 2].map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]),
    };
    let text = if args.json {
        serde_json::to_string(&pose)?
    } else {
        let [p, r0, r1, r2] = [
            pose.position,
            pose.rotation[0],
            pose.rotation[1],
            pose.rotation[2],
        ];
        format!(
            "{} in the {} frame\nposition  {:>12.8} {:>12.8} {:>12.8}\nrotation  {:>12.8} {:>12.8} {:>12.8}\n          {:>12.8} {:>12.8} {:>12.8}\n          {:>12.8} {:>12.8} {:>12.8}\n",
            pose.link,
            robot.base_link(),
            p[0],
            p[1],
            p[2],
            r0[0],
            r0[1],
            r0[2],
            r1[0],
            r1[1],
            r1[2],
            r2[0],
            r2[1],
            r2[2]
        )
    };
    super::print_all(&text)
}
