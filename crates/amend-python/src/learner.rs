//! `amend.Learner`: the learners of the literature behind one class (the subclasses
//! `amend.learners.Gradient`, `Kalman`, `OneFeature`, `Confidence`, `PassiveAggressive`,
//! `PassiveAggressiveI`, `PassiveAggressiveII` are in Python).

use amend_core::{Learner, LearnerSpec, Observation, Update};
use amend_learn::Observed;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use crate::convert::{AmendError, amend_err, flat_array, guarded, vector, vector_array};
use crate::pyjson::to_json;

/// A rule that turns corrections into weights.
///
/// Built from a name (`gradient`, `kalman[:DRIFT]`, `one-feature`, `confidence[:THRESHOLD]`,
/// `passive-aggressive`, `passive-aggressive-i`, `passive-aggressive-ii`), a rate beta and
/// optionally w_0. Without w_0 the learner is sized by its first use (zeros).
#[pyclass(module = "amend._amend", name = "Learner", subclass)]
pub struct PyLearner {
    spec: LearnerSpec,
    beta: f64,
    pub(crate) inner: Option<Box<dyn Learner>>,
}

impl PyLearner {
    /// The learner, built with w_0 = 0 over `features` features if it has not been sized yet;
    /// refused if it has another feature count.
    pub(crate) fn sized(&mut self, features: usize) -> PyResult<&mut Box<dyn Learner>> {
        if self.inner.is_none() {
            let zero = vec![0.0; features];
            let learner = self
                .spec
                .build(features, self.beta, &zero)
                .map_err(amend_err)?;
            self.inner = Some(learner);
        }
        let learner = self.inner.as_mut().expect("built above");
        if learner.feature_count() != features {
            return Err(AmendError::new_err(format!(
                "the learner has {} features, this use {features}",
                learner.feature_count()
            )));
        }
        Ok(learner)
    }
}

/// One entry of a history: an `amend.Step`, or a dict as `Step.observed` (or `amend step`'s
/// printed history, parsed) has it, read by `amend_learn::Observed`'s own serde rules (so its
/// field names are the library's); `at` names it.
fn observed_of(obj: &Bound<'_, PyAny>, at: &str) -> PyResult<Observed> {
    if let Ok(step) = obj.cast::<crate::step_outcome::PyStep>() {
        return Ok(step.get().observed.clone());
    }
    if !obj.is_instance_of::<PyDict>() {
        return Err(AmendError::new_err(format!(
            "{at} must be a dict (as Step.observed) or an amend.Step, not a {}",
            obj.get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        )));
    }
    let value = to_json(obj, at)?;
    serde_json::from_value(value).map_err(|e| AmendError::new_err(format!("{at}: {e}")))
}

/// What one update did, as a dict: change (array), confidence (float or None), feature (int
/// or None), scores (one-feature's |d_k| / r_k, array or None), loss and step_size (the
/// passive-aggressive learners', float or None).
pub fn update_dict<'py>(py: Python<'py>, update: &Update) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("change", vector_array(py, update.change.clone()))?;
    out.set_item("confidence", update.confidence)?;
    out.set_item("feature", update.feature)?;
    out.set_item("scores", update.scores.clone().map(|s| vector_array(py, s)))?;
    out.set_item("loss", update.loss)?;
    out.set_item("step_size", update.step_size)?;
    Ok(out)
}

#[pymethods]
impl PyLearner {
    #[new]
    #[pyo3(signature = (name, beta, weights = None))]
    fn new(name: &str, beta: f64, weights: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let spec: LearnerSpec = name.parse().map_err(amend_err)?;
        let inner = match weights {
            Some(w) => {
                let w = vector(w, "weights")?;
                Some(spec.build(w.len(), beta, &w).map_err(amend_err)?)
            }
            None => {
                // Checks beta and the parameters now rather than at first use.
                spec.build(1, beta, &[0.0]).map_err(amend_err)?;
                None
            }
        };
        Ok(Self { spec, beta, inner })
    }

    /// The learner's stable name: gradient, kalman, one-feature, confidence (with :PARAM for
    /// a non-default parameter).
    #[getter]
    fn name(&self) -> String {
        self.spec.label()
    }

    /// The rate beta.
    #[getter]
    fn beta(&self) -> f64 {
        self.beta
    }

    /// The weights to plan with (a belief's mean); None until the learner is sized.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner
            .as_ref()
            .map(|l| vector_array(py, l.weights().to_vec()))
    }

    /// The belief's covariance (k x k) for the learners that keep one (kalman), else None.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        let c = self.inner.as_ref()?.covariance()?;
        let values = c
            .row_iter()
            .flat_map(|row| row.iter().copied().collect::<Vec<_>>())
            .collect();
        Some(flat_array(py, c.nrows(), c.ncols(), values))
    }

    /// Takes one correction into account: phi(xi) and phi(xibar), plus what the learner
    /// reads: confidence the correction's deformation and the features' dual-norm scales,
    /// one-feature the features' ranges (all 1 when not given), the passive-aggressive
    /// learners the efficiency change lambda (E(xibar) - E(xi)). Returns the update as a dict;
    /// a refused observation changes nothing.
    #[pyo3(signature = (phi, phi_corrected, deformation = None, scales = None, ranges = None, efficiency_change = None))]
    #[allow(clippy::too_many_arguments)]
    fn observe<'py>(
        &mut self,
        py: Python<'py>,
        phi: &Bound<'py, PyAny>,
        phi_corrected: &Bound<'py, PyAny>,
        deformation: Option<f64>,
        scales: Option<&Bound<'py, PyAny>>,
        ranges: Option<&Bound<'py, PyAny>>,
        efficiency_change: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let phi = vector(phi, "phi")?;
        let phi_corrected = vector(phi_corrected, "phi_corrected")?;
        let scales = scales.map(|s| vector(s, "scales")).transpose()?;
        let ranges = ranges.map(|r| vector(r, "ranges")).transpose()?;
        let learner = self.sized(phi.len())?;
        let update = guarded(|| {
            let mut observation = Observation::new(&phi, &phi_corrected);
            if let Some(d) = deformation {
                observation = observation.with_deformation(d);
            }
            if let Some(s) = &scales {
                observation = observation.with_scales(s);
            }
            if let Some(r) = &ranges {
                observation = observation.with_ranges(r);
            }
            if let Some(e) = efficiency_change {
                observation = observation.with_efficiency_change(e);
            }
            learner.observe(&observation)
        })?;
        update_dict(py, &update)
    }

    /// Observes every entry of `history` in order (each an `amend.Step` or its `observed`
    /// dict), through the same rule as `amend.step`; returns the updates. All or nothing: if
    /// one entry is refused, the learner is left as it was and the error names the entry.
    fn replay<'py>(
        &mut self,
        py: Python<'py>,
        history: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyList>> {
        if history.is_instance_of::<PyDict>() || history.is_instance_of::<PyString>() {
            return Err(AmendError::new_err(
                "history must be a list of observations (Step.observed dicts or amend.Step)",
            ));
        }
        let mut observed = Vec::new();
        let items = history.try_iter().map_err(|_| {
            AmendError::new_err(
                "history must be a list of observations (Step.observed dicts or amend.Step)",
            )
        })?;
        for (k, item) in items.enumerate() {
            observed.push(observed_of(&item?, &format!("history[{k}]"))?);
        }
        let mut learner = match (&self.inner, observed.first()) {
            (Some(l), _) => l.clone_box(),
            (None, Some(first)) => {
                let zero = vec![0.0; first.phi.len()];
                self.spec
                    .build(zero.len(), self.beta, &zero)
                    .map_err(amend_err)?
            }
            (None, None) => return Ok(PyList::empty(py)),
        };
        let updates = guarded(|| {
            let mut updates = Vec::with_capacity(observed.len());
            for (k, o) in observed.iter().enumerate() {
                if o.phi.len() != learner.feature_count() {
                    return Err(format!(
                        "history[{k}]: phi has {} features, the learner {}",
                        o.phi.len(),
                        learner.feature_count()
                    ));
                }
                let update = amend_learn::learn(learner.as_mut(), o)
                    .map_err(|e| format!("history[{k}]: {e}"))?;
                updates.push(update);
            }
            Ok(updates)
        })?;
        self.inner = Some(learner);
        let out = PyList::empty(py);
        for u in &updates {
            out.append(update_dict(py, u)?)?;
        }
        Ok(out)
    }

    /// An independent copy of this learner with its state.
    fn copy(&self) -> Self {
        Self {
            spec: self.spec.clone(),
            beta: self.beta,
            inner: self.inner.as_ref().map(|l| l.clone_box()),
        }
    }

    fn __repr__(&self) -> String {
        let weights = self
            .inner
            .as_ref()
            .map_or_else(|| "None".to_string(), |l| format!("{:?}", l.weights()));
        format!(
            "Learner('{}', beta={}, weights={weights})",
            self.spec, self.beta
        )
    }
}
