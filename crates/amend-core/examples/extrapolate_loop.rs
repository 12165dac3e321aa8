//! Runs one extrapolation many times, for profilers (`valgrind --tool=callgrind`, `perf`).
//! Usage: cargo run --release -p amend-core --example extrapolate_loop -- NORM N CALLS

use amend_core::{Correction, Goal, Norm, Trajectory, extrapolate};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let norm: Norm = args
        .get(1)
        .map_or("velocity", String::as_str)
        .parse()
        .unwrap();
    let n: usize = args.get(2).map_or(41, |s| s.parse().unwrap());
    let calls: usize = args.get(3).map_or(100_000, |s| s.parse().unwrap());
    let dof = 7;
    let xi = Trajectory::from_flat(
        n,
        dof,
        (0..n * dof).map(|k| (k as f64 * 0.37).sin()).collect(),
    )
    .unwrap();
    let c = [Correction::new(n / 3, vec![0.3; dof])];
    let mut sum = 0.0;
    for _ in 0..calls {
        let xibar = extrapolate(&xi, &c, &norm, Goal::Fixed).unwrap();
        sum += xibar.waypoint(n / 2)[0];
    }
    println!("{sum}");
}
