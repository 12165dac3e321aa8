//! Python values to and from JSON values, so that the libraries' serde types (a learner's
//! observations) cross into Python with whatever fields they have: dicts are objects, lists
//! of numbers come back as float64 arrays.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::{Map, Number, Value};

use crate::convert::AmendError;

/// `obj` as JSON: None, bools, ints, finite floats, strings, lists, tuples, NumPy arrays and
/// scalars, and dicts with string keys; `at` names it in errors.
pub fn to_json(obj: &Bound<'_, PyAny>, at: &str) -> PyResult<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        if let Ok(v) = obj.extract::<i64>() {
            return Ok(Value::from(v));
        }
        return Ok(Value::from(obj.extract::<u64>().map_err(|_| {
            AmendError::new_err(format!("{at} is {obj}, too large an integer"))
        })?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return float(obj.extract()?, at);
    }
    if let Ok(text) = obj.cast::<PyString>() {
        return Ok(Value::String(text.to_cow()?.into_owned()));
    }
    if let Ok(dict) = obj.cast::<PyDict>() {
        let mut map = Map::new();
        for (k, v) in dict.iter() {
            let key: String = k
                .cast::<PyString>()
                .map_err(|_| AmendError::new_err(format!("{at}: keys must be strings, not {k}")))?
                .to_cow()?
                .into_owned();
            let value = to_json(&v, &format!("{at}.{key}"))?;
            map.insert(key, value);
        }
        return Ok(Value::Object(map));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (k, item) in obj.try_iter()?.enumerate() {
            items.push(to_json(&item?, &format!("{at}[{k}]"))?);
        }
        return Ok(Value::Array(items));
    }
    // NumPy arrays and scalars: their Python values.
    if obj.hasattr("tolist")? && obj.hasattr("dtype")? {
        let plain = obj.call_method0("tolist")?;
        if !plain.is(obj) {
            return to_json(&plain, at);
        }
    }
    if let Ok(v) = obj.extract::<f64>() {
        return float(v, at);
    }
    Err(AmendError::new_err(format!(
        "{at} is a value of type {}, expected numbers, lists or dicts",
        obj.get_type().name()?
    )))
}

fn float(v: f64, at: &str) -> PyResult<Value> {
    Number::from_f64(v)
        .map(Value::Number)
        .ok_or_else(|| AmendError::new_err(format!("{at} is {v}, expected a finite number")))
}

/// `value` in Python: objects as dicts, lists of numbers as float64 arrays, other lists as
/// lists, numbers as floats (integers as ints).
pub fn from_json<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) if !n.is_f64() => i.into_pyobject(py)?.into_any(),
            (_, Some(f)) => PyFloat::new(py, f).into_any(),
            _ => n.to_string().into_pyobject(py)?.into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) if items.iter().all(Value::is_number) => {
            let values: Vec<f64> = items.iter().filter_map(Value::as_f64).collect();
            PyArray1::from_vec(py, values).into_any()
        }
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(from_json(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, from_json(py, v)?)?;
            }
            dict.into_any()
        }
    })
}
