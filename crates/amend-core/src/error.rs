//! The one error type of `amend-core`. Every variant carries the offending value and says, in
//! its message, what was expected instead.

use thiserror::Error;

/// Everything in `amend-core` that can be refused.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// A trajectory needs a start, a goal and at least one waypoint between them.
    #[error(
        "a trajectory needs at least 3 waypoints (start, one interior waypoint, goal), got {n}"
    )]
    TooFewWaypoints {
        /// The number of waypoints given.
        n: usize,
    },
    /// Waypoints with no joint values.
    #[error("waypoints need at least one joint value, got 0")]
    NoJoints,
    /// Waypoints of unequal length.
    #[error(
        "waypoint {index} has {len} joint values, expected {expected} (the length of waypoint 0)"
    )]
    RaggedWaypoint {
        /// The waypoint at fault.
        index: usize,
        /// Its length.
        len: usize,
        /// The length of the first waypoint.
        expected: usize,
    },
    /// NaN or infinity in the input.
    #[error("{what} is {value}, expected a finite number")]
    NonFinite {
        /// Where the value sits, in words ("waypoint 3, joint 2").
        what: String,
        /// The value.
        value: f64,
    },
    /// No corrections were given.
    #[error("no corrections given: expected at least one {{\"index\": t, \"q\": [...]}}")]
    NoCorrections,
    /// A correction of the start, which is always fixed.
    #[error(
        "correction at index 0: the start is fixed; correct an interior waypoint 1..={last_interior}"
    )]
    CorrectionAtStart {
        /// The last interior index.
        last_interior: usize,
    },
    /// A correction of the goal while the goal is fixed.
    #[error(
        "correction at index {index}: the goal is fixed; correct an interior waypoint 1..={last_interior}"
    )]
    CorrectionAtGoal {
        /// The goal's index, T.
        index: usize,
        /// The last interior index, T - 1.
        last_interior: usize,
    },
    /// A correction index past the goal.
    #[error(
        "correction index {index} is out of range: the trajectory has {n} waypoints (indices 0..={last})"
    )]
    CorrectionOutOfRange {
        /// The index given.
        index: usize,
        /// The number of waypoints.
        n: usize,
        /// The goal's index.
        last: usize,
    },
    /// Two corrections of one waypoint.
    #[error("waypoint {index} is corrected twice: give each index at most once")]
    DuplicateCorrection {
        /// The index given twice.
        index: usize,
    },
    /// A corrected configuration of the wrong length.
    #[error(
        "the correction at index {index} has {len} joint values, expected {expected} (the trajectory's joint count)"
    )]
    CorrectionDimension {
        /// The corrected index.
        index: usize,
        /// The length of its `q`.
        len: usize,
        /// The trajectory's joint count.
        expected: usize,
    },
    /// A kernel width that is not a positive finite number.
    #[error("rbf sigma is {sigma}, expected a finite number > 0 (the kernel width, in waypoints)")]
    InvalidSigma {
        /// The width given.
        sigma: f64,
    },
    /// A kernel width in percent of the trajectory that is not a positive finite number.
    #[error(
        "rbf width is {percent}% of the trajectory, expected a finite percentage > 0 (e.g. rbf:15%)"
    )]
    InvalidSigmaPercent {
        /// The percentage given.
        percent: f64,
    },
    /// A finite-difference order outside 1..=3.
    #[error(
        "finite-difference order {order} is not supported, expected 1 (velocity), 2 (acceleration) or 3 (jerk)"
    )]
    InvalidOrder {
        /// The order given.
        order: usize,
    },
    /// A custom matrix with rows of unequal length or not square.
    #[error("custom {role} matrix is not square: {rows} rows, row {row} has {cols} entries")]
    MatrixNotSquare {
        /// "A" or "kernel".
        role: &'static str,
        /// Rows given.
        rows: usize,
        /// The first row whose length differs.
        row: usize,
        /// That row's length.
        cols: usize,
    },
    /// A custom matrix whose size does not match the trajectory.
    #[error(
        "custom {role} matrix is {size} x {size}, but the trajectory has {n} waypoints: expected a {n} x {n} matrix"
    )]
    MatrixSizeMismatch {
        /// "A" or "kernel".
        role: &'static str,
        /// The matrix size.
        size: usize,
        /// The trajectory's waypoint count.
        n: usize,
    },
    /// A custom matrix that is not symmetric.
    #[error(
        "custom {role} matrix is not symmetric: entry ({i}, {j}) is {a_ij} but ({j}, {i}) is {a_ji}"
    )]
    MatrixNotSymmetric {
        /// "A" or "kernel".
        role: &'static str,
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// Entry (i, j).
        a_ij: f64,
        /// Entry (j, i).
        a_ji: f64,
    },
    /// A custom matrix that is not (numerically) positive definite.
    #[error(
        "custom {role} matrix is not positive definite: its eigenvalues range from {min_eigenvalue:e} to {max_eigenvalue:e}; an inner product needs a symmetric matrix whose smallest eigenvalue exceeds {threshold:e} (n * machine epsilon * the largest)"
    )]
    MatrixNotPositiveDefinite {
        /// "A" or "kernel".
        role: &'static str,
        /// The smallest eigenvalue.
        min_eigenvalue: f64,
        /// The largest eigenvalue.
        max_eigenvalue: f64,
        /// The smallest eigenvalue accepted.
        threshold: f64,
    },
    /// A built-in banded system failed to factor (cannot happen for SPD input; reported, not hidden).
    #[error(
        "the {norm} system for constrained waypoints {indices:?} failed to factor at row {row} (pivot {pivot:e})"
    )]
    FactorisationFailed {
        /// The norm's label.
        norm: String,
        /// The pinned indices.
        indices: Vec<usize>,
        /// Row of the failing pivot.
        row: usize,
        /// The pivot.
        pivot: f64,
    },
    /// The small kernel system G[S, S] cannot be solved to the accuracy we promise.
    #[error(
        "the {norm} kernel cannot tell the constrained waypoints {indices:?} apart: G[S, S] has condition number {condition:.2e} (limit {limit:.0e}); {hint}"
    )]
    IllConditionedKernel {
        /// The norm's label, with its sigma.
        norm: String,
        /// The constrained indices S (start, corrections, goal).
        indices: Vec<usize>,
        /// The 1-norm condition number of G[S, S].
        condition: f64,
        /// The largest condition number accepted.
        limit: f64,
        /// What to try instead.
        hint: String,
    },
    /// A norm name that does not parse.
    #[error(
        "unknown norm '{given}', expected one of: euclidean, velocity, acceleration, jerk, rbf:SIGMA (e.g. rbf:3), rbf:PERCENT% (e.g. rbf:15%, sigma a share of the trajectory; on the command line also custom-a or custom-kernel with --matrix FILE; where corrections accumulate also adaptive or adaptive:NORM,NORM,...){}",
        suggestion.map(|s| format!(" (did you mean '{s}'?)")).unwrap_or_default()
    )]
    UnknownNorm {
        /// The text given.
        given: String,
        /// The closest valid name, when the text looks like a typo of one.
        suggestion: Option<&'static str>,
    },
    /// The Gaussian kernel named without its width.
    #[error(
        "the norm '{given}' needs its width: rbf:SIGMA with sigma in waypoints (e.g. rbf:3) or in percent of the trajectory (e.g. rbf:15%)"
    )]
    RbfWithoutSigma {
        /// The text given.
        given: String,
    },
    /// An adaptive interpretation with nothing to choose from.
    #[error(
        "the adaptive interpretation needs at least one candidate norm, got none: e.g. adaptive:euclidean,velocity,rbf:3"
    )]
    NoCandidates,
    /// A candidate norm listed twice.
    #[error(
        "'{norm}' is a candidate twice (positions {first} and {second}): list each candidate norm once"
    )]
    DuplicateCandidate {
        /// The repeated norm's label.
        norm: String,
        /// Its first position.
        first: usize,
        /// Its second position.
        second: usize,
    },
    /// Two candidate norms that are one inner product at this trajectory length (e.g. rbf:2
    /// and rbf:25% at n = 9), so the belief could never tell them apart.
    #[error(
        "'{first}' and '{second}' are the same norm at n = {n} waypoints: list each candidate norm once"
    )]
    SameCandidates {
        /// The first candidate's label.
        first: String,
        /// The second's.
        second: String,
        /// The trajectory length at which they coincide.
        n: usize,
    },
    /// Corrections of a trajectory of another shape than the ones the belief has seen.
    #[error(
        "the corrections are of a trajectory of {n} waypoints x {dof} joints, but the adaptive interpretation's earlier corrections were of {expected_n} waypoints x {expected_dof} joints: one belief follows one task"
    )]
    BeliefShape {
        /// Waypoints of the trajectory given.
        n: usize,
        /// Its joints.
        dof: usize,
        /// Waypoints of the earlier ones.
        expected_n: usize,
        /// Their joints.
        expected_dof: usize,
    },
    /// Corrections with another goal rule than the ones the belief has seen.
    #[error(
        "the corrections leave the goal {goal}, but the adaptive interpretation's earlier corrections left it {expected}: one belief follows one goal rule"
    )]
    BeliefGoal {
        /// The goal rule given ("fixed" or "free").
        goal: String,
        /// The earlier one.
        expected: String,
    },
    /// Learner inputs of mismatched lengths.
    #[error("{what} has {len} entries, expected {expected} (one per feature)")]
    FeatureCount {
        /// Which input.
        what: &'static str,
        /// Its length.
        len: usize,
        /// The learner's feature count.
        expected: usize,
    },
    /// A learner setting outside its range.
    #[error("{what} is {value}, expected {expected}")]
    InvalidSetting {
        /// The setting.
        what: String,
        /// Its value.
        value: f64,
        /// The range it must lie in, in words.
        expected: &'static str,
    },
    /// A learner name that does not parse.
    #[error(
        "unknown learner '{given}', expected one of: gradient, kalman[:DRIFT], one-feature, confidence[:THRESHOLD], passive-aggressive, passive-aggressive-i, passive-aggressive-ii{}",
        suggestion.map(|s| format!(" (did you mean '{s}'?)")).unwrap_or_default()
    )]
    UnknownLearner {
        /// The text given.
        given: String,
        /// The closest valid name, when the text looks like a typo of one.
        suggestion: Option<&'static str>,
    },
    /// A learner parameter that is not a number, or given to a learner that takes none.
    #[error("learner '{given}': {parameter} '{text}' does not parse, expected {expected}")]
    LearnerParameter {
        /// The whole text given.
        given: String,
        /// The parameter's name.
        parameter: &'static str,
        /// The parameter's text.
        text: String,
        /// What it must be, in words.
        expected: &'static str,
    },
    /// An observation without a field the learner needs.
    #[error("the {learner} learner needs Observation::{field}, which was not given: {how}")]
    MissingObservation {
        /// The learner's label.
        learner: &'static str,
        /// The missing field.
        field: &'static str,
        /// How the caller computes it.
        how: &'static str,
    },
    /// A covariance matrix of a learner that is not k x k symmetric positive definite.
    #[error("the kalman {role} must be a k x k symmetric positive-definite matrix: {reason}")]
    InvalidCovariance {
        /// Which matrix ("prior covariance", "noise covariance").
        role: &'static str,
        /// What is wrong, with the offending values.
        reason: String,
    },
}

/// Shorthand for results in this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Fails with [`Error::NonFinite`] unless `value` is finite.
pub(crate) fn check_finite(value: f64, what: impl FnOnce() -> String) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::NonFinite {
            what: what(),
            value,
        })
    }
}
