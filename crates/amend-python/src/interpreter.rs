//! `amend.Interpreter`: how one person's corrections are read, a fixed norm or the adaptive
//! belief over candidate norms (docs/ADAPTIVE.md), kept from one correction to the next.

use amend_core::{Goal, Interpretation, Interpreter};
use amend_learn::BeliefState;
use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{amend_err, guarded, trajectory, trajectory_array, vector_array};
use crate::corrections::corrections as corrections_of;
use crate::norm::PyNorm;

/// The reading of a person's corrections: `Interpreter("adaptive")` (or
/// `"adaptive:euclidean,rbf:3"`, or a fixed norm's name). Every `interpret` (and every
/// `amend.step` given this object) takes the corrections as evidence before extrapolating
/// them, so the belief carries over from one correction to the next.
#[pyclass(module = "amend._amend", name = "Interpreter")]
#[derive(Clone)]
pub struct PyInterpreter {
    pub(crate) label: String,
    pub(crate) inner: Interpreter,
}

/// The belief as a dict: candidates (names), probabilities (array), mode (name).
pub fn belief_dict<'py>(py: Python<'py>, state: &BeliefState) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("candidates", state.candidates.clone())?;
    out.set_item(
        "probabilities",
        vector_array(py, state.probabilities.clone()),
    )?;
    out.set_item("mode", state.mode.clone())?;
    Ok(out)
}

impl PyInterpreter {
    /// The interpreter of `name`, starting from the prior (for `adaptive`: the default
    /// candidates, docs/ADAPTIVE.md).
    pub fn start(name: &str) -> PyResult<Self> {
        let interpretation: Interpretation = name.parse().map_err(amend_err)?;
        Ok(Self {
            label: interpretation.label(),
            inner: interpretation.start(&[]).map_err(amend_err)?,
        })
    }
}

#[pymethods]
impl PyInterpreter {
    #[new]
    fn new(name: &str) -> PyResult<Self> {
        Self::start(name)
    }

    /// The name it was made from: `adaptive`, `adaptive:euclidean,rbf:3`, `velocity`, ...
    #[getter]
    fn name(&self) -> String {
        self.label.clone()
    }

    /// Whether it learns the norm (adaptive).
    #[getter]
    fn adaptive(&self) -> bool {
        self.inner.belief().is_some()
    }

    /// The norm a learner's geometry is measured in now: the fixed norm, or the belief's mode.
    #[getter]
    fn norm(&self) -> PyNorm {
        PyNorm {
            inner: self.inner.norm().clone(),
        }
    }

    /// The belief {"candidates": [...], "probabilities": array, "mode": name}, or None for a
    /// fixed norm.
    #[getter]
    fn belief<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner
            .belief()
            .map(|b| belief_dict(py, &BeliefState::of(b)))
            .transpose()
    }

    /// The intended trajectory for `corrections` of `xi` ({index: q} or (index, q) pairs),
    /// after taking them as evidence (adaptive). A refused correction changes nothing.
    #[pyo3(signature = (xi, corrections, free_goal = false))]
    fn interpret<'py>(
        &mut self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        corrections: &Bound<'py, PyAny>,
        free_goal: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let xi = trajectory(xi, "xi")?;
        let c = corrections_of(corrections)?;
        let goal = if free_goal { Goal::Free } else { Goal::Fixed };
        // A refused correction leaves the interpreter as it was (Interpreter::interpret).
        let inner = &mut self.inner;
        let xibar = py.detach(|| guarded(|| inner.interpret(&xi, &c, goal)))?;
        Ok(trajectory_array(py, &xibar))
    }

    /// An independent copy with the same belief.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __repr__(&self) -> String {
        match self.inner.belief() {
            None => format!("Interpreter('{}')", self.label),
            Some(b) => format!("Interpreter('{}', mode='{}')", self.label, b.mode()),
        }
    }
}
