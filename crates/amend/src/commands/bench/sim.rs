//! `amend bench sim`: a whole simulation study, timed: plans per second, the share of time in
//! planning, and the speed-up of all cores over one.

use amend_sim::ExperimentConfig;
use amend_sim::experiment::{Options, Shard, run_experiment};
use amend_sim::robot_world::RobotWorld;
use amend_sim::sweep::{Quiet, Stats};
use anyhow::{Context, Result};
use serde::Serialize;

use amend_sim::machine::Machine;

/// Time a simulation study end to end, on all cores and on one.
///
/// Runs the chosen profile (quick by default; `--profile paper` for the full study, about a
/// minute on two cores) into a temporary directory twice: on a pool of all cores, then on one
/// thread (the baseline, skipped with --no-baseline). Reports wall time, plans per second, the
/// share of the busy time spent planning, and the speed-up.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// quick or paper.
    #[arg(long, default_value = "quick")]
    profile: String,

    /// Skip the one-thread baseline run.
    #[arg(long)]
    no_baseline: bool,

    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Timing {
    threads: usize,
    seconds: f64,
    tuning: Stats,
    evaluation: Stats,
    plans_per_second: f64,
    planning_share: f64,
}

#[derive(Serialize)]
struct Report {
    benchmark: &'static str,
    profile: String,
    machine: Machine,
    runs: Vec<Timing>,
    speedup: Option<f64>,
}

fn once(config: &ExperimentConfig, threads: usize) -> Result<Timing> {
    let dir =
        std::env::temp_dir().join(format!("amend-bench-sim-{}-{threads}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let world = RobotWorld::new(config)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("thread pool")?;
    let clock = std::time::Instant::now();
    let summary = pool.install(|| {
        run_experiment(
            &world,
            config,
            &dir,
            Shard::WHOLE,
            Options::default(),
            &Quiet,
        )
    })?;
    let seconds = clock.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    let (t, e) = (summary.tuning_stats, summary.evaluation_stats);
    let plans = (t.plans + e.plans) as f64;
    Ok(Timing {
        threads,
        seconds,
        plans_per_second: plans / seconds,
        planning_share: (t.planning_seconds + e.planning_seconds)
            / (t.busy_seconds + e.busy_seconds).max(1e-12),
        tuning: t,
        evaluation: e,
    })
}

/// Runs the benchmark.
pub fn run(args: Args) -> Result<()> {
    let config = ExperimentConfig::profile(&args.profile)?;
    let machine = Machine::this();
    let mut runs = vec![once(&config, machine.cores)?];
    if !args.no_baseline && machine.cores > 1 {
        runs.push(once(&config, 1)?);
    }
    let speedup = (runs.len() == 2).then(|| runs[1].seconds / runs[0].seconds);
    let report = Report {
        benchmark: "sim",
        profile: args.profile.clone(),
        machine,
        runs,
        speedup,
    };
    if args.json {
        return super::print_json(&report);
    }
    let mut text = format!(
        "{}\nprofile {}\n\n{:>8} {:>10} {:>8} {:>10} {:>12} {:>10}\n",
        report.machine.line(),
        report.profile,
        "threads",
        "seconds",
        "runs",
        "plans",
        "plans / s",
        "planning"
    );
    for r in &report.runs {
        text.push_str(&format!(
            "{:>8} {:>10.2} {:>8} {:>10} {:>12.0} {:>9.0}%\n",
            r.threads,
            r.seconds,
            r.tuning.runs + r.evaluation.runs,
            r.tuning.plans + r.evaluation.plans,
            r.plans_per_second,
            100.0 * r.planning_share
        ));
    }
    if let Some(s) = report.speedup {
        text.push_str(&format!("\nall cores against one: {s:.2}x\n"));
    }
    crate::commands::print_all(&text)
}
