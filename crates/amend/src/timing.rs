//! Wall-clock medians for the `amend bench` commands (benchmarks, never tests).

use std::hint::black_box;
use std::time::{Duration, Instant};

/// The median time of one call, from repeated samples.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Measurement {
    /// Median time of one call, in nanoseconds.
    pub median_ns: f64,
    /// Samples taken.
    pub samples: usize,
    /// Calls per sample.
    pub calls_per_sample: usize,
}

/// Times `f` for about `budget`: calibrates how many calls make a sample of ~1/40 of the
/// budget, takes samples until the budget is spent (at least 5), and returns the median.
pub fn measure<R>(budget: Duration, mut f: impl FnMut() -> R) -> Measurement {
    // Warm up and calibrate.
    let target = budget.as_secs_f64() / 40.0;
    let mut calls = 1usize;
    loop {
        let start = Instant::now();
        for _ in 0..calls {
            black_box(f());
        }
        let elapsed = start.elapsed().as_secs_f64();
        if elapsed >= target || calls >= 1 << 30 {
            let scale = if elapsed > 0.0 { target / elapsed } else { 2.0 };
            calls = ((calls as f64 * scale).ceil() as usize).max(1);
            break;
        }
        calls *= 2;
    }
    let deadline = Instant::now() + budget;
    let mut per_call = Vec::new();
    while per_call.len() < 5 || Instant::now() < deadline {
        let start = Instant::now();
        for _ in 0..calls {
            black_box(f());
        }
        per_call.push(start.elapsed().as_secs_f64() * 1e9 / calls as f64);
    }
    per_call.sort_by(f64::total_cmp);
    Measurement {
        median_ns: per_call[per_call.len() / 2],
        samples: per_call.len(),
        calls_per_sample: calls,
    }
}
