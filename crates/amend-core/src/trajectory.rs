//! A discretised trajectory: n = T + 1 waypoints of D joint values each.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, check_finite};

/// A trajectory xi = (q_0, ..., q_T): `n = T + 1 >= 3` waypoints of `dof >= 1` finite joint values.
///
/// Stored row-major (waypoint after waypoint), so a waypoint is a contiguous slice, which is
/// what kinematics, features and JSON want. Every constructor checks its input; there is no way
/// to build a trajectory with NaN, infinities, ragged rows or fewer than three waypoints.
///
/// # Examples
/// ```
/// use amend_core::Trajectory;
/// let xi = Trajectory::straight_line(&[0.0, 0.0], &[1.0, 2.0], 5).unwrap();
/// assert_eq!(xi.len(), 5);
/// assert_eq!(xi.waypoint(2), &[0.5, 1.0]);
/// ```
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "TrajectoryJson", into = "TrajectoryJson")]
pub struct Trajectory {
    n: usize,
    dof: usize,
    data: Vec<f64>,
    /// An upper bound on every |value|, kept so that updates can rule out overflow without
    /// scanning the values again.
    bound: f64,
}

impl PartialEq for Trajectory {
    fn eq(&self, other: &Self) -> bool {
        self.n == other.n && self.dof == other.dof && self.data == other.data
    }
}

/// The wire form: `{"waypoints": [[q_0...], [q_1...], ...]}`.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrajectoryJson {
    waypoints: Vec<Vec<f64>>,
}

impl TryFrom<TrajectoryJson> for Trajectory {
    type Error = Error;
    fn try_from(json: TrajectoryJson) -> Result<Self> {
        Trajectory::new(json.waypoints)
    }
}

impl From<Trajectory> for TrajectoryJson {
    fn from(xi: Trajectory) -> Self {
        TrajectoryJson {
            waypoints: xi.to_rows(),
        }
    }
}

impl Trajectory {
    /// Builds a trajectory from its waypoints, checking shape and finiteness.
    pub fn new(waypoints: Vec<Vec<f64>>) -> Result<Self> {
        let n = waypoints.len();
        let dof = waypoints.first().map_or(0, Vec::len);
        let mut data = Vec::with_capacity(n * dof);
        for (index, q) in waypoints.iter().enumerate() {
            if q.len() != dof {
                return Err(Error::RaggedWaypoint {
                    index,
                    len: q.len(),
                    expected: dof,
                });
            }
            data.extend_from_slice(q);
        }
        Self::from_flat(n, dof, data)
    }

    /// Builds a trajectory from `n * dof` values stored waypoint after waypoint.
    pub fn from_flat(n: usize, dof: usize, data: Vec<f64>) -> Result<Self> {
        if n < 3 {
            return Err(Error::TooFewWaypoints { n });
        }
        if dof == 0 {
            return Err(Error::NoJoints);
        }
        if data.len() != n * dof {
            return Err(Error::RaggedWaypoint {
                index: data.len() / dof,
                len: data.len() % dof,
                expected: dof,
            });
        }
        let mut bound = 0.0f64;
        for (k, &value) in data.iter().enumerate() {
            check_finite(value, || format!("waypoint {}, joint {}", k / dof, k % dof))?;
            bound = bound.max(value.abs());
        }
        Ok(Self {
            n,
            dof,
            data,
            bound,
        })
    }

    /// The straight line in joint space from `start` to `goal` with `n` evenly spaced waypoints.
    pub fn straight_line(start: &[f64], goal: &[f64], n: usize) -> Result<Self> {
        if goal.len() != start.len() {
            return Err(Error::RaggedWaypoint {
                index: n.saturating_sub(1),
                len: goal.len(),
                expected: start.len(),
            });
        }
        if n < 3 {
            return Err(Error::TooFewWaypoints { n });
        }
        let last = (n - 1) as f64;
        let mut data = Vec::with_capacity(n * start.len());
        for t in 0..n {
            let s = t as f64 / last;
            data.extend(start.iter().zip(goal).map(|(a, b)| a + s * (b - a)));
        }
        Self::from_flat(n, start.len(), data)
    }

    /// The number of waypoints, n = T + 1.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: a trajectory has at least three waypoints. Present for API symmetry.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The goal's index, T = n - 1.
    pub fn last_index(&self) -> usize {
        self.n - 1
    }

    /// The number of joints, D.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Waypoint `t`, a slice of `dof` values. Panics if `t >= len()`.
    pub fn waypoint(&self, t: usize) -> &[f64] {
        &self.data[t * self.dof..(t + 1) * self.dof]
    }

    /// The start, q_0.
    pub fn start(&self) -> &[f64] {
        self.waypoint(0)
    }

    /// The goal, q_T.
    pub fn goal(&self) -> &[f64] {
        self.waypoint(self.n - 1)
    }

    /// The waypoints in order.
    pub fn waypoints(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        self.data.chunks_exact(self.dof)
    }

    /// All values, waypoint after waypoint (`n * dof` of them).
    pub fn as_flat(&self) -> &[f64] {
        &self.data
    }

    /// The Euclidean (Frobenius) distance to `other`, a trajectory of the same shape: the
    /// square root of the sum of squared differences of every joint at every waypoint.
    ///
    /// ```
    /// use amend_core::Trajectory;
    ///
    /// let a = Trajectory::new(vec![vec![0.0], vec![0.0], vec![0.0]]).unwrap();
    /// let b = Trajectory::new(vec![vec![0.0], vec![3.0], vec![4.0]]).unwrap();
    /// assert_eq!(a.distance(&b), 5.0);
    /// ```
    ///
    /// # Panics
    ///
    /// If the shapes differ.
    pub fn distance(&self, other: &Trajectory) -> f64 {
        assert_eq!(
            (self.len(), self.dof()),
            (other.len(), other.dof()),
            "the distance between trajectories of different shapes"
        );
        self.data
            .iter()
            .zip(&other.data)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt()
    }

    /// Replaces waypoint `t`, checking its length and finiteness.
    pub fn set_waypoint(&mut self, t: usize, q: &[f64]) -> Result<()> {
        if t >= self.n {
            return Err(Error::CorrectionOutOfRange {
                index: t,
                n: self.n,
                last: self.n - 1,
            });
        }
        if q.len() != self.dof {
            return Err(Error::RaggedWaypoint {
                index: t,
                len: q.len(),
                expected: self.dof,
            });
        }
        for (j, &v) in q.iter().enumerate() {
            check_finite(v, || format!("waypoint {t}, joint {j}"))?;
            self.bound = self.bound.max(v.abs());
        }
        self.data[t * self.dof..(t + 1) * self.dof].copy_from_slice(q);
        Ok(())
    }

    /// The waypoints as owned rows (for serialisation and display).
    pub fn to_rows(&self) -> Vec<Vec<f64>> {
        self.waypoints().map(<[f64]>::to_vec).collect()
    }

    /// All values, mutable, and the magnitude bound the caller must keep true. Crate-internal:
    /// callers keep the values finite.
    pub(crate) fn as_flat_mut(&mut self) -> (&mut [f64], &mut f64) {
        (&mut self.data, &mut self.bound)
    }

    /// The largest absolute joint value difference to `other`, or infinity if the shapes differ.
    pub fn max_abs_diff(&self, other: &Trajectory) -> f64 {
        if self.n != other.n || self.dof != other.dof {
            return f64::INFINITY;
        }
        self.data
            .iter()
            .zip(&other.data)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_short_ragged_and_non_finite_input() {
        let err = Trajectory::new(vec![vec![0.0], vec![1.0]]).unwrap_err();
        assert!(err.to_string().contains("at least 3 waypoints"), "{err}");
        assert!(err.to_string().contains("got 2"), "{err}");

        let err = Trajectory::new(vec![vec![0.0, 1.0], vec![1.0], vec![2.0, 3.0]]).unwrap_err();
        assert_eq!(
            err,
            Error::RaggedWaypoint {
                index: 1,
                len: 1,
                expected: 2
            }
        );

        let err = Trajectory::new(vec![vec![0.0], vec![f64::NAN], vec![1.0]]).unwrap_err();
        assert!(
            err.to_string().contains("waypoint 1, joint 0 is NaN"),
            "{err}"
        );

        let err = Trajectory::new(vec![vec![], vec![], vec![]]).unwrap_err();
        assert_eq!(err, Error::NoJoints);
    }

    #[test]
    fn json_round_trip_and_unknown_fields() {
        let xi = Trajectory::straight_line(&[0.0, 1.0], &[2.0, 3.0], 3).unwrap();
        let text = serde_json::to_string(&xi).unwrap();
        assert_eq!(text, r#"{"waypoints":[[0.0,1.0],[1.0,2.0],[2.0,3.0]]}"#);
        let back: Trajectory = serde_json::from_str(&text).unwrap();
        assert_eq!(back, xi);
        let err =
            serde_json::from_str::<Trajectory>(r#"{"waypoints":[[0],[1],[2]],"x":1}"#).unwrap_err();
        assert!(err.to_string().contains("unknown field `x`"), "{err}");
        let err = serde_json::from_str::<Trajectory>(r#"{"waypoints":[[0],[1]]}"#).unwrap_err();
        assert!(err.to_string().contains("at least 3 waypoints"), "{err}");
    }
}
