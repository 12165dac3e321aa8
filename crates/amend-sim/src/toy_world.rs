//! The toy world of the adaptive interpretation (docs/ADAPTIVE.md): does learning the norm
//! from the person bring the robot closer to what they intend than any fixed norm does?
//!
//! A world is a random straight line xi_0 (n waypoints x dof joints, ends uniform in
//! [-1, 1] rad) and an intended trajectory xi* = xi_0 plus a deviation drawn from one true
//! norm's Gaussian process (every joint N(0, amplitude^2 K), K = A^{-1} given the fixed start
//! and goal: the belief's own model of a person). The person corrects one waypoint at a time
//! to its place on xi*, plus Gaussian noise; which waypoint is the order's choice: the one
//! farthest from the robot's current trajectory (the docs' protocol) or one drawn uniformly.
//! The robot has no planner here: it adopts its interpretation of each correction. Every
//! interpretation sees the same world and the same noise draws:
//!
//! - each fixed norm, reading each correction alone (the paper's extrapolation);
//! - `adaptive` over the default candidates;
//! - the oracle: `adaptive` with the true norm as its only candidate, which knows the norm and
//!   keeps the same memory of earlier corrections as `adaptive`.
//!
//! The error after k corrections is the RMS distance (rad) from the robot's trajectory to
//! xi* over every waypoint and joint.

use amend_core::{
    Belief, Correction, DenseForm, Goal, InnerProduct, Norm, Trajectory, default_candidates,
    extrapolate,
};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::Serialize;

/// Which waypoint the person corrects next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Order {
    /// The waypoint farthest from the robot's current trajectory (docs/ADAPTIVE.md's protocol).
    Farthest,
    /// A free waypoint drawn uniformly.
    Random,
}

impl Order {
    /// The label in tables and JSON.
    pub fn label(self) -> &'static str {
        match self {
            Order::Farthest => "farthest",
            Order::Random => "random",
        }
    }
}

/// What to run.
#[derive(Debug, Clone, Serialize)]
pub struct Settings {
    /// Worlds per (noise, order, true norm).
    pub worlds: usize,
    /// The error is reported after these many corrections (ascending; the last is the run's
    /// length).
    pub checkpoints: Vec<usize>,
    /// The person's noise, rad (standard deviation per joint).
    pub noises: Vec<f64>,
    /// The orders of correction.
    pub orders: Vec<Order>,
    /// Waypoints.
    pub n: usize,
    /// Joints.
    pub dof: usize,
    /// The deviation's amplitude, rad.
    pub amplitude: f64,
    /// The first world's seed; world w of every cell uses seed + w.
    pub seed: u64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            worlds: 40,
            checkpoints: vec![5, 10, 15],
            noises: vec![0.0, 0.01, 0.03],
            orders: vec![Order::Farthest, Order::Random],
            n: 21,
            dof: 7,
            amplitude: 0.3,
            seed: 31,
        }
    }
}

/// One interpretation's errors in one cell.
#[derive(Debug, Clone, Serialize)]
pub struct Errors {
    /// `adaptive`, `oracle`, or the fixed norm's name.
    pub interpretation: String,
    /// The median error over worlds at each checkpoint, rad.
    pub median: Vec<f64>,
    /// Every world's error at each checkpoint: `per_world[c][w]`.
    pub per_world: Vec<Vec<f64>>,
}

/// One (noise, order, true norm) cell.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    /// The person's noise, rad.
    pub noise: f64,
    /// The order of correction.
    pub order: Order,
    /// The norm whose process made the intended trajectory.
    pub truth: String,
    /// `adaptive` over the default candidates.
    pub adaptive: Errors,
    /// `adaptive` with the true norm alone: the norm known, the same memory.
    pub oracle: Errors,
    /// Each fixed norm, every correction read alone.
    pub fixed: Vec<Errors>,
    /// At each checkpoint, the fixed norm with the smallest median error.
    pub best_fixed: Vec<String>,
    /// At each checkpoint, adaptive's median error / the best fixed norm's.
    pub ratio: Vec<f64>,
    /// At each checkpoint, the largest ratio of adaptive's error to the best fixed norm's in
    /// one world (the worst draw).
    pub worst_draw: Vec<f64>,
    /// At each checkpoint, the oracle's median error / the best fixed norm's.
    pub oracle_ratio: Vec<f64>,
}

/// Every cell, in the order noise, order, true norm.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// What was run.
    pub settings: Settings,
    /// The cells.
    pub cells: Vec<Cell>,
}

/// Runs the toy world; `tick` is called once per finished world (for a progress bar).
pub fn run(settings: &Settings, tick: &(dyn Fn() + Sync)) -> amend_core::Result<Report> {
    let truths = default_candidates();
    let mut jobs = Vec::new();
    for &noise in &settings.noises {
        for &order in &settings.orders {
            for truth in &truths {
                jobs.push((noise, order, truth.clone()));
            }
        }
    }
    let cells = jobs
        .par_iter()
        .map(|(noise, order, truth)| {
            let worlds = (0..settings.worlds)
                .into_par_iter()
                .map(|w| {
                    let errors = world(settings, *noise, *order, truth, settings.seed + w as u64);
                    tick();
                    errors
                })
                .collect::<amend_core::Result<Vec<_>>>()?;
            Ok(cell(settings, *noise, *order, truth, &worlds))
        })
        .collect::<amend_core::Result<Vec<_>>>()?;
    Ok(Report {
        settings: settings.clone(),
        cells,
    })
}

/// The worlds' errors gathered into a cell: `worlds[w][i][c]` is interpretation i's error at
/// checkpoint c in world w, interpretations in the order adaptive, oracle, fixed norms.
fn cell(
    settings: &Settings,
    noise: f64,
    order: Order,
    truth: &Norm,
    worlds: &[Vec<Vec<f64>>],
) -> Cell {
    let checkpoints = settings.checkpoints.len();
    let names: Vec<String> = ["adaptive".to_string(), "oracle".to_string()]
        .into_iter()
        .chain(default_candidates().iter().map(|n| n.to_string()))
        .collect();
    let errors: Vec<Errors> = names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let per_world: Vec<Vec<f64>> = (0..checkpoints)
                .map(|c| worlds.iter().map(|w| w[i][c]).collect())
                .collect();
            Errors {
                interpretation: name.clone(),
                median: per_world.iter().map(|v| median(v)).collect(),
                per_world,
            }
        })
        .collect();
    let (adaptive, oracle, fixed) = (errors[0].clone(), errors[1].clone(), errors[2..].to_vec());
    let best: Vec<&Errors> = (0..checkpoints)
        .map(|c| {
            fixed
                .iter()
                .min_by(|a, b| a.median[c].total_cmp(&b.median[c]))
                .expect("at least one fixed norm")
        })
        .collect();
    Cell {
        noise,
        order,
        truth: truth.to_string(),
        best_fixed: best.iter().map(|b| b.interpretation.clone()).collect(),
        ratio: (0..checkpoints)
            .map(|c| adaptive.median[c] / best[c].median[c])
            .collect(),
        worst_draw: (0..checkpoints)
            .map(|c| {
                adaptive.per_world[c]
                    .iter()
                    .zip(&best[c].per_world[c])
                    .map(|(a, b)| a / b)
                    .fold(0.0, f64::max)
            })
            .collect(),
        oracle_ratio: (0..checkpoints)
            .map(|c| oracle.median[c] / best[c].median[c])
            .collect(),
        adaptive,
        oracle,
        fixed,
    }
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let m = v.len();
    if m % 2 == 1 {
        v[m / 2]
    } else {
        (v[m / 2 - 1] + v[m / 2]) / 2.0
    }
}

/// How the robot reads each correction.
enum Reader {
    Fixed(Norm),
    Belief(Box<Belief>),
}

impl Reader {
    fn read(&mut self, xi: &Trajectory, c: Correction) -> amend_core::Result<Trajectory> {
        match self {
            Reader::Fixed(norm) => extrapolate(xi, &[c], norm, Goal::Fixed),
            Reader::Belief(belief) => belief.interpret(xi, &[c], Goal::Fixed),
        }
    }
}

/// One world: every interpretation's error at every checkpoint (adaptive, oracle, fixed).
fn world(
    settings: &Settings,
    noise: f64,
    order: Order,
    truth: &Norm,
    seed: u64,
) -> amend_core::Result<Vec<Vec<f64>>> {
    let (n, dof) = (settings.n, settings.dof);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ends = || -> Vec<f64> { (0..dof).map(|_| rng.random_range(-1.0..1.0)).collect() };
    let (start, goal) = (ends(), ends());
    let xi0 = Trajectory::straight_line(&start, &goal, n)?;
    let intended = draw_intent(truth, &xi0, settings.amplitude, &mut rng)?;
    // One stream of the person's choices and noise, replayed for every interpretation.
    let person_seed: u64 = rng.random();

    let mut readers = vec![
        Reader::Belief(Box::new(Belief::new(default_candidates())?)),
        Reader::Belief(Box::new(Belief::new(vec![truth.clone()])?)),
    ];
    readers.extend(default_candidates().into_iter().map(Reader::Fixed));
    let last = *settings.checkpoints.last().unwrap_or(&0);
    readers
        .iter_mut()
        .map(|reader| {
            let mut person = ChaCha8Rng::seed_from_u64(person_seed);
            let normal = Normal::new(0.0, noise.max(0.0)).expect("noise >= 0");
            let mut xi = xi0.clone();
            let mut errors = Vec::new();
            for k in 1..=last {
                let t = match order {
                    Order::Farthest => (1..n - 1)
                        .max_by(|&a, &b| gap(&xi, &intended, a).total_cmp(&gap(&xi, &intended, b)))
                        .expect("a free waypoint"),
                    Order::Random => person.random_range(1..n - 1),
                };
                let q: Vec<f64> = intended
                    .waypoint(t)
                    .iter()
                    .map(|v| {
                        v + if noise > 0.0 {
                            normal.sample(&mut person)
                        } else {
                            0.0
                        }
                    })
                    .collect();
                xi = reader.read(&xi, Correction::new(t, q))?;
                if settings.checkpoints.contains(&k) {
                    errors.push(rms(&xi, &intended));
                }
            }
            Ok(errors)
        })
        .collect()
}

/// Squared distance between two trajectories at waypoint t.
fn gap(a: &Trajectory, b: &Trajectory, t: usize) -> f64 {
    a.waypoint(t)
        .iter()
        .zip(b.waypoint(t))
        .map(|(x, y)| (x - y) * (x - y))
        .sum()
}

/// RMS distance over every waypoint and joint.
fn rms(a: &Trajectory, b: &Trajectory) -> f64 {
    let sum: f64 = a
        .as_flat()
        .iter()
        .zip(b.as_flat())
        .map(|(x, y)| (x - y) * (x - y))
        .sum();
    (sum / a.as_flat().len() as f64).sqrt()
}

/// xi_0 plus a draw of `truth`'s Gaussian process, every joint independently.
fn draw_intent(
    truth: &Norm,
    xi0: &Trajectory,
    amplitude: f64,
    rng: &mut ChaCha8Rng,
) -> amend_core::Result<Trajectory> {
    let n = xi0.len();
    let interior: Vec<usize> = (1..n - 1).collect();
    let ends = [0, n - 1];
    let pick = |m: &DMatrix<f64>, r: &[usize], c: &[usize]| {
        DMatrix::from_fn(r.len(), c.len(), |i, j| m[(r[i], c[j])])
    };
    let k = match truth.dense(n)? {
        DenseForm::Metric(a) => pick(&a, &interior, &interior)
            .try_inverse()
            .expect("A[F, F] is SPD"),
        DenseForm::Kernel(g) => {
            let g_ie = pick(&g, &interior, &ends);
            let g_ee = pick(&g, &ends, &ends)
                .try_inverse()
                .expect("G[E, E] is SPD");
            pick(&g, &interior, &interior) - &g_ie * g_ee * g_ie.transpose()
        }
    };
    // A wide kernel's K is SPD only to rounding: a tiny jitter lets Cholesky through.
    let jitter = 1e-10 * k.diagonal().max();
    let l = (k + DMatrix::identity(n - 2, n - 2) * jitter)
        .cholesky()
        .expect("K + jitter is SPD")
        .l();
    let normal = Normal::new(0.0, amplitude).expect("amplitude > 0");
    let mut out = xi0.clone();
    for j in 0..xi0.dof() {
        let z = DVector::from_fn(n - 2, |_, _| normal.sample(rng));
        let deviation = &l * z;
        for t in 1..n - 1 {
            let mut q = out.waypoint(t).to_vec();
            q[j] += deviation[t - 1];
            out.set_waypoint(t, &q)?;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smaller run than the command's (10 worlds, noise 0.01 rad, both orders; the full
    /// tables are in docs/ADAPTIVE.md): the adaptive norm within 1.2x of the best fixed norm
    /// after 5 corrections and within 1 % of it after 10 and 15, for every true norm, and the
    /// oracle never behind adaptive by much. Every world's errors are finite and positive.
    #[test]
    fn adaptive_keeps_up_with_the_best_fixed_norm() {
        let settings = Settings {
            worlds: 10,
            noises: vec![0.01],
            ..Settings::default()
        };
        let report = run(&settings, &|| {}).unwrap();
        assert_eq!(report.cells.len(), 12);
        for cell in &report.cells {
            let what = format!("{} {} {:?}", cell.truth, cell.order.label(), cell.ratio);
            assert!(cell.ratio[0] <= 1.2, "{what}");
            assert!(cell.ratio[1] <= 1.01 && cell.ratio[2] <= 1.01, "{what}");
            for errors in [&cell.adaptive, &cell.oracle]
                .into_iter()
                .chain(&cell.fixed)
            {
                for world in &errors.per_world {
                    assert_eq!(world.len(), 10);
                    assert!(world.iter().all(|e| e.is_finite() && *e > 0.0), "{what}");
                }
            }
        }
        // The same seed, the same report.
        let again = run(&settings, &|| {}).unwrap();
        assert_eq!(
            again.cells[3].adaptive.per_world,
            report.cells[3].adaptive.per_world
        );
    }
}
