//! `amend bench ...`: this machine's numbers, each against a baseline measured in the same run.

pub mod adaptive;
pub mod extrapolate;
pub mod kinematics;
pub mod plan;
pub mod sim;

use std::time::Duration;

use anyhow::Result;
use serde::Serialize;

/// Benchmarks (run them on a release build: `cargo run --release -- bench ...`). The studio
/// under load has a harness of its own: `cargo run --release -p amend-bench -- studio`.
#[derive(Debug, clap::Subcommand)]
pub enum Bench {
    Adaptive(adaptive::Args),
    Extrapolate(extrapolate::Args),
    Kinematics(kinematics::Args),
    Plan(plan::Args),
    Sim(sim::Args),
}

/// Runs the chosen benchmark.
pub fn run(bench: Bench) -> Result<()> {
    match bench {
        Bench::Adaptive(args) => adaptive::run(args),
        Bench::Extrapolate(args) => extrapolate::run(args),
        Bench::Kinematics(args) => kinematics::run(args),
        Bench::Plan(args) => plan::run(args),
        Bench::Sim(args) => sim::run(args),
    }
}

/// The arguments every timing benchmark takes.
#[derive(Debug, Clone, clap::Args)]
pub struct TimingArgs {
    /// Print JSON instead of tables.
    #[arg(long)]
    json: bool,

    /// Seconds spent timing each item (default: 0.2 for extrapolate, 1 for kinematics and
    /// plan, which keeps each run within about 15 s).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    budget: Option<f64>,
}

impl TimingArgs {
    /// `--budget` (or the benchmark's default) as a duration, refused unless positive and
    /// finite.
    fn budget(&self, default: f64) -> Result<Duration> {
        let seconds = self.budget.unwrap_or(default);
        anyhow::ensure!(
            seconds.is_finite() && seconds > 0.0,
            "--budget is {seconds}, expected a positive number of seconds"
        );
        Ok(Duration::from_secs_f64(seconds))
    }
}

/// Prints a benchmark's report as indented JSON (`--json`).
fn print_json(report: &impl Serialize) -> Result<()> {
    crate::commands::print_all(&serde_json::to_string_pretty(report)?)
}
