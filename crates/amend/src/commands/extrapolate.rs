//! `amend extrapolate`: the trajectory a person intended, from a JSON request on stdin.

use std::io::Read;

use amend_core::{Correction, Goal, Trajectory, extrapolate};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use super::norm_arg::NormArgs;

/// Extrapolate corrections to the whole trajectory (reads JSON on stdin).
///
/// Reads `{"trajectory": {"waypoints": [[...], ...]}, "corrections": [{"index": t, "q": [...]}]}`
/// and prints `{"trajectory": {"waypoints": [...]}}`: the trajectory closest to the given one in
/// the chosen norm that passes through every corrected waypoint, with the start (and, unless
/// --free-goal, the goal) held fixed.
///
/// Example: echo '{"trajectory":{"waypoints":[[0],[0],[0],[0],[0]]},"corrections":[{"index":2,"q":[1]}]}' | amend extrapolate --norm velocity
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    #[command(flatten)]
    norm: NormArgs,

    /// Let the goal move with the correction (the start always stays fixed).
    #[arg(long)]
    free_goal: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Request {
    trajectory: Trajectory,
    corrections: Vec<Correction>,
}

#[derive(Serialize)]
struct Response {
    trajectory: Trajectory,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let norm = args.norm.build()?;
    let mut text = String::new();
    std::io::stdin()
        .read_to_string(&mut text)
        .context("cannot read the request from stdin")?;
    let request: Request =
        serde_json::from_str(&text).context("the request on stdin is not valid")?;
    let goal = if args.free_goal {
        Goal::Free
    } else {
        Goal::Fixed
    };
    let trajectory = extrapolate(&request.trajectory, &request.corrections, &norm, goal)?;
    super::print_all(&serde_json::to_string(&Response { trajectory })?)
}
