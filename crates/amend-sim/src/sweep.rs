//! The study as a set of independent learning runs: tuning beta per norm, then every
//! environment x norm x user, in parallel, with results appended as runs finish.

use std::collections::BTreeMap;
use std::time::Instant;

use amend_core::{InnerProduct, Norm};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::ExperimentConfig;
use crate::error::SimError;
use crate::results::{ResultRow, UnitKey};
use crate::runner::{IterationRecord, Learning, Reference, Silent, run};
use crate::seeds::derive;
use crate::task::{PlanClock, Task, Timed};
use crate::user::{SimulatedUser, UserModel};

/// Where tasks come from: random environments and the study scenes.
pub trait World: Sync {
    /// The task type.
    type Task: Task + Send;

    /// A random environment with `types` object types of `instances` boxes each, drawn from
    /// `seed`, and its true weights.
    fn random(
        &self,
        types: usize,
        instances: usize,
        seed: u64,
    ) -> Result<(Self::Task, Vec<f64>), SimError>;

    /// The study scenes.
    fn study(&self) -> Result<Vec<StudyScene<Self::Task>>, SimError>;

    /// For the propagation figure: each norm's profile of a unit correction.
    fn propagation_curves(&self, _norms: &[String]) -> Result<Option<Propagation>, SimError> {
        Ok(None)
    }

    /// For the example figure: one correction extrapolated by each norm, as tip paths.
    fn example_paths(
        &self,
        _norms: &[String],
    ) -> Result<Option<crate::figures::TipPaths>, SimError> {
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

/// One tuning score: a norm and beta, and the mean normalised cost they reached.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// "sim" (the random tuning environments) or "study" (the study scenes).
    pub experiment: String,
    /// The norm.
    pub norm: String,
    /// The learning rate.
    pub beta: f64,
    /// Mean normalised cost over iterations 1..=N and the tuning environments.
    pub score: f64,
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

/// The outcome of tuning: the chosen beta per norm and every score behind it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tuning {
    /// Norm label -> chosen beta, for the random environments.
    pub chosen: BTreeMap<String, f64>,
    /// Norm label -> chosen beta, for the study scenes.
    pub study: BTreeMap<String, f64>,
    /// Every (norm, beta) tried.
    pub scores: Vec<Score>,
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
    /// Environment (or participant) index.
    pub environment: usize,
    /// Seeds the environment.
    pub seed: u64,
    /// The runs: (norm label, user model).
    pub runs: Vec<(String, UserModel)>,
}

/// Every evaluation job of `config`, in a fixed order.
pub fn evaluation_jobs(config: &ExperimentConfig, study_scenes: &[String]) -> Vec<Job> {
    let mut jobs = Vec::new();
    let sim_runs: Vec<(String, UserModel)> = config
        .norms
        .iter()
        .flat_map(|n| config.users.iter().map(move |u| (n.clone(), *u)))
        .collect();
    for &k in &config.types {
        for &m in &config.instances {
            for e in 0..config.environments {
                jobs.push(Job {
                    experiment: "sim".into(),
                    scene: None,
                    types: k,
                    instances: m,
                    environment: e,
                    seed: derive(config.seed, "environment", &[k as u64, m as u64, e as u64]),
                    runs: sim_runs.clone(),
                });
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
                        environment: p,
                        seed: derive(config.seed, "participant", &[s as u64, p as u64]),
                        runs: config
                            .study
                            .norms
                            .iter()
                            .map(|n| (n.clone(), user))
                            .collect(),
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
        .map(|(norm, user)| UnitKey {
            experiment: job.experiment.clone(),
            scene: job
                .scene
                .map_or("random".into(), |s| study_scenes[s].clone()),
            types: job.types,
            instances: job.instances,
            environment: job.environment,
            norm: norm.clone(),
            user: user.to_string(),
        })
        .collect()
}

fn rows_of(key: &UnitKey, beta: f64, records: &[IterationRecord]) -> Vec<ResultRow> {
    records
        .iter()
        .map(|r| ResultRow {
            experiment: key.experiment.clone(),
            scene: key.scene.clone(),
            types: key.types,
            instances: key.instances,
            environment: key.environment,
            norm: key.norm.clone(),
            beta,
            user: key.user.clone(),
            iteration: r.iteration,
            normalized_cost: r.normalized_cost,
            true_cost: r.true_cost,
            weight_error: r.weight_error,
            regret: r.regret,
            corrected_index: r.corrected_index,
            plan_success: r.plan_success,
            plan_status: r.plan_status.clone(),
            weights: r
                .weights
                .iter()
                .map(|w| w.to_string())
                .collect::<Vec<_>>()
                .join(" "),
        })
        .collect()
}

/// Every (norm, beta) of the grid on one environment: the mean normalised cost over
/// iterations 1..=N.
#[allow(clippy::too_many_arguments)]
fn grid_scores<T: Task + ?Sized>(
    experiment: &str,
    task: &T,
    reference: &Reference,
    norms: &[Norm],
    betas: &[f64],
    user: SimulatedUser,
    iterations: usize,
    seed: u64,
    progress: &dyn Progress,
) -> Result<Vec<Score>, SimError> {
    let mut scores = Vec::new();
    for norm in norms {
        for &beta in betas {
            let learning = Learning {
                norm: norm.clone(),
                beta,
                user,
                iterations,
            };
            let mut rng = ChaCha8Rng::seed_from_u64(derive(seed, "noise", &[]));
            let records = run(task, reference, &learning, &mut rng, &mut Silent)?;
            let score =
                records[1..].iter().map(|r| r.normalized_cost).sum::<f64>() / iterations as f64;
            scores.push(Score {
                experiment: experiment.into(),
                norm: norm.label(),
                beta,
                score,
            });
            progress.advance();
        }
    }
    Ok(scores)
}

/// Averages scores over environments and picks, per norm, the beta with the lowest mean.
fn choose(per_env: Vec<Vec<Score>>, norms: &[Norm]) -> (BTreeMap<String, f64>, Vec<Score>) {
    let mut sums: BTreeMap<(String, String, u64), (f64, usize)> = BTreeMap::new();
    for s in per_env.into_iter().flatten() {
        let entry = sums
            .entry((s.experiment, s.norm, s.beta.to_bits()))
            .or_insert((0.0, 0));
        entry.0 += s.score;
        entry.1 += 1;
    }
    let scores: Vec<Score> = sums
        .into_iter()
        .map(|((experiment, norm, bits), (sum, count))| Score {
            experiment,
            norm,
            beta: f64::from_bits(bits),
            score: sum / count as f64,
        })
        .collect();
    let mut chosen = BTreeMap::new();
    for norm in norms {
        let label = norm.label();
        if let Some(best) = scores
            .iter()
            .filter(|s| s.norm == label)
            .min_by(|a, b| a.score.total_cmp(&b.score).then(a.beta.total_cmp(&b.beta)))
        {
            chosen.insert(label, best.beta);
        }
    }
    (chosen, scores)
}

/// Tunes beta per norm: every grid value on the tuning environments (seeds disjoint from the
/// evaluation's), keeping the one with the lowest mean normalised cost over iterations 1..=N.
/// The study scenes' features have other units than the proximity features, so the study's
/// norms are tuned apart, on the study scenes themselves with a noise-free `largest`
/// participant: a pilot, as a study's designers would run before inviting anyone.
pub fn tune<W: World>(
    world: &W,
    config: &ExperimentConfig,
    progress: &dyn Progress,
) -> Result<(Tuning, Stats), SimError> {
    let clock = Instant::now();
    let norms = config.parsed_norms()?;
    let betas = config.tuning.betas();
    let mut environments = Vec::new();
    for &k in &config.types {
        for &m in &config.instances {
            for e in 0..config.tuning.environments {
                environments.push((
                    k,
                    m,
                    derive(config.seed, "tuning", &[k as u64, m as u64, e as u64]),
                ));
            }
        }
    }
    let study = if config.study.enabled {
        world.study()?
    } else {
        Vec::new()
    };
    let study_norms: Vec<Norm> = config
        .study
        .norms
        .iter()
        .map(|s| Ok(s.parse()?))
        .collect::<Result<_, SimError>>()?;
    let total = (environments.len() * norms.len() + study.len() * study_norms.len()) * betas.len();
    progress.begin("tuning beta", total);
    let user = SimulatedUser {
        model: config.users[0],
        noise: config.noise,
    };
    let plans = PlanClock::default();
    let busy = BusyClock::default();
    let sim: Vec<Vec<Score>> = environments
        .par_iter()
        .map(|&(k, m, seed)| {
            busy.time(|| {
                let (task, truth) = world.random(k, m, seed)?;
                let task = Timed {
                    task: &task,
                    clock: &plans,
                };
                let reference = Reference::new(&task, &truth);
                grid_scores(
                    "sim",
                    &task,
                    &reference,
                    &norms,
                    &betas,
                    user,
                    config.iterations,
                    seed,
                    progress,
                )
            })
        })
        .collect::<Result<_, SimError>>()?;
    let pilot = SimulatedUser {
        model: UserModel::Largest,
        noise: 0.0,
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
                grid_scores(
                    "study",
                    &task,
                    &reference,
                    &study_norms,
                    &betas,
                    pilot,
                    config.study.iterations,
                    config.seed,
                    progress,
                )
            })
        })
        .collect::<Result<_, SimError>>()?;
    progress.end();
    let (chosen, mut scores) = choose(sim, &norms);
    let (study_chosen, study_scores) = choose(studied, &study_norms);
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
                        let (norm_label, model) = &job.runs[r];
                        let norm: Norm = norm_label.parse()?;
                        let betas = if job.scene.is_some() {
                            &tuning.study
                        } else {
                            &tuning.chosen
                        };
                        let beta = *betas.get(&norm.label()).ok_or_else(|| {
                    SimError::Task(format!(
                        "no tuned beta for norm {norm_label}: add it to `norms` so that it is tuned"
                    ))
                })?;
                        let learning = Learning {
                            norm,
                            beta,
                            user: SimulatedUser {
                                model: *model,
                                noise,
                            },
                            iterations,
                        };
                        let mut rng = ChaCha8Rng::seed_from_u64(derive(job.seed, "noise", &[]));
                        let records = run(&task, reference, &learning, &mut rng, &mut Silent)?;
                        sink(&rows_of(&keys[r], beta, &records))?;
                        progress.advance();
                    }
                    Ok::<(), SimError>(())
                };
            match job.scene {
                None => {
                    let (task, truth) = world.random(job.types, job.instances, job.seed)?;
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
