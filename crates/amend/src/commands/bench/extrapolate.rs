//! `amend bench extrapolate`: one correction under each built-in norm, ours against the paper's
//! closed form evaluated densely.

use amend_core::{Correction, DenseForm, Goal, InnerProduct, Norm, Trajectory, extrapolate};
use anyhow::Result;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::timing::{Measurement, measure};
use amend_sim::machine::Machine;

/// Time extrapolation of one correction for every built-in norm.
///
/// For n = 21, 41, 101, 501 waypoints of 7 joints, one correction at waypoint n/3. Baseline:
/// the paper's closed form evaluated densely per call, xibar = xi + G[:, S] G[S, S]^-1 d_S with
/// G = A^-1 as an n x n matrix (metric norms: Cholesky inverse of A, A itself precomputed;
/// kernel norms: the n x n kernel evaluated). Single-threaded. Takes about 15 seconds.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    timing: super::TimingArgs,
}

const SIZES: [usize; 4] = [21, 41, 101, 501];
const NORMS: [&str; 7] = [
    "euclidean",
    "velocity",
    "acceleration",
    "jerk",
    "rbf:1",
    "rbf:3",
    "rbf:5",
];
const DOF: usize = 7;

#[derive(Serialize)]
struct Row {
    norm: String,
    n: usize,
    dof: usize,
    ours: Measurement,
    dense_baseline: Measurement,
    /// baseline median / ours median
    speedup: f64,
    /// Largest difference between the two answers (they solve the same problem).
    max_abs_difference: f64,
}

#[derive(Serialize)]
struct Report {
    benchmark: &'static str,
    machine: Machine,
    rows: Vec<Row>,
}

/// The baseline: the closed form with a dense G, built per call.
fn dense_extrapolate(
    xi: &Trajectory,
    c: &Correction,
    dense: &DenseForm,
    kernel: &dyn Fn(usize, usize) -> f64,
) -> Trajectory {
    let n = xi.len();
    let g = match dense {
        DenseForm::Metric(a) => a.clone().cholesky().expect("SPD").inverse(),
        DenseForm::Kernel(_) => DMatrix::from_fn(n, n, kernel),
    };
    let s = [0, c.index, n - 1];
    let g_ss = DMatrix::from_fn(3, 3, |a, b| g[(s[a], s[b])]);
    let chol = g_ss.cholesky().expect("SPD");
    let mut rows = xi.to_rows();
    for j in 0..xi.dof() {
        let d = DVector::from_vec(vec![0.0, c.q[j] - xi.waypoint(c.index)[j], 0.0]);
        let alpha = chol.solve(&d);
        for (t, row) in rows.iter_mut().enumerate() {
            row[j] += (0..3).map(|k| g[(t, s[k])] * alpha[k]).sum::<f64>();
        }
    }
    Trajectory::new(rows).expect("finite")
}

/// Runs the benchmark.
pub fn run(args: Args) -> Result<()> {
    let budget = args.timing.budget(0.2)?;
    let mut rows = Vec::new();
    for name in NORMS {
        let norm: Norm = name.parse()?;
        let kernel = |i: usize, j: usize| match &norm {
            Norm::Rbf(rbf) => {
                let d = i.abs_diff(j) as f64;
                (-(d * d) / (2.0 * rbf.sigma() * rbf.sigma())).exp()
            }
            _ => unreachable!("only kernel norms are evaluated entry by entry"),
        };
        for n in SIZES {
            let xi = Trajectory::from_flat(
                n,
                DOF,
                (0..n * DOF).map(|k| (k as f64 * 0.37).sin()).collect(),
            )?;
            let t = n / 3;
            let q: Vec<f64> = xi.waypoint(t).iter().map(|v| v + 0.3).collect();
            let correction = Correction::new(t, q);
            let corrections = std::slice::from_ref(&correction);
            let dense = norm.dense(n)?;

            let ours_answer = extrapolate(&xi, corrections, &norm, Goal::Fixed)?;
            let baseline_answer = dense_extrapolate(&xi, &correction, &dense, &kernel);
            let ours = measure(budget, || extrapolate(&xi, corrections, &norm, Goal::Fixed));
            let dense_baseline = measure(budget, || {
                dense_extrapolate(&xi, &correction, &dense, &kernel)
            });
            rows.push(Row {
                norm: norm.label(),
                n,
                dof: DOF,
                speedup: dense_baseline.median_ns / ours.median_ns,
                max_abs_difference: ours_answer.max_abs_diff(&baseline_answer),
                ours,
                dense_baseline,
            });
        }
    }
    let report = Report {
        benchmark: "extrapolate",
        machine: Machine::this(),
        rows,
    };
    if args.timing.json {
        return super::print_json(&report);
    }
    let mut text = format!(
        "{}\none correction, D = {DOF}, median time per extrapolation\n\n{:<13} {:>5} {:>12} {:>14} {:>9} {:>11}\n",
        report.machine.line(),
        "norm",
        "n",
        "ours (us)",
        "dense (us)",
        "speedup",
        "max |diff|"
    );
    for r in &report.rows {
        text.push_str(&format!(
            "{:<13} {:>5} {:>12.3} {:>14.3} {:>8.1}x {:>11.1e}\n",
            r.norm,
            r.n,
            r.ours.median_ns / 1e3,
            r.dense_baseline.median_ns / 1e3,
            r.speedup,
            r.max_abs_difference
        ));
    }
    crate::commands::print_all(&text)
}
