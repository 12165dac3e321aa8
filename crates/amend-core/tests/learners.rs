//! The learners against independent computations: the Kalman filter against a dense Bayesian
//! linear regression, the one-feature choice against a brute-force likelihood, the confidence
//! against its closed form and against constructed geometry, the gradient step against the
//! paper's formula; then every refusal, and the names.

use std::collections::HashSet;

use amend_core::{
    ConfidenceLearner, GradientLearner, KalmanLearner, Learner, LearnerSpec, Observation,
    OneFeatureLearner,
};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random k-vector with entries in [-scale, scale].
fn vector(rng: &mut ChaCha8Rng, k: usize, scale: f64) -> Vec<f64> {
    (0..k).map(|_| rng.random_range(-scale..scale)).collect()
}

/// A random, well-conditioned SPD k x k matrix B B^T + floor I.
fn spd(rng: &mut ChaCha8Rng, k: usize, floor: f64) -> DMatrix<f64> {
    let b = DMatrix::from_fn(k, k, |_, _| rng.random_range(-1.0..1.0));
    &b * b.transpose() + DMatrix::identity(k, k) * floor
}

/// max |a - b| / max(|b|, 1e-300) over entries.
fn relative_error(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).abs().max() / b.abs().max().max(1e-300)
}

/// Planned and corrected features whose difference is `d` (exactly, as the learner computes
/// it: `d` is recomputed from the pair).
fn pair(rng: &mut ChaCha8Rng, d: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let planned = vector(rng, d.len(), 3.0);
    let corrected: Vec<f64> = planned.iter().zip(d).map(|(p, d)| p + d).collect();
    let d = corrected.iter().zip(&planned).map(|(c, p)| c - p).collect();
    (planned, corrected, d)
}

mod kalman {
    use super::*;

    /// The posterior of w* ~ N(w0, Sigma0) after observations z_j = H_j w* + v_j, v_j ~ N(0, R),
    /// computed in one dense solve: the stacked design matrix H = [I; I; ...] (one identity
    /// block per correction), the block-diagonal noise R_big, Sigma = (Sigma0^{-1} + H^T
    /// R_big^{-1} H)^{-1} and mu = Sigma (Sigma0^{-1} w0 + H^T R_big^{-1} z).
    fn batch_posterior(
        w0: &[f64],
        prior: &DMatrix<f64>,
        noise: &DMatrix<f64>,
        targets: &[Vec<f64>],
    ) -> (DVector<f64>, DMatrix<f64>) {
        let k = w0.len();
        let m = targets.len();
        let mut design = DMatrix::zeros(m * k, k);
        let mut noise_big = DMatrix::zeros(m * k, m * k);
        let mut z = DVector::zeros(m * k);
        for (j, target) in targets.iter().enumerate() {
            design
                .view_mut((j * k, 0), (k, k))
                .copy_from(&DMatrix::identity(k, k));
            noise_big.view_mut((j * k, j * k), (k, k)).copy_from(noise);
            z.rows_mut(j * k, k).copy_from_slice(target);
        }
        let prior_inv = prior.clone().cholesky().unwrap().inverse();
        let noise_big_inv = noise_big.cholesky().unwrap().inverse();
        let precision = &prior_inv + design.transpose() * &noise_big_inv * &design;
        let covariance = precision.cholesky().unwrap().inverse();
        let information =
            &prior_inv * DVector::from_column_slice(w0) + design.transpose() * noise_big_inv * z;
        (&covariance * information, covariance)
    }

    /// The filter, run correction by correction, equals the dense regression on all of them,
    /// after every correction, to 1e-10 relative. The targets z_j = w_j - beta d_j use the weights
    /// w_j the robot planned with, which the test takes from the dense posterior of the
    /// corrections before j, not from the filter.
    #[test]
    fn posterior_equals_dense_bayesian_regression() {
        let mut rng = ChaCha8Rng::seed_from_u64(2018);
        for case in 0..20 {
            let k = rng.random_range(1..6);
            let w0 = vector(&mut rng, k, 2.0);
            let prior = spd(&mut rng, k, 0.3);
            let noise = spd(&mut rng, k, 0.3);
            let beta = rng.random_range(0.2..5.0);
            let mut filter = KalmanLearner::new(k, beta)
                .unwrap()
                .with_initial(&w0)
                .unwrap()
                .with_prior_covariance(prior.clone())
                .unwrap()
                .with_noise_covariance(noise.clone())
                .unwrap();
            let mut targets: Vec<Vec<f64>> = Vec::new();
            for step in 0..8 {
                let planned_with = if targets.is_empty() {
                    DVector::from_column_slice(&w0)
                } else {
                    batch_posterior(&w0, &prior, &noise, &targets).0
                };
                let d = vector(&mut rng, k, 1.5);
                let (planned, corrected, d) = pair(&mut rng, &d);
                targets.push(
                    planned_with
                        .iter()
                        .zip(&d)
                        .map(|(w, d)| w - beta * d)
                        .collect(),
                );
                filter
                    .observe(&Observation::new(&planned, &corrected))
                    .unwrap();
                let (mean, covariance) = batch_posterior(&w0, &prior, &noise, &targets);
                let filter_mean = DMatrix::from_column_slice(k, 1, filter.weights());
                let mean = DMatrix::from_column_slice(k, 1, mean.as_slice());
                let (e_mean, e_cov) = (
                    relative_error(&filter_mean, &mean),
                    relative_error(filter.covariance().unwrap(), &covariance),
                );
                assert!(
                    e_mean < 1e-10 && e_cov < 1e-10,
                    "case {case} step {step}: mean error {e_mean:e}, covariance error {e_cov:e}"
                );
            }
        }
    }

    /// The spec-built filter is the model of the docs: prior I, noise I, so after n
    /// corrections with Q = 0 the covariance is I / (1 + n), and the n-th correction moves w
    /// by 1 / (n + 1) of the paper's step beta d.
    #[test]
    fn spec_build_has_unit_prior_and_noise_and_steps_of_beta_over_n_plus_1() {
        let beta = 30.0;
        let mut learner = LearnerSpec::kalman().build(2, beta, &[1.0, -1.0]).unwrap();
        assert_eq!(learner.covariance().unwrap(), &DMatrix::identity(2, 2));
        for n in 1..=4 {
            let before = learner.weights()[0];
            learner
                .observe(&Observation::new(&[0.5, 0.0], &[0.0, 0.2]))
                .unwrap();
            let step = learner.weights()[0] - before;
            let paper = -beta * (0.0 - 0.5);
            assert!(
                (step - paper / (n as f64 + 1.0)).abs() < 1e-12,
                "n = {n}: {step}"
            );
            let expected = 1.0 / (1.0 + n as f64);
            let covariance = learner.covariance().unwrap();
            assert!((covariance[(0, 0)] - expected).abs() < 1e-15, "n = {n}");
            assert!(covariance[(0, 1)].abs() < 1e-15);
        }
    }
}

mod one_feature {
    use super::*;

    /// The negative log-likelihood, up to constants, of the feature change `d` if the person
    /// meant feature `i`, in a model where each feature's change is on the scale of its range
    /// r_k (`scales` here): d = delta r_i^2 e_i + noise of covariance diag(r^2), minimised over
    /// delta by brute force on a grid refined around the best point. Its minimum over i is
    /// what the learner's argmax of |d_k| / r_k must pick.
    fn misfit(d: &[f64], scales: &[f64], i: usize) -> f64 {
        let cost = |delta: f64| -> f64 {
            d.iter()
                .zip(scales)
                .enumerate()
                .map(|(k, (d, s))| {
                    let mean = if k == i { delta * s * s } else { 0.0 };
                    (d - mean).powi(2) / (s * s)
                })
                .sum()
        };
        let (mut lo, mut hi) = (-1e6, 1e6);
        let mut best = 0.0;
        for _ in 0..60 {
            let step = (hi - lo) / 100.0;
            best = (0..=100)
                .map(|j| lo + j as f64 * step)
                .min_by(|a, b| cost(*a).total_cmp(&cost(*b)))
                .unwrap();
            (lo, hi) = (best - step, best + step);
        }
        cost(best)
    }

    /// On random cases the learner picks the brute-force most likely feature, moves only its
    /// weight, by exactly the paper's step, and reports it.
    #[test]
    fn choice_equals_brute_force_argmax_and_only_it_moves() {
        let mut rng = ChaCha8Rng::seed_from_u64(201803);
        for case in 0..300 {
            let k = rng.random_range(1..7);
            let d = vector(&mut rng, k, 2.0);
            let (planned, corrected, d) = pair(&mut rng, &d);
            let scales: Vec<f64> = (0..k)
                .map(|_| 10f64.powf(rng.random_range(-1.5..1.5)))
                .collect();
            let w0 = vector(&mut rng, k, 1.0);
            let beta = 10f64.powf(rng.random_range(-2.0..1.0));
            let misfits: Vec<f64> = (0..k).map(|i| misfit(&d, &scales, i)).collect();
            let expected = (0..k)
                .min_by(|a, b| misfits[*a].total_cmp(&misfits[*b]))
                .unwrap();
            let mut sorted = misfits.clone();
            sorted.sort_by(f64::total_cmp);
            if k > 1 && sorted[1] - sorted[0] < 1e-6 * sorted[1].abs().max(1.0) {
                continue; // a near tie: the grid cannot tell them apart
            }
            let mut learner = OneFeatureLearner::new(k, beta)
                .unwrap()
                .with_initial(&w0)
                .unwrap();
            let update = learner
                .observe(&Observation::new(&planned, &corrected).with_ranges(&scales))
                .unwrap();
            assert_eq!(
                update.feature,
                Some(expected),
                "case {case}: misfits {misfits:?}"
            );
            for f in 0..k {
                let want = if f == expected {
                    w0[f] - beta * d[f]
                } else {
                    w0[f]
                };
                assert_eq!(learner.weights()[f], want, "case {case}, feature {f}");
                assert_eq!(update.change[f], learner.weights()[f] - w0[f]);
            }
        }
    }

    /// Ranges given at construction act like the authors' feature ranges; an observation's
    /// ranges win over them; the geometry's dual-norm scales are not read.
    #[test]
    fn construction_ranges_and_observation_ranges() {
        let spec_built = LearnerSpec::OneFeature.build(2, 1.0, &[0.0, 0.0]).unwrap();
        let mut unit = spec_built;
        let update = unit
            .observe(&Observation::new(&[0.0, 0.0], &[0.5, 0.1]))
            .unwrap();
        assert_eq!(update.feature, Some(0), "unit scales: the raw argmax");
        let mut ranged = OneFeatureLearner::new(2, 1.0)
            .unwrap()
            .with_ranges(&[1.0, 0.1])
            .unwrap();
        assert_eq!(ranged.ranges(), &[1.0, 0.1]);
        let update = ranged
            .clone()
            .observe(&Observation::new(&[0.0, 0.0], &[0.5, 0.1]))
            .unwrap();
        assert_eq!(update.feature, Some(1));
        assert_eq!(update.scores, Some(vec![0.5, 1.0]));
        let update = ranged
            .clone()
            .observe(&Observation::new(&[0.0, 0.0], &[0.5, 0.1]).with_ranges(&[1.0, 1.0]))
            .unwrap();
        assert_eq!(update.feature, Some(0));
        let update = ranged
            .observe(&Observation::new(&[0.0, 0.0], &[0.5, 0.1]).with_scales(&[1.0, 1e-9]))
            .unwrap();
        assert_eq!(update.feature, Some(1), "the dual-norm scales are not read");
    }

    /// A feature that is almost flat along the plan (its gradient's dual norm 8.6e-7 on
    /// study-conflict's cup, against 0.93 for the table) does not win by dividing by that
    /// scale: with fixed ranges (the table's the arm's reach, the cup's 2), the feature that
    /// changed most for its range is chosen. The numbers are the issue's measured case: the
    /// correction changed the table by 0.066 and the cup by 0.018.
    #[test]
    fn a_flat_feature_does_not_win() {
        let (planned, corrected) = ([0.0, 0.0], [0.066, 0.018]);
        let dual_norm_scales = [0.93, 8.6e-7];
        let mut learner = OneFeatureLearner::new(2, 1.0).unwrap();
        let update = learner
            .observe(
                &Observation::new(&planned, &corrected)
                    .with_scales(&dual_norm_scales)
                    .with_ranges(&[0.98, 2.0]),
            )
            .unwrap();
        assert_eq!(update.feature, Some(0), "the table, not the cup");
        // What the dual-norm normalisation would have chosen: the cup, by 2.1e4 to 0.07.
        assert_eq!(
            OneFeatureLearner::infer(&corrected, &dual_norm_scales),
            Some(1)
        );
    }
}

mod confidence {
    use super::*;

    /// By hand: k = 2 features, d = (0.25, 1.0), scales s = (0.5, 2.0), deformation D = 2.
    /// Explained energy E = (0.25 / 0.5)^2 + (1.0 / 2.0)^2 = 0.25 + 0.25 = 0.5, unexplained
    /// D - E = 1.5. The authors' rationality estimate beta_hat = (k / 2) E / (D - E) = 1/3.
    /// tau = 1: c = beta_hat / (beta_hat + tau k / 2) = (1/3) / (4/3) = 1/4 = E / D.
    /// tau = 3: c = 0.5 / (0.5 + 3 * 1.5) = 0.1. With beta = 2 the change is -beta c d.
    #[test]
    fn estimate_equals_closed_form_by_hand() {
        let d = [0.25, 1.0];
        let scales = [0.5, 2.0];
        for (threshold, expected) in [(1.0, 0.25), (3.0, 0.1)] {
            let mut learner = ConfidenceLearner::new(2, 2.0)
                .unwrap()
                .with_threshold(threshold)
                .unwrap();
            let update = learner
                .observe(
                    &Observation::new(&[0.0, 0.0], &d)
                        .with_deformation(2.0)
                        .with_scales(&scales),
                )
                .unwrap();
            let c = update.confidence.unwrap();
            assert!((c - expected).abs() < 1e-15, "tau {threshold}: {c}");
            for (change, d) in update.change.iter().zip(d) {
                assert!((change + 2.0 * expected * d).abs() < 1e-15);
            }
        }
        // The same through the spec, whose label carries the non-default threshold.
        let spec: LearnerSpec = "confidence:3".parse().unwrap();
        let mut learner = spec.build(2, 2.0, &[0.0, 0.0]).unwrap();
        let update = learner
            .observe(
                &Observation::new(&[0.0, 0.0], &d)
                    .with_deformation(2.0)
                    .with_scales(&scales),
            )
            .unwrap();
        assert!((update.confidence.unwrap() - 0.1).abs() < 1e-15);
    }

    /// Linear features phi_k(xi) = g_k . xi in R^12 with orthogonal gradients g_k (Euclidean
    /// A = I, so s_k = |g_k|), and corrections u built in or against their span.
    struct Geometry {
        gradients: Vec<Vec<f64>>,
        scales: Vec<f64>,
    }

    impl Geometry {
        fn new(rng: &mut ChaCha8Rng, k: usize, n: usize) -> Self {
            let mut gradients: Vec<Vec<f64>> = Vec::new();
            while gradients.len() < k {
                let mut g = vector(rng, n, 1.0);
                for h in &gradients {
                    let along = dot(&g, h) / dot(h, h);
                    g.iter_mut().zip(h).for_each(|(g, h)| *g -= along * h);
                }
                let length: f64 = rng.random_range(0.2..5.0) / dot(&g, &g).sqrt();
                g.iter_mut().for_each(|g| *g *= length);
                gradients.push(g);
            }
            let scales = gradients.iter().map(|g| dot(g, g).sqrt()).collect();
            Self { gradients, scales }
        }

        /// d = J u and D = |u|^2.
        fn observe(&self, u: &[f64]) -> (Vec<f64>, f64) {
            (
                self.gradients.iter().map(|g| dot(g, u)).collect(),
                dot(u, u),
            )
        }

        /// A random vector orthogonal to every gradient.
        fn orthogonal(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
            let mut v = vector(rng, self.gradients[0].len(), 1.0);
            for g in &self.gradients {
                let along = dot(&v, g) / dot(g, g);
                v.iter_mut().zip(g).for_each(|(v, g)| *v -= along * g);
            }
            v
        }
    }

    fn dot(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).map(|(a, b)| a * b).sum()
    }

    fn step(d: &[f64], deformation: f64, scales: &[f64], beta: f64) -> (Vec<f64>, f64) {
        let mut learner = ConfidenceLearner::new(d.len(), beta).unwrap();
        let update = learner
            .observe(
                &Observation::new(&vec![0.0; d.len()], d)
                    .with_deformation(deformation)
                    .with_scales(scales),
            )
            .unwrap();
        (update.change, update.confidence.unwrap())
    }

    /// A correction (almost) orthogonal to the features barely moves w: with an in-span part of
    /// relative size 1e-3 the confidence is ~1e-6 and the step that much smaller than the
    /// paper's; a correction inside the span gets the paper's full step (to 1e-12).
    #[test]
    fn orthogonal_barely_moves_explained_takes_the_full_step() {
        let mut rng = ChaCha8Rng::seed_from_u64(2020);
        for case in 0..50 {
            let k = rng.random_range(1..5);
            let geometry = Geometry::new(&mut rng, k, 12);
            let beta = 0.7;

            let mut u = geometry.orthogonal(&mut rng);
            let size = dot(&u, &u).sqrt();
            let g = &geometry.gradients[0];
            let g_size = dot(g, g).sqrt();
            u.iter_mut()
                .zip(g)
                .for_each(|(u, g)| *u += 1e-3 * size * g / g_size);
            let (d, deformation) = geometry.observe(&u);
            let (change, c) = step(&d, deformation, &geometry.scales, beta);
            assert!(c < 1.1e-6, "case {case}: confidence {c}");
            for (change, d) in change.iter().zip(&d) {
                assert!(change.abs() <= 1.1e-6 * beta * d.abs(), "case {case}");
            }

            let coefficients = vector(&mut rng, k, 2.0);
            let mut u = vec![0.0; 12];
            for (a, g) in coefficients.iter().zip(&geometry.gradients) {
                u.iter_mut().zip(g).for_each(|(u, g)| *u += a * g);
            }
            let (d, deformation) = geometry.observe(&u);
            let (change, c) = step(&d, deformation, &geometry.scales, beta);
            assert!((c - 1.0).abs() < 1e-12, "case {case}: confidence {c}");
            for (change, d) in change.iter().zip(&d) {
                assert!((change + beta * d).abs() <= 1e-12 * (beta * d).abs().max(1e-300));
            }
        }
    }
}

mod gradient {
    use super::*;

    /// The spec-built gradient learner is the paper's update, bit for bit:
    /// w <- w - beta (phi(xibar) - phi(xi)).
    #[test]
    fn paper_update_exactly() {
        let mut rng = ChaCha8Rng::seed_from_u64(2019);
        for _ in 0..100 {
            let k = rng.random_range(1..8);
            let beta = 10f64.powf(rng.random_range(-3.0..1.0));
            let w0 = vector(&mut rng, k, 1.0);
            let mut learner = LearnerSpec::Gradient.build(k, beta, &w0).unwrap();
            let mut direct = GradientLearner::new(k, beta)
                .unwrap()
                .with_initial(&w0)
                .unwrap();
            let mut w = w0.clone();
            for _ in 0..5 {
                let planned = vector(&mut rng, k, 3.0);
                let corrected = vector(&mut rng, k, 3.0);
                let observation = Observation::new(&planned, &corrected);
                let update = learner.observe(&observation).unwrap();
                direct.observe(&observation).unwrap();
                let before = w.clone();
                for f in 0..k {
                    w[f] -= beta * (corrected[f] - planned[f]);
                }
                assert_eq!(learner.weights(), w.as_slice());
                assert_eq!(direct.weights(), w.as_slice());
                let change: Vec<f64> = w.iter().zip(&before).map(|(a, b)| a - b).collect();
                assert_eq!(update.change, change);
                assert_eq!((update.confidence, update.feature), (None, None));
            }
        }
    }
}

mod refusals {
    use super::*;

    fn message<T>(result: amend_core::Result<T>) -> String {
        match result {
            Ok(_) => panic!("expected an error"),
            Err(e) => e.to_string(),
        }
    }

    /// An observation that every learner accepts (all optional fields given).
    fn good<'a>(planned: &'a [f64], corrected: &'a [f64]) -> Observation<'a> {
        Observation::new(planned, corrected)
            .with_deformation(1.0)
            .with_scales(&[1.0, 1.0])
            .with_ranges(&[1.0, 1.0])
            .with_efficiency_change(0.1)
    }

    #[test]
    fn bad_beta_and_initial_weights() {
        for spec in LearnerSpec::all() {
            for beta in [0.0, -1.0, f64::NAN, f64::INFINITY] {
                let err = message(spec.build(2, beta, &[0.0, 0.0]));
                assert!(
                    err.contains(&format!(
                        "learning rate beta is {beta}, expected a finite number > 0"
                    )),
                    "{spec}: {err}"
                );
            }
            let err = message(spec.build(2, 1.0, &[0.0]));
            assert!(
                err.contains("initial weights has 1 entries, expected 2"),
                "{spec}: {err}"
            );
            let err = message(spec.build(2, 1.0, &[0.0, f64::NAN]));
            assert!(
                err.contains("initial weights[1] is NaN, expected a finite number"),
                "{spec}: {err}"
            );
        }
    }

    /// Wrong feature counts, NaN features and bad optional fields are refused by every
    /// learner, and a refused observation changes neither the weights nor the covariance.
    #[test]
    fn bad_observations_change_nothing() {
        let nan = [0.0, f64::NAN];
        let cases: [(Observation<'_>, &str); 9] = [
            (
                good(&[0.0], &[0.0, 1.0]),
                "phi(planned) has 1 entries, expected 2",
            ),
            (
                good(&[0.0, 1.0], &[1.0, 1.0, 1.0]),
                "phi(corrected) has 3 entries, expected 2",
            ),
            (
                good(&[0.0, 1.0], &nan),
                "phi(corrected) feature 1 is NaN, expected a finite number",
            ),
            (
                good(&[0.0, 1.0], &[1.0, 0.0]).with_deformation(-1.0),
                "observation deformation ||xibar - xi||_A^2 is -1, expected a finite number >= 0",
            ),
            (
                good(&[0.0, 1.0], &[1.0, 0.0]).with_scales(&[1.0]),
                "observation scales has 1 entries, expected 2",
            ),
            (
                good(&[0.0, 1.0], &[1.0, 0.0]).with_scales(&[1.0, 0.0]),
                "observation scale of feature 1 is 0, expected a finite number > 0",
            ),
            (
                good(&[0.0, 1.0], &[1.0, 0.0]).with_ranges(&[1.0, 2.0, 3.0]),
                "observation ranges has 3 entries, expected 2",
            ),
            (
                good(&[0.0, 1.0], &[1.0, 0.0]).with_ranges(&[f64::NAN, 1.0]),
                "observation range of feature 0 is NaN, expected a finite number > 0",
            ),
            (
                good(&[0.0, 1.0], &[1.0, 0.0]).with_efficiency_change(f64::INFINITY),
                "observation efficiency change lambda (E(xibar) - E(xi)) is inf",
            ),
        ];
        for spec in LearnerSpec::all() {
            let mut learner = spec.build(2, 0.5, &[0.3, -0.2]).unwrap();
            learner.observe(&good(&[0.0, 1.0], &[1.0, 0.5])).unwrap();
            let weights = learner.weights().to_vec();
            let covariance = learner.covariance().cloned();
            for (observation, expected) in &cases {
                let err = message(learner.observe(observation));
                assert!(err.contains(expected), "{spec}: {err}");
                assert_eq!(learner.weights(), weights.as_slice(), "{spec}: {expected}");
                assert_eq!(
                    learner.covariance().cloned(),
                    covariance,
                    "{spec}: {expected}"
                );
            }
        }
    }

    #[test]
    fn missing_fields_are_named() {
        let mut learner = LearnerSpec::confidence()
            .build(2, 1.0, &[0.0, 0.0])
            .unwrap();
        let err = message(
            learner.observe(&Observation::new(&[0.0, 0.0], &[1.0, 0.0]).with_scales(&[1.0, 1.0])),
        );
        assert!(
            err.contains(
                "the confidence learner needs Observation::deformation, which was not given"
            ),
            "{err}"
        );
        assert!(err.contains("||xibar - xi||_A^2"), "{err}");
        let err = message(
            learner.observe(&Observation::new(&[0.0, 0.0], &[1.0, 0.0]).with_deformation(1.0)),
        );
        assert!(
            err.contains("the confidence learner needs Observation::scales, which was not given"),
            "{err}"
        );
        assert_eq!(learner.weights(), &[0.0, 0.0]);
        // The others do without.
        for spec in [
            LearnerSpec::Gradient,
            LearnerSpec::kalman(),
            LearnerSpec::OneFeature,
        ] {
            let mut learner = spec.build(2, 1.0, &[0.0, 0.0]).unwrap();
            learner
                .observe(&Observation::new(&[0.0, 0.0], &[1.0, 0.0]))
                .unwrap();
        }
    }

    #[test]
    fn bad_names_and_parameters() {
        let err = message("kalmn".parse::<LearnerSpec>());
        assert!(err.contains("unknown learner 'kalmn'"), "{err}");
        assert!(
            err.contains(
                "expected one of: gradient, kalman[:DRIFT], one-feature, confidence[:THRESHOLD]"
            ),
            "{err}"
        );
        assert!(err.contains("(did you mean 'kalman'?)"), "{err}");
        for (typo, meant) in [
            ("one_feature", "one-feature"),
            ("grad", "gradient"),
            ("Confidance", "confidence"),
        ] {
            let err = message(typo.parse::<LearnerSpec>());
            assert!(
                err.contains(&format!("did you mean '{meant}'")),
                "{typo}: {err}"
            );
        }
        let err = message("bayes".parse::<LearnerSpec>());
        assert!(
            err.contains("unknown learner 'bayes'") && !err.contains("did you mean"),
            "{err}"
        );

        for (text, expected) in [
            (
                "kalman:-1",
                "kalman drift (process noise per correction) is -1, expected a finite number >= 0",
            ),
            (
                "kalman:inf",
                "kalman drift (process noise per correction) is inf",
            ),
            (
                "kalman:x",
                "learner 'kalman:x': drift 'x' does not parse, expected a number >= 0",
            ),
            (
                "confidence:0",
                "confidence threshold is 0, expected a finite number > 0",
            ),
            ("confidence:NaN", "confidence threshold is NaN"),
            (
                "confidence:",
                "learner 'confidence:': threshold '' does not parse",
            ),
            (
                "gradient:2",
                "learner 'gradient:2': parameter '2' does not parse, expected no parameter",
            ),
            (
                "one-feature:1",
                "expected no parameter: this learner takes none",
            ),
        ] {
            let err = message(text.parse::<LearnerSpec>());
            assert!(err.contains(expected), "{text}: {err}");
        }
        // Parameters are checked by build too, for specs made in code.
        let err = message(
            LearnerSpec::Kalman {
                drift: -0.5,
                prior: 1.0,
                noise: 1.0,
            }
            .build(1, 1.0, &[0.0]),
        );
        assert!(
            err.contains("drift (process noise per correction) is -0.5"),
            "{err}"
        );
        let err = message(LearnerSpec::Confidence { threshold: 0.0 }.build(1, 1.0, &[0.0]));
        assert!(err.contains("confidence threshold is 0"), "{err}");
    }
}

mod passive_aggressive {
    use super::*;
    use amend_core::{Aggressiveness, PassiveAggressiveLearner};

    /// A random case: k features, weights w, phi(xi), phi(xibar), d = their difference, and
    /// an efficiency change e that makes the loss w . d + e of either sign.
    #[allow(clippy::type_complexity)]
    fn random_case(rng: &mut ChaCha8Rng) -> (usize, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, f64) {
        let k = rng.random_range(1..6);
        let w = vector(rng, k, 2.0);
        let wanted = vector(rng, k, 1.0);
        let (planned, corrected, d) = pair(rng, &wanted);
        let e = rng.random_range(-1.0..3.0);
        (k, w, planned, corrected, d, e)
    }

    /// The update is the Euclidean projection of w onto the half-space {w' : w' . d + e <= 0}:
    /// checked by its KKT conditions (the constraint holds with equality and the change is a
    /// non-positive multiple of d) and against 2,000 random points of the half-space, none of
    /// which is closer to w.
    #[test]
    fn the_step_is_the_projection_onto_the_preferred_half_space() {
        let mut rng = ChaCha8Rng::seed_from_u64(61);
        for case in 0..200 {
            let (k, w, planned, corrected, d, e) = random_case(&mut rng);
            let mut learner = PassiveAggressiveLearner::new(k, 1.0)
                .unwrap()
                .with_initial(&w)
                .unwrap();
            let o = Observation::new(&planned, &corrected).with_efficiency_change(e);
            learner.observe(&o).unwrap();
            let next = learner.weights().to_vec();
            let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
            let loss = dot(&w, &d) + e;
            let change: Vec<f64> = next.iter().zip(&w).map(|(a, b)| a - b).collect();
            if loss <= 0.0 {
                assert_eq!(next, w, "case {case}: already preferred");
                continue;
            }
            let scale = 1.0 + loss.abs();
            assert!((dot(&next, &d) + e).abs() < 1e-12 * scale, "case {case}");
            let along = -dot(&change, &d) / dot(&d, &d);
            assert!(along >= 0.0, "case {case}");
            for (c, v) in change.iter().zip(&d) {
                assert!(
                    (c + along * v).abs() < 1e-12 * scale,
                    "case {case}: not along d"
                );
            }
            let distance = dot(&change, &change).sqrt();
            for _ in 0..10 {
                let mut other = vector(&mut rng, k, 4.0);
                let violation = dot(&other, &d) + e;
                if violation > 0.0 {
                    let t = violation / dot(&d, &d);
                    other.iter_mut().zip(&d).for_each(|(o, v)| *o -= t * v);
                }
                let gap: Vec<f64> = other.iter().zip(&w).map(|(a, b)| a - b).collect();
                assert!(dot(&gap, &gap).sqrt() >= distance - 1e-12, "case {case}");
            }
        }
    }

    /// PA-I's objective 1/2 ||w' - w||^2 + C xi, PA-II's 1/2 ||w' - w||^2 + C xi^2, with the
    /// smallest slack xi = max(0, w' . d + e) (Crammer et al. 2006, eqs. 4 and 5).
    fn relaxed_objective(
        aggressiveness: Aggressiveness,
        c: f64,
        w: &[f64],
        next: &[f64],
        d: &[f64],
        e: f64,
    ) -> f64 {
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let gap: Vec<f64> = next.iter().zip(w).map(|(a, b)| a - b).collect();
        let slack = (dot(next, d) + e).max(0.0);
        0.5 * dot(&gap, &gap)
            + match aggressiveness {
                Aggressiveness::Capped => c * slack,
                Aggressiveness::Smoothed => c * slack * slack,
                Aggressiveness::Unbounded => unreachable!("PA has no slack"),
            }
    }

    /// PA-I and PA-II minimise their relaxed problems: no w' on a fine 1-D grid along d
    /// (refined around its best point), and none of 500 random points of weight space, has a
    /// smaller objective than the learner's answer (to 1e-12 relative); and the reported loss
    /// and step size are l = w . d + e and the step taken. C = beta.
    #[test]
    fn pa_i_and_pa_ii_solve_their_relaxed_problems() {
        let mut rng = ChaCha8Rng::seed_from_u64(2006);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        for case in 0..200 {
            let (k, w, planned, corrected, d, e) = random_case(&mut rng);
            let c = 10f64.powf(rng.random_range(-2.0..2.0));
            for aggressiveness in [Aggressiveness::Capped, Aggressiveness::Smoothed] {
                let mut learner =
                    PassiveAggressiveLearner::with_aggressiveness(k, c, aggressiveness)
                        .unwrap()
                        .with_initial(&w)
                        .unwrap();
                let o = Observation::new(&planned, &corrected).with_efficiency_change(e);
                let update = learner.observe(&o).unwrap();
                let next = learner.weights().to_vec();
                let loss = dot(&w, &d) + e;
                assert_eq!(update.loss, Some(loss), "case {case}");
                let tau = update.step_size.unwrap();
                for ((n, w), v) in next.iter().zip(&w).zip(&d) {
                    assert!((n - (w - tau * v)).abs() < 1e-12 * (1.0 + w.abs()));
                }
                let best = relaxed_objective(aggressiveness, c, &w, &next, &d, e);
                let tolerance = 1e-12 * (1.0 + best.abs());
                let along =
                    |t: f64| -> Vec<f64> { w.iter().zip(&d).map(|(w, v)| w - t * v).collect() };
                let (mut lo, mut hi) = (
                    -10.0 * c.max(1.0),
                    10.0 * c.max(1.0) + 10.0 * loss.abs() / dot(&d, &d).max(1e-300),
                );
                for _ in 0..40 {
                    let step = (hi - lo) / 200.0;
                    let t = (0..=200)
                        .map(|j| lo + j as f64 * step)
                        .min_by(|a, b| {
                            relaxed_objective(aggressiveness, c, &w, &along(*a), &d, e).total_cmp(
                                &relaxed_objective(aggressiveness, c, &w, &along(*b), &d, e),
                            )
                        })
                        .unwrap();
                    let value = relaxed_objective(aggressiveness, c, &w, &along(t), &d, e);
                    assert!(
                        value >= best - tolerance,
                        "case {case} {aggressiveness:?}: tau {t} beats {tau}"
                    );
                    (lo, hi) = (t - step, t + step);
                }
                for _ in 0..500 {
                    let other: Vec<f64> = next
                        .iter()
                        .map(|n| {
                            n + rng.random_range(-1.0..1.0)
                                * 10f64.powf(rng.random_range(-6.0..0.0))
                        })
                        .collect();
                    let value = relaxed_objective(aggressiveness, c, &w, &other, &d, e);
                    assert!(
                        value >= best - tolerance,
                        "case {case} {aggressiveness:?}: a random point beats it"
                    );
                }
                if loss <= 0.0 {
                    assert_eq!(next, w, "case {case}: already preferred");
                }
            }
        }
    }
}

mod names {
    use super::*;

    #[test]
    fn all_labels_are_stable() {
        let labels: Vec<String> = LearnerSpec::all().iter().map(LearnerSpec::label).collect();
        assert_eq!(
            labels,
            [
                "gradient",
                "kalman",
                "one-feature",
                "confidence",
                "passive-aggressive",
                "passive-aggressive-i",
                "passive-aggressive-ii"
            ]
        );
        assert_eq!(LearnerSpec::default(), LearnerSpec::Gradient);
        let set: HashSet<LearnerSpec> = LearnerSpec::all().into_iter().collect();
        assert_eq!(set.len(), 7);
        let tuned: Vec<bool> = LearnerSpec::all().iter().map(|s| s.tunes_rate()).collect();
        assert_eq!(tuned, [true, true, true, true, false, true, true]);
    }

    #[test]
    fn display_parse_and_serde_round_trip() {
        let mut specs = LearnerSpec::all();
        specs.push(LearnerSpec::Kalman {
            drift: 0.01,
            prior: 1.0,
            noise: 1.0,
        });
        specs.push("kalman:prior=2,noise=0.5".parse().unwrap());
        specs.push(LearnerSpec::Confidence { threshold: 2.5 });
        specs.push(LearnerSpec::Confidence { threshold: 1e-7 });
        for spec in specs {
            let text = spec.to_string();
            assert_eq!(text, spec.label());
            assert_eq!(text.parse::<LearnerSpec>().unwrap(), spec, "{text}");
            let json = serde_json::to_string(&spec).unwrap();
            assert_eq!(json, format!("\"{text}\""));
            assert_eq!(serde_json::from_str::<LearnerSpec>(&json).unwrap(), spec);
        }
        assert_eq!(
            "kalman:0.01".parse::<LearnerSpec>().unwrap().label(),
            "kalman:0.01"
        );
        assert_eq!(
            "confidence:2.5".parse::<LearnerSpec>().unwrap().label(),
            "confidence:2.5"
        );
        // Default parameters written out parse to the default, whose label drops them.
        assert_eq!(
            "kalman:0".parse::<LearnerSpec>().unwrap(),
            LearnerSpec::kalman()
        );
        assert_eq!(
            " confidence:1 ".parse::<LearnerSpec>().unwrap().label(),
            "confidence"
        );
        let err = serde_json::from_str::<LearnerSpec>("\"kalman:-1\"")
            .unwrap_err()
            .to_string();
        assert!(err.contains("kalman drift"), "{err}");
    }

    /// `kalman:prior=P,noise=R,drift=Q` builds the filter with Sigma_0 = P I, R = R I,
    /// Q = Q I: one step by hand, the labels, and every bad setting refused by name.
    #[test]
    fn kalman_settings_from_text() {
        // Prior 3, noise 2, no drift, beta 1, d = -1: K = 3 / 5, w = 0.6, Sigma = 1.2.
        let spec: LearnerSpec = "kalman:prior=3,noise=2".parse().unwrap();
        let mut learner = spec.build(1, 1.0, &[0.0]).unwrap();
        learner.observe(&Observation::new(&[2.0], &[1.0])).unwrap();
        assert!((learner.weights()[0] - 0.6).abs() < 1e-15);
        assert!((learner.covariance().unwrap()[(0, 0)] - 1.2).abs() < 1e-15);
        // With drift 1 on top: P = 4, K = 4 / 6, w = 2/3, Sigma = 4/3.
        let spec: LearnerSpec = " kalman: noise = 2 , drift=1, prior=3".parse().unwrap();
        assert_eq!(spec.label(), "kalman:prior=3,noise=2,drift=1");
        let mut learner = spec.build(1, 1.0, &[0.0]).unwrap();
        learner.observe(&Observation::new(&[2.0], &[1.0])).unwrap();
        assert!((learner.weights()[0] - 2.0 / 3.0).abs() < 1e-15);
        assert!((learner.covariance().unwrap()[(0, 0)] - 4.0 / 3.0).abs() < 1e-15);
        for (text, label) in [
            ("kalman:prior=1,noise=1,drift=0", "kalman"),
            ("kalman:drift=0.01", "kalman:0.01"),
            ("kalman:noise=0.5", "kalman:noise=0.5"),
        ] {
            assert_eq!(
                text.parse::<LearnerSpec>().unwrap().label(),
                label,
                "{text}"
            );
        }
        for (text, names) in [
            ("kalman:prior=-1", "kalman prior"),
            ("kalman:noise=0", "kalman noise"),
            ("kalman:drift=-2", "kalman drift"),
            ("kalman:prio=2", "'prio'"),
            ("kalman:prior=2,prior=3", "at most once"),
            ("kalman:prior=x", "'x'"),
            ("kalman:prior=2,", "prior=P, noise=R"),
        ] {
            let err = text.parse::<LearnerSpec>().unwrap_err().to_string();
            assert!(err.contains(names), "{text}: {err}");
        }
    }

    #[test]
    fn updates_serialise() {
        let mut learner = LearnerSpec::OneFeature.build(2, 1.0, &[0.0, 0.0]).unwrap();
        let update = learner
            .observe(&Observation::new(&[0.0, 0.0], &[0.0, 0.5]))
            .unwrap();
        assert_eq!(
            serde_json::to_string(&update).unwrap(),
            r#"{"change":[0.0,-0.5],"confidence":null,"feature":1,"scores":[0.0,0.5]}"#
        );
        let mut learner = LearnerSpec::PassiveAggressiveI
            .build(1, 1.0, &[0.0])
            .unwrap();
        let update = learner
            .observe(&Observation::new(&[0.5], &[0.0]).with_efficiency_change(1.0))
            .unwrap();
        assert_eq!(
            serde_json::to_string(&update).unwrap(),
            r#"{"change":[0.5],"confidence":null,"feature":null,"loss":1.0,"step_size":1.0}"#
        );
    }
}
