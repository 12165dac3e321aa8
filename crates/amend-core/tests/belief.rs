//! The adaptive interpretation in a toy world whose person intends a trajectory made by one
//! known norm: the belief must concentrate on that norm, within a measured number of
//! corrections.
//!
//! The world: a random straight line xi_0 of 21 waypoints x 7 joints; the intended trajectory
//! xi* is xi_0 plus a deviation drawn from the generating norm's Gaussian process (every joint
//! N(0, 0.3^2 K), K = A^{-1} given the fixed start and goal, computed here by dense inversion:
//! the belief's own model); the person corrects the waypoint farthest from the robot's
//! trajectory to its place on xi*, with Gaussian noise of 0.01 rad; the robot, having no
//! planner here, adopts its interpretation. 40 worlds per generating norm, for each of the six
//! default candidates.
//!
//! A second world, reported and not asserted (docs/ADAPTIVE.md): xi* is xi_0 deformed by three
//! min-norm corrections under the generating norm, a shape the paper's extrapolation makes
//! rather than a draw of the norm's process.

use amend_core::{
    Belief, Correction, DenseForm, Goal, InnerProduct, Norm, Trajectory, default_candidates,
    extrapolate,
};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const N: usize = 21;
const DOF: usize = 7;
const WORLDS: usize = 40;
const CORRECTIONS: usize = 19;
/// The belief counts as concentrated once the generating norm holds this much of it.
const CONCENTRATED: f64 = 0.9;

fn random_q(rng: &mut ChaCha8Rng, scale: f64) -> Vec<f64> {
    (0..DOF).map(|_| rng.random_range(-scale..scale)).collect()
}

/// How the intended trajectory departs from the straight line.
#[derive(Clone, Copy)]
enum Intent {
    /// A draw of the norm's Gaussian process.
    Sample,
    /// Three min-norm corrections under the norm.
    Shaped,
}

/// K for the interior 1..=n-2 given fixed ends, by dense linear algebra.
fn interior_covariance(norm: &Norm) -> DMatrix<f64> {
    let interior: Vec<usize> = (1..N - 1).collect();
    let ends = [0, N - 1];
    let pick = |m: &DMatrix<f64>, r: &[usize], c: &[usize]| {
        DMatrix::from_fn(r.len(), c.len(), |i, j| m[(r[i], c[j])])
    };
    match norm.dense(N).unwrap() {
        DenseForm::Metric(a) => pick(&a, &interior, &interior).try_inverse().unwrap(),
        DenseForm::Kernel(g) => {
            let g_ie = pick(&g, &interior, &ends);
            let g_ee = pick(&g, &ends, &ends).try_inverse().unwrap();
            pick(&g, &interior, &interior) - &g_ie * g_ee * g_ie.transpose()
        }
    }
}

fn intended(
    generating: &Norm,
    intent: Intent,
    xi0: &Trajectory,
    rng: &mut ChaCha8Rng,
) -> Trajectory {
    match intent {
        Intent::Sample => {
            let k = interior_covariance(generating);
            let jitter = 1e-10 * k.diagonal().max();
            let l = (k + DMatrix::identity(N - 2, N - 2) * jitter)
                .cholesky()
                .unwrap()
                .l();
            let normal = Normal::new(0.0, 0.3).unwrap();
            let mut out = xi0.clone();
            for j in 0..DOF {
                let z = DVector::from_fn(N - 2, |_, _| normal.sample(rng));
                let deviation = &l * z;
                for t in 1..N - 1 {
                    let mut q = out.waypoint(t).to_vec();
                    q[j] += deviation[t - 1];
                    out.set_waypoint(t, &q).unwrap();
                }
            }
            out
        }
        Intent::Shaped => {
            let mut indices: Vec<usize> = Vec::new();
            while indices.len() < 3 {
                let t = rng.random_range(2..N - 2);
                if indices.iter().all(|&u| u.abs_diff(t) >= 3) {
                    indices.push(t);
                }
            }
            let shaping: Vec<Correction> = indices
                .iter()
                .map(|&t| {
                    let q = xi0
                        .waypoint(t)
                        .iter()
                        .zip(random_q(rng, 0.5))
                        .map(|(a, b)| a + b)
                        .collect();
                    Correction::new(t, q)
                })
                .collect();
            extrapolate(xi0, &shaping, generating, Goal::Fixed).unwrap()
        }
    }
}

/// The corrections after which the generating norm first holds CONCENTRATED of the belief
/// (None if it never did within CORRECTIONS), and whether it still does at the end.
fn run_world(generating: &Norm, intent: Intent, seed: u64) -> (Option<usize>, bool) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = random_q(&mut rng, 1.0);
    let goal = random_q(&mut rng, 1.0);
    let xi0 = Trajectory::straight_line(&start, &goal, N).unwrap();
    let intended = intended(generating, intent, &xi0, &mut rng);

    let candidates = default_candidates();
    let target = candidates.iter().position(|c| c == generating).unwrap();
    let mut belief = Belief::new(candidates).unwrap();
    let noise = Normal::new(0.0, 0.01).unwrap();
    let mut xi = xi0;
    let mut first = None;
    for count in 1..=CORRECTIONS {
        let farthest = (1..N - 1)
            .max_by(|&a, &b| {
                let d = |t: usize| -> f64 {
                    xi.waypoint(t)
                        .iter()
                        .zip(intended.waypoint(t))
                        .map(|(x, y)| (x - y) * (x - y))
                        .sum()
                };
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        let q = intended
            .waypoint(farthest)
            .iter()
            .map(|v| v + noise.sample(&mut rng))
            .collect();
        xi = belief
            .interpret(&xi, &[Correction::new(farthest, q)], Goal::Fixed)
            .unwrap();
        if first.is_none() && belief.probabilities()[target] >= CONCENTRATED {
            first = Some(count);
        }
    }
    (first, belief.probabilities()[target] >= CONCENTRATED)
}

/// Median corrections to concentration, concentrated-at-the-end count, and every count.
fn measure(generating: &Norm, g: usize, intent: Intent) -> (usize, usize, Vec<usize>) {
    let outcomes: Vec<(Option<usize>, bool)> = (0..WORLDS)
        .map(|w| run_world(generating, intent, 1000 * g as u64 + w as u64))
        .collect();
    let mut firsts: Vec<usize> = outcomes
        .iter()
        .map(|(f, _)| f.unwrap_or(CORRECTIONS + 1))
        .collect();
    firsts.sort_unstable();
    let held = outcomes.iter().filter(|(_, end)| *end).count();
    (firsts[WORLDS / 2], held, firsts)
}

/// Measured (seeds as here, 19 corrections, readings with earlier corrections noisy, 2026-12-22):
/// median corrections to P >= 0.9 of 4 (euclidean), 7 (velocity), 6 (acceleration), 7 (rbf:1),
/// 5 (rbf:3), 5 (rbf:5); concentrated at the end in 40, 35, 40, 40, 40 and 40 of 40 worlds. Asserted with margin: median <= 14, at least 30
/// of 40.
#[test]
fn the_belief_concentrates_on_the_norm_whose_process_made_the_intent() {
    for (g, generating) in default_candidates().iter().enumerate() {
        let (median, held, firsts) = measure(generating, g, Intent::Sample);
        println!("sample, {generating}: median {median}, held {held} of {WORLDS}: {firsts:?}");
        assert!(median <= 14, "{generating}: median {median}: {firsts:?}");
        assert!(
            held >= 30,
            "{generating}: concentrated in {held} of {WORLDS}"
        );
    }
}

/// The second world, printed for docs/ADAPTIVE.md (`cargo test -p amend-core --test belief --
/// --nocapture`); the test checks only that every world runs.
#[test]
fn min_norm_shaped_intents_are_reported() {
    for (g, generating) in default_candidates().iter().enumerate() {
        let (median, held, firsts) = measure(generating, g, Intent::Shaped);
        println!("shaped, {generating}: median {median}, held {held} of {WORLDS}: {firsts:?}");
        assert_eq!(firsts.len(), WORLDS);
    }
}
