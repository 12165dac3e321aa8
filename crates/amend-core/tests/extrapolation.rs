//! Extrapolation against independent computations: the exact KKT solution, the constraints,
//! minimality against feasible perturbations, and the shapes the paper describes.

/// The exact rational reference (`tests/exact/mod.rs`).
mod exact;

use amend_core::{
    Constraints, Correction, CustomKernel, CustomMetric, Error, Goal, InnerProduct, Norm,
    Trajectory, extrapolate, propagation,
};
use exact::{ExactForm, exact_form, exact_metric, exact_sq_norm, kkt_reference};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn built_in_norms() -> Vec<Norm> {
    [
        "euclidean",
        "velocity",
        "acceleration",
        "jerk",
        "rbf:1",
        "rbf:3",
        "rbf:5",
        "rbf:20%",
    ]
    .iter()
    .map(|s| s.parse().unwrap())
    .collect()
}

/// A custom metric (a random SPD matrix) and a custom kernel (its inverse) for `n` waypoints.
fn custom_norms(n: usize, rng: &mut ChaCha8Rng) -> Vec<Norm> {
    let b: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect())
        .collect();
    let mut a = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..n {
            a[i][j] =
                (0..n).map(|k| b[i][k] * b[j][k]).sum::<f64>() + if i == j { 0.5 } else { 0.0 };
        }
    }
    let metric = CustomMetric::from_rows(a.clone()).unwrap();
    let kernel = CustomKernel::from_rows(a).unwrap();
    vec![
        Norm::CustomMetric(metric.into()),
        Norm::CustomKernel(kernel.into()),
    ]
}

fn random_trajectory(n: usize, dof: usize, rng: &mut ChaCha8Rng) -> Trajectory {
    Trajectory::new(
        (0..n)
            .map(|_| (0..dof).map(|_| rng.random_range(-3.0..3.0)).collect())
            .collect(),
    )
    .unwrap()
}

/// `count` distinct corrected indices, spread so that kernel systems stay well conditioned.
fn random_corrections(
    xi: &Trajectory,
    count: usize,
    goal: Goal,
    rng: &mut ChaCha8Rng,
) -> Vec<Correction> {
    let last = match goal {
        Goal::Fixed => xi.last_index() - 1,
        Goal::Free => xi.last_index(),
    };
    let mut indices: Vec<usize> = Vec::new();
    while indices.len() < count {
        let t = rng.random_range(1..=last);
        if !indices.contains(&t) {
            indices.push(t);
        }
    }
    indices
        .into_iter()
        .map(|t| {
            let q = xi
                .waypoint(t)
                .iter()
                .map(|v| v + rng.random_range(-1.0..1.0))
                .collect();
            Correction::new(t, q)
        })
        .collect()
}

/// Runs our extrapolation and the exact KKT reference on random cases; returns how many were
/// compared (wide kernels refuse some close sets of corrections; that is tested separately).
fn compare_with_kkt(norm: &Norm, form: &ExactForm, n: usize, rng: &mut ChaCha8Rng) -> usize {
    let mut checked = 0;
    for goal in [Goal::Fixed, Goal::Free] {
        for count in 1..=3 {
            let xi = random_trajectory(n, 3, rng);
            let corrections = random_corrections(&xi, count, goal, rng);
            let ours = match extrapolate(&xi, &corrections, norm, goal) {
                Ok(t) => t,
                Err(Error::IllConditionedKernel { .. }) => continue,
                Err(e) => panic!("{norm}: {e}"),
            };
            let reference = kkt_reference(form, &xi, &corrections, goal);
            let error = ours.max_abs_diff(&reference);
            assert!(
                error <= 1e-9,
                "{norm}, n = {n}, {goal:?}, corrections at {:?}: off by {error:e}",
                corrections.iter().map(|c| c.index).collect::<Vec<_>>()
            );
            checked += 1;
        }
    }
    checked
}

#[test]
fn agrees_with_exact_kkt_solve() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut checked = 0;
    for n in [7, 11, 15, 24, 41] {
        let mut norms = built_in_norms();
        norms.extend(custom_norms(n, &mut rng));
        for norm in &norms {
            // Exact arithmetic on dense matrices grows fast with n; banded integer metrics stay cheap.
            if n > 15 && !matches!(norm, Norm::Euclidean(_) | Norm::FiniteDifference(_)) {
                continue;
            }
            checked += compare_with_kkt(norm, &exact_form(norm, n), n, &mut rng);
        }
    }
    // Most cases must have been solvable, or the test says little.
    assert!(checked >= 200, "only {checked} cases checked");
}

/// For the kernel norms, also the KKT system in A itself, with A = G^{-1} formed exactly.
#[test]
fn kernels_agree_with_the_kkt_system_in_the_metric() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut checked = 0;
    for n in [7, 9] {
        let mut norms: Vec<Norm> = ["rbf:1", "rbf:3", "rbf:5"]
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        norms.push(custom_norms(n, &mut rng).pop().unwrap());
        for norm in &norms {
            let metric = ExactForm::Metric(exact_metric(norm, n));
            checked += compare_with_kkt(norm, &metric, n, &mut rng);
        }
    }
    assert!(checked >= 30, "only {checked} cases checked");
}

#[test]
fn refuses_kernel_systems_it_cannot_solve_accurately() {
    let xi = Trajectory::new(vec![vec![0.0]; 21]).unwrap();
    let close = [1, 2, 3, 4].map(|t| Correction::new(t, vec![1.0]));
    let err = extrapolate(&xi, &close, &Norm::rbf(5.0).unwrap(), Goal::Fixed).unwrap_err();
    let Error::IllConditionedKernel {
        ref indices,
        condition,
        ..
    } = err
    else {
        panic!("expected an ill-conditioning error, got {err}");
    };
    assert_eq!(indices, &[0, 1, 2, 3, 4, 20]);
    assert!(condition > 1e6);
    let text = err.to_string();
    assert!(text.contains("rbf:5"), "{text}");
    assert!(text.contains("[0, 1, 2, 3, 4, 20]"), "{text}");
    assert!(text.contains("use a smaller sigma"), "{text}");
    // The same corrections are fine under a narrower kernel.
    assert!(extrapolate(&xi, &close, &Norm::rbf(1.0).unwrap(), Goal::Fixed).is_ok());
}

/// With every waypoint pinned the answer is the corrections themselves, whatever the norm:
/// the wide kernel whose G[S, S] is ill-conditioned (condition 7.7e6 at n = 5, corrections at
/// 1, 2, 3) gets it exactly instead of a refusal.
#[test]
fn every_waypoint_pinned_is_answered_exactly() {
    let xi = Trajectory::new(vec![vec![0.0, 1.0]; 5]).unwrap();
    let all = [1, 2, 3].map(|t| Correction::new(t, vec![t as f64, -(t as f64)]));
    for name in ["euclidean", "velocity", "jerk", "rbf:1", "rbf:5", "rbf:50"] {
        let norm: Norm = name.parse().unwrap();
        let xibar = extrapolate(&xi, &all, &norm, Goal::Fixed).unwrap();
        assert_eq!(xibar.waypoint(0), xi.waypoint(0), "{name}");
        assert_eq!(xibar.waypoint(4), xi.waypoint(4), "{name}");
        for c in &all {
            assert_eq!(xibar.waypoint(c.index), c.q.as_slice(), "{name}");
        }
    }
}

/// Strategy: a norm name, n, dof, goal and a seed for the rest.
fn case() -> impl Strategy<Value = (usize, usize, usize, bool, usize, u64)> {
    (
        0usize..7,
        3usize..40,
        1usize..8,
        any::<bool>(),
        1usize..4,
        any::<u64>(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn constraints_hold((norm_k, n, dof, free, count, seed) in case()) {
        let goal = if free { Goal::Free } else { Goal::Fixed };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Indices 7 and 8 are a random custom metric and its inverse as a custom kernel.
        let mut norms = built_in_norms();
        norms.extend(custom_norms(n, &mut rng));
        let norm = &norms[norm_k];
        let xi = random_trajectory(n, dof, &mut rng);
        let available = if free { n - 1 } else { n - 2 };
        let corrections = random_corrections(&xi, count.min(available), goal, &mut rng);
        match extrapolate(&xi, &corrections, norm, goal) {
            Ok(xibar) => {
                for c in &corrections {
                    for (a, b) in xibar.waypoint(c.index).iter().zip(&c.q) {
                        prop_assert!((a - b).abs() <= 1e-12);
                    }
                }
                for (a, b) in xibar.start().iter().zip(xi.start()) {
                    prop_assert!((a - b).abs() <= 1e-12);
                }
                if goal == Goal::Fixed {
                    for (a, b) in xibar.goal().iter().zip(xi.goal()) {
                        prop_assert!((a - b).abs() <= 1e-12);
                    }
                }
            }
            Err(Error::IllConditionedKernel { condition, .. }) => {
                prop_assert!(norm.label().starts_with("rbf") || norm.label() == "custom-kernel");
                prop_assert!(condition > 1e6);
            }
            Err(e) => prop_assert!(false, "{norm}: {e}"),
        }
    }

    /// No feasible perturbation (zero on the pinned waypoints) brings xibar closer to xi in the
    /// norm. Kernels with sigma >= 3 have no A that f64 can form; they are checked exactly below.
    #[test]
    fn no_feasible_perturbation_is_closer((norm_k, n, free, seed) in (0usize..7, 3usize..30, any::<bool>(), any::<u64>())) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut norms: Vec<Norm> = ["euclidean", "velocity", "acceleration", "jerk", "rbf:0.7", "rbf:1"]
            .iter().map(|s| s.parse().unwrap()).collect();
        norms.push(custom_norms(n, &mut rng).remove(0));
        let norm = &norms[norm_k];
        let goal = if free { Goal::Free } else { Goal::Fixed };
        let xi = random_trajectory(n, 2, &mut rng);
        let corrections = random_corrections(&xi, 1, goal, &mut rng);
        let xibar = extrapolate(&xi, &corrections, norm, goal).unwrap();
        let a = dense_metric(norm, n);
        let constraints = Constraints::new(n, &[corrections[0].index], goal).unwrap();
        let best = sq_distance(&a, &xibar, &xi, None);
        for _ in 0..20 {
            let scale = 10f64.powf(rng.random_range(-4.0..0.0));
            let p: Vec<Vec<f64>> = (0..n).map(|t| (0..2).map(|_| {
                if constraints.is_fixed(t) { 0.0 } else { scale * rng.random_range(-1.0..1.0) }
            }).collect()).collect();
            let other = sq_distance(&a, &xibar, &xi, Some(&p));
            prop_assert!(other >= best * (1.0 - 1e-9) - 1e-12, "{norm}: {other} < {best}");
        }
    }
}

fn dense_metric(norm: &Norm, n: usize) -> nalgebra::DMatrix<f64> {
    match norm.dense(n).unwrap() {
        amend_core::DenseForm::Metric(a) => a,
        amend_core::DenseForm::Kernel(g) => g.try_inverse().unwrap(),
    }
}

/// ||xibar + p - xi||_A^2 in floating point.
fn sq_distance(
    a: &nalgebra::DMatrix<f64>,
    xibar: &Trajectory,
    xi: &Trajectory,
    p: Option<&Vec<Vec<f64>>>,
) -> f64 {
    let n = xi.len();
    let mut total = 0.0;
    for j in 0..xi.dof() {
        let v = nalgebra::DVector::from_fn(n, |t, _| {
            xibar.waypoint(t)[j] - xi.waypoint(t)[j] + p.map_or(0.0, |p| p[t][j])
        });
        total += v.dot(&(a * &v));
    }
    total
}

#[test]
fn wide_kernels_are_minimal_in_exact_arithmetic() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for sigma in [3.0, 5.0] {
        let norm = Norm::rbf(sigma).unwrap();
        let n = 12;
        let a = exact_metric(&norm, n);
        let xi = random_trajectory(n, 2, &mut rng);
        let corrections = vec![Correction::new(6, vec![1.0, -1.0])];
        let xibar = extrapolate(&xi, &corrections, &norm, Goal::Fixed).unwrap();
        let diff = |p: Option<&Vec<Vec<f64>>>| -> Vec<Vec<f64>> {
            (0..n)
                .map(|t| {
                    (0..2)
                        .map(|j| {
                            xibar.waypoint(t)[j] - xi.waypoint(t)[j] + p.map_or(0.0, |p| p[t][j])
                        })
                        .collect()
                })
                .collect()
        };
        let best = exact_sq_norm(&a, &diff(None));
        for _ in 0..5 {
            let p: Vec<Vec<f64>> = (0..n)
                .map(|t| {
                    (0..2)
                        .map(|_| {
                            if [0, 6, n - 1].contains(&t) {
                                0.0
                            } else {
                                rng.random_range(-0.01..0.01)
                            }
                        })
                        .collect()
                })
                .collect();
            assert!(exact_sq_norm(&a, &diff(Some(&p))) >= best, "rbf:{sigma}");
        }
    }
}

#[test]
fn euclidean_moves_only_the_corrected_rows() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let xi = random_trajectory(15, 7, &mut rng);
    let corrections = random_corrections(&xi, 3, Goal::Fixed, &mut rng);
    let xibar = extrapolate(&xi, &corrections, &Norm::euclidean(), Goal::Fixed).unwrap();
    for t in 0..15 {
        match corrections.iter().find(|c| c.index == t) {
            Some(c) => assert_eq!(xibar.waypoint(t), c.q.as_slice()),
            None => assert_eq!(xibar.waypoint(t), xi.waypoint(t), "row {t} moved"),
        }
    }
}

#[test]
fn velocity_gives_the_tent() {
    let n = 21;
    for at in [1, 5, 10, 19] {
        let p = propagation(&Norm::velocity(), n, at, Goal::Fixed).unwrap();
        for (t, &v) in p.iter().enumerate() {
            let tent = if t <= at {
                t as f64 / at as f64
            } else {
                (n - 1 - t) as f64 / (n - 1 - at) as f64
            };
            assert!((v - tent).abs() < 1e-13, "at {at}, t {t}: {v} vs {tent}");
        }
    }
    // With the goal free, the far side of the tent reaches down to the zero ghost point past the
    // goal, at index n.
    let p = propagation(&Norm::velocity(), n, 5, Goal::Free).unwrap();
    for (t, &v) in p.iter().enumerate().skip(5) {
        let ramp = (n - t) as f64 / (n - 5) as f64;
        assert!((v - ramp).abs() < 1e-12, "t {t}: {v} vs {ramp}");
    }
}

#[test]
fn rbf_profiles_are_gaussian_bumps_widening_with_sigma() {
    let n = 101;
    let at = 50;
    let mut widths = Vec::new();
    for sigma in [1.0, 3.0, 5.0] {
        let p = propagation(&Norm::rbf(sigma).unwrap(), n, at, Goal::Fixed).unwrap();
        for (t, &v) in p.iter().enumerate() {
            let bump = (-((t as f64 - at as f64).powi(2)) / (2.0 * sigma * sigma)).exp();
            assert!(
                (v - bump).abs() < 1e-9,
                "sigma {sigma}, t {t}: {v} vs {bump}"
            );
        }
        for t in at..n - 1 {
            assert!(p[t + 1] <= p[t], "sigma {sigma}: not decreasing at {t}");
        }
        widths.push(p.iter().filter(|&&v| v >= 0.5).count());
    }
    assert!(widths[0] < widths[1] && widths[1] < widths[2], "{widths:?}");
}

#[test]
fn higher_orders_propagate_smoothly_and_wider_than_velocity_near_the_correction() {
    let n = 41;
    let velocity = propagation(&Norm::velocity(), n, 20, Goal::Fixed).unwrap();
    for name in ["acceleration", "jerk"] {
        let p = propagation(&name.parse::<Norm>().unwrap(), n, 20, Goal::Fixed).unwrap();
        // A smooth peak: the neighbours move almost as much as the corrected waypoint.
        assert!(
            p[19] > velocity[19] && p[21] > velocity[21],
            "{name}: {:?}",
            &p[18..23]
        );
        assert!(
            (p[19] - p[21]).abs() < 1e-12,
            "{name} is symmetric about the middle"
        );
    }
}

/// Orders 2 and 3 square an ill-conditioned difference matrix; at a hundred waypoints and more
/// f64 alone would be off by up to 1e-7 here (see the double-double note in the norm's docs).
#[test]
fn finite_differences_stay_exact_at_many_waypoints() {
    let n = 121;
    for name in ["velocity", "acceleration", "jerk"] {
        let norm: Norm = name.parse().unwrap();
        let form = exact_form(&norm, n);
        let xi = Trajectory::new((0..n).map(|t| vec![(t as f64 * 0.1).sin()]).collect()).unwrap();
        let cases = [
            vec![Correction::new(1, vec![1.0])],
            vec![Correction::new(60, vec![-1.0])],
            vec![
                Correction::new(2, vec![1.0]),
                Correction::new(n - 3, vec![0.5]),
            ],
        ];
        for corrections in &cases {
            let ours = extrapolate(&xi, corrections, &norm, Goal::Fixed).unwrap();
            let reference = kkt_reference(&form, &xi, corrections, Goal::Fixed);
            let error = ours.max_abs_diff(&reference);
            assert!(
                error <= 1e-12,
                "{name}, corrections at {:?}: off by {error:e}",
                corrections.iter().map(|c| c.index).collect::<Vec<_>>()
            );
        }
    }
}
