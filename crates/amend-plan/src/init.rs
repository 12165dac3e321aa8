//! Initial trajectories: the straight line in joint space, and via-point seeds for multi-start
//! (TrajOpt's multi-init).

use amend_core::Trajectory;

use crate::problem::Problem;

/// The straight line from the problem's start to its goal with `n` waypoints.
pub fn straight_line<P: Problem + ?Sized>(
    problem: &P,
    n: usize,
) -> Result<Trajectory, amend_core::Error> {
    Trajectory::straight_line(problem.start(), problem.goal(), n)
}

/// Via-point seeds the default planner adds to the straight line (TrajOpt's multi-init). With
/// three, the default planner ends within 1% of the best plan long multi-start runs find on
/// 35 of the benchmark set's 36 problems; with two, on 34; with none, on 32 (measured; see
/// docs/PLANNER.md).
pub const DEFAULT_RESTARTS: usize = 3;

/// How far, in radians, the default via-point seeds move the midpoint.
pub const DEFAULT_AMPLITUDE: f64 = 0.6;

/// The default planner's seeds: the straight line and [`DEFAULT_RESTARTS`] via-point seeds.
pub fn default_seeds<P: Problem + ?Sized>(
    problem: &P,
    n: usize,
) -> Result<Vec<Trajectory>, amend_core::Error> {
    let mut seeds = vec![straight_line(problem, n)?];
    seeds.extend(via_point_seeds(
        problem,
        n,
        DEFAULT_RESTARTS,
        DEFAULT_AMPLITUDE,
    )?);
    Ok(seeds)
}

/// `count` seeds through via-points: the midpoint of the straight line moved by +-`amplitude`
/// radians along one joint at a time (joints in order, + then -), clipped to the limits, joined
/// to start and goal by straight segments. Deterministic.
pub fn via_point_seeds<P: Problem + ?Sized>(
    problem: &P,
    n: usize,
    count: usize,
    amplitude: f64,
) -> Result<Vec<Trajectory>, amend_core::Error> {
    let dof = problem.dof();
    let (start, goal) = (problem.start(), problem.goal());
    let mut seeds = Vec::with_capacity(count);
    for k in 0..count {
        let joint = (k / 2) % dof;
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        let via: Vec<f64> = (0..dof)
            .map(|j| {
                let mid = 0.5 * (start[j] + goal[j]);
                let v = if j == joint {
                    mid + sign * amplitude
                } else {
                    mid
                };
                v.clamp(problem.lower()[j], problem.upper()[j])
            })
            .collect();
        let half = (n - 1) as f64 / 2.0;
        let mut data = Vec::with_capacity(n * dof);
        for t in 0..n {
            let u = t as f64;
            let (from, to, s) = if u <= half {
                (start, via.as_slice(), u / half)
            } else {
                (via.as_slice(), goal, (u - half) / half)
            };
            data.extend((0..dof).map(|j| from[j] + s * (to[j] - from[j])));
        }
        seeds.push(Trajectory::from_flat(n, dof, data)?);
    }
    Ok(seeds)
}
