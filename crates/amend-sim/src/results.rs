//! Result files: one CSV row per (run, iteration), written as runs finish, read back to resume
//! or to draw figures, merged across shards.
//!
//! A run (a "unit") is one learning run: an experiment, a scene or (types, instances) cell, an
//! environment or participant, a norm and a user model. Its N + 1 rows are written in one
//! piece and flushed, so a killed sweep leaves only whole runs, except perhaps a torn last
//! line, which resuming drops (with the unfinished run it belonged to).

use std::collections::{BTreeMap, HashSet};
use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::runner::IterationRecord;

/// The results file's name inside a results directory.
pub const RESULTS_CSV: &str = "results.csv";
/// The config copy's name inside a results directory.
pub const CONFIG_TOML: &str = "config.toml";

/// One iteration of one learning run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// "sim" (random environments) or "study" (the user-study analogue).
    pub experiment: String,
    /// The scene: "random" for the random environments, else the study scene's name.
    pub scene: String,
    /// Object types K the robot learns (0 in the study).
    pub types: usize,
    /// Instances M per type (0 in the study).
    pub instances: usize,
    /// Hidden object types H: in the true cost, without a feature of the robot's.
    pub hidden: usize,
    /// The environment within its cell, or the simulated participant.
    pub environment: usize,
    /// The norm.
    pub norm: String,
    /// The learner.
    pub learner: String,
    /// The learning rate used.
    pub beta: f64,
    /// The user model.
    pub user: String,
    /// The iteration i (0 = before any correction).
    pub iteration: usize,
    /// The paper's normalised cost of the plan xi_i.
    pub normalized_cost: f64,
    /// Its true cost.
    pub true_cost: f64,
    /// Cosine distance between w_i and w* (over the learned features).
    pub weight_error: f64,
    /// Cumulative normalised cost of the plans so far.
    pub regret: f64,
    /// The corrected waypoint (empty at iteration 0).
    pub corrected_index: Option<usize>,
    /// Whether the planner succeeded.
    pub plan_success: bool,
    /// The planner's status, by its stable name (`converged`, `iteration-limit`, ...).
    pub plan_status: String,
    /// w_i, space-separated.
    pub weights: String,
    /// The confidence learner's confidence in the correction that led here (else empty).
    pub confidence: Option<f64>,
    /// The feature the one-feature learner updated for it (else empty).
    pub updated_feature: Option<usize>,
    /// The Kalman learner's standard deviation of each weight, space-separated (else empty).
    pub weight_sd: Option<String>,
    /// cos(phi(xibar) - phi(xi), phi(xi*) - phi(xi)) of the correction that led here.
    pub update_alignment: Option<f64>,
    /// ||xibar - xi*|| / ||xi - xi*|| of the correction that led here.
    pub interpretation_error: Option<f64>,
    /// The adaptive interpretation's most probable norm after the correction that led here
    /// (else empty).
    #[serde(default)]
    pub belief_mode: Option<String>,
    /// Its belief then, `norm=probability` space-separated (else empty).
    #[serde(default)]
    pub belief: Option<String>,
}

fn spaced(values: &[f64]) -> String {
    values
        .iter()
        .map(|w| w.to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Identifies a learning run.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct UnitKey {
    /// See [`ResultRow::experiment`].
    pub experiment: String,
    /// See [`ResultRow::scene`].
    pub scene: String,
    /// See [`ResultRow::types`].
    pub types: usize,
    /// See [`ResultRow::instances`].
    pub instances: usize,
    /// See [`ResultRow::hidden`].
    pub hidden: usize,
    /// See [`ResultRow::environment`].
    pub environment: usize,
    /// See [`ResultRow::norm`].
    pub norm: String,
    /// See [`ResultRow::learner`].
    pub learner: String,
    /// See [`ResultRow::user`].
    pub user: String,
}

impl ResultRow {
    /// The row of iteration `record` of the run `key`, learned at rate `beta`.
    pub fn new(key: &UnitKey, beta: f64, record: &IterationRecord) -> Self {
        ResultRow {
            experiment: key.experiment.clone(),
            scene: key.scene.clone(),
            types: key.types,
            instances: key.instances,
            hidden: key.hidden,
            environment: key.environment,
            norm: key.norm.clone(),
            learner: key.learner.clone(),
            beta,
            user: key.user.clone(),
            iteration: record.iteration,
            normalized_cost: record.normalized_cost,
            true_cost: record.true_cost,
            weight_error: record.weight_error,
            regret: record.regret,
            corrected_index: record.corrected_index,
            plan_success: record.plan_status.is_success(),
            plan_status: record.plan_status.name().to_string(),
            weights: spaced(&record.weights),
            confidence: record.confidence,
            updated_feature: record.updated_feature,
            weight_sd: record.weight_sd.as_deref().map(spaced),
            update_alignment: record.update_alignment,
            interpretation_error: record.interpretation_error,
            belief_mode: record.belief_mode.clone(),
            belief: record.belief.clone(),
        }
    }

    /// The run this row belongs to.
    pub fn unit(&self) -> UnitKey {
        UnitKey {
            experiment: self.experiment.clone(),
            scene: self.scene.clone(),
            types: self.types,
            instances: self.instances,
            hidden: self.hidden,
            environment: self.environment,
            norm: self.norm.clone(),
            learner: self.learner.clone(),
            user: self.user.clone(),
        }
    }
}

/// Reads a results CSV; errors name the line. A last line without its newline (a torn write)
/// is dropped; `torn` says whether that happened.
pub fn read_rows(path: &Path) -> Result<(Vec<ResultRow>, bool), SimError> {
    let mut text = String::new();
    File::open(path)
        .and_then(|mut f| f.read_to_string(&mut text))
        .map_err(|e| SimError::io(path, e))?;
    let torn = !text.is_empty() && !text.ends_with('\n');
    if torn {
        let keep = text.rfind('\n').map_or(0, |i| i + 1);
        text.truncate(keep);
    }
    let mut reader = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for (k, record) in reader.deserialize::<ResultRow>().enumerate() {
        let row = record.map_err(|e| SimError::CorruptResults {
            file: path.to_path_buf(),
            line: e.position().map_or(k + 2, |p| p.line() as usize),
            message: e.to_string(),
        })?;
        rows.push(row);
    }
    Ok((rows, torn))
}

/// Keeps only the runs with all `iterations + 1` rows (iterations 0..=N, once each).
pub fn complete_runs(rows: Vec<ResultRow>, iterations: usize) -> Vec<ResultRow> {
    let mut by_unit: BTreeMap<UnitKey, Vec<ResultRow>> = BTreeMap::new();
    for row in rows {
        by_unit.entry(row.unit()).or_default().push(row);
    }
    by_unit
        .into_values()
        .filter(|rows| {
            let seen: HashSet<usize> = rows.iter().map(|r| r.iteration).collect();
            rows.len() == iterations + 1 && (0..=iterations).all(|i| seen.contains(&i))
        })
        .flatten()
        .collect()
}

/// Sorts rows by run and iteration: the order of a finished results file.
pub fn sort_rows(rows: &mut [ResultRow]) {
    rows.sort_by(|a, b| a.unit().cmp(&b.unit()).then(a.iteration.cmp(&b.iteration)));
}

/// Writes `rows` as a complete CSV at `path` (atomically: a temporary file, then a rename).
pub fn write_rows(path: &Path, rows: &[ResultRow]) -> Result<(), SimError> {
    let temporary = path.with_extension("csv.partial");
    {
        let file = File::create(&temporary).map_err(|e| SimError::io(&temporary, e))?;
        let mut writer = csv::Writer::from_writer(BufWriter::new(file));
        for row in rows {
            writer
                .serialize(row)
                .map_err(|e| SimError::io(&temporary, std::io::Error::other(e)))?;
        }
        writer.flush().map_err(|e| SimError::io(&temporary, e))?;
    }
    fs::rename(&temporary, path).map_err(|e| SimError::io(path, e))
}

/// Appends whole runs to a results CSV as they finish.
pub struct Appender {
    path: PathBuf,
    file: File,
}

impl Appender {
    /// Opens `path` for appending, writing the header if the file is new or empty.
    pub fn open(path: &Path) -> Result<Self, SimError> {
        let fresh = fs::metadata(path).map_or(true, |m| m.len() == 0);
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| SimError::io(path, e))?;
        if fresh {
            let mut header = csv::Writer::from_writer(Vec::new());
            header
                .write_record(HEADER)
                .and_then(|_| header.flush().map_err(Into::into))
                .map_err(|e| SimError::io(path, std::io::Error::other(e)))?;
            let bytes = header
                .into_inner()
                .map_err(|e| SimError::io(path, std::io::Error::other(e.to_string())))?;
            file.write_all(&bytes).map_err(|e| SimError::io(path, e))?;
        }
        Ok(Self {
            path: path.to_path_buf(),
            file,
        })
    }

    /// Appends one run's rows in a single write and flushes them to disk.
    pub fn append(&mut self, rows: &[ResultRow]) -> Result<(), SimError> {
        let mut writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        for row in rows {
            writer
                .serialize(row)
                .map_err(|e| SimError::io(&self.path, std::io::Error::other(e)))?;
        }
        let bytes = writer
            .into_inner()
            .map_err(|e| SimError::io(&self.path, std::io::Error::other(e.to_string())))?;
        self.file
            .write_all(&bytes)
            .and_then(|_| self.file.sync_data())
            .map_err(|e| SimError::io(&self.path, e))
    }
}

/// The CSV header, in field order.
pub const HEADER: [&str; 26] = [
    "experiment",
    "scene",
    "types",
    "instances",
    "hidden",
    "environment",
    "norm",
    "learner",
    "beta",
    "user",
    "iteration",
    "normalized_cost",
    "true_cost",
    "weight_error",
    "regret",
    "corrected_index",
    "plan_success",
    "plan_status",
    "weights",
    "confidence",
    "updated_feature",
    "weight_sd",
    "update_alignment",
    "interpretation_error",
    "belief_mode",
    "belief",
];

#[cfg(test)]
mod tests {
    use super::*;

    fn row(environment: usize, iteration: usize) -> ResultRow {
        ResultRow {
            experiment: "sim".into(),
            scene: "random".into(),
            types: 3,
            instances: 2,
            hidden: 0,
            environment,
            norm: "rbf:3".into(),
            learner: "gradient".into(),
            beta: 0.1,
            user: "largest".into(),
            iteration,
            normalized_cost: 0.1 + 1.0 / 3.0,
            true_cost: 1e-17,
            weight_error: 0.25,
            regret: 0.0,
            corrected_index: (iteration > 0).then_some(7),
            plan_success: true,
            plan_status: "converged".into(),
            weights: "0.5 -0.25".into(),
            confidence: None,
            updated_feature: None,
            weight_sd: None,
            update_alignment: None,
            interpretation_error: None,
            belief_mode: (iteration > 0).then(|| "velocity".into()),
            belief: (iteration > 0).then(|| "euclidean=0.250000 velocity=0.750000".into()),
        }
    }

    #[test]
    fn rows_round_trip_exactly_and_torn_lines_are_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(RESULTS_CSV);
        let mut appender = Appender::open(&path).unwrap();
        let run: Vec<ResultRow> = (0..3).map(|i| row(0, i)).collect();
        appender.append(&run).unwrap();
        let (back, torn) = read_rows(&path).unwrap();
        assert_eq!(back, run);
        assert!(!torn);

        // A second run torn by a crash mid-line.
        let mut text = fs::read_to_string(&path).unwrap();
        text.push_str("sim,random,3,2,0,1,rbf:3,gradient,0.1,largest,0,0.4");
        fs::write(&path, &text).unwrap();
        let (back, torn) = read_rows(&path).unwrap();
        assert!(torn);
        assert_eq!(complete_runs(back, 2), run);
    }

    #[test]
    fn corrupt_lines_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(RESULTS_CSV);
        let mut appender = Appender::open(&path).unwrap();
        appender.append(&[row(0, 0), row(0, 1)]).unwrap();
        let mut text = fs::read_to_string(&path).unwrap();
        text.push_str(
            "sim,random,three,2,0,1,rbf:3,gradient,0.1,largest,0,0.4,1,0,0,,true,ok,,,,,,,,\n",
        );
        fs::write(&path, &text).unwrap();
        let err = read_rows(&path).unwrap_err().to_string();
        assert!(err.contains("line 4"), "{err}");
        assert!(
            err.contains("types") || err.contains("invalid digit"),
            "{err}"
        );
    }

    #[test]
    fn incomplete_runs_are_not_counted() {
        let mut rows: Vec<ResultRow> = (0..3).map(|i| row(0, i)).collect();
        rows.push(row(1, 0));
        rows.push(row(1, 1));
        let complete = complete_runs(rows, 2);
        assert_eq!(complete.len(), 3);
        assert!(complete.iter().all(|r| r.environment == 0));
    }
}
