//! A whole study in a results directory: check or create it, tune, run what is not yet done
//! (this shard's part), write the sorted results and a summary, draw the figures; and merging
//! the directories of shards into the one a single run would have written.

use std::collections::{BTreeMap, HashSet};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use crate::config::ExperimentConfig;
use crate::error::SimError;
use crate::figures;
use crate::results::{
    Appender, CONFIG_TOML, RESULTS_CSV, ResultRow, UnitKey, complete_runs, read_rows, sort_rows,
    write_rows,
};
use crate::sweep::{Progress, Stats, Tuning, World, evaluate, evaluation_jobs, job_units, tune};

const TUNING_JSON: &str = "tuning.json";
const SHARD_JSON: &str = "shard.json";
const SUMMARY_JSON: &str = "summary.json";

/// One deterministic slice of a sweep: jobs whose index modulo `count` is `index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This slice, 0-based.
    pub index: usize,
    /// Slices in all.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N` (1-based I, as Slurm arrays count: 1/4 .. 4/4).
    pub fn parse(text: &str) -> Result<Self, String> {
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| format!("shard '{text}' is not of the form I/N (e.g. 2/8)"))?;
        let (i, n): (usize, usize) = match (i.trim().parse(), n.trim().parse()) {
            (Ok(i), Ok(n)) => (i, n),
            _ => return Err(format!("shard '{text}': I and N must be whole numbers")),
        };
        if n == 0 || i == 0 || i > n {
            return Err(format!("shard '{text}': expected 1 <= I <= N"));
        }
        Ok(Shard {
            index: i - 1,
            count: n,
        })
    }
}

/// How to treat an existing results directory.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Options {
    /// Continue an unfinished run of the same configuration.
    pub resume: bool,
    /// Discard whatever the directory holds.
    pub overwrite: bool,
    /// Take beta from this directory, written by [`tune_into`] for the same configuration,
    /// instead of tuning (so that N shards do not tune N times).
    pub tuning: Option<PathBuf>,
}

/// Tunes beta for `config` into `dir` (its config.toml and tuning.json), for shards to take
/// with [`Options::tuning`]. A directory that holds another configuration is refused unless
/// `overwrite`; one that holds this configuration's tuning already is kept as it is.
pub fn tune_into<W: World>(
    world: &W,
    config: &ExperimentConfig,
    dir: &Path,
    overwrite: bool,
    progress: &dyn Progress,
) -> Result<(Tuning, Stats), SimError> {
    fs::create_dir_all(dir).map_err(|e| SimError::io(dir, e))?;
    let config_path = dir.join(CONFIG_TOML);
    let tuning_path = dir.join(TUNING_JSON);
    if let Ok(text) = fs::read_to_string(&config_path) {
        let existing = ExperimentConfig::from_toml_str(&text, &config_path.display().to_string())?;
        if existing != *config && !overwrite {
            return Err(SimError::DifferentRun {
                dir: dir.to_path_buf(),
                what: "its config.toml differs from this configuration".into(),
            });
        }
        if existing == *config
            && let Some(t) = read_json::<Tuning>(&tuning_path)?
        {
            return Ok((t, Stats::default()));
        }
    }
    let (tuning, stats) = tune(world, config, progress)?;
    fs::write(&config_path, config_text(config)).map_err(|e| SimError::io(&config_path, e))?;
    write_json(&tuning_path, &tuning)?;
    Ok((tuning, stats))
}

/// The tuning that `dir` (written by [`tune_into`]) holds for `config`.
fn tuning_from(dir: &Path, config: &ExperimentConfig) -> Result<Tuning, SimError> {
    let config_path = dir.join(CONFIG_TOML);
    let text = fs::read_to_string(&config_path).map_err(|e| SimError::io(&config_path, e))?;
    let theirs = ExperimentConfig::from_toml_str(&text, &config_path.display().to_string())?;
    if theirs != *config {
        return Err(SimError::DifferentRun {
            dir: dir.to_path_buf(),
            what: "its tuning was made for another configuration (config.toml differs)".into(),
        });
    }
    read_json::<Tuning>(&dir.join(TUNING_JSON))?.ok_or_else(|| SimError::DifferentRun {
        dir: dir.to_path_buf(),
        what: "it has no tuning.json: run `amend sim tune` into it first".into(),
    })
}

/// What a finished run reports.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// The amend version that wrote it.
    pub amend_version: String,
    /// The configuration.
    pub config: ExperimentConfig,
    /// The slice this directory holds.
    pub shard: Shard,
    /// beta per norm, and the scores behind the choice.
    pub tuning: Tuning,
    /// Time and plans of tuning (this process; 0 when it was loaded from the directory).
    pub tuning_stats: Stats,
    /// Time and plans of the learning runs done by this process.
    pub evaluation_stats: Stats,
    /// Runs already done before this process started.
    pub resumed_runs: usize,
    /// Median normalised cost of the last plan, per (experiment, scene, types, instances, norm, user).
    pub final_medians: Vec<FinalMedian>,
    /// The figures written.
    pub figures: Vec<PathBuf>,
}

/// One line of [`Summary::final_medians`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinalMedian {
    /// "sim" or "study".
    pub experiment: String,
    /// The scene.
    pub scene: String,
    /// Object types.
    pub types: usize,
    /// Instances.
    pub instances: usize,
    /// Hidden object types.
    pub hidden: usize,
    /// The norm.
    pub norm: String,
    /// The learner.
    pub learner: String,
    /// The user model.
    pub user: String,
    /// Runs behind the median.
    pub runs: usize,
    /// The median normalised cost after the last correction.
    pub median: f64,
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<Option<T>, SimError> {
    match fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| SimError::CorruptResults {
                file: path.to_path_buf(),
                line: e.line(),
                message: e.to_string(),
            }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(SimError::io(path, e)),
    }
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), SimError> {
    let text = serde_json::to_string_pretty(value).expect("serialisable");
    fs::write(path, text + "\n").map_err(|e| SimError::io(path, e))
}

fn config_text(config: &ExperimentConfig) -> String {
    toml::to_string(config).expect("serialisable")
}

/// Prepares `dir` for `config` and `shard`; returns the runs already done.
fn prepare(
    dir: &Path,
    config: &ExperimentConfig,
    shard: Shard,
    options: &Options,
) -> Result<Vec<ResultRow>, SimError> {
    fs::create_dir_all(dir).map_err(|e| SimError::io(dir, e))?;
    let config_path = dir.join(CONFIG_TOML);
    let existing = match fs::read_to_string(&config_path) {
        Ok(text) => Some(ExperimentConfig::from_toml_str(
            &text,
            &config_path.display().to_string(),
        )?),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(SimError::io(&config_path, e)),
    };
    let existing_shard: Option<Shard> = read_json(&dir.join(SHARD_JSON))?;
    let differs = match (&existing, existing_shard) {
        (Some(c), _) if c != config => {
            Some("its config.toml differs from this configuration".to_string())
        }
        (Some(_), Some(s)) if s != shard => {
            Some(format!("it holds shard {}/{}", s.index + 1, s.count))
        }
        _ => None,
    };
    let stray = existing.is_none() && dir.join(RESULTS_CSV).exists();
    if options.overwrite {
        for f in [
            RESULTS_CSV,
            TUNING_JSON,
            SUMMARY_JSON,
            SHARD_JSON,
            CONFIG_TOML,
        ] {
            let path = dir.join(f);
            if path.exists() {
                fs::remove_file(&path).map_err(|e| SimError::io(&path, e))?;
            }
        }
    } else if let Some(what) = differs {
        return Err(SimError::DifferentRun {
            dir: dir.to_path_buf(),
            what,
        });
    } else if stray {
        return Err(SimError::DifferentRun {
            dir: dir.to_path_buf(),
            what: "it has results.csv but no config.toml".into(),
        });
    }
    fs::write(&config_path, config_text(config)).map_err(|e| SimError::io(&config_path, e))?;
    write_json(&dir.join(SHARD_JSON), &shard)?;

    let results = dir.join(RESULTS_CSV);
    if !results.exists() {
        return Ok(Vec::new());
    }
    let (rows, _torn) = read_rows(&results)?;
    let (study, sim): (Vec<ResultRow>, Vec<ResultRow>) =
        rows.into_iter().partition(|r| r.experiment == "study");
    let mut done = complete_runs(sim, config.iterations);
    done.extend(complete_runs(study, config.study.iterations));
    // Keep only whole runs, so that resuming appends after a clean file.
    sort_rows(&mut done);
    write_rows(&results, &done)?;
    Ok(done)
}

/// Runs (or resumes) `config`'s study, this `shard` of it, into `dir`.
pub fn run_experiment<W: World>(
    world: &W,
    config: &ExperimentConfig,
    dir: &Path,
    shard: Shard,
    options: Options,
    progress: &dyn Progress,
) -> Result<Summary, SimError> {
    let done_rows = prepare(dir, config, shard, &options)?;
    let scene_names: Vec<String> = if config.study.enabled {
        world.study()?.into_iter().map(|s| s.name).collect()
    } else {
        Vec::new()
    };
    let jobs: Vec<_> = evaluation_jobs(config, &scene_names)
        .into_iter()
        .enumerate()
        .filter(|(k, _)| k % shard.count == shard.index)
        .map(|(_, j)| j)
        .collect();
    let expected: HashSet<UnitKey> = jobs
        .iter()
        .flat_map(|j| job_units(j, &scene_names))
        .collect();
    let done: HashSet<UnitKey> = done_rows.iter().map(ResultRow::unit).collect();
    if let Some(foreign) = done.iter().find(|k| !expected.contains(k)) {
        return Err(SimError::DifferentRun {
            dir: dir.to_path_buf(),
            what: format!("it has a run this configuration does not contain ({foreign:?})"),
        });
    }
    if !done.is_empty() && done.len() < expected.len() && !options.resume {
        return Err(SimError::Unfinished {
            dir: dir.to_path_buf(),
            done: done.len(),
            total: expected.len(),
        });
    }

    let tuning_path = dir.join(TUNING_JSON);
    let given = options
        .tuning
        .as_deref()
        .map(|from| tuning_from(from, config))
        .transpose()?;
    let (tuning, tuning_stats) = match (read_json::<Tuning>(&tuning_path)?, given) {
        (Some(t), Some(g)) if t != g => {
            return Err(SimError::DifferentRun {
                dir: dir.to_path_buf(),
                what: "its tuning.json differs from the one given with --tuning".into(),
            });
        }
        (Some(t), _) => (t, Stats::default()),
        (None, Some(g)) => {
            write_json(&tuning_path, &g)?;
            (g, Stats::default())
        }
        (None, None) => {
            let (t, stats) = tune(world, config, progress)?;
            write_json(&tuning_path, &t)?;
            (t, stats)
        }
    };

    let results = dir.join(RESULTS_CSV);
    let appender = Mutex::new(Appender::open(&results)?);
    let sink = |rows: &[ResultRow]| appender.lock().expect("not poisoned").append(rows);
    let evaluation_stats = evaluate(world, config, &tuning, &jobs, &done, &sink, progress)?;

    let (mut rows, _) = read_rows(&results)?;
    sort_rows(&mut rows);
    write_rows(&results, &rows)?;
    let figures = if shard.count == 1 {
        draw_figures(world, &rows, dir)?
    } else {
        Vec::new()
    };
    let summary = Summary {
        amend_version: env!("CARGO_PKG_VERSION").into(),
        config: config.clone(),
        shard,
        tuning,
        tuning_stats,
        evaluation_stats,
        resumed_runs: done.len(),
        final_medians: final_medians(&rows, config),
        figures,
    };
    write_json(&dir.join(SUMMARY_JSON), &summary)?;
    Ok(summary)
}

/// Medians of the last iteration's normalised cost per condition.
fn final_medians(rows: &[ResultRow], config: &ExperimentConfig) -> Vec<FinalMedian> {
    // (experiment, scene, types, instances, hidden, norm, learner, user) -> final costs.
    type Condition = (String, String, usize, usize, usize, String, String, String);
    let mut groups: BTreeMap<Condition, Vec<f64>> = BTreeMap::new();
    for r in rows {
        let last = if r.experiment == "study" {
            config.study.iterations
        } else {
            config.iterations
        };
        if r.iteration == last {
            groups
                .entry((
                    r.experiment.clone(),
                    r.scene.clone(),
                    r.types,
                    r.instances,
                    r.hidden,
                    r.norm.clone(),
                    r.learner.clone(),
                    r.user.clone(),
                ))
                .or_default()
                .push(r.normalized_cost);
        }
    }
    groups
        .into_iter()
        .map(
            |((experiment, scene, types, instances, hidden, norm, learner, user), mut v)| {
                let median = crate::median::median(&mut v);
                FinalMedian {
                    experiment,
                    scene,
                    types,
                    instances,
                    hidden,
                    norm,
                    learner,
                    user,
                    runs: v.len(),
                    median,
                }
            },
        )
        .collect()
}

/// Draws every figure of a results directory into `dir/figures`.
pub fn draw_figures<W: World>(
    world: &W,
    rows: &[ResultRow],
    dir: &Path,
) -> Result<Vec<PathBuf>, SimError> {
    let out = dir.join("figures");
    fs::create_dir_all(&out).map_err(|e| SimError::io(&out, e))?;
    let mut written = figures::main_figure(rows, &out)?;
    written.extend(figures::study_figure(rows, &out)?);
    written.extend(figures::learners_figure(rows, &out)?);
    let mut labels: Vec<&str> = Vec::new();
    for r in rows {
        if !labels.contains(&r.norm.as_str()) {
            labels.push(&r.norm);
        }
    }
    // The propagation and example figures show fixed norms (an adaptive one has no single
    // profile: it mixes them).
    let interpretations = labels
        .iter()
        .map(|label| label.parse())
        .collect::<Result<Vec<amend_core::Interpretation>, _>>()?;
    let norms = crate::config::fixed_norms(&interpretations);
    if let Some(p) = world.propagation_curves(&norms)? {
        written.extend(figures::propagation_figure(&p.curves, p.at, &out)?);
    }
    if let Some(paths) = world.example_paths(&norms)? {
        written.extend(figures::example_figure(&paths, &out)?);
    }
    Ok(written)
}

/// Reads a results directory's rows (for `amend figures`).
pub fn load_rows(dir: &Path) -> Result<Vec<ResultRow>, SimError> {
    Ok(read_rows(&dir.join(RESULTS_CSV))?.0)
}

/// Merges the directories of every shard of one sweep into `out`, as one run would have
/// written it.
pub fn merge<W: World>(
    world: &W,
    shards: &[PathBuf],
    out: &Path,
    options: Options,
) -> Result<Summary, SimError> {
    let mut config: Option<ExperimentConfig> = None;
    let mut tuning: Option<Tuning> = None;
    let mut seen: BTreeMap<usize, PathBuf> = BTreeMap::new();
    let mut count = None;
    let mut rows = Vec::new();
    for dir in shards {
        let path = dir.join(CONFIG_TOML);
        let text = fs::read_to_string(&path).map_err(|e| SimError::io(&path, e))?;
        let c = ExperimentConfig::from_toml_str(&text, &path.display().to_string())?;
        match &config {
            None => config = Some(c),
            Some(first) if *first != c => {
                return Err(SimError::Merge(format!(
                    "{} has a different config.toml from {}",
                    dir.display(),
                    shards[0].display()
                )));
            }
            _ => {}
        }
        let shard: Shard = read_json(&dir.join(SHARD_JSON))?.ok_or_else(|| {
            SimError::Merge(format!(
                "{} has no shard.json: is it a results directory?",
                dir.display()
            ))
        })?;
        if *count.get_or_insert(shard.count) != shard.count {
            return Err(SimError::Merge(format!(
                "{} is a shard of {} slices, not {}",
                dir.display(),
                shard.count,
                count.unwrap_or(0)
            )));
        }
        if let Some(other) = seen.insert(shard.index, dir.clone()) {
            return Err(SimError::Merge(format!(
                "{} and {} are both shard {}",
                other.display(),
                dir.display(),
                shard.index + 1
            )));
        }
        let t: Tuning = read_json(&dir.join(TUNING_JSON))?.ok_or_else(|| {
            SimError::Merge(format!(
                "{} has no tuning.json: it never started",
                dir.display()
            ))
        })?;
        match &tuning {
            None => tuning = Some(t),
            Some(first) if *first != t => {
                return Err(SimError::Merge(format!(
                    "{} tuned beta differently",
                    dir.display()
                )));
            }
            _ => {}
        }
        rows.extend(read_rows(&dir.join(RESULTS_CSV))?.0);
    }
    let (config, tuning, count) = match (config, tuning, count) {
        (Some(c), Some(t), Some(n)) => (c, t, n),
        _ => return Err(SimError::Merge("no shard directories given".into())),
    };
    if let Some(missing) = (0..count).find(|i| !seen.contains_key(i)) {
        return Err(SimError::Merge(format!(
            "shard {}/{count} is missing",
            missing + 1
        )));
    }
    let scene_names: Vec<String> = if config.study.enabled {
        world.study()?.into_iter().map(|s| s.name).collect()
    } else {
        Vec::new()
    };
    let expected: HashSet<UnitKey> = evaluation_jobs(&config, &scene_names)
        .iter()
        .flat_map(|j| job_units(j, &scene_names))
        .collect();
    let (study, sim): (Vec<ResultRow>, Vec<ResultRow>) =
        rows.into_iter().partition(|r| r.experiment == "study");
    let mut rows = complete_runs(sim, config.iterations);
    rows.extend(complete_runs(study, config.study.iterations));
    let got: HashSet<UnitKey> = rows.iter().map(ResultRow::unit).collect();
    if got.len() != expected.len() || !got.is_subset(&expected) {
        return Err(SimError::Merge(format!(
            "the shards hold {} of the {} runs: finish every shard first",
            got.len(),
            expected.len()
        )));
    }
    sort_rows(&mut rows);
    prepare(out, &config, Shard::WHOLE, &options)?;
    write_rows(&out.join(RESULTS_CSV), &rows)?;
    write_json(&out.join(TUNING_JSON), &tuning)?;
    let figures = draw_figures(world, &rows, out)?;
    let summary = Summary {
        amend_version: env!("CARGO_PKG_VERSION").into(),
        config: config.clone(),
        shard: Shard::WHOLE,
        tuning,
        tuning_stats: Stats::default(),
        evaluation_stats: Stats::default(),
        resumed_runs: rows.len() / (config.iterations + 1),
        final_medians: final_medians(&rows, &config),
        figures,
    };
    write_json(&out.join(SUMMARY_JSON), &summary)?;
    Ok(summary)
}
