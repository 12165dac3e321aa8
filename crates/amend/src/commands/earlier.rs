//! Earlier corrections in a request, for the commands that take an adaptive interpretation
//! (`amend extrapolate`, `amend step`): each with the trajectory it corrected, oldest first.

use amend_core::{Correction, Goal, Interpreter, Trajectory};
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

/// One earlier correction and the trajectory it corrected.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Earlier {
    /// The trajectory the correction was given on.
    pub trajectory: Trajectory,
    /// The correction.
    pub corrections: Vec<Correction>,
}

/// Lets `interpreter` take `earlier` as evidence, in order; refused under a fixed norm (named
/// `norm`), which reads no history. `field` is the request's field, for the messages.
pub fn replay(
    interpreter: &mut Interpreter,
    earlier: &[Earlier],
    goal: Goal,
    field: &str,
    norm: &str,
) -> Result<()> {
    if !earlier.is_empty() && interpreter.belief().is_none() {
        bail!(
            "the request has {} earlier corrections in \"{field}\", which only --norm adaptive reads: a fixed norm ({norm}) interprets each correction alone",
            earlier.len()
        );
    }
    for (k, e) in earlier.iter().enumerate() {
        interpreter
            .interpret(&e.trajectory, &e.corrections, goal)
            .with_context(|| format!("{field} entry {k} is refused"))?;
    }
    Ok(())
}
