//! `amend.Norm`, and norms given as strings.

use std::borrow::Cow;
use std::sync::Mutex;

use amend_core::{CustomKernel, CustomMetric, Norm};
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::convert::{AmendError, amend_err, matrix};

/// An inner product on trajectories: the A of min ||xibar - xi||_A^2.
#[pyclass(module = "amend._amend", name = "Norm", frozen, eq)]
#[derive(Debug, Clone, PartialEq)]
pub struct PyNorm {
    pub(crate) inner: Norm,
}

/// A square array-like as rows.
fn rows(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Vec<f64>>> {
    let (n, m, values) = matrix(obj, what)?;
    if n != m {
        return Err(AmendError::new_err(format!(
            "{what} is {n} x {m}, expected a square n x n matrix"
        )));
    }
    Ok(values.chunks(m.max(1)).map(<[f64]>::to_vec).collect())
}

#[pymethods]
impl PyNorm {
    /// A norm by name: euclidean, velocity, acceleration, jerk, rbf:SIGMA, rbf:PERCENT%.
    #[new]
    fn new(name: &str) -> PyResult<Self> {
        parse(name).map(|inner| Self { inner })
    }

    /// A = I.
    #[staticmethod]
    fn euclidean() -> Self {
        Self {
            inner: Norm::euclidean(),
        }
    }

    /// The paper's finite-difference matrix (2 on the diagonal, -1 beside it).
    #[staticmethod]
    fn velocity() -> Self {
        Self {
            inner: Norm::velocity(),
        }
    }

    /// Second differences, A = D_2^T D_2.
    #[staticmethod]
    fn acceleration() -> PyResult<Self> {
        Self::new("acceleration")
    }

    /// Third differences, A = D_3^T D_3.
    #[staticmethod]
    fn jerk() -> PyResult<Self> {
        Self::new("jerk")
    }

    /// The Gaussian kernel G[i, j] = exp(-(i - j)^2 / (2 sigma^2)), sigma in waypoints.
    #[staticmethod]
    fn rbf(sigma: f64) -> PyResult<Self> {
        Norm::rbf(sigma)
            .map(|inner| Self { inner })
            .map_err(amend_err)
    }

    /// A user-supplied SPD metric A (n x n).
    #[staticmethod]
    fn custom_matrix(a: &Bound<'_, PyAny>) -> PyResult<Self> {
        let metric = CustomMetric::from_rows(rows(a, "the metric A")?).map_err(amend_err)?;
        Ok(Self {
            inner: Norm::CustomMetric(metric.into()),
        })
    }

    /// A user-supplied SPD kernel G = A^-1 (n x n).
    #[staticmethod]
    fn custom_kernel(g: &Bound<'_, PyAny>) -> PyResult<Self> {
        let kernel = CustomKernel::from_rows(rows(g, "the kernel G")?).map_err(amend_err)?;
        Ok(Self {
            inner: Norm::CustomKernel(kernel.into()),
        })
    }

    /// The stable name: euclidean, velocity, rbf:3, ...
    #[getter]
    fn name(&self) -> String {
        self.inner.to_string()
    }

    fn __str__(&self) -> String {
        self.inner.to_string()
    }

    fn __repr__(&self) -> String {
        format!("Norm('{}')", self.inner)
    }
}

/// Whether `name` names the adaptive interpretation (`adaptive`, `adaptive:NORM,...`), a
/// belief over norms that `amend.Interpreter` reads, not one norm.
pub fn names_adaptive(name: &str) -> bool {
    let name = name.trim();
    name == "adaptive" || name.starts_with("adaptive:")
}

/// A norm by name, as the command line's --norm parses it.
fn parse(name: &str) -> PyResult<Norm> {
    if names_adaptive(name) {
        return Err(AmendError::new_err(format!(
            "'{name}' is a belief over norms, not one norm: use amend.Interpreter('{name}') \
             (which keeps the belief from one correction to the next), or pass '{name}' to \
             amend.extrapolate or amend.step (a belief from the prior, for that call alone)"
        )));
    }
    if matches!(name.trim(), "custom-a" | "custom-kernel") {
        return Err(AmendError::new_err(format!(
            "norm '{name}' needs its matrix: use amend.Norm.custom_matrix(A) or \
             amend.Norm.custom_kernel(G)"
        )));
    }
    name.parse().map_err(amend_err)
}

/// Norm names parsed lately, by the Python string object that named them (most recent
/// last). A name written in Python code is one interned object, so a loop that passes
/// `"velocity"` finds it here by pointer and skips reading the string (which under the
/// stable ABI copies it into a new bytes object) and parsing it.
static PARSED: Mutex<Vec<(Py<PyString>, Norm)>> = Mutex::new(Vec::new());

/// How many names [`PARSED`] keeps.
const PARSED_NAMES: usize = 16;

/// A norm by its Python name, through [`PARSED`].
fn parse_name(text: &Bound<'_, PyString>) -> PyResult<Norm> {
    // The GIL is held: the lock is never contended, and the objects compared stay alive.
    let mut parsed = PARSED.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, norm)) = parsed.iter().find(|(s, _)| s.as_ptr() == text.as_ptr()) {
        return Ok(norm.clone());
    }
    let norm = parse(&text.to_cow()?)?;
    if parsed.len() == PARSED_NAMES {
        parsed.remove(0);
    }
    parsed.push((text.clone().unbind(), norm.clone()));
    Ok(norm)
}

/// A norm argument: an `amend.Norm` (borrowed, not copied) or its name.
pub fn norm_ref<'a>(obj: &'a Bound<'_, PyAny>) -> PyResult<Cow<'a, Norm>> {
    if let Ok(norm) = obj.cast::<PyNorm>() {
        return Ok(Cow::Borrowed(&norm.get().inner));
    }
    if let Ok(text) = obj.cast::<PyString>() {
        return parse_name(text).map(Cow::Owned);
    }
    Err(not_a_norm(obj))
}

/// A norm argument: an `amend.Norm` or its name.
pub fn norm_arg(obj: &Bound<'_, PyAny>) -> PyResult<Norm> {
    norm_ref(obj).map(Cow::into_owned)
}

fn not_a_norm(obj: &Bound<'_, PyAny>) -> PyErr {
    let kind = obj
        .get_type()
        .name()
        .map_or_else(|_| "?".to_string(), |n| n.to_string());
    AmendError::new_err(format!(
        "norm must be an amend.Norm or a name (euclidean, velocity, acceleration, jerk, \
         rbf:SIGMA), not {kind}"
    ))
}
