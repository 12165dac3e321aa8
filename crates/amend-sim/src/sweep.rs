//! The study as a set of independent learning runs: tuning beta per norm, then every
//! environment x norm x user, in parallel, with results appended as runs finish.

use std::collections::{BTreeMap, BTreeSet};
use std::time::Instant;

use amend_core::{Interpretation, LearnerSpec, Norm};
use amend_learn::{Reference, Task};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::{ExperimentConfig, TuningCriterion, TuningScope, fixed_norms};
use crate::error::SimError;
use crate::results::{ResultRow, UnitKey};
use crate::runner::{IterationRecord, Learning, Silent, run};
use crate::seeds::derive;
use crate::task::{PlanClock, Timed};
use crate::user::{SimulatedUser, UserModel};

/// Where tasks come from: random environments and the study scenes.
pub trait World: Sync {
    /// The task type.
    type Task: Task + Send;

    /// A random environment with `types` learned object types of `instances` boxes each,
    /// plus `hidden` types the true weights include but the robot has no feature for, drawn
    /// from `seed`, and its true weights (over all `types + hidden`).
    fn random(
        &self,
        types: usize,
        instances: usize,
        hidden: usize,
        seed: u64,
    ) -> Result<(Self::Task, Vec<f64>), SimError>;

    /// The study scenes.
    fn study(&self) -> Result<Vec<StudyScene<Self::Task>>, SimError>;

    /// For the propagation figure: each norm's profile of a unit correction.
    fn propagation_curves(&self, _norms: &[Norm]) -> Result<Option<Propagation>, SimError> {
        Ok(None)
    }

    /// For the example figure: one correction extrapolated by each norm, as tip paths.
    fn example_paths(&self, _norms: &[Norm]) -> Result<Option<crate::figures::TipPaths>, SimError> {
        Ok(None)
    }
}

/// A study scene: its name, its task and the weights the simulated participants want.
pub struct StudyScene<T> {
    /// The scene's name.
    pub name: String,
    /// The task in it.
    pub task: T,
    /// The true weights w*.
    pub truth: Vec<f64>,
}

/// Each norm's propagation of a unit correction at waypoint `at`.
#[derive(Debug, Clone)]
pub struct Propagation {
    /// (norm label, profile over the waypoints).
    pub curves: Vec<(String, Vec<f64>)>,
    /// The corrected waypoint.
    pub at: usize,
}

/// One tuning score: a learner, a norm and beta, and the mean normalised cost they reached.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// "sim" (the random tuning environments) or "study" (the study scenes).
    pub experiment: String,
    /// The learner.
    pub learner: String,
    /// The norm.
    pub norm: String,
    /// The learning rate.
    pub beta: f64,
    /// The (types, instances, hidden) cell, for scores of one cell (per-cell tuning, and the
    /// per-environment scores before they are aggregated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell: Option<[usize; 3]>,
    /// Mean normalised cost over iterations 1..=N, aggregated over the tuning environments by
    /// the configured criterion.
    pub score: f64,
    /// How many tuning environments the score aggregates: all of them for a finalist of the
    /// successive halving, the cells' first ones for a value it left out.
    #[serde(default)]
    pub environments: usize,
}

/// Hears how far a phase has got (the binary draws a progress bar).
pub trait Progress: Sync {
    /// A phase with `total` runs begins.
    fn begin(&self, _phase: &str, _total: usize) {}
    /// One more run of the phase finished.
    fn advance(&self) {}
    /// The phase ended.
    fn end(&self) {}
}

/// Progress nobody watches.
pub struct Quiet;
impl Progress for Quiet {}

/// Learner label -> norm label -> the chosen beta.
pub type Chosen = BTreeMap<String, BTreeMap<String, f64>>;

/// The outcome of tuning: the chosen beta per (learner, norm) and every score behind it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tuning {
    /// The chosen betas for the random environments (with `scope = "shared"`).
    pub chosen: Chosen,
    /// The chosen betas per cell ("K M H" -> learner -> norm -> beta), with `scope = "cell"`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub per_cell: BTreeMap<String, Chosen>,
    /// The chosen betas for the study scenes.
    pub study: Chosen,
    /// Every (learner, norm, beta) tried, aggregated as chosen.
    pub scores: Vec<Score>,
}

/// The key of a cell in [`Tuning::per_cell`].
pub fn cell_key([types, instances, hidden]: [usize; 3]) -> String {
    format!("{types} {instances} {hidden}")
}

impl Tuning {
    /// The beta tuned for `learner` under `norm` for `job`: the study's, the job's cell's
    /// (per-cell tuning) or the shared one.
    /// A learner whose rate is not tuned ([`LearnerSpec::tunes_rate`]) runs at beta = 1.
    pub fn beta(
        &self,
        job: &Job,
        learner: &LearnerSpec,
        norm: &Interpretation,
    ) -> Result<f64, SimError> {
        if !learner.tunes_rate() {
            return Ok(1.0);
        }
        let chosen = if job.scene.is_some() {
            &self.study
        } else if self.per_cell.is_empty() {
            &self.chosen
        } else {
            self.per_cell
                .get(&cell_key([job.types, job.instances, job.hidden]))
                .ok_or_else(|| SimError::Untuned {
                    learner: learner.label(),
                    norm: format!(
                        "{norm} in cell {}",
                        cell_key([job.types, job.instances, job.hidden])
                    ),
                })?
        };
        chosen
            .get(&learner.label())
            .and_then(|by_norm| by_norm.get(&norm.to_string()))
            .copied()
            .ok_or_else(|| SimError::Untuned {
                learner: learner.label(),
                norm: norm.to_string(),
            })
    }
}

/// Time spent, for the summary and the benchmark.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Learning runs done.
    pub runs: usize,
    /// Plans made (optimal trajectories included; a plan from several seeds counts once).
    pub plans: usize,
    /// Wall-clock time of the phase.
    pub seconds: f64,
    /// Time spent planning, summed over threads.
    pub planning_seconds: f64,
    /// Time spent in environments (setting them up and running), summed over threads.
    pub busy_seconds: f64,
}

/// Sums time spent in environments across threads.
#[derive(Default)]
struct BusyClock(std::sync::atomic::AtomicU64);

impl BusyClock {
    fn time<R>(&self, f: impl FnOnce() -> R) -> R {
        let start = Instant::now();
        let out = f();
        self.0.fetch_add(
            start.elapsed().as_nanos() as u64,
            std::sync::atomic::Ordering::Relaxed,
        );
        out
    }
    fn seconds(&self) -> f64 {
        self.0.load(std::sync::atomic::Ordering::Relaxed) as f64 * 1e-9
    }
}

/// An environment to set up and the runs to do in it.
#[derive(Debug, Clone)]
pub struct Job {
    /// "sim" or "study".
    pub experiment: String,
    /// The study scene's index, for study jobs.
    pub scene: Option<usize>,
    /// Object types K (0 in the study).
    pub types: usize,
    /// Instances M (0 in the study).
    pub instances: usize,
    /// Hidden object types H (0 in the study).
    pub hidden: usize,
    /// Environment (or participant) index.
    pub environment: usize,
    /// Seeds the environment.
    pub seed: u64,
    /// The runs: (interpretation, learner, user model).
    pub runs: Vec<(Interpretation, LearnerSpec, UserModel)>,
    /// The candidates of a bare `adaptive`: the fixed norms of the job's list.
    pub candidates: Vec<Norm>,
}

/// Every (norm, learner, user) combination, in config order.
fn combinations(
    norms: &[Interpretation],
    learners: &[LearnerSpec],
    users: &[UserModel],
) -> Vec<(Interpretation, LearnerSpec, UserModel)> {
    let mut runs = Vec::new();
    for norm in norms {
        for learner in learners {
            for user in users {
                runs.push((norm.clone(), learner.clone(), *user));
            }
        }
    }
    runs
}

/// The seed of a random environment. Cells without hidden types keep the seeds they had
/// before hidden types existed, so the paper's study is unchanged.
fn environment_seed(base: u64, purpose: &str, k: usize, m: usize, h: usize, e: usize) -> u64 {
    let mut parts = vec![k as u64, m as u64, e as u64];
    if h > 0 {
        parts.push(h as u64);
    }
    derive(base, purpose, &parts)
}

/// Every evaluation job of `config`, in a fixed order.
pub fn evaluation_jobs(config: &ExperimentConfig, study_scenes: &[String]) -> Vec<Job> {
    let mut jobs = Vec::new();
    let sim_runs = combinations(&config.norms, &config.learners, &config.users);
    for &k in &config.types {
        for &m in &config.instances {
            for &h in &config.hidden {
                for e in 0..config.environments {
                    jobs.push(Job {
                        experiment: "sim".into(),
                        scene: None,
                        types: k,
                        instances: m,
                        hidden: h,
                        environment: e,
                        seed: environment_seed(config.seed, "environment", k, m, h, e),
                        runs: sim_runs.clone(),
                        candidates: fixed_norms(&config.norms),
                    });
                }
            }
        }
    }
    if config.study.enabled {
        for (s, _) in study_scenes.iter().enumerate() {
            for &user in &config.study.users {
                for p in 0..config.study.participants {
                    jobs.push(Job {
                        experiment: "study".into(),
                        scene: Some(s),
                        types: 0,
                        instances: 0,
                        hidden: 0,
                        environment: p,
                        seed: derive(config.seed, "participant", &[s as u64, p as u64]),
                        runs: combinations(&config.study.norms, &config.learners, &[user]),
                        candidates: fixed_norms(&config.study.norms),
                    });
                }
            }
        }
    }
    jobs
}

/// The unit keys of a job's runs.
pub fn job_units(job: &Job, study_scenes: &[String]) -> Vec<UnitKey> {
    job.runs
        .iter()
        .map(|(norm, learner, user)| UnitKey {
            experiment: job.experiment.clone(),
            scene: job
                .scene
                .map_or("random".into(), |s| study_scenes[s].clone()),
            types: job.types,
            instances: job.instances,
            hidden: job.hidden,
            environment: job.environment,
            norm: norm.to_string(),
            learner: learner.label(),
            user: user.to_string(),
        })
        .collect()
}

fn rows_of(key: &UnitKey, beta: f64, records: &[IterationRecord]) -> Vec<ResultRow> {
    records
        .iter()
        .map(|r| ResultRow::new(key, beta, r))
        .collect()
}

/// A run's score as the tuning counts it: the mean normalised cost over iterations 1..=N,
/// each clipped to [0, 1] first under `clipped-mean`.
fn run_score(records: &[IterationRecord], criterion: TuningCriterion) -> f64 {
    let clip = criterion == TuningCriterion::ClippedMean;
    let cost = |c: f64| if clip { c.clamp(0.0, 1.0) } else { c };
    let after = &records[1..];
    after.iter().map(|r| cost(r.normalized_cost)).sum::<f64>() / after.len() as f64
}

/// What every tuning run of one environment shares.
struct Grid<'a> {
    experiment: &'a str,
    combinations: &'a [(Interpretation, LearnerSpec)],
    candidates: Vec<Norm>,
    betas: &'a [f64],
    user: SimulatedUser,
    iterations: usize,
    clip: bool,
    progress: &'a dyn Progress,
}

impl Grid<'_> {
    /// Every (learner, norm, beta) of the grid on one environment: the mean normalised cost
    /// over iterations 1..=N.
    fn scores<T: Task + ?Sized>(
        &self,
        task: &T,
        reference: &Reference,
        seed: u64,
        cell: Option<[usize; 3]>,
        keep: &dyn Fn(&str, &str, f64) -> bool,
    ) -> Result<Vec<Score>, SimError> {
        let mut scores = Vec::new();
        for (norm, learner) in self.combinations {
            let (learner_label, norm_label) = (learner.label(), norm.to_string());
            for &beta in self.betas {
                if !keep(&learner_label, &norm_label, beta) {
                    continue;
                }
                let learning = Learning {
                    norm: norm.clone(),
                    candidates: self.candidates.clone(),
                    learner: learner.clone(),
                    beta,
                    user: self.user,
                    iterations: self.iterations,
                };
                let mut rng = ChaCha8Rng::seed_from_u64(derive(seed, "noise", &[]));
                let records = run(task, reference, &learning, &mut rng, &mut Silent)?;
                let cost = |c: f64| if self.clip { c.clamp(0.0, 1.0) } else { c };
                let score = records[1..]
                    .iter()
                    .map(|r| cost(r.normalized_cost))
                    .sum::<f64>()
                    / self.iterations as f64;
                scores.push(Score {
                    experiment: self.experiment.into(),
                    learner: learner_label.clone(),
                    norm: norm_label.clone(),
                    beta,
                    cell,
                    score,
                    environments: 1,
                });
                self.progress.advance();
            }
        }
        Ok(scores)
    }
}

/// Aggregates per-environment scores by `criterion` (within each cell if `by_cell`) and
/// picks, per (learner, norm[, cell]), the beta with the lowest score, the smaller beta on a
/// tie. Returns the shared choice (empty when by cell), the per-cell choice (empty when
/// shared) and the aggregated scores.
fn choose(
    per_env: Vec<Vec<Score>>,
    by_cell: bool,
    criterion: TuningCriterion,
) -> (Chosen, BTreeMap<String, Chosen>, Vec<Score>) {
    type Key = (String, String, String, Option<[usize; 3]>, u64);
    let mut groups: BTreeMap<Key, Vec<f64>> = BTreeMap::new();
    for s in per_env.into_iter().flatten() {
        let cell = if by_cell { s.cell } else { None };
        groups
            .entry((s.experiment, s.learner, s.norm, cell, s.beta.to_bits()))
            .or_default()
            .push(s.score);
    }
    let scores: Vec<Score> = groups
        .into_iter()
        .map(|((experiment, learner, norm, cell, bits), mut v)| Score {
            experiment,
            learner,
            norm,
            beta: f64::from_bits(bits),
            cell,
            environments: v.len(),
            score: match criterion {
                TuningCriterion::Mean | TuningCriterion::ClippedMean => {
                    v.iter().sum::<f64>() / v.len() as f64
                }
                TuningCriterion::Median => crate::median::median(&mut v),
            },
        })
        .collect();
    let mut best: BTreeMap<(Option<[usize; 3]>, String, String), &Score> = BTreeMap::new();
    for s in &scores {
        let key = (s.cell, s.learner.clone(), s.norm.clone());
        let better = best.get(&key).is_none_or(|b| {
            s.score
                .total_cmp(&b.score)
                .then(s.beta.total_cmp(&b.beta))
                .is_lt()
        });
        if better {
            best.insert(key, s);
        }
    }
    let (mut chosen, mut per_cell) = (Chosen::new(), BTreeMap::<String, Chosen>::new());
    for ((cell, learner, norm), s) in best {
        let target = match cell {
            Some(c) => per_cell.entry(cell_key(c)).or_default(),
            None => &mut chosen,
        };
        target.entry(learner).or_default().insert(norm, s.beta);
    }
    (chosen, per_cell, scores)
}

/// What one beta is tuned for: learner, norm and, with `scope = "cell"`, the cell.
type Tuned = (String, String, Option<[usize; 3]>);

/// A value of the grid for one [`Tuned`]: learner, norm, cell and beta's bits.
type Finalist = (String, String, Option<[usize; 3]>, u64);

fn finalist_of(s: &Score, by_cell: bool) -> Finalist {
    let cell = if by_cell { s.cell } else { None };
    (s.learner.clone(), s.norm.clone(), cell, s.beta.to_bits())
}

/// Splits the aggregated first-environment scores into the `count` best values per (learner,
/// norm[, cell]) (by score, the smaller beta on a tie, as [`choose`] ranks) and the scores of
/// the others.
fn finalists(first: Vec<Score>, count: usize) -> (BTreeSet<Finalist>, Vec<Score>) {
    let mut groups: BTreeMap<Tuned, Vec<Score>> = BTreeMap::new();
    for s in first {
        groups
            .entry((s.learner.clone(), s.norm.clone(), s.cell))
            .or_default()
            .push(s);
    }
    let (mut kept, mut out) = (BTreeSet::new(), Vec::new());
    for (_, mut group) in groups {
        group.sort_by(|a, b| a.score.total_cmp(&b.score).then(a.beta.total_cmp(&b.beta)));
        for (rank, s) in group.into_iter().enumerate() {
            if rank < count {
                kept.insert((s.learner, s.norm, s.cell, s.beta.to_bits()));
            } else {
                out.push(s);
            }
        }
    }
    (kept, out)
}

/// The (interpretation, learner) pairs whose rate is tuned.
fn norm_learner_pairs(
    norms: &[Interpretation],
    learners: &[LearnerSpec],
) -> Vec<(Interpretation, LearnerSpec)> {
    norms
        .iter()
        .flat_map(|n| {
            learners
                .iter()
                .filter(|l| l.tunes_rate())
                .map(move |l| (n.clone(), l.clone()))
        })
        .collect()
}

/// Tunes beta per (learner, norm): every grid value on the tuning environments (seeds
/// disjoint from the evaluation's), keeping the one with the lowest mean normalised cost over
/// iterations 1..=N. With fewer `finalists` than grid values, by successive halving: every
/// value on each cell's first environment, the finalists alone on the others. The study
/// scenes' features have other units than the proximity features, so the study's are tuned
/// apart, on the study scenes themselves with a noise-free `largest` participant: a pilot, as
/// a study's designers would run before inviting anyone.
pub fn tune<W: World>(
    world: &W,
    config: &ExperimentConfig,
    progress: &dyn Progress,
) -> Result<(Tuning, Stats), SimError> {
    let clock = Instant::now();
    let betas = config.tuning.betas();
    // (types, instances, hidden, index within the cell, seed) of every tuning environment.
    let mut environments = Vec::new();
    // The oracle tunes each run on its own environment, during the evaluation.
    let oracle = config.tuning.scope == TuningScope::Environment;
    for &k in config.types.iter().filter(|_| !oracle) {
        for &m in &config.instances {
            for &h in &config.hidden {
                for e in 0..config.tuning.environments {
                    environments.push((
                        k,
                        m,
                        h,
                        e,
                        environment_seed(config.seed, "tuning", k, m, h, e),
                    ));
                }
            }
        }
    }
    let study = if config.study.enabled {
        world.study()?
    } else {
        Vec::new()
    };
    let sim_pairs = norm_learner_pairs(&config.norms, &config.learners);
    let study_pairs = norm_learner_pairs(&config.study.norms, &config.learners);
    let firsts = environments.iter().filter(|env| env.3 == 0).count();
    let rest = environments.len() - firsts;
    // Successive halving only when it leaves a value out.
    let racing = rest > 0 && config.tuning.finalists < betas.len();
    let per_rest = if racing {
        config.tuning.finalists
    } else {
        betas.len()
    };
    let total = (firsts * betas.len() + rest * per_rest) * sim_pairs.len()
        + study.len() * study_pairs.len() * betas.len();
    progress.begin("tuning beta", total);
    let plans = PlanClock::default();
    let busy = BusyClock::default();
    let sim_grid = Grid {
        experiment: "sim",
        combinations: &sim_pairs,
        candidates: fixed_norms(&config.norms),
        betas: &betas,
        user: SimulatedUser {
            model: config.users[0],
            noise: config.noise,
        },
        iterations: config.iterations,
        clip: config.tuning.criterion == TuningCriterion::ClippedMean,
        progress,
    };
    // Scores every value that `keep` admits (learner, norm, cell, beta) on the first or the
    // later environments of each cell, each with its index in `environments`.
    let by_cell = config.tuning.scope == TuningScope::Cell;
    let stage = |first: bool, keep: &(dyn Fn(&Finalist) -> bool + Sync)| {
        environments
            .par_iter()
            .enumerate()
            .filter(|(_, env)| (env.3 == 0) == first)
            .map(|(i, &(k, m, h, _, seed))| {
                busy.time(|| {
                    let (task, truth) = world.random(k, m, h, seed)?;
                    let task = Timed {
                        task: &task,
                        clock: &plans,
                    };
                    let reference = Reference::new(&task, &truth);
                    let cell = by_cell.then_some([k, m, h]);
                    let admit = |learner: &str, norm: &str, beta: f64| {
                        keep(&(learner.into(), norm.into(), cell, beta.to_bits()))
                    };
                    let scores =
                        sim_grid.scores(&task, &reference, seed, Some([k, m, h]), &admit)?;
                    Ok((i, scores))
                })
            })
            .collect::<Result<Vec<_>, SimError>>()
    };
    let mut sim = stage(true, &|_| true)?;
    let criterion = config.tuning.criterion;
    let mut left_out = Vec::new();
    if rest > 0 {
        let finalists = if racing {
            let (_, _, first_scores) = choose(
                sim.iter().map(|(_, s)| s.clone()).collect(),
                by_cell,
                criterion,
            );
            let (kept, out) = finalists(first_scores, config.tuning.finalists);
            left_out = out;
            Some(kept)
        } else {
            None
        };
        let admit = |f: &Finalist| finalists.as_ref().is_none_or(|kept| kept.contains(f));
        if let Some(kept) = &finalists {
            for (_, scores) in &mut sim {
                scores.retain(|s| kept.contains(&finalist_of(s, by_cell)));
            }
        }
        sim.extend(stage(false, &admit)?);
        // Back in the environments' order, so that a mean sums as it always has.
        sim.sort_by_key(|&(i, _)| i);
    }
    let sim: Vec<Vec<Score>> = sim.into_iter().map(|(_, s)| s).collect();
    let study_grid = Grid {
        experiment: "study",
        combinations: &study_pairs,
        candidates: fixed_norms(&config.study.norms),
        betas: &betas,
        user: SimulatedUser {
            model: UserModel::Largest,
            noise: 0.0,
        },
        iterations: config.study.iterations,
        clip: config.tuning.criterion == TuningCriterion::ClippedMean,
        progress,
    };
    let studied: Vec<Vec<Score>> = study
        .par_iter()
        .map(|scene| {
            busy.time(|| {
                let task = Timed {
                    task: &scene.task,
                    clock: &plans,
                };
                let reference = Reference::new(&task, &scene.truth);
                study_grid.scores(&task, &reference, config.seed, None, &|_, _, _| true)
            })
        })
        .collect::<Result<_, SimError>>()?;
    progress.end();
    let (chosen, per_cell, mut scores) = choose(sim, by_cell, criterion);
    // The values the halving left out keep their first-environment scores, for the record.
    scores.extend(left_out);
    scores.sort_by(|a, b| {
        (&a.experiment, &a.learner, &a.norm, a.cell, a.beta.to_bits()).cmp(&(
            &b.experiment,
            &b.learner,
            &b.norm,
            b.cell,
            b.beta.to_bits(),
        ))
    });
    let (study_chosen, _, study_scores) = choose(studied, false, criterion);
    scores.extend(study_scores);
    let stats = Stats {
        runs: total,
        plans: plans.plans(),
        seconds: clock.elapsed().as_secs_f64(),
        planning_seconds: plans.seconds(),
        busy_seconds: busy.seconds(),
    };
    Ok((
        Tuning {
            chosen,
            per_cell,
            study: study_chosen,
            scores,
        },
        stats,
    ))
}

/// Runs `jobs` (skipping runs in `done`), handing each finished run's rows to `sink`.
pub fn evaluate<W: World>(
    world: &W,
    config: &ExperimentConfig,
    tuning: &Tuning,
    jobs: &[Job],
    done: &std::collections::HashSet<UnitKey>,
    sink: &(dyn Fn(&[ResultRow]) -> Result<(), SimError> + Sync + '_),
    progress: &dyn Progress,
) -> Result<Stats, SimError> {
    let clock = Instant::now();
    let study = if config.study.enabled {
        world.study()?
    } else {
        Vec::new()
    };
    let scene_names: Vec<String> = study.iter().map(|s| s.name.clone()).collect();
    let plans = PlanClock::default();
    let busy = BusyClock::default();
    let study_references: Vec<Reference> = study
        .iter()
        .map(|s| {
            busy.time(|| {
                Reference::new(
                    &Timed {
                        task: &s.task,
                        clock: &plans,
                    },
                    &s.truth,
                )
            })
        })
        .collect();
    let todo: Vec<(&Job, Vec<usize>)> = jobs
        .iter()
        .map(|job| {
            let keys = job_units(job, &scene_names);
            let pending = (0..job.runs.len())
                .filter(|&r| !done.contains(&keys[r]))
                .collect();
            (job, pending)
        })
        .filter(|(_, pending): &(&Job, Vec<usize>)| !pending.is_empty())
        .collect();
    let total: usize = todo.iter().map(|(_, p)| p.len()).sum();
    progress.begin("learning runs", total);
    let outcome: Result<(), SimError> = todo.par_iter().try_for_each(|(job, pending)| {
        busy.time(|| {
            let keys = job_units(job, &scene_names);
            let run_pending =
                |task: &W::Task, reference: &Reference, noise: f64, iterations: usize| {
                    let task = Timed {
                        task,
                        clock: &plans,
                    };
                    for &r in pending {
                        let (norm, learner, model) = &job.runs[r];
                        let oracle = config.tuning.scope == TuningScope::Environment
                            && job.scene.is_none()
                            && learner.tunes_rate();
                        let betas = if oracle {
                            config.tuning.betas()
                        } else {
                            vec![tuning.beta(job, learner, norm)?]
                        };
                        // Every beta with the same noise; the oracle keeps the lowest score.
                        let mut best: Option<(f64, f64, Vec<IterationRecord>)> = None;
                        for beta in betas {
                            let learning = Learning {
                                norm: norm.clone(),
                                candidates: job.candidates.clone(),
                                learner: learner.clone(),
                                beta,
                                user: SimulatedUser {
                                    model: *model,
                                    noise,
                                },
                                iterations,
                            };
                            let mut rng = ChaCha8Rng::seed_from_u64(derive(job.seed, "noise", &[]));
                            let records = run(&task, reference, &learning, &mut rng, &mut Silent)?;
                            let score = run_score(&records, config.tuning.criterion);
                            if best.as_ref().is_none_or(|b| score < b.0) {
                                best = Some((score, beta, records));
                            }
                        }
                        let (_, beta, records) = best.expect("at least one beta");
                        sink(&rows_of(&keys[r], beta, &records))?;
                        progress.advance();
                    }
                    Ok::<(), SimError>(())
                };
            match job.scene {
                None => {
                    let (task, truth) =
                        world.random(job.types, job.instances, job.hidden, job.seed)?;
                    let reference = Reference::new(
                        &Timed {
                            task: &task,
                            clock: &plans,
                        },
                        &truth,
                    );
                    run_pending(&task, &reference, config.noise, config.iterations)
                }
                Some(s) => run_pending(
                    &study[s].task,
                    &study_references[s],
                    config.study.noise,
                    config.study.iterations,
                ),
            }
        })
    });
    progress.end();
    outcome?;
    Ok(Stats {
        runs: total,
        plans: plans.plans(),
        seconds: clock.elapsed().as_secs_f64(),
        planning_seconds: plans.seconds(),
        busy_seconds: busy.seconds(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn score(beta: f64, cell: [usize; 3], value: f64) -> Score {
        Score {
            experiment: "sim".into(),
            learner: "gradient".into(),
            norm: "velocity".into(),
            beta,
            cell: Some(cell),
            score: value,
            environments: 1,
        }
    }

    /// One diverging environment decides the mean but not the median; per cell, each cell
    /// gets its own choice.
    #[test]
    fn the_criterion_and_the_scope_decide_the_choice() {
        let per_env = vec![
            vec![score(1.0, [1, 1, 0], 0.1), score(2.0, [1, 1, 0], 0.5)],
            vec![score(1.0, [1, 1, 0], 0.1), score(2.0, [1, 1, 0], 0.5)],
            vec![score(1.0, [3, 1, 0], 10.0), score(2.0, [3, 1, 0], 0.5)],
        ];
        let (mean, _, _) = choose(per_env.clone(), false, TuningCriterion::Mean);
        assert_eq!(mean["gradient"]["velocity"], 2.0, "mean 3.4 against 0.5");
        let (median, _, scores) = choose(per_env.clone(), false, TuningCriterion::Median);
        assert_eq!(
            median["gradient"]["velocity"], 1.0,
            "median 0.1 against 0.5"
        );
        assert!(scores.iter().all(|s| s.cell.is_none()));
        let (shared, per_cell, _) = choose(per_env, true, TuningCriterion::Mean);
        assert!(shared.is_empty());
        assert_eq!(per_cell["1 1 0"]["gradient"]["velocity"], 1.0);
        assert_eq!(per_cell["3 1 0"]["gradient"]["velocity"], 2.0);
    }
}
