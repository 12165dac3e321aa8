//! `amend sim`: the paper's simulation study; `amend sim merge`: combine shards.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Duration;

use amend_sim::ExperimentConfig;
use amend_sim::experiment::{Options, Shard, Summary, merge, run_experiment, tune_into};
use amend_sim::robot_world::RobotWorld;
use amend_sim::sweep::Progress;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

/// Reproduce the paper's simulation study: random environments, every norm, tuned beta, figures.
///
/// Writes config.toml, tuning.json, results.csv (one row per run and iteration, appended as runs
/// finish), summary.json and figures/ into --out. An interrupted run continues with --resume;
/// a finished one of the same configuration is reused as it is (its runs are kept, nothing is
/// recomputed, the output says so; --overwrite starts over). --shard I/N runs one
/// deterministic slice, and `amend sim merge` combines the slices.
///
/// Examples:
///   amend sim                                  # the paper's study, into results/paper
///   amend sim --profile quick                  # a small version, in seconds
///   amend sim --profile learners               # the four learners compared, a few minutes
///   amend sim --config my.toml --out results/my --shard 3/8
///   amend sim tune --config my.toml --out results/my-tuning   # tune once, then
///   amend sim --config my.toml --tuning results/my-tuning --shard 3/8 --out results/my-3
///   amend sim merge --out results/my results/my-shard-*
///   amend sim compare results/paper            # which norms differ, per cell, significantly
///   amend sim optima                           # is each optimum a detour or a re-timing?
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    action: Option<Action>,

    #[command(flatten)]
    run: RunArgs,
}

#[derive(Debug, clap::Subcommand)]
enum Action {
    /// Combine the result directories of every shard of one sweep into one directory.
    Merge(MergeArgs),
    /// Tune beta only, into --out (config.toml and tuning.json), for shards to take with
    /// --tuning DIR: N shards then do not tune N times.
    Tune(TuneArgs),
    /// Compare the norms of a results directory cell by cell, on the same environments:
    /// each norm's median score (mean normalised cost over iterations 1..N) with a bootstrap
    /// 95% interval, and every pair by the Wilcoxon signed-rank test, Holm-corrected per cell.
    /// "ties" lists the norms not significantly worse than the cell's best.
    Compare(CompareArgs),
    /// How each evaluation environment's optimum xi* departs from the straight line, seen at
    /// the tip: a re-timing (the tip keeps to the straight path and runs ahead of it or lags,
    /// which lowers costs summed over evenly timed waypoints) or a detour (it leaves the path),
    /// counted per cell. Plans xi* as the sweep does, without running the sweep.
    Optima(OptimaArgs),
}

#[derive(Debug, clap::Args)]
struct OptimaArgs {
    #[command(flatten)]
    experiment: ConfigArgs,

    /// Print every environment and cell as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
struct CompareArgs {
    /// The results directory (with results.csv).
    #[arg(value_name = "DIR")]
    dir: PathBuf,

    /// Only this learner's runs (default: every learner, each compared on its own).
    #[arg(long, value_name = "NAME")]
    learner: Option<String>,

    /// Significance level of the Holm-corrected tests.
    #[arg(
        long,
        default_value_t = 0.05,
        value_name = "ALPHA",
        allow_negative_numbers = true
    )]
    alpha: f64,

    /// Print every cell, norm and pair as JSON.
    #[arg(long)]
    json: bool,
}

/// Which experiment: a built-in profile or a configuration file.
#[derive(Debug, clap::Args)]
struct ConfigArgs {
    /// A built-in configuration: paper (the default), quick or learners (the same files as
    /// experiments/*.toml).
    #[arg(long, value_name = "NAME", conflicts_with = "config")]
    profile: Option<String>,

    /// An experiment configuration file (TOML; see experiments/paper.toml for every field).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

#[derive(Debug, clap::Args)]
struct TuneArgs {
    #[command(flatten)]
    experiment: ConfigArgs,

    /// Where the tuning goes (default: results/<profile or config stem>-tuning).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,

    /// Replace a directory that holds another configuration's tuning.
    #[arg(long)]
    overwrite: bool,

    /// Print the tuning as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    #[command(flatten)]
    experiment: ConfigArgs,

    /// The results directory (default: results/<profile>, or results/<config file stem>).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,

    /// Continue an unfinished run in --out instead of refusing (a finished run of the same
    /// configuration is reused without it).
    #[arg(long)]
    resume: bool,

    /// Discard whatever --out holds and start over.
    #[arg(long, conflicts_with = "resume")]
    overwrite: bool,

    /// Run slice I of N (1-based), e.g. --shard 2/8.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,

    /// Take beta from a directory written by `amend sim tune` for the same configuration
    /// instead of tuning again.
    #[arg(long, value_name = "DIR")]
    tuning: Option<PathBuf>,

    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,

    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
struct MergeArgs {
    /// The merged results directory.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,

    /// Discard whatever --out holds.
    #[arg(long)]
    overwrite: bool,

    /// The shard directories, every shard of the sweep once.
    #[arg(required = true, value_name = "SHARD_DIR")]
    shards: Vec<PathBuf>,

    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// A progress bar per phase, with the time left estimated from the runs done.
struct Bars {
    bar: Mutex<Option<ProgressBar>>,
}

impl Progress for Bars {
    fn begin(&self, phase: &str, total: usize) {
        let bar = ProgressBar::new(total as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix:>14} [{bar:36}] {pos}/{len} runs  {elapsed} elapsed, ~{eta} left",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_prefix(phase.to_string());
        bar.enable_steady_tick(Duration::from_millis(250));
        *self.bar.lock().expect("not poisoned") = Some(bar);
    }
    fn advance(&self) {
        if let Some(bar) = &*self.bar.lock().expect("not poisoned") {
            bar.inc(1);
        }
    }
    fn end(&self) {
        if let Some(bar) = self.bar.lock().expect("not poisoned").take() {
            bar.finish();
        }
    }
}

/// The configuration the arguments name, and the name of its default results directory.
fn load_config(args: &ConfigArgs) -> Result<(ExperimentConfig, String)> {
    if let Some(path) = &args.config {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read the config {}", path.display()))?;
        let stem = path
            .file_stem()
            .map_or("custom".into(), |s| s.to_string_lossy().into_owned());
        return Ok((
            ExperimentConfig::from_toml_str(&text, &path.display().to_string())?,
            stem,
        ));
    }
    let name = args.profile.as_deref().unwrap_or("paper");
    Ok((ExperimentConfig::profile(name)?, name.to_string()))
}

/// The tuned betas, a line per learner (and per cell with per-cell tuning).
fn tuning_text(tuning: &amend_sim::sweep::Tuning) -> String {
    let lines = |chosen: &amend_sim::sweep::Chosen, indent: &str| {
        let mut text = String::new();
        for (learner, by_norm) in chosen {
            text.push_str(&format!("{indent}{learner:<12}"));
            for (norm, beta) in by_norm {
                text.push_str(&format!("  {norm} {beta:.3}"));
            }
            text.push('\n');
        }
        text
    };
    let mut text = String::new();
    if tuning.per_cell.is_empty() {
        text.push_str("tuned beta:\n");
        text.push_str(&lines(&tuning.chosen, "  "));
    } else {
        text.push_str("tuned beta per cell (K M H):\n");
        for (cell, chosen) in &tuning.per_cell {
            text.push_str(&format!("  {cell}\n"));
            text.push_str(&lines(chosen, "    "));
        }
    }
    if !tuning.study.is_empty() {
        text.push_str("tuned beta, study scenes:\n");
        text.push_str(&lines(&tuning.study, "  "));
    }
    text
}

fn print_summary(summary: &Summary, dir: &std::path::Path, json: bool) -> Result<()> {
    if json {
        return super::print_all(&serde_json::to_string_pretty(summary)?);
    }
    let mut text = format!("results in {}\n\n", dir.display());
    text.push_str(&tuning_text(&summary.tuning));
    let tuning = &summary.tuning_stats;
    if tuning.runs > 0 {
        text.push_str(&format!(
            "tuning: {} runs ({} plans) in {:.1} s\n",
            tuning.runs, tuning.plans, tuning.seconds
        ));
    } else {
        text.push_str("tuning: reused from tuning.json\n");
    }
    let stats = &summary.evaluation_stats;
    text.push_str(&format!(
        "evaluation: {} learning runs ({} plans) in {:.1} s",
        stats.runs, stats.plans, stats.seconds
    ));
    if summary.resumed_runs > 0 {
        text.push_str(&format!(
            "; {} finished runs were already in the directory and were kept",
            summary.resumed_runs
        ));
    }
    text.push_str("\n\nmedian normalised cost after the last correction:\n");
    text.push_str(&format!(
        "{:<8} {:<16} {:>3} {:>3} {:>3}  {:<14} {:<12} {:<9} {:>6} {:>8}\n",
        "", "scene", "K", "M", "H", "norm", "learner", "user", "runs", "median"
    ));
    for m in &summary.final_medians {
        text.push_str(&format!(
            "{:<8} {:<16} {:>3} {:>3} {:>3}  {:<14} {:<12} {:<9} {:>6} {:>8.3}\n",
            m.experiment,
            m.scene,
            m.types,
            m.instances,
            m.hidden,
            m.norm,
            m.learner,
            m.user,
            m.runs,
            m.median
        ));
    }
    if !summary.figures.is_empty() {
        text.push_str("\nfigures:\n");
        for f in &summary.figures {
            text.push_str(&format!("  {}\n", f.display()));
        }
    }
    super::print_all(&text)
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    match args.action {
        Some(Action::Compare(c)) => compare_norms(&c),
        Some(Action::Optima(o)) => optima(&o),
        Some(Action::Merge(m)) => {
            let first = m.shards.first().expect("clap requires one");
            let text = std::fs::read_to_string(first.join("config.toml")).with_context(|| {
                format!(
                    "{} is not a results directory (no config.toml)",
                    first.display()
                )
            })?;
            let config = ExperimentConfig::from_toml_str(
                &text,
                &first.join("config.toml").display().to_string(),
            )?;
            let world = RobotWorld::new(&config)?;
            let options = Options {
                overwrite: m.overwrite,
                ..Options::default()
            };
            let summary = merge(&world, &m.shards, &m.out, options)?;
            print_summary(&summary, &m.out, m.json)
        }
        Some(Action::Tune(t)) => {
            let (config, name) = load_config(&t.experiment)?;
            let out = t
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("results").join(format!("{name}-tuning")));
            let world = RobotWorld::new(&config)?;
            let bars = Bars {
                bar: Mutex::new(None),
            };
            let (tuning, stats) = tune_into(&world, &config, &out, t.overwrite, &bars)?;
            if t.json {
                return super::print_all(&serde_json::to_string_pretty(&tuning)?);
            }
            let mut text = format!("tuning in {}\n", out.display());
            if stats.runs == 0 {
                text.push_str("(reused: the directory already held this configuration's tuning)\n");
            } else {
                text.push_str(&format!(
                    "{} runs ({} plans) in {:.1} s\n",
                    stats.runs, stats.plans, stats.seconds
                ));
            }
            text.push_str(&tuning_text(&tuning));
            super::print_all(&text)
        }
        None => {
            let run = args.run;
            let (config, name) = load_config(&run.experiment)?;
            let shard = match &run.shard {
                Some(text) => Shard::parse(text).map_err(anyhow::Error::msg)?,
                None => Shard::WHOLE,
            };
            let out = run
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("results").join(&name));
            if let Some(threads) = run.threads {
                anyhow::ensure!(threads > 0, "--threads is 0, expected at least 1");
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build_global()
                    .context("cannot size the thread pool")?;
            }
            let world = RobotWorld::new(&config)?;
            let options = Options {
                resume: run.resume,
                overwrite: run.overwrite,
                tuning: run.tuning.clone(),
            };
            let bars = Bars {
                bar: Mutex::new(None),
            };
            let summary = run_experiment(&world, &config, &out, shard, options, &bars)?;
            print_summary(&summary, &out, run.json)
        }
    }
}

/// `amend sim optima`: re-timings and detours per cell.
fn optima(args: &OptimaArgs) -> Result<()> {
    let (config, _) = load_config(&args.experiment)?;
    let world = RobotWorld::new(&config)?;
    let optima = amend_sim::optima::optima(&world, &config)?;
    let cells = amend_sim::optima::shares(&optima);
    if args.json {
        let all = serde_json::json!({ "environments": optima, "cells": cells });
        return super::print_all(&serde_json::to_string_pretty(&all)?);
    }
    let mut text = String::from(
        "xi* against the straight line, at the tip: detour if its largest sideways shift is at least\n\
         its largest shift along the path, re-timing otherwise, straight under 1 mm\n\n\
         cell (K x M, hidden)  environments  detours  re-timings  straight  median sideways, along (m)\n",
    );
    for c in &cells {
        text.push_str(&format!(
            "{:>4} x {} ({}){:>19}{:>9}{:>12}{:>10}   {:.3}, {:.3}\n",
            c.types,
            c.instances,
            c.hidden,
            c.environments,
            c.detours,
            c.retimings,
            c.straight,
            c.median_sideways,
            c.median_along
        ));
    }
    super::print_all(&text)
}

/// `amend sim compare`: the paired comparison of norms, per cell.
fn compare_norms(args: &CompareArgs) -> Result<()> {
    let rows = amend_sim::experiment::load_rows(&args.dir)?;
    let rows: Vec<_> = match &args.learner {
        Some(l) => {
            let kept: Vec<_> = rows.into_iter().filter(|r| &r.learner == l).collect();
            if kept.is_empty() {
                anyhow::bail!("{} has no runs of learner '{l}'", args.dir.display());
            }
            kept
        }
        None => rows,
    };
    let options = amend_sim::compare::CompareOptions {
        alpha: args.alpha,
        ..Default::default()
    };
    let cells = amend_sim::compare::compare(&rows, options)?;
    if args.json {
        return super::print_all(&serde_json::to_string_pretty(&cells)?);
    }
    let mut text = format!(
        "median over runs of the mean normalised cost over iterations 1..N [bootstrap 95% interval];\n\
         ties: not significantly worse than the best (Wilcoxon signed-rank, Holm, alpha {})\n",
        args.alpha
    );
    for c in &cells {
        let place = if c.experiment == "sim" {
            format!("{} x {} (hidden {})", c.types, c.instances, c.hidden)
        } else {
            c.scene.clone()
        };
        text.push_str(&format!(
            "\n{} {place}, {}, {} user, {} runs\n",
            c.experiment, c.learner, c.user, c.norms[0].runs
        ));
        for n in &c.norms {
            text.push_str(&format!(
                "  {:<14} {:>9.4} [{:.4}, {:.4}]\n",
                n.norm, n.median, n.ci[0], n.ci[1]
            ));
        }
        text.push_str(&format!("  ties: {}\n", c.tied_with_best().join(", ")));
    }
    super::print_all(&text)
}
