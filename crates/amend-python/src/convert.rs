//! Arrays in and out, errors out, panics kept in.

use std::fmt::Display;
use std::panic::{AssertUnwindSafe, catch_unwind};

use amend_core::Trajectory;
use numpy::ndarray::Array2;
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2, PyArrayMethods,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

pyo3::create_exception!(
    _amend,
    AmendError,
    PyValueError,
    "What amend refuses or fails at, with the message the command line prints."
);

/// An `AmendError` with `error`'s message.
pub fn amend_err(error: impl Display) -> PyErr {
    AmendError::new_err(error.to_string())
}

/// Runs `f`, turning its error into an `AmendError` with the error's message, and a panic (a
/// bug in amend: inputs are checked before they reach code that could panic) into an
/// `AmendError` saying so, instead of letting it cross into Python. Needs no GIL.
pub fn guarded<T, E: Display>(f: impl FnOnce() -> Result<T, E>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(result) => result.map_err(amend_err),
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(AmendError::new_err(format!(
                "internal error (a bug in amend, please report it): {message}"
            )))
        }
    }
}

/// The first non-finite value of `values`, as (position, value).
fn non_finite(values: &[f64]) -> Option<(usize, f64)> {
    values
        .iter()
        .copied()
        .enumerate()
        .find(|(_, v)| !v.is_finite())
}

/// Above this many values, results move their Rust buffer into NumPy instead of copying it
/// into an array NumPy allocates (below, the copy is cheaper than the owner object the move
/// creates).
const MOVE_ABOVE: usize = 4096;

/// A C-contiguous float64 array's values, copied, without the numpy crate's borrow tracking
/// (which costs more than the copy at the paper's sizes); None for anything else.
fn contiguous_f64<D: numpy::ndarray::Dimension>(
    obj: &Bound<'_, PyAny>,
) -> Option<(Vec<usize>, Vec<f64>)> {
    let array = obj.cast::<numpy::PyArray<f64, D>>().ok()?;
    if !array.is_c_contiguous() {
        return None;
    }
    // SAFETY: the GIL is held for the whole copy and no Rust borrow of this array is alive in
    // this call, so nothing amend runs writes to it meanwhile; `to_vec` reads the contiguous
    // buffer once, as NumPy's own copy would.
    let values = array.to_vec().ok()?;
    Some((array.shape().to_vec(), values))
}

/// A 2-D array-like of numbers as (rows, columns, values row after row), every value finite.
/// Lists, integer arrays and non-contiguous views convert; ragged lists, other dimensions and
/// values that are not numbers are refused, naming `what`.
pub fn matrix(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(usize, usize, Vec<f64>)> {
    if let Some((shape, values)) = contiguous_f64::<numpy::Ix2>(obj) {
        let (rows, columns) = (shape[0], shape[1]);
        return finite_matrix(rows, columns, values, what);
    }
    let array: PyArrayLike2<'_, f64, AllowTypeChange> =
        obj.extract().map_err(|e| match shape(obj) {
            Some(shape) if shape.len() != 2 => AmendError::new_err(format!(
                "{what} has shape {}, expected a 2-D array (rows x columns)",
                shape_text(&shape)
            )),
            _ => AmendError::new_err(format!(
                "{what} must be a 2-D array of numbers (rows of equal length): {}",
                short(&e, obj.py())
            )),
        })?;
    let view = array.as_array();
    let (rows, columns) = view.dim();
    let values: Vec<f64> = view.iter().copied().collect();
    finite_matrix(rows, columns, values, what)
}

/// The matrix, refused if a value is not finite.
fn finite_matrix(
    rows: usize,
    columns: usize,
    values: Vec<f64>,
    what: &str,
) -> PyResult<(usize, usize, Vec<f64>)> {
    if let Some((k, v)) = non_finite(&values) {
        let (i, j) = (k / columns.max(1), k % columns.max(1));
        return Err(AmendError::new_err(format!(
            "{what}[{i}, {j}] is {v}, expected a finite number"
        )));
    }
    Ok((rows, columns, values))
}

/// A 1-D array-like of finite numbers, naming `what` when refused.
pub fn vector(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    vector_named(obj, || what.to_string())
}

/// [`vector`], with the name made only when it is needed (for an error).
pub fn vector_named(obj: &Bound<'_, PyAny>, what: impl Fn() -> String) -> PyResult<Vec<f64>> {
    if let Some((_, values)) = contiguous_f64::<numpy::Ix1>(obj) {
        return finite_vector(values, what);
    }
    // A list or tuple of numbers, read directly (NumPy's conversion costs a microsecond).
    if (obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>())
        && let Ok(values) = obj.extract::<Vec<f64>>()
    {
        return finite_vector(values, what);
    }
    let what = what();
    let what = what.as_str();
    let array: PyArrayLike1<'_, f64, AllowTypeChange> =
        obj.extract().map_err(|e| match shape(obj) {
            Some(shape) if shape.len() != 1 => AmendError::new_err(format!(
                "{what} has shape {}, expected a 1-D array of numbers",
                shape_text(&shape)
            )),
            _ => AmendError::new_err(format!(
                "{what} must be a 1-D array of numbers: {}",
                short(&e, obj.py())
            )),
        })?;
    let values: Vec<f64> = array.as_array().iter().copied().collect();
    finite_vector(values, || what.to_string())
}

/// The values, refused if one is not finite.
fn finite_vector(values: Vec<f64>, what: impl Fn() -> String) -> PyResult<Vec<f64>> {
    if let Some((k, v)) = non_finite(&values) {
        return Err(AmendError::new_err(format!(
            "{}[{k}] is {v}, expected a finite number",
            what()
        )));
    }
    Ok(values)
}

/// An (n, D) array-like as a trajectory (n >= 3 waypoints of D >= 1 finite joint values).
pub fn trajectory(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Trajectory> {
    let (n, dof, values) = matrix(obj, what)?;
    Trajectory::from_flat(n, dof, values).map_err(|e| amend_err(format!("{what}: {e}")))
}

/// The shape NumPy gives `obj`, if it converts at all (for error messages).
fn shape(obj: &Bound<'_, PyAny>) -> Option<Vec<usize>> {
    let numpy = obj.py().import("numpy").ok()?;
    let array = numpy.call_method1("asarray", (obj,)).ok()?;
    array.getattr("shape").ok()?.extract().ok()
}

/// A shape as Python prints it: (5,), (2, 3).
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The text of a conversion error, without its Python type.
fn short(error: &PyErr, py: Python<'_>) -> String {
    error.value(py).to_string()
}

/// A trajectory as an (n, D) array.
pub fn trajectory_array<'py>(py: Python<'py>, xi: &Trajectory) -> Bound<'py, PyArray2<f64>> {
    copied_array(py, xi.len(), xi.dof(), xi.as_flat())
}

/// Row-major values as a new (rows, columns) array that NumPy allocates.
fn copied_array<'py>(
    py: Python<'py>,
    rows: usize,
    columns: usize,
    values: &[f64],
) -> Bound<'py, PyArray2<f64>> {
    assert_eq!(values.len(), rows * columns, "rows x columns values");
    // SAFETY: a new C-ordered array of exactly rows x columns elements that nothing else
    // references yet; every element is written before it is returned.
    unsafe {
        let array = PyArray2::<f64>::new(py, [rows, columns], false);
        array
            .as_slice_mut()
            .expect("a new array is contiguous")
            .copy_from_slice(values);
        array
    }
}

/// Row-major values as a (rows, columns) array.
pub fn flat_array(
    py: Python<'_>,
    rows: usize,
    columns: usize,
    values: Vec<f64>,
) -> Bound<'_, PyArray2<f64>> {
    if values.len() <= MOVE_ABOVE {
        return copied_array(py, rows, columns, &values);
    }
    Array2::from_shape_vec((rows, columns), values)
        .expect("rows x columns values")
        .into_pyarray(py)
}

/// Values as a 1-D array.
pub fn vector_array(py: Python<'_>, values: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    if values.len() <= MOVE_ABOVE {
        return PyArray1::from_slice(py, &values);
    }
    values.into_pyarray(py)
}
