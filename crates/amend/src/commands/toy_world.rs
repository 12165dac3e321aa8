//! `amend toy-world`: the adaptive interpretation against every fixed norm, and against the
//! oracle that knows the true norm, in the toy world of docs/ADAPTIVE.md.

use std::time::Duration;

use amend_sim::toy_world::{self, Order, Report, Settings};
use anyhow::{Result, ensure};
use indicatif::{ProgressBar, ProgressStyle};

/// Does learning the norm from a noisy person beat every fixed norm? (docs/ADAPTIVE.md)
///
/// For each person's noise, order of correction and true norm (the six default candidates),
/// WORLDS random worlds: a person intends a straight line plus a draw of the true norm's
/// Gaussian process and corrects one waypoint at a time (the farthest from the robot's
/// trajectory, or one drawn at random) with Gaussian noise; the robot adopts its
/// interpretation. Prints, after each checkpoint, the adaptive norm's median RMS error over
/// the best fixed norm's (< 1: adaptive is closer), its worst world, and the oracle's (the
/// true norm with the same memory). Deterministic given --seed.
///
/// Example: amend toy-world --worlds 40 --noise 0,0.01,0.03
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Worlds per (noise, order, true norm).
    #[arg(long, default_value_t = 40, value_name = "WORLDS")]
    worlds: usize,

    /// The person's noise levels, rad (standard deviation per joint), comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0,0.01,0.03",
        value_name = "RAD"
    )]
    noise: Vec<f64>,

    /// Orders of correction, comma-separated: farthest (the waypoint farthest from the
    /// robot's trajectory) and/or random.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "farthest,random",
        value_name = "ORDER"
    )]
    order: Vec<OrderArg>,

    /// Report after these many corrections, comma-separated (the largest is the run's length).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "5,10,15",
        value_name = "K"
    )]
    after: Vec<usize>,

    /// The first world's seed.
    #[arg(long, default_value_t = 31)]
    seed: u64,

    /// Print the whole report (every world's error) as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum OrderArg {
    Farthest,
    Random,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    ensure!(args.worlds > 0, "--worlds is 0, expected at least 1");
    for &noise in &args.noise {
        ensure!(
            noise.is_finite() && noise >= 0.0,
            "--noise has {noise}, expected finite standard deviations >= 0 (rad)"
        );
    }
    let mut after = args.after.clone();
    after.sort_unstable();
    after.dedup();
    ensure!(
        after.first().is_some_and(|&k| k > 0),
        "--after has 0, expected correction counts >= 1"
    );
    let settings = Settings {
        worlds: args.worlds,
        checkpoints: after,
        noises: args.noise.clone(),
        orders: args
            .order
            .iter()
            .map(|o| match o {
                OrderArg::Farthest => Order::Farthest,
                OrderArg::Random => Order::Random,
            })
            .collect(),
        seed: args.seed,
        ..Settings::default()
    };
    let total = settings.worlds * settings.noises.len() * settings.orders.len() * 6;
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>10} [{bar:36}] {pos}/{len} worlds  ~{eta} left")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix("toy world");
    bar.enable_steady_tick(Duration::from_millis(250));
    let report = toy_world::run(&settings, &|| bar.inc(1))?;
    bar.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        super::print_all(&tables(&report))?;
    }
    Ok(())
}

/// One Markdown table per (noise, order).
fn tables(report: &Report) -> String {
    let s = &report.settings;
    let mut out = format!(
        "Toy world: {} worlds per cell, {} waypoints x {} joints, deviation amplitude {} rad, seed {}.\n\
         Ratios are medians of RMS error to the intended trajectory, over the best fixed norm's (< 1: closer).\n",
        s.worlds, s.n, s.dof, s.amplitude, s.seed
    );
    let ks: Vec<String> = s.checkpoints.iter().map(|k| k.to_string()).collect();
    let last = s.checkpoints.len() - 1;
    for &noise in &s.noises {
        for &order in &s.orders {
            out += &format!("\n### noise {noise} rad, {} waypoint\n\n", order.label());
            out += "| true norm |";
            for k in &ks {
                out += &format!(" adaptive / best fixed, k = {k} |");
            }
            out += &format!(
                " best fixed at k = {} | worst world, k = {} | oracle / best fixed, k = {} |\n|---|",
                ks[last], ks[last], ks[last]
            );
            out += &"---|".repeat(ks.len() + 3);
            out += "\n";
            for cell in report
                .cells
                .iter()
                .filter(|c| c.noise == noise && c.order == order)
            {
                out += &format!("| {} |", cell.truth);
                for r in &cell.ratio {
                    out += &format!(" {r:.3} |");
                }
                out += &format!(
                    " {} | {:.2} | {:.3} |\n",
                    cell.best_fixed[last], cell.worst_draw[last], cell.oracle_ratio[last]
                );
            }
        }
    }
    out
}
