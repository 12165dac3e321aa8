//! Corrections from Python: `{index: q}` or a sequence of `(index, q)` pairs, read once at the
//! edge by every function that takes them (extrapolation, the interpreter, the learning step).

use amend_core::Correction;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::convert::{AmendError, vector_named};

/// Corrections as `{index: q}` or a sequence of `(index, q)` pairs.
pub fn corrections(obj: &Bound<'_, PyAny>) -> PyResult<Vec<Correction>> {
    let one = |index: &Bound<'_, PyAny>, q: &Bound<'_, PyAny>| -> PyResult<Correction> {
        let index: usize = index.extract().map_err(|_| {
            AmendError::new_err(format!(
                "a correction's index must be a waypoint number >= 0, not {}",
                index.repr().map_or_else(|_| "?".into(), |r| r.to_string())
            ))
        })?;
        let q = vector_named(q, || format!("the correction of waypoint {index}"))?;
        Ok(Correction::new(index, q))
    };
    if let Ok(dict) = obj.cast::<PyDict>() {
        return dict.iter().map(|(k, v)| one(&k, &v)).collect();
    }
    let refuse = || {
        AmendError::new_err(
            "corrections must be a dict {index: q} or a list of (index, q) pairs".to_string(),
        )
    };
    if obj.is_instance_of::<PyString>() {
        return Err(refuse());
    }
    let mut out = Vec::new();
    for item in obj.try_iter().map_err(|_| refuse())? {
        let item = item?;
        let (index, q): (Bound<'_, PyAny>, Bound<'_, PyAny>) =
            item.extract().map_err(|_| refuse())?;
        out.push(one(&index, &q)?);
    }
    Ok(out)
}
