//! amend from Python: the `amend._amend` extension module, NumPy in and out.
//!
//! The pure-Python package `amend` (python/amend/) re-exports everything defined here; its
//! stubs (`__init__.pyi`) document every public name. This crate is glue only: each function
//! converts its arguments once at the edge (arrays into [`amend_core::Trajectory`], norm
//! strings into [`amend_core::Norm`], learner names into [`amend_core::LearnerSpec`]), calls
//! the libraries, and converts the answer back into arrays.
//!
//! # Errors
//! Every error of the libraries becomes `amend.AmendError` (a `ValueError`) carrying the
//! library error's message, the text the command line prints. Bad arrays (NaN, ragged, wrong
//! shape, a dtype that does not convert to float64) are refused the same way. No panic
//! reaches Python: the calls into the libraries run under [`convert::guarded`], which turns a
//! panic (a bug) into an `AmendError` saying so.
//!
//! # Threads
//! Planning, inverse kinematics, a learning step, an experiment and extrapolation of large
//! inputs release the GIL ([`pyo3::Python::detach`]), so several Python threads run them in
//! parallel.

#![warn(missing_docs)]

mod columns;
mod convert;
mod corrections;
mod extrapolate;
mod interpreter;
mod learner;
mod norm;
mod plan;
mod pyjson;
mod robot;
mod scene;
mod sim;
mod step;
mod step_outcome;

use pyo3::prelude::*;

pub use convert::AmendError;

/// The extension module.
#[pymodule]
fn _amend(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("AmendError", m.py().get_type::<AmendError>())?;
    m.add("DEFAULT_RESTARTS", amend_plan::DEFAULT_RESTARTS)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<norm::PyNorm>()?;
    m.add_class::<interpreter::PyInterpreter>()?;
    m.add_function(wrap_pyfunction!(extrapolate::extrapolate, m)?)?;
    m.add_function(wrap_pyfunction!(extrapolate::extrapolate_many, m)?)?;
    m.add_function(wrap_pyfunction!(extrapolate::propagation, m)?)?;
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<scene::PyScene>()?;
    m.add_class::<plan::PyPlan>()?;
    m.add_class::<plan::PyTask>()?;
    m.add_function(wrap_pyfunction!(plan::plan, m)?)?;
    m.add_class::<learner::PyLearner>()?;
    m.add_class::<step_outcome::PyStep>()?;
    m.add_function(wrap_pyfunction!(step::step, m)?)?;
    m.add_function(wrap_pyfunction!(sim::run_experiment, m)?)?;
    Ok(())
}
