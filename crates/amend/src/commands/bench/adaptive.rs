//! `amend bench adaptive`: one call of the adaptive interpretation with a history, against the
//! fixed norms and against the dense prior it used to build, at lengths up to n = 2,000.

use amend_core::{
    Belief, Correction, DenseForm, Goal, InnerProduct, Norm, Trajectory, default_candidates,
    extrapolate,
};
use anyhow::Result;
use nalgebra::DMatrix;
use serde::Serialize;

use crate::timing::{Measurement, measure};
use amend_sim::machine::Machine;

/// Time one `amend extrapolate --norm adaptive` call's work with four earlier corrections.
///
/// For n = 21, 201, 1,002 and 2,000 waypoints of 7 joints (a 20 s motion at 100 Hz has
/// n = 2,000): a belief over the six default candidates is made, the four earlier corrections
/// (at 20, 40, 55 and 70 % of the trajectory) replayed, and the latest (at 85 %) read, as the
/// command does with a request's history. Beside it, in the same run: each fixed norm's
/// extrapolation of the latest correction alone, and the baseline, the dense prior covariance
/// (an n x n inverse per candidate) the belief built before it used banded and kernel algebra
/// (timed up to n = 1,002; at 2,002 it took 16 s). Single-threaded. Takes about 20 seconds.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    timing: super::TimingArgs,
}

const SIZES: [usize; 4] = [21, 201, 1002, 2000];
const DENSE_UP_TO: usize = 1002;
const DOF: usize = 7;

#[derive(Serialize)]
struct Row {
    n: usize,
    dof: usize,
    /// Belief made, four corrections replayed, the latest read.
    adaptive_call: Measurement,
    /// Each fixed norm's extrapolation of the latest correction alone.
    fixed: Vec<(String, Measurement)>,
    /// The dense prior of all six candidates (the old way), up to n = 1,002.
    dense_prior_baseline: Option<Measurement>,
    /// dense_prior_baseline median / adaptive_call median.
    speedup: Option<f64>,
}

#[derive(Serialize)]
struct Report {
    benchmark: &'static str,
    machine: Machine,
    rows: Vec<Row>,
}

/// The old prior: K = (A[F, F])^{-1} or the conditioned kernel, dense, for every candidate.
fn dense_priors(candidates: &[Norm], n: usize) -> Result<Vec<DMatrix<f64>>> {
    let free: Vec<usize> = (1..n - 1).collect();
    let ends = [0, n - 1];
    let pick = |m: &DMatrix<f64>, r: &[usize], c: &[usize]| {
        DMatrix::from_fn(r.len(), c.len(), |i, j| m[(r[i], c[j])])
    };
    candidates
        .iter()
        .map(|norm| {
            Ok(match norm.dense(n)? {
                DenseForm::Metric(a) => pick(&a, &free, &free)
                    .cholesky()
                    .expect("A[F, F] is SPD")
                    .inverse(),
                DenseForm::Kernel(g) => {
                    let g_ee = pick(&g, &ends, &ends).cholesky().expect("SPD");
                    let g_fe = pick(&g, &free, &ends);
                    pick(&g, &free, &free) - &g_fe * g_ee.solve(&g_fe.transpose())
                }
            })
        })
        .collect()
}

/// Runs the benchmark.
pub fn run(args: Args) -> Result<()> {
    let budget = args.timing.budget(0.5)?;
    let mut rows = Vec::new();
    for n in SIZES {
        let xi = Trajectory::from_flat(
            n,
            DOF,
            (0..n * DOF).map(|k| (k as f64 * 0.37).sin()).collect(),
        )?;
        let at = |share: f64| -> Correction {
            let t = ((n - 1) as f64 * share).round() as usize;
            let q = xi
                .waypoint(t)
                .iter()
                .enumerate()
                .map(|(j, v)| v + 0.3 * (share * 7.0 + j as f64).sin())
                .collect();
            Correction::new(t, q)
        };
        let earlier: Vec<Correction> = [0.2, 0.4, 0.55, 0.7].into_iter().map(at).collect();
        let latest = [at(0.85)];
        let call = || -> Result<Trajectory> {
            let mut belief = Belief::new(default_candidates())?;
            let mut plan = xi.clone();
            for c in &earlier {
                plan = belief.interpret(&plan, std::slice::from_ref(c), Goal::Fixed)?;
            }
            Ok(belief.interpret(&plan, &latest, Goal::Fixed)?)
        };
        call()?;
        let adaptive_call = measure(budget, call);
        let fixed = default_candidates()
            .iter()
            .map(|norm| {
                let m = measure(budget, || extrapolate(&xi, &latest, norm, Goal::Fixed));
                (norm.label(), m)
            })
            .collect();
        let dense_prior_baseline =
            (n <= DENSE_UP_TO).then(|| measure(budget, || dense_priors(&default_candidates(), n)));
        rows.push(Row {
            n,
            dof: DOF,
            speedup: dense_prior_baseline
                .as_ref()
                .map(|d| d.median_ns / adaptive_call.median_ns),
            adaptive_call,
            fixed,
            dense_prior_baseline,
        });
    }
    let report = Report {
        benchmark: "adaptive",
        machine: Machine::this(),
        rows,
    };
    if args.timing.json {
        return super::print_json(&report);
    }
    let mut text = format!(
        "{}\nadaptive over the six default candidates, 4 earlier corrections + the latest, D = {DOF}; median times\n\n{:>5} {:>16} {:>22} {:>20} {:>9}\n",
        report.machine.line(),
        "n",
        "adaptive (ms)",
        "fixed norms (us)",
        "dense prior (ms)",
        "speedup"
    );
    for r in &report.rows {
        let (lo, hi) = r
            .fixed
            .iter()
            .map(|(_, m)| m.median_ns / 1e3)
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        text.push_str(&format!(
            "{:>5} {:>16.3} {:>22} {:>20} {:>9}\n",
            r.n,
            r.adaptive_call.median_ns / 1e6,
            format!("{lo:.1} - {hi:.1}"),
            r.dense_prior_baseline
                .as_ref()
                .map_or("not timed".into(), |d| format!("{:.3}", d.median_ns / 1e6)),
            r.speedup.map_or("-".into(), |s| format!("{s:.1}x")),
        ));
    }
    crate::commands::print_all(&text)
}
