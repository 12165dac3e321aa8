//! `amend.extrapolate`, `amend.extrapolate_many`, `amend.propagation`.

use amend_core::{Correction, Goal, Norm, Trajectory};
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;

use crate::convert::{AmendError, guarded, trajectory, trajectory_array, vector_array};
use crate::corrections::corrections as corrections_of;
use crate::norm::{norm_arg, norm_ref};

/// Above this many values of xi times corrections, extrapolation releases the GIL (below, the
/// release costs more than it lets other threads gain).
const DETACH_ABOVE: usize = 4096;

fn goal(free_goal: bool) -> Goal {
    if free_goal { Goal::Free } else { Goal::Fixed }
}

/// A refused correction of the goal, with how these functions leave it free.
fn free_goal_hint(error: amend_core::Error) -> String {
    match error {
        amend_core::Error::CorrectionAtGoal { .. } => {
            format!("{error}, or leave the goal free (free_goal=True)")
        }
        other => other.to_string(),
    }
}

fn run(xi: &Trajectory, c: &[Correction], norm: &Norm, goal: Goal) -> PyResult<Trajectory> {
    guarded(|| amend_core::extrapolate(xi, c, norm, goal).map_err(free_goal_hint))
}

/// The trajectory the person intended: xi (n x D) corrected at the given waypoints, the
/// correction spread under `norm`.
#[pyfunction]
#[pyo3(signature = (xi, corrections, norm = None, free_goal = false))]
pub fn extrapolate<'py>(
    py: Python<'py>,
    xi: &Bound<'py, PyAny>,
    corrections: &Bound<'py, PyAny>,
    norm: Option<&Bound<'py, PyAny>>,
    free_goal: bool,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let xi = trajectory(xi, "xi")?;
    let c = corrections_of(corrections)?;
    if let Some(name) = norm.and_then(|n| n.extract::<String>().ok())
        && crate::norm::names_adaptive(&name)
    {
        // A belief from the prior, for these corrections alone: what `amend extrapolate
        // --norm adaptive` does without a history (amend.Interpreter keeps one).
        let mut interpreter = crate::interpreter::PyInterpreter::start(&name)?.inner;
        let goal = goal(free_goal);
        let xibar =
            py.detach(|| guarded(|| interpreter.interpret(&xi, &c, goal).map_err(free_goal_hint)))?;
        return Ok(trajectory_array(py, &xibar));
    }
    let norm = match norm {
        Some(n) => norm_ref(n)?,
        None => std::borrow::Cow::Owned(Norm::velocity()),
    };
    let norm: &Norm = &norm;
    let goal = goal(free_goal);
    let xibar = if xi.as_flat().len() * c.len() > DETACH_ABOVE {
        py.detach(|| run(&xi, &c, norm, goal))?
    } else {
        run(&xi, &c, norm, goal)?
    };
    Ok(trajectory_array(py, &xibar))
}

/// Several extrapolations of the same xi, one per set of corrections: an (m, n, D) array.
#[pyfunction]
#[pyo3(signature = (xi, corrections, norm = None, free_goal = false))]
pub fn extrapolate_many<'py>(
    py: Python<'py>,
    xi: &Bound<'py, PyAny>,
    corrections: &Bound<'py, PyAny>,
    norm: Option<&Bound<'py, PyAny>>,
    free_goal: bool,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let xi = trajectory(xi, "xi")?;
    let mut sets = Vec::new();
    for (k, item) in corrections
        .try_iter()
        .map_err(|_| AmendError::new_err("corrections must be a list of correction sets"))?
        .enumerate()
    {
        sets.push(
            corrections_of(&item?)
                .map_err(|e| AmendError::new_err(format!("corrections[{k}]: {}", e.value(py))))?,
        );
    }
    let norm = norm.map_or_else(|| Ok(Norm::velocity()), norm_arg)?;
    let goal = goal(free_goal);
    let (n, dof) = (xi.len(), xi.dof());
    let values = py.detach(|| {
        guarded(|| {
            let mut values = Vec::with_capacity(sets.len() * n * dof);
            for (k, c) in sets.iter().enumerate() {
                let xibar = amend_core::extrapolate(&xi, c, &norm, goal)
                    .map_err(|e| format!("corrections[{k}]: {}", free_goal_hint(e)))?;
                values.extend_from_slice(xibar.as_flat());
            }
            Ok::<_, String>(values)
        })
    })?;
    Ok(Array3::from_shape_vec((sets.len(), n, dof), values)
        .expect("m x n x D values")
        .into_pyarray(py))
}

/// How `norm` spreads a unit correction at waypoint `at` over `n` waypoints: n weights.
#[pyfunction]
#[pyo3(signature = (norm, n, at, free_goal = false))]
pub fn propagation<'py>(
    py: Python<'py>,
    norm: &Bound<'py, PyAny>,
    n: usize,
    at: usize,
    free_goal: bool,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let norm = norm_arg(norm)?;
    let weights =
        guarded(|| amend_core::propagation(&norm, n, at, goal(free_goal)).map_err(free_goal_hint))?;
    Ok(vector_array(py, weights))
}
