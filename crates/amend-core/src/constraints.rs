//! Corrections and the set of waypoints they pin: the constraints of the extrapolation problem.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, check_finite};

/// A person's correction: waypoint `index` should be at configuration `q`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Correction {
    /// The corrected waypoint t, 1 <= t < T (or t = T when the goal is free).
    pub index: usize,
    /// The corrected configuration, one value per joint.
    pub q: Vec<f64>,
}

impl Correction {
    /// A correction of waypoint `index` to `q`.
    pub fn new(index: usize, q: Vec<f64>) -> Self {
        Self { index, q }
    }
}

/// Whether the extrapolated trajectory keeps the goal where it was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Goal {
    /// xibar(T) = xi(T), as in the paper.
    #[default]
    Fixed,
    /// The goal moves with the correction (the start is always fixed).
    Free,
}

/// The waypoints pinned in one extrapolation: the start, every corrected waypoint, and the goal
/// unless it is free. Built only through [`Constraints::new`], which enforces the rules on
/// correction indices, so every norm can rely on them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Constraints {
    n: usize,
    fixed: Vec<usize>,
    corrected: Vec<usize>,
}

impl Constraints {
    /// Constraints for a trajectory of `n` waypoints corrected at `corrected` (in the order
    /// given; the influence columns follow this order).
    pub fn new(n: usize, corrected: &[usize], goal: Goal) -> Result<Self> {
        Self::from_indices(n, corrected.to_vec(), goal)
    }

    fn from_indices(n: usize, corrected: Vec<usize>, goal: Goal) -> Result<Self> {
        if n < 3 {
            return Err(Error::TooFewWaypoints { n });
        }
        if corrected.is_empty() {
            return Err(Error::NoCorrections);
        }
        let last = n - 1;
        let last_interior = match goal {
            Goal::Fixed => last - 1,
            Goal::Free => last,
        };
        for (k, &index) in corrected.iter().enumerate() {
            if index == 0 {
                return Err(Error::CorrectionAtStart { last_interior });
            }
            if index > last {
                return Err(Error::CorrectionOutOfRange { index, n, last });
            }
            if index == last && goal == Goal::Fixed {
                return Err(Error::CorrectionAtGoal {
                    index,
                    last_interior,
                });
            }
            if corrected[..k].contains(&index) {
                return Err(Error::DuplicateCorrection { index });
            }
        }
        let mut fixed = Vec::with_capacity(corrected.len() + 2);
        fixed.push(0);
        fixed.extend_from_slice(&corrected);
        if goal == Goal::Fixed {
            fixed.push(last);
        }
        fixed.sort_unstable();
        Ok(Self {
            n,
            fixed,
            corrected,
        })
    }

    /// The number of waypoints.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The pinned indices S, sorted: 0, the corrected indices, and T when the goal is fixed.
    pub fn fixed(&self) -> &[usize] {
        &self.fixed
    }

    /// The free indices F (the complement of S), in order.
    pub fn free(&self) -> impl Iterator<Item = usize> + '_ {
        let mut pins = self.fixed.iter().peekable();
        (0..self.n).filter(move |t| pins.next_if_eq(&t).is_none())
    }

    /// Whether the goal is pinned.
    pub fn goal(&self) -> Goal {
        if self.fixed.last() == Some(&(self.n - 1)) && !self.corrected.contains(&(self.n - 1)) {
            Goal::Fixed
        } else {
            Goal::Free
        }
    }

    /// The corrected indices, in the order given.
    pub fn corrected(&self) -> &[usize] {
        &self.corrected
    }

    /// The position of corrected index number `j` in [`Constraints::fixed`].
    pub fn corrected_slot(&self, j: usize) -> usize {
        self.fixed
            .binary_search(&self.corrected[j])
            .expect("every corrected index is pinned")
    }

    /// Whether waypoint `t` is pinned.
    pub fn is_fixed(&self, t: usize) -> bool {
        self.fixed.binary_search(&t).is_ok()
    }
}

/// Checks the corrections against a trajectory of `n` waypoints and `dof` joints and returns the
/// constraints they impose.
pub fn check_corrections(
    n: usize,
    dof: usize,
    corrections: &[Correction],
    goal: Goal,
) -> Result<Constraints> {
    let indices: Vec<usize> = corrections.iter().map(|c| c.index).collect();
    let constraints = Constraints::from_indices(n, indices, goal)?;
    for c in corrections {
        if c.q.len() != dof {
            return Err(Error::CorrectionDimension {
                index: c.index,
                len: c.q.len(),
                expected: dof,
            });
        }
        for (j, &v) in c.q.iter().enumerate() {
            check_finite(v, || format!("correction at index {}, joint {j}", c.index))?;
        }
    }
    Ok(constraints)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_rules() {
        let c = Constraints::new(6, &[3, 1], Goal::Fixed).unwrap();
        assert_eq!(c.fixed(), &[0, 1, 3, 5]);
        assert_eq!((c.corrected_slot(0), c.corrected_slot(1)), (2, 1));
        assert_eq!(c.free().collect::<Vec<_>>(), vec![2, 4]);
        assert_eq!(c.goal(), Goal::Fixed);
        assert_eq!(
            Constraints::new(6, &[5], Goal::Free).unwrap().goal(),
            Goal::Free
        );
        assert_eq!(
            Constraints::new(6, &[2], Goal::Free).unwrap().goal(),
            Goal::Free
        );

        let c = Constraints::new(6, &[5], Goal::Free).unwrap();
        assert_eq!(c.fixed(), &[0, 5]);

        let msg = |r: Result<Constraints>| r.unwrap_err().to_string();
        assert!(msg(Constraints::new(6, &[0], Goal::Free)).contains("index 0: the start is fixed"));
        assert!(msg(Constraints::new(6, &[5], Goal::Fixed)).contains("index 5: the goal is fixed"));
        assert!(msg(Constraints::new(6, &[6], Goal::Free)).contains("index 6 is out of range"));
        assert!(
            msg(Constraints::new(6, &[2, 2], Goal::Fixed))
                .contains("waypoint 2 is corrected twice")
        );
        assert!(msg(Constraints::new(6, &[], Goal::Fixed)).contains("no corrections"));
        assert!(msg(Constraints::new(2, &[1], Goal::Free)).contains("at least 3 waypoints"));
    }

    #[test]
    fn correction_shape_and_values() {
        let bad_len = [Correction::new(2, vec![0.0])];
        let err = check_corrections(5, 2, &bad_len, Goal::Fixed).unwrap_err();
        assert!(
            err.to_string().contains("has 1 joint values, expected 2"),
            "{err}"
        );
        let nan = [Correction::new(2, vec![0.0, f64::INFINITY])];
        let err = check_corrections(5, 2, &nan, Goal::Fixed).unwrap_err();
        assert!(
            err.to_string()
                .contains("correction at index 2, joint 1 is inf"),
            "{err}"
        );
    }
}
