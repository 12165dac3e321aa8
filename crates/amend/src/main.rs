//! `amend`: the command-line face of the amend libraries. It parses arguments, calls the
//! libraries and prints; all the work is in the crates.

mod commands;
mod timing;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Learn what a person wants from their corrections to a robot's motion.
///
/// Implements "Learning from Extrapolated Corrections" (Zhang and Dragan, ICRA 2019): a person
/// corrects one waypoint of a planned trajectory, the robot extrapolates the trajectory the
/// person intended under an inner product (Euclidean, finite differences, Gaussian kernel),
/// updates the weights of its cost, and replans.
#[derive(Debug, Parser)]
#[command(name = "amend", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    Extrapolate(commands::extrapolate::Args),
    Propagation(commands::propagation::Args),
    Fk(commands::fk::Args),
    Features(commands::features::Args),
    Plan(commands::plan::Args),
    Step(commands::step::Args),
    Sim(commands::sim::Args),
    ToyWorld(commands::toy_world::Args),
    Figures(commands::figures::Args),
    Studio(commands::studio::Args),
    Ros(commands::ros::Args),
    #[command(subcommand)]
    Study(commands::study::Study),
    #[command(subcommand)]
    Bench(commands::bench::Bench),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Extrapolate(args) => commands::extrapolate::run(args),
        Command::Propagation(args) => commands::propagation::run(args),
        Command::Fk(args) => commands::fk::run(args),
        Command::Features(args) => commands::features::run(args),
        Command::Plan(args) => commands::plan::run(args),
        Command::Step(args) => commands::step::run(args),
        Command::Sim(args) => commands::sim::run(args),
        Command::ToyWorld(args) => commands::toy_world::run(args),
        Command::Figures(args) => commands::figures::run(args),
        Command::Studio(args) => commands::studio::run(args),
        Command::Ros(args) => commands::ros::run(args),
        Command::Study(study) => commands::study::run(study),
        Command::Bench(bench) => commands::bench::run(bench),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each once: a cause whose text an earlier message already holds
/// (an error type that prints its source itself) is not repeated.
fn message(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}

#[cfg(test)]
mod tests {
    use super::message;

    #[test]
    fn every_cause_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = anyhow::Error::new(io).context("cannot read x.toml");
        assert_eq!(message(&e), "cannot read x.toml: no such file");
        // A context that already quotes its cause.
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = anyhow::Error::new(io).context("cannot read x.toml: no such file");
        assert_eq!(message(&e), "cannot read x.toml: no such file");
    }
}
