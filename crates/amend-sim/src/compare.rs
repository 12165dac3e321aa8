//! Paired comparisons of interpretations on the same environments: which differences between
//! norms in a cell are more than the luck of 25 environments.
//!
//! In a cell every norm runs on the same environments (and the same simulated user), so the
//! comparison is paired. Each run is scored by its mean normalised cost over iterations 1..N
//! (its regret over N). Per cell: each norm's median score with a percentile bootstrap
//! confidence interval, and for every pair of norms the Wilcoxon signed-rank test on the
//! per-environment differences (two-sided; exact without ties for fewer than 50 pairs, else
//! the normal approximation with continuity correction, as R's `wilcox.test`), its p-values
//! Holm-corrected across the cell's pairs. Both from anofox-statistics.

use std::collections::BTreeMap;

use anofox_statistics::{Alternative, PAdjustMethod, bootstrap_ci, p_adjust, wilcoxon_signed_rank};
use serde::Serialize;

use crate::error::SimError;
use crate::results::ResultRow;

/// One norm's runs in a cell.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NormSummary {
    /// The interpretation's label.
    pub norm: String,
    /// Runs (environments or participants).
    pub runs: usize,
    /// The median over runs of the mean normalised cost over iterations 1..N.
    pub median: f64,
    /// The bootstrap confidence interval of that median.
    pub ci: [f64; 2],
}

/// One pair of norms in a cell.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairTest {
    /// The first norm.
    pub a: String,
    /// The second norm.
    pub b: String,
    /// Paired runs.
    pub pairs: usize,
    /// The median of the per-run differences a - b.
    pub median_difference: f64,
    /// Wilcoxon signed-rank p-value (1 when every difference is 0).
    pub p: f64,
    /// Holm-corrected across the cell's pairs.
    pub p_holm: f64,
    /// p_holm < alpha.
    pub significant: bool,
}

/// A cell: one (experiment, scene, types, instances, hidden, learner, user).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellComparison {
    /// "sim" or "study".
    pub experiment: String,
    /// "random" or the study scene.
    pub scene: String,
    /// K.
    pub types: usize,
    /// M.
    pub instances: usize,
    /// H.
    pub hidden: usize,
    /// The learner.
    pub learner: String,
    /// The user model.
    pub user: String,
    /// Every norm, lowest median first.
    pub norms: Vec<NormSummary>,
    /// Every pair, in the order of `norms`.
    pub pairs: Vec<PairTest>,
}

impl CellComparison {
    /// The norms whose difference from the lowest median is not significant (the lowest
    /// included).
    pub fn tied_with_best(&self) -> Vec<&str> {
        let best = &self.norms[0].norm;
        let mut tied = vec![best.as_str()];
        for n in &self.norms[1..] {
            let pair = self
                .pairs
                .iter()
                .find(|p| (&p.a == best && p.b == n.norm) || (&p.b == best && p.a == n.norm));
            if pair.is_some_and(|p| !p.significant) {
                tied.push(&n.norm);
            }
        }
        tied
    }
}

/// How to compare.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareOptions {
    /// The significance level of the Holm-corrected tests.
    pub alpha: f64,
    /// The confidence level of the bootstrap intervals.
    pub confidence: f64,
    /// Bootstrap resamples.
    pub resamples: usize,
    /// Seeds the bootstrap.
    pub seed: u64,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            alpha: 0.05,
            confidence: 0.95,
            resamples: 2000,
            seed: 2019,
        }
    }
}

type CellKey = (String, String, usize, usize, usize, String, String);
/// Run -> (sum of normalised costs over iterations >= 1, their count).
type RunSums = BTreeMap<usize, (f64, usize)>;

/// Every cell of `rows` compared (cells in which only one norm ran are left out).
pub fn compare(
    rows: &[ResultRow],
    options: CompareOptions,
) -> Result<Vec<CellComparison>, SimError> {
    if !(options.alpha > 0.0 && options.alpha < 1.0) {
        return Err(SimError::Compare(format!(
            "alpha is {}, expected a level in (0, 1), e.g. 0.05",
            options.alpha
        )));
    }
    if !(options.confidence > 0.0 && options.confidence < 1.0) {
        return Err(SimError::Compare(format!(
            "confidence is {}, expected a level in (0, 1), e.g. 0.95",
            options.confidence
        )));
    }
    let mut scores: BTreeMap<CellKey, BTreeMap<String, RunSums>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.iteration > 0) {
        let key = (
            r.experiment.clone(),
            r.scene.clone(),
            r.types,
            r.instances,
            r.hidden,
            r.learner.clone(),
            r.user.clone(),
        );
        let entry = scores
            .entry(key)
            .or_default()
            .entry(r.norm.clone())
            .or_default()
            .entry(r.environment)
            .or_insert((0.0, 0));
        entry.0 += r.normalized_cost;
        entry.1 += 1;
    }
    let median = |v: &[f64]| crate::median::median(&mut v.to_vec());
    let mut cells = Vec::new();
    for ((experiment, scene, types, instances, hidden, learner, user), by_norm) in scores {
        if by_norm.len() < 2 {
            continue;
        }
        let per_run: BTreeMap<String, BTreeMap<usize, f64>> = by_norm
            .into_iter()
            .map(|(norm, runs)| {
                let means = runs
                    .into_iter()
                    .map(|(run, (sum, count))| (run, sum / count as f64))
                    .collect();
                (norm, means)
            })
            .collect();
        let mut norms = Vec::new();
        for (norm, runs) in &per_run {
            let values: Vec<f64> = runs.values().copied().collect();
            let ci = if values.len() >= 2 {
                let b = bootstrap_ci(
                    &values,
                    median,
                    options.resamples,
                    options.confidence,
                    Some(options.seed),
                )
                .map_err(|e| SimError::Compare(format!("bootstrap of {norm}: {e}")))?;
                [b.conf_int_lower, b.conf_int_upper]
            } else {
                [values[0], values[0]]
            };
            norms.push(NormSummary {
                norm: norm.clone(),
                runs: values.len(),
                median: median(&values),
                ci,
            });
        }
        norms.sort_by(|x, y| x.median.total_cmp(&y.median).then(x.norm.cmp(&y.norm)));
        let mut pairs = Vec::new();
        for (i, x) in norms.iter().enumerate() {
            for y in &norms[i + 1..] {
                let (ra, rb) = (&per_run[&x.norm], &per_run[&y.norm]);
                let shared: Vec<usize> =
                    ra.keys().filter(|k| rb.contains_key(k)).copied().collect();
                let a: Vec<f64> = shared.iter().map(|k| ra[k]).collect();
                let b: Vec<f64> = shared.iter().map(|k| rb[k]).collect();
                let differences: Vec<f64> = a.iter().zip(&b).map(|(p, q)| p - q).collect();
                let p = if differences.iter().all(|d| *d == 0.0) {
                    1.0
                } else {
                    wilcoxon_signed_rank(&a, &b, Alternative::TwoSided, true, true, None, None)
                        .map_err(|e| {
                            SimError::Compare(format!(
                                "Wilcoxon test of {} - {}: {e}",
                                x.norm, y.norm
                            ))
                        })?
                        .p_value
                };
                pairs.push(PairTest {
                    a: x.norm.clone(),
                    b: y.norm.clone(),
                    pairs: shared.len(),
                    median_difference: if differences.is_empty() {
                        0.0
                    } else {
                        median(&differences)
                    },
                    p,
                    p_holm: p,
                    significant: false,
                });
            }
        }
        let raw: Vec<f64> = pairs.iter().map(|p| p.p).collect();
        for (pair, adjusted) in pairs.iter_mut().zip(p_adjust(&raw, PAdjustMethod::Holm)) {
            pair.p_holm = adjusted;
            pair.significant = adjusted < options.alpha;
        }
        cells.push(CellComparison {
            experiment,
            scene,
            types,
            instances,
            hidden,
            learner,
            user,
            norms,
            pairs,
        });
    }
    Ok(cells)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(norm: &str, environment: usize, iteration: usize, cost: f64) -> ResultRow {
        ResultRow {
            experiment: "sim".into(),
            scene: "random".into(),
            types: 1,
            instances: 1,
            hidden: 0,
            environment,
            norm: norm.into(),
            learner: "gradient".into(),
            beta: 1.0,
            user: "largest".into(),
            iteration,
            normalized_cost: cost,
            true_cost: cost,
            weight_error: 0.0,
            regret: 0.0,
            corrected_index: None,
            plan_success: true,
            plan_status: "converged".into(),
            weights: String::new(),
            confidence: None,
            updated_feature: None,
            weight_sd: None,
            update_alignment: None,
            interpretation_error: None,
            belief_mode: None,
            belief: None,
        }
    }

    /// Runs of two iterations each whose mean costs per environment are `scores`.
    fn runs(norm: &str, scores: &[f64]) -> Vec<ResultRow> {
        scores
            .iter()
            .enumerate()
            .flat_map(|(e, &s)| {
                [
                    row(norm, e, 0, 1.0),
                    row(norm, e, 1, s - 0.25),
                    row(norm, e, 2, s + 0.25),
                ]
            })
            .collect()
    }

    /// The exact two-sided signed-rank p-value by enumerating all 2^n sign patterns of the
    /// ranks 1..n (no ties, no zeros): P(|V - n(n+1)/4| >= |v - n(n+1)/4|).
    fn brute_force_p(differences: &[f64]) -> f64 {
        let n = differences.len();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&i, &j| differences[i].abs().total_cmp(&differences[j].abs()));
        let mut rank = vec![0.0; n];
        for (r, &i) in order.iter().enumerate() {
            rank[i] = (r + 1) as f64;
        }
        let v: f64 = (0..n)
            .filter(|&i| differences[i] > 0.0)
            .map(|i| rank[i])
            .sum();
        let centre = (n * (n + 1)) as f64 / 4.0;
        let extreme = (0..1u32 << n)
            .filter(|mask| {
                let w: f64 = (0..n)
                    .filter(|i| mask >> i & 1 == 1)
                    .map(|i| (i + 1) as f64)
                    .sum();
                (w - centre).abs() >= (v - centre).abs() - 1e-9
            })
            .count();
        extreme as f64 / (1u64 << n) as f64
    }

    #[test]
    fn the_tests_agree_with_independent_computations() {
        let a = [0.31, 0.52, 0.18, 0.77, 0.43, 0.95, 0.26, 0.61];
        let b = [0.30, 0.40, 0.25, 0.50, 0.20, 0.60, 0.10, 0.99];
        let c = [0.50, 0.73, 0.40, 0.93, 0.66, 1.20, 0.50, 0.90];
        let mut rows = runs("euclidean", &a);
        rows.extend(runs("velocity", &b));
        rows.extend(runs("rbf:3", &c));
        let cells = compare(&rows, CompareOptions::default()).unwrap();
        assert_eq!(cells.len(), 1);
        let cell = &cells[0];
        let order: Vec<&str> = cell.norms.iter().map(|n| n.norm.as_str()).collect();
        assert_eq!(order, ["velocity", "euclidean", "rbf:3"]);
        // The medians of the per-environment scores.
        let median = |v: &[f64]| {
            let mut s = v.to_vec();
            s.sort_by(f64::total_cmp);
            0.5 * (s[3] + s[4])
        };
        assert!((cell.norms[1].median - median(&a)).abs() < 1e-12);
        for n in &cell.norms {
            assert!(n.ci[0] <= n.median && n.median <= n.ci[1], "{n:?}");
        }
        let scores = |name: &str| match name {
            "euclidean" => a,
            "velocity" => b,
            _ => c,
        };
        let mut raw = Vec::new();
        for pair in &cell.pairs {
            let d: Vec<f64> = scores(&pair.a)
                .iter()
                .zip(scores(&pair.b))
                .map(|(x, y)| x - y)
                .collect();
            let expected = brute_force_p(&d);
            assert!((pair.p - expected).abs() < 1e-12, "{pair:?} vs {expected}");
            raw.push(pair.p);
        }
        // Holm by hand: sort ascending, multiply the i-th smallest by (m - i), running max,
        // capped at 1.
        let mut idx: Vec<usize> = (0..raw.len()).collect();
        idx.sort_by(|&i, &j| raw[i].total_cmp(&raw[j]));
        let mut running: f64 = 0.0;
        let mut holm = vec![0.0; raw.len()];
        for (k, &i) in idx.iter().enumerate() {
            running = running.max(((raw.len() - k) as f64 * raw[i]).min(1.0));
            holm[i] = running;
        }
        for (pair, h) in cell.pairs.iter().zip(&holm) {
            assert!((pair.p_holm - h).abs() < 1e-12, "{pair:?} vs {h}");
            assert_eq!(pair.significant, *h < 0.05);
        }
        // rbf:3 is above euclidean in every environment: p = 2 / 2^8, significant after Holm.
        let worst = cell
            .pairs
            .iter()
            .find(|p| p.b == "rbf:3" && p.a == "euclidean")
            .unwrap();
        assert!(
            (worst.p - 2.0 / 256.0).abs() < 1e-12 && worst.significant,
            "{worst:?}"
        );
        assert!(cell.tied_with_best().contains(&"euclidean"));
        assert!(!cell.tied_with_best().contains(&"rbf:3"));
    }

    #[test]
    fn bad_levels_are_refused_and_identical_runs_are_not_different() {
        let rows = runs("euclidean", &[0.1, 0.2, 0.3]);
        let mut both = rows.clone();
        both.extend(runs("velocity", &[0.1, 0.2, 0.3]));
        let err = compare(
            &both,
            CompareOptions {
                alpha: 1.5,
                ..Default::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("alpha is 1.5, expected a level in (0, 1)"),
            "{err}"
        );
        let cells = compare(&both, CompareOptions::default()).unwrap();
        assert_eq!(cells[0].pairs[0].p, 1.0);
        assert!(!cells[0].pairs[0].significant);
        // One norm alone: nothing to compare.
        assert!(
            compare(&rows, CompareOptions::default())
                .unwrap()
                .is_empty()
        );
    }
}
