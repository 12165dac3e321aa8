//! `amend propagation`: how a norm spreads a unit correction over a trajectory.

use amend_core::{Goal, propagation};
use anyhow::Result;
use serde::Serialize;

use super::norm_arg::NormArgs;

/// Print how a norm propagates a unit correction at waypoint --at.
///
/// Weight t is how far waypoint t moves when waypoint --at is moved by 1 (the start, and unless
/// --free-goal the goal, stay fixed). Example: amend propagation --norm rbf:3 --waypoints 21 --at 10
#[derive(Debug, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    #[command(flatten)]
    norm: NormArgs,

    /// The number of waypoints n (at least 3).
    #[arg(long, value_name = "N", value_parser = super::numbers::waypoints)]
    waypoints: usize,

    /// The corrected waypoint, 1 ..= n - 2 (or n - 1 with --free-goal).
    #[arg(long, value_name = "T", value_parser = super::numbers::whole)]
    at: usize,

    /// Let the goal move with the correction.
    #[arg(long)]
    free_goal: bool,

    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,

    /// The same as --format json (the default), as the other commands spell it.
    #[arg(long, conflicts_with = "format")]
    json: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Format {
    /// `{"norm": ..., "waypoints": n, "at": t, "weights": [...]}`
    Json,
    /// `index,weight` rows with a header.
    Csv,
}

#[derive(Serialize)]
struct Profile<'a> {
    norm: &'a str,
    waypoints: usize,
    at: usize,
    free_goal: bool,
    weights: &'a [f64],
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let norm = args.norm.build()?;
    let goal = if args.free_goal {
        Goal::Free
    } else {
        Goal::Fixed
    };
    let weights =
        propagation(&norm, args.waypoints, args.at, goal).map_err(super::free_goal_hint)?;
    let format = if args.json { Format::Json } else { args.format };
    let text = match format {
        Format::Json => serde_json::to_string(&Profile {
            norm: &norm.to_string(),
            waypoints: args.waypoints,
            at: args.at,
            free_goal: args.free_goal,
            weights: &weights,
        })?,
        Format::Csv => {
            let mut csv = String::from("index,weight\n");
            for (t, w) in weights.iter().enumerate() {
                csv.push_str(&format!("{t},{w}\n"));
            }
            csv
        }
    };
    super::print_all(&text)
}
