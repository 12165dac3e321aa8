//! Influence from a kernel G = A^{-1}: P = G[:, S] (G[S, S])^{-1} E_C, where E_C picks the
//! corrected columns of the pinned set S. Costs O(|S|^3 + n |S|) per extrapolation.

use nalgebra::DMatrix;

use crate::constraints::Constraints;
use crate::error::{Error, Result};

/// The largest 1-norm condition number of G[S, S] we solve with. Above it the relative error of
/// the extrapolation could exceed about 1e-10 (condition times machine epsilon).
pub(crate) const CONDITION_LIMIT: f64 = 1e6;

fn norm1(m: &DMatrix<f64>) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The influence matrix for kernel `g(i, j)`, refusing ill-conditioned pinned sets.
pub(crate) fn kernel_influence(
    constraints: &Constraints,
    label: impl FnOnce() -> String,
    hint: &str,
    g: impl Fn(usize, usize) -> f64,
) -> Result<DMatrix<f64>> {
    let fixed = constraints.fixed();
    let s = fixed.len();
    let g_ss = DMatrix::from_fn(s, s, |a, b| g(fixed[a], fixed[b]));
    let norm = norm1(&g_ss);
    let inverse = g_ss.cholesky().map(|c| c.inverse());
    let condition = inverse.as_ref().map_or(f64::INFINITY, |inv| norm * norm1(inv));
    let inverse = match inverse {
        Some(inv) if condition <= CONDITION_LIMIT => inv,
        _ => {
            return Err(Error::IllConditionedKernel {
                norm: label(),
                indices: fixed.to_vec(),
                condition,
                limit: CONDITION_LIMIT,
                hint: hint.to_string(),
            });
        }
    };

    let n = constraints.n();
    let corrected = constraints.corrected();
    let mut p = DMatrix::zeros(n, corrected.len());
    for (j, &slot) in constraints.corrected_slots().iter().enumerate() {
        let w = inverse.column(slot);
        let mut column = p.column_mut(j);
        let mut next_fixed = 0;
        for t in 0..n {
            if next_fixed < s && fixed[next_fixed] == t {
                // Pinned rows are exact: the corrected waypoint moves by 1, the rest not at all.
                column[t] = if next_fixed == slot { 1.0 } else { 0.0 };
                next_fixed += 1;
            } else {
                column[t] = fixed.iter().zip(w.iter()).map(|(&f, &wk)| g(t, f) * wk).sum();
            }
        }
    }
    Ok(p)
}
