//! The whole simulation pipeline on a toy world (a 2-joint point among joint-space "objects"),
//! fast enough to run sweeps in tests: results, resuming, shards and merging, figures.

use std::fs;
use std::path::Path;

use amend_core::Trajectory;
use amend_plan::Solution;
use amend_plan::{ConstraintRows, Problem, Settings, plan, straight_line, via_point_seeds};
use amend_sim::experiment::{Options, Shard, load_rows, merge, run_experiment, tune_into};
use amend_sim::sweep::{Quiet, StudyScene, World};
use amend_sim::{ExperimentConfig, SimError, Task};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Objects are Gaussian bumps in joint space; one feature per type sums its instances.
struct ToyTask {
    /// Every feature's name; the robot learns the first `learned`.
    names: Vec<String>,
    learned: usize,
    objects: Vec<(usize, [f64; 2])>,
    n: usize,
}

const WIDTH: f64 = 0.3;

impl ToyTask {
    fn phi(&self, xi: &Trajectory, mut gradient: Option<(&[f64], &mut [f64])>) -> Vec<f64> {
        let dt = 1.0 / (xi.len() - 1) as f64;
        let mut phi = vec![0.0; self.names.len()];
        for (t, q) in xi.waypoints().enumerate() {
            for &(k, c) in &self.objects {
                let d2 = (q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2);
                let bump = (-d2 / (2.0 * WIDTH * WIDTH)).exp();
                phi[k] += dt * bump;
                if let Some((w, g)) = gradient.as_mut() {
                    for j in 0..2 {
                        g[t * 2 + j] += w[k] * dt * bump * -(q[j] - c[j]) / (WIDTH * WIDTH);
                    }
                }
            }
        }
        phi
    }
}

struct ToyProblem<'a> {
    task: &'a ToyTask,
    weights: &'a [f64],
}

impl Problem for ToyProblem<'_> {
    fn dof(&self) -> usize {
        2
    }
    fn start(&self) -> &[f64] {
        &[0.0, 0.0]
    }
    fn goal(&self) -> &[f64] {
        &[2.0, 0.0]
    }
    fn lower(&self) -> &[f64] {
        &[-3.0, -3.0]
    }
    fn upper(&self) -> &[f64] {
        &[3.0, 3.0]
    }
    fn smoothness(&self) -> f64 {
        1.0
    }
    fn cost(&self, xi: &Trajectory, gradient: Option<&mut [f64]>) -> f64 {
        let phi = match gradient {
            Some(g) => {
                g.fill(0.0);
                self.task.phi(xi, Some((self.weights, g)))
            }
            None => self.task.phi(xi, None),
        };
        phi.iter().zip(self.weights).map(|(p, w)| p * w).sum()
    }
    fn cost_terms(&self, xi: &Trajectory) -> Vec<(String, f64)> {
        vec![("features".into(), self.cost(xi, None))]
    }
    fn constraints(&self, _: &Trajectory, _: f64, _: &mut ConstraintRows) {}
    fn check_endpoint(&self, _: &[f64]) -> Result<(), String> {
        Ok(())
    }
}

impl ToyTask {
    fn padded(&self, weights: &[f64]) -> Vec<f64> {
        let mut w = weights.to_vec();
        w.resize(self.names.len(), 0.0);
        w
    }
}

impl Task for ToyTask {
    fn feature_names(&self) -> &[String] {
        &self.names[..self.learned]
    }
    fn features(&self, xi: &Trajectory) -> Vec<f64> {
        self.phi(xi, None)[..self.learned].to_vec()
    }
    fn truth_feature_names(&self) -> &[String] {
        &self.names
    }
    fn truth_features(&self, xi: &Trajectory) -> Vec<f64> {
        self.phi(xi, None)
    }
    fn learned_part(&self, truth: &[f64]) -> Vec<f64> {
        truth[..self.learned].to_vec()
    }
    fn efficiency_cost(&self, xi: &Trajectory) -> f64 {
        let n = xi.len();
        (n - 1) as f64
            * (0..n - 1)
                .map(|t| {
                    let (a, b) = (xi.waypoint(t), xi.waypoint(t + 1));
                    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
                })
                .sum::<f64>()
    }
    fn plan(&self, weights: &[f64], warm: Option<&Trajectory>) -> Solution {
        let weights = &self.padded(weights);
        let problem = ToyProblem {
            task: self,
            weights,
        };
        let mut best = plan(&problem, &self.initial(), &Settings::default());
        if let Some(w) = warm {
            let other = plan(&problem, w, &Settings::default());
            if other.cost.total < best.cost.total {
                best = other;
            }
        }
        best
    }
    fn plan_best(&self, weights: &[f64]) -> Solution {
        let problem = ToyProblem {
            task: self,
            weights,
        };
        let mut seeds = vec![straight_line(&problem, self.n).unwrap()];
        seeds.extend(via_point_seeds(&problem, self.n, 4, 0.8).unwrap());
        amend_plan::plan_multistart(&problem, &seeds, &Settings::default()).unwrap()
    }
    fn initial(&self) -> Trajectory {
        Trajectory::straight_line(&[0.0, 0.0], &[2.0, 0.0], self.n).unwrap()
    }
    fn clip(&self, q: &mut [f64]) {
        for v in q {
            *v = v.clamp(-3.0, 3.0);
        }
    }
}

struct ToyWorld {
    n: usize,
}

impl World for ToyWorld {
    type Task = ToyTask;
    fn random(
        &self,
        types: usize,
        instances: usize,
        hidden: usize,
        seed: u64,
    ) -> Result<(ToyTask, Vec<f64>), SimError> {
        let learned = types;
        let types = types + hidden;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut objects = Vec::new();
        for k in 0..types {
            for _ in 0..instances {
                objects.push((k, [rng.random_range(0.4..1.6), rng.random_range(-0.4..0.4)]));
            }
        }
        let truth = (0..types)
            .map(|k| if k % 2 == 0 { 1.5 } else { -1.0 })
            .collect();
        let names = (0..types).map(|k| format!("proximity:{k}")).collect();
        Ok((
            ToyTask {
                names,
                learned,
                objects,
                n: self.n,
            },
            truth,
        ))
    }
    fn study(&self) -> Result<Vec<StudyScene<ToyTask>>, SimError> {
        let (task, truth) = self.random(2, 1, 0, 99)?;
        Ok(vec![StudyScene {
            name: "toy-study".into(),
            task,
            truth,
        }])
    }
}

fn tiny_config() -> ExperimentConfig {
    let text = r#"
        seed = 7
        waypoints = 9
        iterations = 3
        environments = 2
        types = [1, 2]
        instances = [1]
        norms = ["euclidean", "velocity", "rbf:2"]
        learners = ["gradient"]
        [tuning]
        environments = 1
        beta_min = 0.1
        beta_max = 1.0
        beta_count = 2
        [planner]
        restarts = 2
        [study]
        participants = 2
        iterations = 2
        norms = ["euclidean", "velocity"]
    "#;
    ExperimentConfig::from_toml_str(text, "tiny.toml").unwrap()
}

/// A whole sweep of `config` into `dir`, with the default options and no progress.
fn whole_run(
    world: &ToyWorld,
    config: &ExperimentConfig,
    dir: &Path,
) -> Result<amend_sim::experiment::Summary, SimError> {
    run_experiment(world, config, dir, Shard::WHOLE, Options::default(), &Quiet)
}

fn results(dir: &Path) -> String {
    fs::read_to_string(dir.join("results.csv")).unwrap()
}

#[test]
fn a_sweep_writes_every_run_and_its_figures() {
    let world = ToyWorld { n: 9 };
    let config = tiny_config();
    let dir = tempfile::tempdir().unwrap();
    let summary = whole_run(&world, &config, dir.path()).unwrap();
    let rows = load_rows(dir.path()).unwrap();
    // sim: 2 cells x 2 environments x 3 norms x 1 user x 4 rows; study: 1 scene x 2 users x 2
    // participants x 2 norms x 3 rows.
    assert_eq!(rows.len(), 2 * 2 * 3 * 4 + 2 * 2 * 2 * 3);
    assert_eq!(summary.tuning.chosen["gradient"].len(), 3);
    for r in rows
        .iter()
        .filter(|r| r.iteration == 0 && r.experiment == "sim")
    {
        assert!(
            (r.normalized_cost - 1.0).abs() < 1e-6,
            "w = 0 plans the straight line: {r:?}"
        );
    }
    if let Ok(keep) = std::env::var("AMEND_KEEP_FIGURES") {
        for name in ["main.png", "study.png"] {
            fs::copy(
                dir.path().join("figures").join(name),
                Path::new(&keep).join(name),
            )
            .unwrap();
        }
    }
    for name in ["main.svg", "main.png", "study.svg", "study.png"] {
        let path = dir.path().join("figures").join(name);
        assert!(
            fs::metadata(&path).map(|m| m.len() > 1000).unwrap_or(false),
            "{}",
            path.display()
        );
    }
    // Running again finds everything done and changes nothing.
    let before = results(dir.path());
    let again = whole_run(&world, &config, dir.path()).unwrap();
    assert_eq!(again.evaluation_stats.runs, 0);
    assert_eq!(results(dir.path()), before);
}

#[test]
fn the_seed_and_the_config_decide_the_result() {
    let world = ToyWorld { n: 9 };
    let config = tiny_config();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    whole_run(&world, &config, a.path()).unwrap();
    whole_run(&world, &config, b.path()).unwrap();
    assert_eq!(results(a.path()), results(b.path()));

    // ... and another seed gives another result: the seed is not ignored.
    let mut other = config.clone();
    other.seed += 1;
    let c = tempfile::tempdir().unwrap();
    whole_run(&world, &other, c.path()).unwrap();
    assert_ne!(results(a.path()), results(c.path()));
}

#[test]
fn an_interrupted_run_resumes_without_redoing_finished_work() {
    let world = ToyWorld { n: 9 };
    let config = tiny_config();
    let whole = tempfile::tempdir().unwrap();
    whole_run(&world, &config, whole.path()).unwrap();
    let complete = results(whole.path());

    // Keep the first 10 runs and half of the 11th: what a kill leaves behind.
    let cut = tempfile::tempdir().unwrap();
    whole_run(&world, &config, cut.path()).unwrap();
    let lines: Vec<&str> = complete.lines().collect();
    let mut partial = lines[..1 + 10 * 4 + 2].join("\n");
    partial.push_str("\nsim,random,2,1");
    fs::write(cut.path().join("results.csv"), partial).unwrap();

    let err = whole_run(&world, &config, cut.path()).unwrap_err();
    assert!(matches!(err, SimError::Unfinished { .. }), "{err}");
    assert!(err.to_string().contains("--resume"), "{err}");

    let resume = Options {
        resume: true,
        ..Options::default()
    };
    let summary =
        run_experiment(&world, &config, cut.path(), Shard::WHOLE, resume, &Quiet).unwrap();
    assert_eq!(summary.resumed_runs, 10);
    assert_eq!(results(cut.path()), complete);
}

#[test]
fn a_different_config_is_refused_unless_overwriting() {
    let world = ToyWorld { n: 9 };
    let config = tiny_config();
    let dir = tempfile::tempdir().unwrap();
    whole_run(&world, &config, dir.path()).unwrap();
    let mut other = config.clone();
    other.seed = 8;
    let err = whole_run(&world, &other, dir.path()).unwrap_err();
    assert!(err.to_string().contains("config.toml differs"), "{err}");
    assert!(err.to_string().contains("--overwrite"), "{err}");
    let overwrite = Options {
        overwrite: true,
        ..Options::default()
    };
    run_experiment(&world, &other, dir.path(), Shard::WHOLE, overwrite, &Quiet).unwrap();
}

#[test]
fn a_corrupt_results_file_is_named_by_line() {
    let world = ToyWorld { n: 9 };
    let config = tiny_config();
    let dir = tempfile::tempdir().unwrap();
    whole_run(&world, &config, dir.path()).unwrap();
    let mut text = results(dir.path());
    let third = text.match_indices('\n').nth(2).unwrap().0;
    text.insert_str(
        third + 1,
        "sim,random,x,1,0,euclidean,0.1,largest,0,1,1,1,0,,true,ok,0\n",
    );
    fs::write(dir.path().join("results.csv"), text).unwrap();
    let resume = Options {
        resume: true,
        ..Options::default()
    };
    let err =
        run_experiment(&world, &config, dir.path(), Shard::WHOLE, resume, &Quiet).unwrap_err();
    assert!(err.to_string().contains("results.csv line 4"), "{err}");
}

#[test]
fn merged_shards_equal_a_single_run() {
    let world = ToyWorld { n: 9 };
    let config = tiny_config();
    let whole = tempfile::tempdir().unwrap();
    whole_run(&world, &config, whole.path()).unwrap();

    let parts: Vec<tempfile::TempDir> = (0..3).map(|_| tempfile::tempdir().unwrap()).collect();
    for (i, dir) in parts.iter().enumerate() {
        let shard = Shard::parse(&format!("{}/3", i + 1)).unwrap();
        run_experiment(
            &world,
            &config,
            dir.path(),
            shard,
            Options::default(),
            &Quiet,
        )
        .unwrap();
    }
    let merged = tempfile::tempdir().unwrap();
    let paths: Vec<_> = parts.iter().map(|d| d.path().to_path_buf()).collect();
    merge(&world, &paths, merged.path(), Options::default()).unwrap();
    assert_eq!(results(merged.path()), results(whole.path()));
    assert_eq!(
        fs::read_to_string(merged.path().join("tuning.json")).unwrap(),
        fs::read_to_string(whole.path().join("tuning.json")).unwrap()
    );

    let err = merge(
        &world,
        &paths[..2],
        tempfile::tempdir().unwrap().path(),
        Options::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("shard 3/3 is missing"), "{err}");
    assert!(
        Shard::parse("0/3").is_err() && Shard::parse("4/3").is_err() && Shard::parse("x").is_err()
    );
}

/// Every learner of the literature, with and without a hidden object type, in one sweep: each
/// run's rows say what its learner reported, and the figure of learners is drawn.
#[test]
fn learners_and_hidden_features_run_in_a_sweep() {
    let world = ToyWorld { n: 9 };
    let text = r#"
        seed = 11
        waypoints = 9
        iterations = 3
        environments = 2
        types = [2]
        instances = [1]
        hidden = [0, 1]
        norms = ["euclidean", "velocity"]
        learners = ["gradient", "kalman", "one-feature", "confidence"]
        [tuning]
        beta_min = 0.1
        beta_max = 1.0
        beta_count = 2
        [planner]
        restarts = 2
        [study]
        enabled = false
    "#;
    let config = ExperimentConfig::from_toml_str(text, "learners.toml").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let summary = whole_run(&world, &config, dir.path()).unwrap();
    let rows = load_rows(dir.path()).unwrap();
    // 2 hidden settings x 2 environments x 2 norms x 4 learners x 4 rows.
    assert_eq!(rows.len(), 2 * 2 * 2 * 4 * 4);
    for learner in ["gradient", "kalman", "one-feature", "confidence"] {
        assert_eq!(summary.tuning.chosen[learner].len(), 2, "{learner}");
    }
    let weights = |r: &amend_sim::results::ResultRow| -> Vec<f64> {
        r.weights.split(' ').map(|w| w.parse().unwrap()).collect()
    };
    for pair in rows.windows(2) {
        let (before, r) = (&pair[0], &pair[1]);
        if r.iteration == 0 {
            assert!((r.normalized_cost - 1.0).abs() < 1e-6, "{r:?}");
            assert!(r.update_alignment.is_none() && r.interpretation_error.is_none());
            continue;
        }
        // The robot learns the two known types only, hidden or not.
        assert_eq!(weights(r).len(), 2, "{r:?}");
        assert_eq!(r.confidence.is_some(), r.learner == "confidence", "{r:?}");
        assert_eq!(
            r.updated_feature.is_some(),
            r.learner == "one-feature",
            "{r:?}"
        );
        assert_eq!(r.weight_sd.is_some(), r.learner == "kalman", "{r:?}");
        // The diagnostics of the correction that led here.
        let alignment = r.update_alignment.expect("iterations after 0 have one");
        assert!((-1.0 - 1e-12..=1.0 + 1e-12).contains(&alignment), "{r:?}");
        assert!(r.interpretation_error.expect("the plan is not the optimum") >= 0.0);
        if let Some(c) = r.confidence {
            assert!((0.0..=1.0).contains(&c), "{r:?}");
        }
        if let Some(k) = r.updated_feature {
            let (w0, w1) = (weights(before), weights(r));
            for j in 0..2 {
                if j != k {
                    assert_eq!(w0[j], w1[j], "only feature {k} moves: {r:?}");
                }
            }
        }
    }
    assert!(rows.iter().any(|r| r.hidden == 1) && rows.iter().any(|r| r.hidden == 0));
    let figure = dir.path().join("figures").join("learners.png");
    assert!(
        fs::metadata(&figure)
            .map(|m| m.len() > 1000)
            .unwrap_or(false),
        "{}",
        figure.display()
    );
}

/// Tuning once and handing it to every shard: no shard tunes, and their merge is a single
/// run's result byte for byte. A tuning made for another configuration is refused.
#[test]
fn shards_take_one_tuning() {
    let world = ToyWorld { n: 9 };
    let config = tiny_config();
    let whole = tempfile::tempdir().unwrap();
    whole_run(&world, &config, whole.path()).unwrap();
    let tuned = tempfile::tempdir().unwrap();
    let (_, stats) = tune_into(&world, &config, tuned.path(), false, &Quiet).unwrap();
    assert!(stats.runs > 0);
    let (_, again) = tune_into(&world, &config, tuned.path(), false, &Quiet).unwrap();
    assert_eq!(again.runs, 0, "a finished tuning is reused");
    let with_tuning = Options {
        tuning: Some(tuned.path().to_path_buf()),
        ..Options::default()
    };
    let parts: Vec<tempfile::TempDir> = (0..2).map(|_| tempfile::tempdir().unwrap()).collect();
    for (i, dir) in parts.iter().enumerate() {
        let shard = Shard::parse(&format!("{}/2", i + 1)).unwrap();
        let summary = run_experiment(
            &world,
            &config,
            dir.path(),
            shard,
            with_tuning.clone(),
            &Quiet,
        )
        .unwrap();
        assert_eq!(summary.tuning_stats.runs, 0, "shard {} tuned again", i + 1);
    }
    let merged = tempfile::tempdir().unwrap();
    let paths: Vec<_> = parts.iter().map(|d| d.path().to_path_buf()).collect();
    merge(&world, &paths, merged.path(), Options::default()).unwrap();
    assert_eq!(results(merged.path()), results(whole.path()));

    let mut other = config.clone();
    other.seed += 1;
    let err = run_experiment(
        &world,
        &other,
        tempfile::tempdir().unwrap().path(),
        Shard::WHOLE,
        with_tuning,
        &Quiet,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("tuning was made for another configuration"),
        "{err}"
    );
}

/// Tuning per cell chooses a beta for every (learner, norm, cell) and the runs of a cell use
/// their cell's; the criteria that aggregate differently run too.
#[test]
fn tuning_per_cell_and_by_other_criteria() {
    let world = ToyWorld { n: 9 };
    let mut config = tiny_config();
    config.study.enabled = false;
    config.tuning.scope = amend_sim::config::TuningScope::Cell;
    config.tuning.beta_count = 3;
    config.tuning.beta_max = 30.0;
    let dir = tempfile::tempdir().unwrap();
    let summary = whole_run(&world, &config, dir.path()).unwrap();
    let tuning = &summary.tuning;
    assert!(tuning.chosen.is_empty(), "per cell: no shared choice");
    assert_eq!(
        tuning.per_cell.keys().collect::<Vec<_>>(),
        ["1 1 0", "2 1 0"]
    );
    for rows in load_rows(dir.path()).unwrap().iter() {
        let cell = amend_sim::sweep::cell_key([rows.types, rows.instances, rows.hidden]);
        assert_eq!(
            rows.beta, tuning.per_cell[&cell][&rows.learner][&rows.norm],
            "{rows:?}"
        );
    }
    for criterion in [
        amend_sim::config::TuningCriterion::Median,
        amend_sim::config::TuningCriterion::ClippedMean,
    ] {
        let mut c = config.clone();
        c.tuning.criterion = criterion;
        c.tuning.environments = 2;
        let d = tempfile::tempdir().unwrap();
        let s = whole_run(&world, &c, d.path()).unwrap();
        if criterion == amend_sim::config::TuningCriterion::ClippedMean {
            assert!(
                s.tuning
                    .scores
                    .iter()
                    .all(|x| (0.0..=1.0).contains(&x.score)),
                "clipped costs average within [0, 1]"
            );
        }
    }
}

/// The oracle (`scope = "environment"`): every run of the random environments is the best of
/// the grid's betas on its own environment: the same rows as the run at that beta alone, and
/// a score no other beta beats there; nothing is tuned beforehand for them.
#[test]
fn the_oracle_keeps_each_runs_best_beta_on_its_own_environment() {
    use amend_sim::config::TuningScope;
    let world = ToyWorld { n: 9 };
    let mut config = tiny_config();
    config.study.enabled = false;
    config.tuning.beta_count = 4;
    config.tuning.beta_max = 1000.0;
    let betas = config.tuning.betas();
    let mut oracle = config.clone();
    oracle.tuning.scope = TuningScope::Environment;
    let dir = tempfile::tempdir().unwrap();
    let summary = whole_run(&world, &oracle, dir.path()).unwrap();
    assert!(summary.tuning.chosen.is_empty() && summary.tuning.per_cell.is_empty());
    let rows = load_rows(dir.path()).unwrap();
    // Each beta alone: a grid of one value (the tuning has nothing to choose).
    let fixed: Vec<Vec<amend_sim::results::ResultRow>> = betas
        .iter()
        .map(|&beta| {
            let mut c = config.clone();
            (c.tuning.beta_min, c.tuning.beta_max, c.tuning.beta_count) = (beta, beta, 1);
            let d = tempfile::tempdir().unwrap();
            whole_run(&world, &c, d.path()).unwrap();
            load_rows(d.path()).unwrap()
        })
        .collect();
    let unit = |r: &amend_sim::results::ResultRow| {
        (
            r.types,
            r.instances,
            r.environment,
            r.norm.clone(),
            r.learner.clone(),
        )
    };
    let score = |rows: &[amend_sim::results::ResultRow],
                 key: &(usize, usize, usize, String, String)| {
        let run: Vec<f64> = rows
            .iter()
            .filter(|r| unit(r) == *key && r.iteration > 0)
            .map(|r| r.normalized_cost)
            .collect();
        run.iter().sum::<f64>() / run.len() as f64
    };
    let mut chosen = std::collections::BTreeSet::new();
    for r in rows.iter().filter(|r| r.iteration == 0) {
        let key = unit(r);
        let k = betas
            .iter()
            .position(|b| *b == r.beta)
            .expect("a beta of the grid");
        chosen.insert(k);
        let mine = score(&rows, &key);
        assert_eq!(
            mine,
            score(&fixed[k], &key),
            "{key:?}: the run at beta {}",
            r.beta
        );
        for (j, other) in fixed.iter().enumerate() {
            assert!(
                mine <= score(other, &key),
                "{key:?}: beta {} beats the oracle's {}",
                betas[j],
                r.beta
            );
        }
    }
    assert!(
        chosen.len() >= 2,
        "the oracle picks different betas in different runs: {chosen:?}"
    );
}

/// Successive halving (`finalists`): every value is scored on each cell's first tuning
/// environment, the best `finalists` of them on all; checked against two tunings without it,
/// on the first environments alone and on all of them with every value, per scope.
#[test]
fn successive_halving_scores_the_finalists_on_every_environment() {
    use amend_sim::config::TuningScope;
    use amend_sim::sweep::Score;
    let world = ToyWorld { n: 9 };
    for scope in [TuningScope::Shared, TuningScope::Cell] {
        let mut config = tiny_config();
        config.study.enabled = false;
        config.tuning.scope = scope;
        (config.tuning.beta_max, config.tuning.beta_count) = (1000.0, 5);
        config.tuning.environments = 3;
        let tuned = |environments: usize, finalists: usize| {
            let mut c = config.clone();
            (c.tuning.environments, c.tuning.finalists) = (environments, finalists);
            let d = tempfile::tempdir().unwrap();
            whole_run(&world, &c, d.path()).unwrap()
        };
        let (first, full, halved) = (tuned(1, 5), tuned(3, 5), tuned(3, 2));
        let key = |s: &Score| (s.learner.clone(), s.norm.clone(), s.cell, s.beta.to_bits());
        let find = |scores: &[Score], s: &Score| -> Score {
            scores
                .iter()
                .find(|t| key(t) == key(s))
                .unwrap_or_else(|| panic!("{s:?} not scored"))
                .clone()
        };
        // 2 cells x 3 norms; 5 values on the first environment, 2 on the other two.
        assert_eq!(
            halved.tuning_stats.runs,
            3 * (2 * 5 + 2 * 2 * 2),
            "{scope:?}"
        );
        assert_eq!(halved.tuning.scores.len(), first.tuning.scores.len());
        let per_group = if scope == TuningScope::Cell { 1 } else { 2 };
        let mut groups = std::collections::BTreeMap::<_, Vec<&Score>>::new();
        for s in &first.tuning.scores {
            groups
                .entry((s.learner.clone(), s.norm.clone(), s.cell))
                .or_default()
                .push(s);
        }
        let mut finalists_seen = 0;
        for (group, mut values) in groups {
            values.sort_by(|a, b| a.score.total_cmp(&b.score).then(a.beta.total_cmp(&b.beta)));
            for (rank, s) in values.iter().enumerate() {
                let mine = find(&halved.tuning.scores, s);
                if rank < 2 {
                    // A finalist: scored exactly as the full tuning scores it.
                    let all = find(&full.tuning.scores, s);
                    assert_eq!(mine.score, all.score, "{group:?} beta {}", s.beta);
                    assert_eq!(mine.environments, 3 * per_group);
                    finalists_seen += 1;
                } else {
                    // Left out: its first-environment score, said to be one.
                    assert_eq!(mine.score, s.score, "{group:?} beta {}", s.beta);
                    assert_eq!(mine.environments, per_group);
                }
            }
            // The choice: the best finalist over every environment.
            let best = values[..2]
                .iter()
                .map(|s| find(&full.tuning.scores, s))
                .min_by(|a, b| a.score.total_cmp(&b.score).then(a.beta.total_cmp(&b.beta)))
                .unwrap();
            let chosen = match best.cell {
                Some(c) => &halved.tuning.per_cell[&amend_sim::sweep::cell_key(c)],
                None => &halved.tuning.chosen,
            };
            assert_eq!(chosen[&group.0][&group.1], best.beta, "{scope:?} {group:?}");
        }
        assert_eq!(
            finalists_seen,
            if scope == TuningScope::Cell { 12 } else { 6 }
        );
        // Finalists at least the grid's size: every value on every environment.
        assert_eq!(tuned(3, 7).tuning, full.tuning);
    }
}

/// `adaptive` runs beside the fixed norms: its rows carry a belief over exactly those norms
/// (summing to 1, its mode the most probable), the fixed norms' rows none; it is tuned like a
/// norm, and `passive-aggressive` is not tuned at all (beta 1 in every row).
#[test]
fn the_adaptive_interpretation_and_the_untuned_learner_run_in_a_sweep() {
    let world = ToyWorld { n: 9 };
    let text = r#"
        seed = 5
        waypoints = 9
        iterations = 4
        environments = 2
        types = [2]
        instances = [1]
        norms = ["euclidean", "velocity", "adaptive"]
        learners = ["gradient", "passive-aggressive"]
        [tuning]
        beta_min = 0.1
        beta_max = 1.0
        beta_count = 2
        [planner]
        restarts = 2
        [study]
        enabled = false
    "#;
    let config = ExperimentConfig::from_toml_str(text, "adaptive.toml").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let summary = whole_run(&world, &config, dir.path()).unwrap();
    assert_eq!(summary.tuning.chosen["gradient"].len(), 3);
    assert!(!summary.tuning.chosen.contains_key("passive-aggressive"));
    let rows = load_rows(dir.path()).unwrap();
    assert_eq!(rows.len(), 2 * 3 * 2 * 5);
    for r in &rows {
        if r.learner == "passive-aggressive" {
            assert_eq!(r.beta, 1.0, "{r:?}");
        }
        let adaptive_after_a_correction = r.norm == "adaptive" && r.iteration > 0;
        assert_eq!(r.belief.is_some(), adaptive_after_a_correction, "{r:?}");
        assert_eq!(
            r.belief_mode.is_some(),
            adaptive_after_a_correction,
            "{r:?}"
        );
        if let Some(belief) = &r.belief {
            let pairs: Vec<(&str, f64)> = belief
                .split(' ')
                .map(|p| {
                    let (norm, value) = p.split_once('=').unwrap();
                    (norm, value.parse().unwrap())
                })
                .collect();
            let names: Vec<&str> = pairs.iter().map(|p| p.0).collect();
            assert_eq!(names, ["euclidean", "velocity"], "{r:?}");
            let total: f64 = pairs.iter().map(|p| p.1).sum();
            assert!((total - 1.0).abs() < 1e-5, "{r:?}");
            let top = pairs
                .iter()
                .fold(pairs[0], |a, b| if b.1 > a.1 { *b } else { a });
            assert_eq!(r.belief_mode.as_deref(), Some(top.0), "{r:?}");
        }
    }
    // The first correction carries no evidence of shape: a uniform belief.
    let first = rows
        .iter()
        .find(|r| r.norm == "adaptive" && r.iteration == 1)
        .unwrap();
    assert_eq!(
        first.belief.as_deref(),
        Some("euclidean=0.500000 velocity=0.500000")
    );
}
