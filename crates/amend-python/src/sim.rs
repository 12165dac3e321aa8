//! `amend.run_experiment`: the simulation study of an experiment config (as `amend sim` runs
//! it), its results as columns, in memory.

use std::path::PathBuf;

use amend_sim::ExperimentConfig;
use amend_sim::config::PROFILES;
use amend_sim::in_memory::{Collected, run_in_memory};
use amend_sim::results::HEADER;
use amend_sim::robot_world::RobotWorld;
use amend_sim::sweep::Quiet;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::columns::{Column, columns};
use crate::convert::{AmendError, guarded};

/// An error and its sources, one after the other.
fn chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

fn sim_err(error: amend_sim::SimError) -> PyErr {
    AmendError::new_err(chain(&error))
}

fn profile_names() -> String {
    PROFILES
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// A Python value of a config dict as a TOML value; `at` names it in errors.
fn toml_value(obj: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        let v: i64 = obj.extract().map_err(|_| {
            AmendError::new_err(format!("config {at} is {obj}, expected a 64-bit integer"))
        })?;
        return Ok(toml::Value::Integer(v));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if let Ok(text) = obj.cast::<PyString>() {
        return Ok(toml::Value::String(text.to_cow()?.into_owned()));
    }
    if let Ok(dict) = obj.cast::<PyDict>() {
        return Ok(toml::Value::Table(toml_table(dict, at)?));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (k, item) in obj.try_iter()?.enumerate() {
            items.push(toml_value(&item?, &format!("{at}[{k}]"))?);
        }
        return Ok(toml::Value::Array(items));
    }
    // NumPy scalars and other numbers.
    if let Ok(v) = obj.extract::<i64>() {
        return Ok(toml::Value::Integer(v));
    }
    if let Ok(v) = obj.extract::<f64>() {
        return Ok(toml::Value::Float(v));
    }
    Err(AmendError::new_err(format!(
        "config {at} is a value of type {}, expected a number, a string, a bool, a list or a \
         dict",
        obj.get_type().name()?
    )))
}

fn toml_table(dict: &Bound<'_, PyDict>, at: &str) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    for (k, v) in dict.iter() {
        let key: String = k
            .cast::<PyString>()
            .map_err(|_| {
                AmendError::new_err(format!(
                    "config keys must be strings, {} has the key {k}",
                    if at.is_empty() { "the config" } else { at }
                ))
            })?
            .to_cow()?
            .into_owned();
        let path = if at.is_empty() {
            key.clone()
        } else {
            format!("{at}.{key}")
        };
        table.insert(key, toml_value(&v, &path)?);
    }
    Ok(table)
}

fn from_file(path: &std::path::Path) -> PyResult<ExperimentConfig> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        AmendError::new_err(format!(
            "cannot read the experiment config {}: {e}",
            path.display()
        ))
    })?;
    ExperimentConfig::from_toml_str(&text, &path.display().to_string()).map_err(sim_err)
}

/// The experiment config of `obj`: a dict, a path, or a string: a profile's name, else a file's
/// path if one line naming a file, else TOML text if it has a newline or a `=`.
fn config_of(obj: &Bound<'_, PyAny>) -> PyResult<ExperimentConfig> {
    if let Ok(dict) = obj.cast::<PyDict>() {
        let table = toml_table(dict, "")?;
        let text = toml::to_string(&table).map_err(|e| {
            AmendError::new_err(format!("the config dict cannot be written as TOML: {e}"))
        })?;
        return ExperimentConfig::from_toml_str(&text, "the config dict").map_err(sim_err);
    }
    if let Ok(text) = obj.cast::<PyString>() {
        let text = text.to_cow()?;
        if PROFILES.iter().any(|(n, _)| *n == text.as_ref()) {
            return ExperimentConfig::profile(&text).map_err(sim_err);
        }
        let path = std::path::Path::new(text.as_ref());
        if !text.contains('\n') && path.is_file() {
            return from_file(path);
        }
        if text.contains('\n') || text.contains('=') {
            return ExperimentConfig::from_toml_str(&text, "the config text").map_err(sim_err);
        }
        return Err(AmendError::new_err(format!(
            "config '{text}' is neither a built-in profile ({}) nor a file; TOML text needs at \
             least one `key = value` line",
            profile_names()
        )));
    }
    if let Ok(path) = obj.extract::<PathBuf>() {
        return from_file(&path);
    }
    Err(AmendError::new_err(format!(
        "config must be a profile name ({}), a TOML file's path, TOML text or a dict, not a {}",
        profile_names(),
        obj.get_type().name()?
    )))
}

/// A column as a NumPy array: float64, int64, bool, or object (str, None where empty).
fn array<'py>(py: Python<'py>, column: Column) -> PyResult<Bound<'py, PyAny>> {
    Ok(match column {
        Column::Int(v) => PyArray1::from_vec(py, v).into_any(),
        Column::Float(v) => PyArray1::from_vec(py, v).into_any(),
        Column::Bool(v) => PyArray1::from_vec(py, v).into_any(),
        Column::Text(v) => {
            let objects = v
                .into_iter()
                .map(|s| s.into_pyobject(py).map(Bound::unbind))
                .collect::<Result<Vec<_>, _>>()?;
            PyArray1::<Py<PyAny>>::from_vec(py, objects).into_any()
        }
    })
}

/// Runs the simulation study of an experiment config and returns its results as columns.
#[pyfunction]
#[pyo3(signature = (config, *, seed = None, threads = None))]
pub fn run_experiment<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyAny>,
    seed: Option<u64>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut config = config_of(config)?;
    if let Some(seed) = seed {
        config.seed = seed;
    }
    if threads == Some(0) {
        return Err(AmendError::new_err("threads is 0, expected at least 1"));
    }
    let collected = py.detach(|| {
        guarded(|| -> Result<Collected, String> {
            let world = RobotWorld::new(&config).map_err(|e| chain(&e))?;
            let run = || run_in_memory(&world, &config, &Quiet).map_err(|e| chain(&e));
            match threads {
                Some(n) => rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| format!("cannot start {n} threads: {e}"))?
                    .install(run),
                None => run(),
            }
        })
    })?;
    let out = PyDict::new(py);
    let columns = columns(&collected.rows, &HEADER)
        .map_err(|e| AmendError::new_err(format!("internal error: {e}")))?;
    for (name, column) in columns {
        out.set_item(name, array(py, column)?)?;
    }
    Ok(out)
}
