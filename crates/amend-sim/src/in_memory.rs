//! A whole study in memory: tune, run every learning run, and return the rows as a finished
//! `results.csv` holds them (sorted by run and iteration), without a results directory. For
//! callers that want the results as data rather than files (the Python bindings).

use std::collections::HashSet;
use std::sync::Mutex;

use crate::config::ExperimentConfig;
use crate::error::SimError;
use crate::results::{ResultRow, sort_rows};
use crate::sweep::{Progress, Stats, Tuning, World, evaluate, evaluation_jobs, tune};

/// What [`run_in_memory`] returns.
#[derive(Debug, Clone)]
pub struct Collected {
    /// beta per (learner, norm), and the scores behind the choice.
    pub tuning: Tuning,
    /// Every row of every run, in the order of a finished `results.csv`.
    pub rows: Vec<ResultRow>,
    /// Time and plans of tuning.
    pub tuning_stats: Stats,
    /// Time and plans of the learning runs.
    pub evaluation_stats: Stats,
}

/// Runs `config`'s whole study (tuning, then every learning run, in parallel on rayon's
/// current pool) and returns its rows: the same rows, in the same order, as the `results.csv`
/// that [`crate::experiment::run_experiment`] writes for the whole sweep, with no file written.
pub fn run_in_memory<W: World>(
    world: &W,
    config: &ExperimentConfig,
    progress: &dyn Progress,
) -> Result<Collected, SimError> {
    let scene_names: Vec<String> = if config.study.enabled {
        world.study()?.into_iter().map(|s| s.name).collect()
    } else {
        Vec::new()
    };
    let jobs = evaluation_jobs(config, &scene_names);
    let (tuning, tuning_stats) = tune(world, config, progress)?;
    let rows = Mutex::new(Vec::new());
    let sink = |run: &[ResultRow]| {
        rows.lock().expect("not poisoned").extend_from_slice(run);
        Ok(())
    };
    let evaluation_stats = evaluate(
        world,
        config,
        &tuning,
        &jobs,
        &HashSet::new(),
        &sink,
        progress,
    )?;
    let mut rows = rows.into_inner().expect("not poisoned");
    sort_rows(&mut rows);
    Ok(Collected {
        tuning,
        rows,
        tuning_stats,
        evaluation_stats,
    })
}
