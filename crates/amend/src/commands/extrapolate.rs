//! `amend extrapolate`: the trajectory a person intended, from a JSON request on stdin.

use std::io::Read;

use amend_core::{Correction, Goal, Trajectory};
use amend_learn::BeliefState;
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
///
/// With --norm adaptive (or adaptive:NORM,NORM,..., default candidates euclidean, velocity,
/// acceleration, rbf:1, rbf:3, rbf:5), the norm is learned from the person's corrections: the
/// request may carry "history", the earlier corrections in order, each with the trajectory it
/// was given on ([{"trajectory": {...}, "corrections": [...]}, ...]); the answer adds "belief",
/// each candidate's probability after them all and this one (docs/ADAPTIVE.md).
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
    /// Earlier corrections, oldest first, for an adaptive interpretation.
    #[serde(default)]
    history: Vec<super::earlier::Earlier>,
}

#[derive(Serialize)]
struct Response {
    trajectory: Trajectory,
    /// An adaptive interpretation's belief after the corrections.
    #[serde(skip_serializing_if = "Option::is_none")]
    belief: Option<BeliefState>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let interpretation = args.norm.build_interpretation()?;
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
    let mut interpreter = interpretation.start(&[])?;
    super::earlier::replay(
        &mut interpreter,
        &request.history,
        goal,
        "history",
        &args.norm.norm,
    )?;
    let trajectory = interpreter
        .interpret(&request.trajectory, &request.corrections, goal)
        .map_err(super::free_goal_hint)?;
    let belief = interpreter.belief().map(BeliefState::of);
    super::print_all(&serde_json::to_string(&Response { trajectory, belief })?)
}
