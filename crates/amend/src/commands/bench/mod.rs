//! `amend bench ...`: this machine's numbers, each against a baseline measured in the same run.

pub mod extrapolate;
pub mod kinematics;
pub mod plan;
pub mod sim;

use anyhow::Result;

/// Benchmarks (run them on a release build: `cargo run --release -- bench ...`).
#[derive(Debug, clap::Subcommand)]
pub enum Bench {
    Extrapolate(extrapolate::Args),
    Kinematics(kinematics::Args),
    Plan(plan::Args),
    Sim(sim::Args),
}

/// Runs the chosen benchmark.
pub fn run(bench: Bench) -> Result<()> {
    match bench {
        Bench::Extrapolate(args) => extrapolate::run(args),
        Bench::Kinematics(args) => kinematics::run(args),
        Bench::Plan(args) => plan::run(args),
        Bench::Sim(args) => sim::run(args),
    }
}
