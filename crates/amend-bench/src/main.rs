//! `amend-bench`: the benchmarks that need a harness of their own, kept out of the `amend`
//! command's build. Today one: the studio under load (`amend-bench studio`), a studio server on
//! loopback and a crowd of simulated participants, each request timed from the client's side.
//! The other benchmarks (`amend bench plan`, `extrapolate`, `kinematics`, `sim`) time library
//! calls and live in the `amend` command.

mod studio;

use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Benchmarks with a harness of their own (run them on a release build:
/// `cargo run --release -p amend-bench -- studio`).
#[derive(Debug, Parser)]
#[command(name = "amend-bench", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    Studio(studio::Args),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Studio(args) => studio::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Writes `text` to stdout in one piece, after all work is done, so a failure never leaves
/// half an answer on stdout.
fn print_all(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    if !text.ends_with('\n') {
        out.write_all(b"\n")?;
    }
    out.flush()?;
    Ok(())
}
