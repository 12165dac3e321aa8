//! Tukey's HSD: every pair of means compared with the studentized range, the family's error
//! rate held at alpha.
//!
//! For means m_i of n_i observations and an error mean square MSE with df degrees of freedom
//! (from the ANOVA), q_ij = |m_i - m_j| / sqrt(MSE / 2 (1 / n_i + 1 / n_j)) (Tukey-Kramer;
//! with n_i = n_j = n, sqrt(MSE / n)), p_ij = P(Q(k, df) > q_ij) for k means, and the honestly
//! significant difference is q(alpha; k, df) sqrt(MSE / 2 (1 / n_i + 1 / n_j)). The studentized
//! range distribution is anofox-statistics' `ptukey` / `qtukey`, ports of R's (AS 190), tested
//! here against published table values and, for two means (where Q = sqrt(2) |T|), against the
//! t distribution integrated independently.

use anofox_statistics::{ptukey, qtukey};
use serde::Serialize;

/// The family-wise error rate of the honestly significant difference.
pub const ALPHA: f64 = 0.05;

/// A mean compared: its name, value and observations.
#[derive(Debug, Clone, PartialEq)]
pub struct Mean {
    /// Its name ("velocity").
    pub name: String,
    /// The mean.
    pub value: f64,
    /// The observations it averages.
    pub n: usize,
}

/// One pair of means.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// The first mean's name (earlier in the given order).
    pub first: String,
    /// The second's.
    pub second: String,
    /// second - first.
    pub difference: f64,
    /// The studentized range statistic.
    pub q: f64,
    /// The error's degrees of freedom.
    pub df: f64,
    /// P(Q(k, df) > q), family-wise for the k means.
    pub p: f64,
    /// The honestly significant difference at [`ALPHA`]: |difference| above it is significant.
    pub hsd: f64,
}

/// Tukey's HSD of every pair of `means` against the error mean square `mse` on `df` degrees
/// of freedom. Pairs are (0, 1), (0, 2), ..., (1, 2), ...
pub fn tukey_hsd(means: &[Mean], mse: f64, df: f64) -> Vec<Comparison> {
    let k = means.len() as f64;
    let critical = qtukey(1.0 - ALPHA, k, df, 1.0, true);
    let mut out = Vec::new();
    for (i, a) in means.iter().enumerate() {
        for b in &means[i + 1..] {
            let se = (mse / 2.0 * (1.0 / a.n as f64 + 1.0 / b.n as f64)).sqrt();
            let difference = b.value - a.value;
            let q = difference.abs() / se;
            out.push(Comparison {
                first: a.name.clone(),
                second: b.name.clone(),
                difference,
                q,
                df,
                p: ptukey(q, k, df, 1.0, false),
                hsd: critical * se,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::split_plot::reference::{ln_gamma_half, simpson};

    /// P(|T| < x) for Student's t with `df` degrees of freedom, by integrating its density.
    fn t_within(x: f64, df: u32) -> f64 {
        let nu = f64::from(df);
        let ln_c =
            ln_gamma_half(df + 1) - ln_gamma_half(df) - 0.5 * (nu * std::f64::consts::PI).ln();
        2.0 * simpson(
            |t| (ln_c - (nu + 1.0) / 2.0 * (1.0 + t * t / nu).ln()).exp(),
            0.0,
            x,
            20_000,
        )
    }

    #[test]
    fn critical_values_match_published_tables() {
        // Harter (1960) / every textbook's table of q(0.05; k, df), printed to 3 decimals;
        // R's qtukey stops its secant at 1e-4, so within 1e-3.
        for (k, df, table) in [
            (2.0, 20.0, 2.950),
            (3.0, 10.0, 3.877),
            (4.0, 30.0, 3.845),
            (5.0, 60.0, 3.977),
        ] {
            let q = qtukey(0.95, k, df, 1.0, true);
            assert!(
                (q - table).abs() < 1e-3,
                "q(0.05; {k}, {df}) = {q}, table {table}"
            );
            // And the distribution at the table's value is 0.95 to the table's rounding.
            let p = ptukey(table, k, df, 1.0, true);
            assert!((p - 0.95).abs() < 5e-4, "P(Q({k}, {df}) < {table}) = {p}");
        }
    }

    #[test]
    fn two_means_are_the_t_distribution() {
        // With two means Q = sqrt(2) |T|: P(Q < q) = P(|T| < q / sqrt 2).
        for (q, df) in [(1.0, 5), (2.95, 20), (4.2, 9), (0.3, 40)] {
            let by_t = t_within(q / 2f64.sqrt(), df);
            let p = ptukey(q, 2.0, f64::from(df), 1.0, true);
            assert!((p - by_t).abs() < 1e-9, "q {q}, df {df}: {p} vs {by_t}");
        }
    }

    #[test]
    fn the_comparisons_by_hand() {
        let mean = |name: &str, value: f64, n: usize| Mean {
            name: name.into(),
            value,
            n,
        };
        let means = [mean("a", 1.0, 8), mean("b", 1.5, 8), mean("c", 3.0, 4)];
        let c = tukey_hsd(&means, 0.8, 17.0);
        assert_eq!(c.len(), 3);
        // a vs b: se = sqrt(0.8 / 8) = sqrt(0.1); a vs c: sqrt(0.4 (1/8 + 1/4)) = sqrt(0.15).
        assert!((c[0].q - 0.5 / 0.1f64.sqrt()).abs() < 1e-12);
        assert!((c[1].q - 2.0 / 0.15f64.sqrt()).abs() < 1e-12);
        assert_eq!((c[1].first.as_str(), c[1].second.as_str()), ("a", "c"));
        assert_eq!(c[2].difference, 1.5);
        let critical = qtukey(0.95, 3.0, 17.0, 1.0, true);
        assert!((c[1].hsd - critical * 0.15f64.sqrt()).abs() < 1e-12);
        assert!((c[1].p - ptukey(c[1].q, 3.0, 17.0, 1.0, false)).abs() < 1e-15);
        // Significant exactly when the difference exceeds the HSD.
        for x in &c {
            assert_eq!(x.p < ALPHA, x.difference.abs() > x.hsd, "{x:?}");
        }
    }
}
