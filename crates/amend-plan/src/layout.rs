//! How a trajectory's interior waypoints are laid out as the solvers' variables. Below the
//! problem (which builds constraint rows in this layout) and the solvers alike.

/// The interior waypoints are the variables: variable (t - 1) * dof + j is joint j of waypoint
/// t, for t = 1 ..= n - 2.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    pub n: usize,
    pub dof: usize,
}

impl Layout {
    /// The number of variables.
    pub fn variables(&self) -> usize {
        (self.n - 2) * self.dof
    }

    /// The variable of joint j at waypoint t, if t is interior.
    pub fn variable(&self, t: usize, j: usize) -> Option<usize> {
        (t >= 1 && t + 1 < self.n).then(|| (t - 1) * self.dof + j)
    }

    /// Index of variable v in a full trajectory's flat layout.
    pub fn flat(&self, v: usize) -> usize {
        v + self.dof
    }

    /// The limits of variable v.
    pub fn bounds<'a>(&self, lower: &'a [f64], upper: &'a [f64], v: usize) -> (f64, f64) {
        let j = v % self.dof;
        (lower[j], upper[j])
    }
}
