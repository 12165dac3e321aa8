//! The paper's model (`amend study analyze --model paper`), beside the split-plot the analysis
//! runs by default.
//!
//! Zhang and Dragan report, for 26 participants, two norms and six plans (312 observations),
//! the between effects on F(1, 22) and every within effect on F(., 277). 22 is the
//! participants within the 4 scene x instruction groups; 277 is no split-plot error term: the
//! within-participant part has 312 - 26 = 286 df, less 9 df of within effects (norm 1, time 5,
//! norm x scene, norm x instruction, norm x scene x instruction 1 each). That is
//! `aov(cost ~ scene * instruction * norm + time + Error(participant))` in R: two strata.
//!
//! - **Between participants**: each participant's total over their within cells, scaled by
//!   1 / sqrt(cells) (so sums of squares are on the observations' scale), against the full
//!   factorial of the between factors; each between effect against the participants within
//!   groups (df N - G).
//! - **Within participants**: every observation, with the participants as a fixed effect (which
//!   takes up everything between them), the first within factor (the norm) crossed with every
//!   between factor and interaction, further within factors (time) as main effects only; every
//!   within effect against one pooled within-participant residual (df N_obs - N - its
//!   parameters), which keeps what the model leaves out (norm x time, time x the between
//!   factors, the participants' own norm and time effects).
//!
//! Both strata: sum-to-zero coding, Type III sums of squares by the Wald form,
//!
//! ```text
//! b = (X'X)^-1 X'y,  SS_E = b_E' [(X'X)^-1]_EE^-1 b_E,  SS_res = |y - X b|^2
//! F = (SS_E / df_E) / (SS_res / df_res)
//! ```
//!
//! Pooling assumes the omitted interactions absent and one error for every within effect; the
//! split-plot (the default) gives each within effect its own error term, the participants'
//! interaction with it, which is the right model for this design. The paper's is offered only to
//! put a lab's table beside the paper's (docs/STUDIO.md, "Which model").

use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, FisherSnedecor};

use super::split_plot::{Between, Effect, Unsupported, Within};

/// The paper's model's table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pooled {
    /// Observations (participants x within cells).
    pub observations: usize,
    /// Participants.
    pub participants: usize,
    /// The crossed factors (between, then the first within factor) with their levels.
    pub crossed: Vec<(String, Vec<String>)>,
    /// The factors entered as main effects only (the other within factors).
    pub main_only: Vec<(String, Vec<String>)>,
    /// Factors left out for having one level in the data.
    pub dropped: Vec<String>,
    /// Every effect: the between ones against the participants within groups, the within
    /// ones against the pooled within-participant residual.
    pub effects: Vec<Effect>,
}

/// The error term of the between effects.
pub const BETWEEN_ERROR: &str = "participants within groups";
/// The error term of every within effect.
pub const WITHIN_ERROR: &str = "pooled within-participant residual";

/// One term of a stratum's model: the factors (indices into the used factors) it crosses.
struct Term {
    factors: Vec<usize>,
}

/// A used factor: its name, its sorted levels, each observation's level.
type Factor = (String, Vec<String>, Vec<usize>);

/// Fits the paper's model to `values` (one row per participant, one value per within cell, the
/// first within factor's level changing slowest, as [`super::split_plot::split_plot`] takes
/// them).
pub fn pooled(
    between: &[Between],
    within: &[Within],
    values: &[Vec<f64>],
) -> Result<Pooled, Unsupported> {
    let (n, cells_within) = super::split_plot::check_values(within, values)?;
    let rows = n * cells_within;
    let within_index = |c: usize, k: usize| -> usize {
        // The level of within factor k in within cell c (the first factor slowest).
        let inner: usize = within[k + 1..].iter().map(|w| w.levels.len()).product();
        (c / inner) % within[k].levels.len()
    };
    // The factors, each observation's level; between factors first.
    let mut dropped = Vec::new();
    let mut factors: Vec<Factor> = Vec::new();
    for b in between {
        let mut levels = b.levels.clone();
        levels.sort();
        levels.dedup();
        if levels.len() < 2 {
            dropped.push(b.name.clone());
            continue;
        }
        let of: Vec<usize> = (0..rows)
            .map(|r| {
                levels
                    .binary_search(&b.levels[r / cells_within])
                    .expect("a level of the list")
            })
            .collect();
        factors.push((b.name.clone(), levels, of));
    }
    let n_between = factors.len();
    let mut norm_used = false;
    for (k, w) in within.iter().enumerate() {
        if w.levels.len() < 2 {
            dropped.push(w.name.clone());
            continue;
        }
        norm_used |= k == 0;
        let of: Vec<usize> = (0..rows)
            .map(|r| within_index(r % cells_within, k))
            .collect();
        factors.push((w.name.clone(), w.levels.clone(), of));
    }
    if factors.is_empty() {
        return Err(Unsupported::NothingToTest);
    }
    let crossed = n_between + usize::from(norm_used);
    if let Some(why) = empty_cell(&factors[..crossed]) {
        return Err(why);
    }
    // Terms: every non-empty subset of the crossed factors, by size, then each further factor
    // alone. Between terms hold only between factors.
    let mut terms: Vec<Term> = Vec::new();
    for size in 1..=crossed {
        for mask in 1u32..(1 << crossed) {
            if mask.count_ones() as usize == size {
                terms.push(Term {
                    factors: (0..crossed).filter(|i| mask & (1 << i) != 0).collect(),
                });
            }
        }
    }
    for k in crossed..factors.len() {
        terms.push(Term { factors: vec![k] });
    }
    let is_between = |t: &Term| t.factors.iter().all(|&k| k < n_between);

    // Between participants: each participant's total over the within cells / sqrt(cells), on
    // one row per participant (observation r = s * cells_within carries the levels).
    let between_terms: Vec<&Term> = terms.iter().filter(|t| is_between(t)).collect();
    let z: Vec<f64> = values
        .iter()
        .map(|v| v.iter().sum::<f64>() / (cells_within as f64).sqrt())
        .collect();
    let participant_rows: Vec<usize> = (0..n).map(|s| s * cells_within).collect();
    let mut effects: Vec<(usize, Effect)> = Vec::new();
    if !between_terms.is_empty() {
        let (x, spans) = design(&factors, &between_terms, &participant_rows, None);
        let fit = fit(&x, &DVector::from_vec(z), BETWEEN_ERROR)?;
        for (term, span) in between_terms.iter().zip(&spans) {
            effects.push((
                index_of(&terms, term),
                fit.effect(term, span, &factors, n_between),
            ));
        }
    }
    // Within participants: every observation, the participants as a fixed effect.
    let within_terms: Vec<&Term> = terms.iter().filter(|t| !is_between(t)).collect();
    if !within_terms.is_empty() {
        let all_rows: Vec<usize> = (0..rows).collect();
        let (x, spans) = design(&factors, &within_terms, &all_rows, Some((n, cells_within)));
        let y = DVector::from_fn(rows, |r, _| values[r / cells_within][r % cells_within]);
        let fit = fit(&x, &y, WITHIN_ERROR)?;
        for (term, span) in within_terms.iter().zip(&spans) {
            effects.push((
                index_of(&terms, term),
                fit.effect(term, span, &factors, n_between),
            ));
        }
    }
    effects.sort_by_key(|(k, _)| *k);
    let levels = |range: std::ops::Range<usize>| {
        factors[range]
            .iter()
            .map(|(n, l, _)| (n.clone(), l.clone()))
            .collect()
    };
    Ok(Pooled {
        observations: rows,
        participants: n,
        crossed: levels(0..crossed),
        main_only: levels(crossed..factors.len()),
        dropped,
        effects: effects.into_iter().map(|(_, e)| e).collect(),
    })
}

fn index_of(terms: &[Term], term: &Term) -> usize {
    terms
        .iter()
        .position(|t| t.factors == term.factors)
        .expect("a term of the list")
}

/// The design matrix of `terms` on the observations `rows`, in sum-to-zero coding (a factor of
/// L levels gives L - 1 columns: level i < L - 1 a 1 in column i, the last level -1 in every
/// column; a term's columns are the products of its factors'), after an intercept, or after
/// one indicator column per participant when `participants` gives (participants, cells per
/// participant). Also each term's columns.
fn design(
    factors: &[Factor],
    terms: &[&Term],
    rows: &[usize],
    participants: Option<(usize, usize)>,
) -> (DMatrix<f64>, Vec<std::ops::Range<usize>>) {
    let coding = |k: usize, r: usize| -> Vec<f64> {
        let (_, levels, of) = &factors[k];
        let l = levels.len();
        (0..l - 1)
            .map(|i| match of[r] {
                level if level == i => 1.0,
                level if level == l - 1 => -1.0,
                _ => 0.0,
            })
            .collect()
    };
    let columns = |term: &Term, r: usize| -> Vec<f64> {
        term.factors.iter().fold(vec![1.0], |acc, &k| {
            let codes = coding(k, r);
            acc.iter()
                .flat_map(|a| codes.iter().map(move |c| a * c))
                .collect()
        })
    };
    let lead = participants.map_or(1, |(n, _)| n);
    let mut spans = Vec::new();
    let mut width = lead;
    for term in terms {
        let w = columns(term, rows[0]).len();
        spans.push(width..width + w);
        width += w;
    }
    let mut x = DMatrix::zeros(rows.len(), width);
    for (i, &r) in rows.iter().enumerate() {
        match participants {
            Some((_, cells)) => x[(i, r / cells)] = 1.0,
            None => x[(i, 0)] = 1.0,
        }
        for (term, span) in terms.iter().zip(&spans) {
            for (j, v) in span.clone().zip(columns(term, r)) {
                x[(i, j)] = v;
            }
        }
    }
    (x, spans)
}

/// A least-squares fit of one stratum: the coefficients, their (X'X)^-1, the residual.
struct Fit {
    b: DVector<f64>,
    inverse: DMatrix<f64>,
    ss_error: f64,
    df_error: f64,
    error: &'static str,
}

fn fit(x: &DMatrix<f64>, y: &DVector<f64>, error: &'static str) -> Result<Fit, Unsupported> {
    let (rows, width) = x.shape();
    if rows <= width {
        return Err(Unsupported::NoResidual {
            error: format!("{error} ({rows} observations, {width} parameters)"),
        });
    }
    let Some(cholesky) = (x.transpose() * x).cholesky() else {
        return Err(Unsupported::NoResidual {
            error: format!("{error} (the design is singular)"),
        });
    };
    let inverse = cholesky.inverse();
    let b = &inverse * (x.transpose() * y);
    let ss_error = (y - x * &b).norm_squared();
    let scale = y.iter().map(|v| v * v).sum::<f64>().max(f64::MIN_POSITIVE);
    if ss_error <= 1e-24 * scale {
        return Err(Unsupported::NoResidual {
            error: error.into(),
        });
    }
    Ok(Fit {
        b,
        inverse,
        ss_error,
        df_error: (rows - width) as f64,
        error,
    })
}

impl Fit {
    /// The Type III test of the term whose coefficients are `span`.
    fn effect(
        &self,
        term: &Term,
        span: &std::ops::Range<usize>,
        factors: &[Factor],
        n_between: usize,
    ) -> Effect {
        let be = self.b.rows(span.start, span.len()).into_owned();
        let v = self
            .inverse
            .view((span.start, span.start), (span.len(), span.len()))
            .into_owned();
        let v_inv = v
            .cholesky()
            .map(|c| c.inverse())
            .expect("a principal block of an SPD inverse is SPD");
        let ss = (be.transpose() * v_inv * &be)[(0, 0)];
        let df = span.len() as f64;
        let f = (ss / df) / (self.ss_error / self.df_error);
        let p = FisherSnedecor::new(df, self.df_error)
            .map(|d| d.sf(f))
            .unwrap_or(f64::NAN);
        let name = |k: &usize| factors[*k].0.clone();
        Effect {
            name: term
                .factors
                .iter()
                .map(name)
                .collect::<Vec<_>>()
                .join(" x "),
            between: term
                .factors
                .iter()
                .filter(|&&k| k < n_between)
                .map(name)
                .collect(),
            within: term
                .factors
                .iter()
                .filter(|&&k| k >= n_between)
                .map(name)
                .collect(),
            ss,
            df,
            error: self.error.into(),
            ss_error: self.ss_error,
            df_error: self.df_error,
            f,
            p,
            partial_eta_squared: ss / (ss + self.ss_error),
        }
    }
}

/// A crossed cell with no observation (which would make X'X singular), if there is one.
fn empty_cell(crossed: &[Factor]) -> Option<Unsupported> {
    let rows = crossed.first().map_or(0, |(_, _, of)| of.len());
    let sizes: Vec<usize> = crossed.iter().map(|(_, l, _)| l.len()).collect();
    let count: usize = sizes.iter().product();
    let mut seen = vec![false; count];
    for r in 0..rows {
        let cell = crossed
            .iter()
            .zip(&sizes)
            .fold(0, |acc, ((_, _, of), size)| acc * size + of[r]);
        seen[cell] = true;
    }
    let missing = seen.iter().position(|s| !s)?;
    let mut rest = missing;
    let mut parts = vec![String::new(); crossed.len()];
    for (i, size) in sizes.iter().enumerate().rev() {
        parts[i] = format!("{}={}", crossed[i].0, crossed[i].1[rest % size]);
        rest /= size;
    }
    Some(Unsupported::SmallCell {
        cell: parts.join(", "),
        participants: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Least squares by QR (another route than the normal equations of `fit`): R b = Q' y.
    fn sse(x: &DMatrix<f64>, y: &DVector<f64>) -> f64 {
        let qr = x.clone().qr();
        let qty = qr.q().transpose() * y;
        let b = qr
            .r()
            .solve_upper_triangular(&qty)
            .expect("full column rank");
        (y - x * b).norm_squared()
    }

    /// The long data, built here from scratch: per observation its participant and its levels
    /// of scene, instruction, norm and time.
    struct Long {
        y: DVector<f64>,
        participant: Vec<usize>,
        levels: Vec<[usize; 4]>,
        participants: usize,
    }

    const SIZES: [usize; 4] = [2, 2, 2, 3];

    /// Sum-to-zero columns of `terms` (factor indices into scene, instruction, norm, time) on
    /// the observations `rows`, after `lead` (one column per participant, or an intercept).
    fn columns(long: &Long, terms: &[&[usize]], rows: &[usize], dummies: bool) -> DMatrix<f64> {
        let code = |k: usize, level: usize| -> Vec<f64> {
            (0..SIZES[k] - 1)
                .map(|i| {
                    if level == i {
                        1.0
                    } else if level == SIZES[k] - 1 {
                        -1.0
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let mut cols: Vec<Vec<f64>> = Vec::new();
        if dummies {
            for s in 0..long.participants {
                cols.push(
                    rows.iter()
                        .map(|&r| f64::from(u8::from(long.participant[r] == s)))
                        .collect(),
                );
            }
        } else {
            cols.push(vec![1.0; rows.len()]);
        }
        for term in terms {
            let per_row: Vec<Vec<f64>> = rows
                .iter()
                .map(|&r| {
                    term.iter().fold(vec![1.0], |acc, &k| {
                        let codes = code(k, long.levels[r][k]);
                        acc.iter()
                            .flat_map(|x| codes.iter().map(move |c| x * c))
                            .collect()
                    })
                })
                .collect();
            for j in 0..per_row[0].len() {
                cols.push(per_row.iter().map(|c| c[j]).collect());
            }
        }
        DMatrix::from_fn(rows.len(), cols.len(), |r, c| cols[c][r])
    }

    /// Participants in a 2 x 2 between design (cell sizes `cells`), 2 norms, `times` plans.
    fn data(
        cells: [usize; 4],
        times: usize,
        seed: u64,
    ) -> (Vec<Between>, Vec<Within>, Vec<Vec<f64>>, Long) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (mut scene, mut instruction, mut values) = (Vec::new(), Vec::new(), Vec::new());
        let (mut ys, mut participant, mut levels) = (Vec::new(), Vec::new(), Vec::new());
        let mut s = 0;
        for (cell, &count) in cells.iter().enumerate() {
            for _ in 0..count {
                let (a, b) = (cell / 2, cell % 2);
                scene.push(["s1", "s2"][a].to_string());
                instruction.push(["anywhere", "largest"][b].to_string());
                let own = rng.random_range(-0.3..0.3);
                let mut row = Vec::new();
                for norm in 0..2 {
                    for time in 0..times {
                        let v = 1.0 + own + 0.5 * a as f64 - 0.3 * norm as f64 * (1 + a) as f64
                            + 0.2 * time as f64
                            + rng.random_range(-0.5..0.5);
                        row.push(v);
                        ys.push(v);
                        participant.push(s);
                        levels.push([a, b, norm, time]);
                    }
                }
                values.push(row);
                s += 1;
            }
        }
        let between = vec![
            Between {
                name: "scene".into(),
                levels: scene,
            },
            Between {
                name: "instruction".into(),
                levels: instruction,
            },
        ];
        let within = vec![
            Within {
                name: "norm".into(),
                levels: vec!["euclidean".into(), "velocity".into()],
            },
            Within {
                name: "time".into(),
                levels: (0..times).map(|t| t.to_string()).collect(),
            },
        ];
        let long = Long {
            y: DVector::from_vec(ys),
            participant,
            levels,
            participants: s,
        };
        (between, within, values, long)
    }

    const BETWEEN: [&[usize]; 3] = [&[0], &[1], &[0, 1]];
    const WITHIN: [&[usize]; 5] = [&[2], &[0, 2], &[1, 2], &[0, 1, 2], &[3]];

    /// Every effect against a model comparison by QR on data built here: drop the term's
    /// columns and refit; Type III is the residual's increase.
    fn check(cells: [usize; 4], seed: u64) {
        let (between, within, values, long) = data(cells, 3, seed);
        let table = pooled(&between, &within, &values).unwrap();
        let names: Vec<&str> = table.effects.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "scene",
                "instruction",
                "norm",
                "scene x instruction",
                "scene x norm",
                "instruction x norm",
                "scene x instruction x norm",
                "time"
            ]
        );
        let effect = |name: &str| table.effects.iter().find(|e| e.name == name).unwrap();
        let close = |a: f64, b: f64, what: &str| {
            assert!(
                (a - b).abs() < 1e-9 * b.abs().max(1.0),
                "{what}: {a} vs {b}"
            );
        };
        // Within participants: every observation, one indicator column per participant.
        let all: Vec<usize> = (0..long.y.len()).collect();
        let full = sse(&columns(&long, &WITHIN, &all, true), &long.y);
        let names = [
            "norm",
            "scene x norm",
            "instruction x norm",
            "scene x instruction x norm",
            "time",
        ];
        for (k, name) in names.iter().enumerate() {
            let reduced: Vec<&[usize]> = WITHIN
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != k)
                .map(|(_, t)| *t)
                .collect();
            let reference = sse(&columns(&long, &reduced, &all, true), &long.y) - full;
            close(effect(name).ss, reference, name);
            close(effect(name).ss_error, full, "within residual");
            assert_eq!(effect(name).error, WITHIN_ERROR);
        }
        let n = long.participants as f64;
        let df_within = long.y.len() as f64 - n - 1.0 - 3.0 - 2.0;
        assert_eq!(effect("norm").df_error, df_within);
        // Between participants: the participants' totals / sqrt(cells), one row each.
        let firsts: Vec<usize> = (0..long.participants).map(|s| s * 6).collect();
        let z = DVector::from_iterator(
            long.participants,
            values.iter().map(|v| v.iter().sum::<f64>() / 6f64.sqrt()),
        );
        let full = sse(&columns(&long, &BETWEEN, &firsts, false), &z);
        for (k, name) in ["scene", "instruction", "scene x instruction"]
            .iter()
            .enumerate()
        {
            let reduced: Vec<&[usize]> = BETWEEN
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != k)
                .map(|(_, t)| *t)
                .collect();
            let reference = sse(&columns(&long, &reduced, &firsts, false), &z) - full;
            close(effect(name).ss, reference, name);
            close(effect(name).ss_error, full, "between residual");
            assert_eq!(effect(name).df_error, n - 4.0);
            assert_eq!(effect(name).error, BETWEEN_ERROR);
        }
    }

    #[test]
    fn every_effect_equals_a_model_comparison_by_qr_balanced_and_not() {
        check([3, 3, 3, 3], 1);
        check([2, 4, 3, 5], 2);
        check([6, 2, 2, 3], 3);
    }

    #[test]
    fn the_paper_s_degrees_of_freedom_and_a_balanced_table_by_hand() {
        // The paper: 26 participants in 4 groups, 2 norms, 6 plans: F(1, 22) between,
        // F(5, 277) and F(1, 277) within.
        let (between, within, values, _) = data([7, 6, 7, 6], 6, 5);
        let table = pooled(&between, &within, &values).unwrap();
        assert_eq!((table.observations, table.participants), (312, 26));
        let df = |name: &str| {
            let e = table.effects.iter().find(|e| e.name == name).unwrap();
            (e.df, e.df_error)
        };
        assert_eq!(df("scene"), (1.0, 22.0));
        assert_eq!(df("instruction"), (1.0, 22.0));
        assert_eq!(df("time"), (5.0, 277.0));
        assert_eq!(df("norm"), (1.0, 277.0));
        assert_eq!(df("scene x norm"), (1.0, 277.0));

        // Balanced: the within effects are orthogonal, so the within-participant sum of
        // squares splits exactly into them and the residual; time's is the textbook one.
        let (between, within, values, long) = data([3, 3, 3, 3], 3, 7);
        let table = pooled(&between, &within, &values).unwrap();
        let mut within_total = 0.0;
        for v in &values {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            within_total += v.iter().map(|x| (x - m).powi(2)).sum::<f64>();
        }
        let within_effects: f64 = table
            .effects
            .iter()
            .filter(|e| !e.within.is_empty())
            .map(|e| e.ss)
            .sum();
        let residual = table
            .effects
            .iter()
            .find(|e| e.name == "time")
            .unwrap()
            .ss_error;
        assert!((within_effects + residual - within_total).abs() < 1e-10 * within_total);
        let grand = long.y.mean();
        let mut by_hand = 0.0;
        for t in 0..3 {
            let of: Vec<f64> = long
                .levels
                .iter()
                .zip(long.y.iter())
                .filter(|(l, _)| l[3] == t)
                .map(|(_, y)| *y)
                .collect();
            let m = of.iter().sum::<f64>() / of.len() as f64;
            by_hand += of.len() as f64 * (m - grand).powi(2);
        }
        let time = table.effects.iter().find(|e| e.name == "time").unwrap();
        assert!(
            (time.ss - by_hand).abs() < 1e-10,
            "{} vs {by_hand}",
            time.ss
        );
    }

    #[test]
    fn an_empty_crossed_cell_and_a_value_not_finite_are_named() {
        let (between, within, values, _) = data([3, 0, 3, 3], 3, 4);
        let err = pooled(&between, &within, &values).unwrap_err();
        assert!(
            err.to_string().contains("scene=s1, instruction=largest"),
            "{err}"
        );
        let (between, within, mut values, _) = data([3, 3, 3, 3], 3, 4);
        values[1][2] = f64::INFINITY;
        assert!(matches!(
            pooled(&between, &within, &values),
            Err(Unsupported::NotFinite { row: 1, .. })
        ));
    }
}
