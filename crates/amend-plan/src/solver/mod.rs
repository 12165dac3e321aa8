//! The planners, one file each, and what they share: the outcome, and
//! the guarantee that a solve never ends worse than a feasible point it has seen.

pub(crate) mod penalty_gauss_newton;
pub(crate) mod trust_region_qp;

use crate::objective::Evaluation;
use crate::solution::Status;

/// The outcome before it is dressed as a [`crate::Solution`].
pub(crate) struct Outcome {
    pub status: Status,
    pub x: Vec<f64>,
    pub iterations: usize,
}

/// The best feasible point a solve has seen, so that it never ends worse than one (the seed
/// included): a penalty method may wander through infeasible points, or stop at one when the
/// iterations or the penalty increases run out, after having passed a plan that was fine.
///
/// Feasible means every constraint row at least `-feasibility_tolerance`; better means a lower
/// objective (lambda E + c, without any penalty). Each solver offers the seed and every
/// accepted iterate, and asks [`BestFeasible::finish`] what to return.
pub(crate) struct BestFeasible {
    tolerance: f64,
    best: Option<(f64, Vec<f64>)>,
}

impl BestFeasible {
    /// Nothing seen yet; rows count as satisfied down to `-feasibility_tolerance`.
    pub fn new(feasibility_tolerance: f64) -> Self {
        Self {
            tolerance: feasibility_tolerance,
            best: None,
        }
    }

    /// Whether every constraint row of `e` is satisfied to the tolerance.
    pub fn is_feasible(&self, e: &Evaluation) -> bool {
        e.rows.min_value() >= -self.tolerance
    }

    /// Keeps `x` (evaluated as `e`) if it is feasible and better than the best so far.
    pub fn offer(&mut self, e: &Evaluation, x: &[f64]) {
        if self.is_feasible(e) && self.best.as_ref().is_none_or(|(f, _)| e.objective < *f) {
            self.best = Some((e.objective, x.to_vec()));
        }
    }

    /// What to return for a solve ending at `x` (evaluated as `e`): the best feasible point
    /// seen if `x` is infeasible or worse than it, `x` otherwise.
    pub fn finish(self, e: &Evaluation, x: Vec<f64>) -> Vec<f64> {
        let feasible = self.is_feasible(e);
        match self.best {
            Some((objective, best)) if !feasible || objective < e.objective => best,
            _ => x,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::ConstraintRows;

    /// An evaluation with `objective` and one constraint row of value `g`.
    fn at(objective: f64, g: f64) -> Evaluation {
        let mut rows = ConstraintRows::new(1);
        rows.push(g, 0, 0.0, &[1.0]);
        Evaluation {
            objective,
            gradient: Vec::new(),
            rows,
        }
    }

    #[test]
    fn an_infeasible_end_gives_back_the_best_feasible_point_seen() {
        let mut best = BestFeasible::new(1e-4);
        best.offer(&at(5.0, 0.1), &[1.0]); // the seed
        best.offer(&at(4.0, 0.0), &[2.0]);
        best.offer(&at(3.0, -0.5), &[3.0]); // cheaper, but infeasible: not kept
        best.offer(&at(4.5, 0.2), &[4.0]); // feasible, but dearer: not kept
        assert_eq!(best.finish(&at(1.0, -0.01), vec![5.0]), [2.0]);
    }

    #[test]
    fn a_feasible_end_is_kept_unless_a_feasible_point_seen_was_cheaper() {
        let mut best = BestFeasible::new(1e-4);
        best.offer(&at(5.0, 0.0), &[1.0]);
        assert_eq!(
            best.finish(&at(5.0, 0.0), vec![2.0]),
            [2.0],
            "a tie keeps the end"
        );
        let mut best = BestFeasible::new(1e-4);
        best.offer(&at(5.0, 0.0), &[1.0]);
        assert_eq!(best.finish(&at(6.0, 0.0), vec![2.0]), [1.0]);
        let mut best = BestFeasible::new(1e-4);
        best.offer(&at(5.0, 0.0), &[1.0]);
        assert_eq!(best.finish(&at(4.0, 0.0), vec![2.0]), [2.0]);
    }

    #[test]
    fn with_nothing_feasible_seen_the_end_is_returned_and_the_tolerance_counts() {
        let best = BestFeasible::new(1e-4);
        assert_eq!(best.finish(&at(1.0, -1.0), vec![7.0]), [7.0]);
        let mut best = BestFeasible::new(1e-4);
        best.offer(&at(2.0, -0.5e-4), &[1.0]); // within the tolerance: feasible
        assert!(best.is_feasible(&at(0.0, -1e-4)));
        assert!(!best.is_feasible(&at(0.0, -1.1e-4)));
        assert_eq!(best.finish(&at(1.0, -1.0), vec![7.0]), [1.0]);
    }
}
