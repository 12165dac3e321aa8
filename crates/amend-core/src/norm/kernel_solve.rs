//! Influence from a kernel G = A^{-1}: P = G[:, S] (G[S, S])^{-1} E_C, where E_C picks the
//! corrected columns of the pinned set S. Costs O(|S|^3 + n |S|) per extrapolation.

use nalgebra::DMatrix;

use crate::constraints::Constraints;
use crate::error::{Error, Result};

/// The largest 1-norm condition number of G[S, S] we solve with. Above it the relative error of
/// the extrapolation could exceed about 1e-10 (condition times machine epsilon).
pub(crate) const CONDITION_LIMIT: f64 = 1e6;

/// A kernel that can hand out its entries and add multiples of its columns.
pub(crate) trait Kernel {
    /// G[i, j].
    fn entry(&self, i: usize, j: usize) -> f64;
    /// out[t] += w * G[t, j] for every t.
    fn add_column(&self, j: usize, w: f64, out: &mut [f64]);
}

fn norm1(m: &DMatrix<f64>) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The influence matrix for kernel `g`, refusing ill-conditioned pinned sets.
pub(crate) fn kernel_influence(
    constraints: &Constraints,
    label: impl FnOnce() -> String,
    hint: &str,
    g: &impl Kernel,
) -> Result<DMatrix<f64>> {
    let fixed = constraints.fixed();
    let s = fixed.len();
    let g_ss = DMatrix::from_fn(s, s, |a, b| g.entry(fixed[a], fixed[b]));
    let norm = norm1(&g_ss);
    // One correction pins 2 or 3 waypoints: nalgebra inverts those in closed form, which is
    // fast and as accurate as Cholesky at these sizes. Larger systems go through Cholesky,
    // which stays accurate up to the condition limit where a 4 x 4 cofactor formula does not.
    let inverse = if s <= 3 {
        g_ss.try_inverse()
    } else {
        g_ss.cholesky().map(|c| c.inverse())
    };
    let condition = inverse
        .as_ref()
        .map_or(f64::INFINITY, |inv| norm * norm1(inv));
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
    for j in 0..corrected.len() {
        let slot = constraints.corrected_slot(j);
        let column = &mut p.as_mut_slice()[j * n..(j + 1) * n];
        for (&f, &w) in fixed.iter().zip(inverse.column(slot).iter()) {
            g.add_column(f, w, column);
        }
        // Pinned rows are exact: the corrected waypoint moves by 1, the others not at all.
        for (k, &f) in fixed.iter().enumerate() {
            column[f] = if k == slot { 1.0 } else { 0.0 };
        }
    }
    Ok(p)
}
