//! A split-plot (mixed) ANOVA: between-subjects factors (each participant in one level of
//! each), within-subjects factors (every participant measured in every combination), and all
//! their interactions, with Type III sums of squares.
//!
//! The model is the textbook split-plot (Kirk, *Experimental Design*, ch. 12; what afex's
//! `aov_ez` and SPSS's GLM repeated measures print without a sphericity correction): an effect
//! made of between factors T and within factors S is tested against the error of its stratum
//! S, the interaction of S with the participants within groups. In terms of per-participant
//! scores: for a stratum S, let B_S be the orthonormal basis of S's contrasts over the within
//! cells (the Kronecker product, over the within factors, of normalised Helmert contrasts for
//! the factors in S and the normalised constant for the others), and z = y B_S each
//! participant's scores. With m_g the mean score of between cell g, n_g its participants and
//! L_T the hypothesis "the contrasts of T over the between cells' unweighted means are 0",
//!
//! ```text
//! SS(T, S)  = sum over score columns j of (L_T m_j)' (L_T D L_T')^-1 (L_T m_j),  D = diag(1 / n_g)
//! SS_err(S) = sum over participants of |z_s - m_g(s)|^2
//! df = rank(L_T) df(S),  df_err = (N - G) df(S),  F = (SS / df) / (SS_err / df_err)
//! ```
//!
//! which is Type III: each between effect is a hypothesis on the cells' unweighted means, so
//! unequal cell sizes do not let one effect borrow from another. The unit tests check every
//! sum of squares against least-squares model comparisons on the long data (a different
//! route), and the p-values against a numerical integration of the F density.

use std::fmt;

use nalgebra::DMatrix;
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, FisherSnedecor};

/// A between-subjects factor: its name and each participant's level.
#[derive(Debug, Clone, PartialEq)]
pub struct Between {
    /// The factor's name ("scene").
    pub name: String,
    /// The level of each participant, in the order of the rows of values.
    pub levels: Vec<String>,
}

/// A within-subjects factor: its name and its levels.
#[derive(Debug, Clone, PartialEq)]
pub struct Within {
    /// The factor's name ("norm").
    pub name: String,
    /// Its levels. A participant's values list every combination of the within factors' levels,
    /// the first factor's level changing slowest.
    pub levels: Vec<String>,
}

/// Why the design cannot be run on the data.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Unsupported {
    /// No participant has every within cell.
    NoParticipants,
    /// A participant's values do not cover the within cells.
    WrongCells {
        /// The participant's row.
        row: usize,
        /// The participant's label, when the caller named the rows ([`Unsupported::naming`]).
        #[serde(skip_serializing_if = "Option::is_none")]
        participant: Option<String>,
        /// How many values it has.
        values: usize,
        /// How many within cells there are.
        expected: usize,
    },
    /// A value is NaN or infinite.
    NotFinite {
        /// The participant's row.
        row: usize,
        /// The participant's label, when the caller named the rows ([`Unsupported::naming`]).
        #[serde(skip_serializing_if = "Option::is_none")]
        participant: Option<String>,
    },
    /// Every factor has a single level: there is nothing to test.
    NothingToTest,
    /// A value that no test can use (not finite, or too large to square), named in words.
    UnusableValue {
        /// Which value, whose, and why.
        message: String,
    },
    /// The sessions were run with different numbers of corrections per norm, so their plans
    /// do not make one time factor.
    MixedTimes {
        /// Each number of plans (max_corrections + 1) with its sessions, the fewest sessions
        /// first.
        groups: Vec<TimeGroup>,
    },
    /// A between cell has fewer than 2 participants, so it has no variance of its own (and an
    /// empty cell has no mean for the unweighted means).
    SmallCell {
        /// The cell's levels, as "scene=wide, instruction=largest".
        cell: String,
        /// Its participants.
        participants: usize,
    },
    /// An error stratum has no variance: every participant's scores equal their cell's mean,
    /// so F is undefined.
    NoResidual {
        /// The error term's name.
        error: String,
    },
}

/// Sessions with the same number of plans per norm.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeGroup {
    /// Plans per norm (the protocol's max_corrections + 1).
    pub plans: usize,
    /// The protocols these sessions ran.
    pub protocols: Vec<String>,
    /// The participants.
    pub participants: Vec<String>,
}

impl Unsupported {
    /// The same reason with the participant named by `labels[row]` instead of a row number.
    pub fn naming(self, labels: &[String]) -> Self {
        let label = |row: usize| labels.get(row).cloned();
        match self {
            Unsupported::WrongCells {
                row,
                values,
                expected,
                ..
            } => Unsupported::WrongCells {
                row,
                participant: label(row),
                values,
                expected,
            },
            Unsupported::NotFinite { row, .. } => Unsupported::NotFinite {
                row,
                participant: label(row),
            },
            other => other,
        }
    }
}

/// "participant P07", or "the participant in row 3" when the rows were not named.
fn who(row: usize, participant: &Option<String>) -> String {
    match participant {
        Some(label) => format!("participant {label}"),
        None => format!("the participant in row {row}"),
    }
}

impl fmt::Display for Unsupported {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unsupported::NoParticipants => {
                f.write_str("no participant has a value in every within-subjects cell")
            }
            Unsupported::WrongCells {
                row,
                participant,
                values,
                expected,
            } => write!(
                f,
                "{} has {values} values, expected one per within cell ({expected})",
                who(*row, participant)
            ),
            Unsupported::NotFinite { row, participant } => {
                write!(
                    f,
                    "{} has a value that is not a finite number (NaN or infinite), so the design is not run",
                    who(*row, participant)
                )
            }
            Unsupported::NothingToTest => {
                f.write_str("every factor has a single level in the data: nothing to compare")
            }
            Unsupported::UnusableValue { message } => f.write_str(message),
            Unsupported::MixedTimes { groups } => {
                let describe = |g: &TimeGroup| {
                    format!(
                        "{} ({} plan(s) per norm, protocol {})",
                        g.participants.join(", "),
                        g.plans,
                        g.protocols.join(", ")
                    )
                };
                let (differing, usual) = groups.split_at(groups.len() - 1);
                write!(
                    f,
                    "the sessions differ in the corrections allowed per norm: {} against {}; time is not one factor across them. Analyse one protocol at a time (amend study analyze --protocol NAME) or leave the differing sessions out (--exclude {})",
                    differing
                        .iter()
                        .map(describe)
                        .collect::<Vec<_>>()
                        .join("; "),
                    usual.iter().map(describe).collect::<Vec<_>>().join("; "),
                    differing
                        .iter()
                        .flat_map(|g| g.participants.iter().cloned())
                        .collect::<Vec<_>>()
                        .join(",")
                )
            }
            Unsupported::SmallCell { cell, participants } => write!(
                f,
                "the between-subjects cell {cell} has {participants} participant(s) with every within cell; the design needs at least 2 in every cell"
            ),
            Unsupported::NoResidual { error } => write!(
                f,
                "no residual variance in the error term {error} (every participant equals their cell's mean there), so F is undefined"
            ),
        }
    }
}

/// One effect of the design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Effect {
    /// The factors joined by " x " ("scene x norm").
    pub name: String,
    /// Its between-subjects factors.
    pub between: Vec<String>,
    /// Its within-subjects factors.
    pub within: Vec<String>,
    /// Type III sum of squares.
    pub ss: f64,
    /// Its degrees of freedom.
    pub df: f64,
    /// The error term it is tested against ("participants within groups", "norm x
    /// participants within groups").
    pub error: String,
    /// The error's sum of squares.
    pub ss_error: f64,
    /// The error's degrees of freedom.
    pub df_error: f64,
    /// (ss / df) / (ss_error / df_error).
    pub f: f64,
    /// P(F(df, df_error) > f).
    pub p: f64,
    /// ss / (ss + ss_error).
    pub partial_eta_squared: f64,
}

/// A between cell and its participants.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// Its level of each between factor, in the factors' order.
    pub levels: Vec<String>,
    /// Its participants.
    pub participants: usize,
}

/// The ANOVA's table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SplitPlot {
    /// Participants analysed.
    pub participants: usize,
    /// The between factors used (those with 2 or more levels in the data), with their levels.
    pub between: Vec<(String, Vec<String>)>,
    /// The within factors used, with their levels.
    pub within: Vec<(String, Vec<String>)>,
    /// Factors left out because the data has a single level of them.
    pub dropped: Vec<String>,
    /// The between cells.
    pub cells: Vec<Cell>,
    /// Every effect: the between-subjects ones first, then per within stratum its effect and
    /// its interactions with the between factors.
    pub effects: Vec<Effect>,
}

impl SplitPlot {
    /// The effect named `name`.
    pub fn effect(&self, name: &str) -> Option<&Effect> {
        self.effects.iter().find(|e| e.name == name)
    }
}

/// Normalised Helmert contrasts of k levels: k x (k - 1), orthonormal columns orthogonal to
/// the constant.
fn helmert(k: usize) -> DMatrix<f64> {
    DMatrix::from_fn(k, k - 1, |i, j| {
        let j1 = (j + 1) as f64;
        let scale = (j1 * (j1 + 1.0)).sqrt();
        match i.cmp(&(j + 1)) {
            std::cmp::Ordering::Less => 1.0 / scale,
            std::cmp::Ordering::Equal => -j1 / scale,
            std::cmp::Ordering::Greater => 0.0,
        }
    })
}

fn kron(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    a.kronecker(b)
}

/// Subsets of 0..n as bit masks, by size, then by mask.
fn subsets(n: usize) -> Vec<usize> {
    let mut all: Vec<usize> = (0..1 << n).collect();
    all.sort_by_key(|m| (m.count_ones(), *m));
    all
}

fn members(mask: usize, names: &[(String, Vec<String>)]) -> Vec<String> {
    names
        .iter()
        .enumerate()
        .filter(|(i, _)| mask & (1 << i) != 0)
        .map(|(_, (n, _))| n.clone())
        .collect()
}

/// Checks what both fits take: at least one participant, each with one finite value per
/// within cell. Returns (participants, within cells).
pub(crate) fn check_values(
    within: &[Within],
    values: &[Vec<f64>],
) -> Result<(usize, usize), Unsupported> {
    let n = values.len();
    if n == 0 {
        return Err(Unsupported::NoParticipants);
    }
    let cells_within: usize = within.iter().map(|w| w.levels.len()).product();
    for (row, v) in values.iter().enumerate() {
        if v.len() != cells_within {
            return Err(Unsupported::WrongCells {
                row,
                participant: None,
                values: v.len(),
                expected: cells_within,
            });
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(Unsupported::NotFinite {
                row,
                participant: None,
            });
        }
    }
    Ok((n, cells_within))
}

/// Runs the split-plot ANOVA of `values` (one row per participant, one value per within cell).
pub fn split_plot(
    between: &[Between],
    within: &[Within],
    values: &[Vec<f64>],
) -> Result<SplitPlot, Unsupported> {
    let (n, cells_within) = check_values(within, values)?;
    let mut dropped = Vec::new();
    // Between factors with their sorted levels and each participant's level index.
    let mut used_between: Vec<(String, Vec<String>)> = Vec::new();
    let mut level_of: Vec<Vec<usize>> = Vec::new();
    for b in between {
        assert_eq!(b.levels.len(), n, "one level per participant of {}", b.name);
        let mut levels: Vec<String> = b.levels.clone();
        levels.sort();
        levels.dedup();
        if levels.len() < 2 {
            dropped.push(b.name.clone());
            continue;
        }
        level_of.push(
            b.levels
                .iter()
                .map(|l| levels.binary_search(l).expect("a level of the list"))
                .collect(),
        );
        used_between.push((b.name.clone(), levels));
    }
    // Within factors: keep the ones with 2 or more levels; the values of a one-level factor
    // are already the cells of the others.
    let used_within: Vec<(String, Vec<String>)> = within
        .iter()
        .filter(|w| {
            let keep = w.levels.len() >= 2;
            if !keep {
                dropped.push(w.name.clone());
            }
            keep
        })
        .map(|w| (w.name.clone(), w.levels.clone()))
        .collect();
    if used_between.is_empty() && used_within.is_empty() {
        return Err(Unsupported::NothingToTest);
    }
    // Between cells: mixed radix, the first factor slowest.
    let sizes: Vec<usize> = used_between.iter().map(|(_, l)| l.len()).collect();
    let g_count: usize = sizes.iter().product();
    let cell_of: Vec<usize> = (0..n)
        .map(|s| {
            level_of
                .iter()
                .zip(&sizes)
                .fold(0, |acc, (levels, size)| acc * size + levels[s])
        })
        .collect();
    let mut counts = vec![0usize; g_count];
    for &g in &cell_of {
        counts[g] += 1;
    }
    let cell_levels = |g: usize| -> Vec<String> {
        let mut rest = g;
        let mut out = vec![String::new(); sizes.len()];
        for (i, size) in sizes.iter().enumerate().rev() {
            out[i] = used_between[i].1[rest % size].clone();
            rest /= size;
        }
        out
    };
    let cells: Vec<Cell> = (0..g_count)
        .map(|g| Cell {
            levels: cell_levels(g),
            participants: counts[g],
        })
        .collect();
    if let Some(small) = cells.iter().find(|c| c.participants < 2) {
        let cell = used_between
            .iter()
            .zip(&small.levels)
            .map(|((name, _), level)| format!("{name}={level}"))
            .collect::<Vec<_>>()
            .join(", ");
        return Err(Unsupported::SmallCell {
            cell,
            participants: small.participants,
        });
    }
    let y = DMatrix::from_fn(n, cells_within, |s, c| values[s][c]);
    // The within factors that were dropped have one level: they change no index, so the
    // Kronecker products run over all given factors, one-level ones contributing 1 x 1.
    let d_inv = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        g_count,
        counts.iter().map(|&c| 1.0 / c as f64),
    ));
    let subject_groups = (n - g_count) as f64;
    let mut effects = Vec::new();
    for s_mask in subsets(used_within.len()) {
        let mut basis = DMatrix::from_element(1, 1, 1.0);
        let mut used = 0;
        for w in within {
            let k = w.levels.len();
            let factor = if k < 2 {
                DMatrix::from_element(1, 1, 1.0)
            } else {
                let in_s = s_mask & (1 << used) != 0;
                used += 1;
                if in_s {
                    helmert(k)
                } else {
                    DMatrix::from_element(k, 1, 1.0 / (k as f64).sqrt())
                }
            };
            basis = kron(&basis, &factor);
        }
        let z = &y * &basis;
        let columns = z.ncols();
        // Cell means of the scores.
        let mut means: DMatrix<f64> = DMatrix::zeros(g_count, columns);
        for s in 0..n {
            for j in 0..columns {
                means[(cell_of[s], j)] += z[(s, j)] / counts[cell_of[s]] as f64;
            }
        }
        let mut ss_error = 0.0;
        let mut ss_scores = 0.0;
        for s in 0..n {
            for j in 0..columns {
                ss_error += (z[(s, j)] - means[(cell_of[s], j)]).powi(2);
                ss_scores += z[(s, j)].powi(2);
            }
        }
        let within_names = members(s_mask, &used_within);
        let error = within_names
            .iter()
            .map(String::as_str)
            .chain(["participants within groups"])
            .collect::<Vec<_>>()
            .join(" x ");
        if ss_error <= 1e-12 * ss_scores || ss_error == 0.0 {
            return Err(Unsupported::NoResidual { error });
        }
        let df_error = subject_groups * columns as f64;
        for t_mask in subsets(used_between.len()) {
            if s_mask == 0 && t_mask == 0 {
                continue; // the grand mean
            }
            let mut hypothesis = DMatrix::from_element(1, 1, 1.0);
            for (i, size) in sizes.iter().enumerate() {
                let factor = if t_mask & (1 << i) != 0 {
                    helmert(*size).transpose()
                } else {
                    DMatrix::from_element(1, *size, 1.0 / *size as f64)
                };
                hypothesis = kron(&hypothesis, &factor);
            }
            let middle = &hypothesis * &d_inv * hypothesis.transpose();
            let middle_inv = middle
                .cholesky()
                .expect("L D L' is positive definite: L has full row rank, D > 0")
                .inverse();
            let lm = &hypothesis * &means;
            let ss = (lm.transpose() * middle_inv * &lm).trace();
            let df = (hypothesis.nrows() * columns) as f64;
            let f = (ss / df) / (ss_error / df_error);
            let p = FisherSnedecor::new(df, df_error)
                .expect("degrees of freedom are positive")
                .sf(f);
            let between_names = members(t_mask, &used_between);
            let name = between_names
                .iter()
                .chain(&within_names)
                .map(String::as_str)
                .collect::<Vec<_>>()
                .join(" x ");
            effects.push(Effect {
                name,
                between: between_names,
                within: within_names.clone(),
                ss,
                df,
                error: error.clone(),
                ss_error,
                df_error,
                f,
                p,
                partial_eta_squared: ss / (ss + ss_error),
            });
        }
    }
    Ok(SplitPlot {
        participants: n,
        between: used_between,
        within: used_within,
        dropped,
        cells,
        effects,
    })
}

/// Independent computations the tests check the ANOVA against.
#[cfg(test)]
pub(crate) mod reference {
    /// ln Gamma(n / 2) for a positive integer n, from Gamma(1) = 1, Gamma(1/2) = sqrt(pi) and
    /// Gamma(x + 1) = x Gamma(x).
    pub fn ln_gamma_half(n: u32) -> f64 {
        let (mut x, mut acc) = if n.is_multiple_of(2) {
            (1.0, 0.0)
        } else {
            (0.5, 0.5 * std::f64::consts::PI.ln())
        };
        while 2.0 * x < f64::from(n) {
            acc += x.ln();
            x += 1.0;
        }
        acc
    }

    /// Composite Simpson's rule on [a, b] with `intervals` (even) intervals.
    pub fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, intervals: usize) -> f64 {
        let h = (b - a) / intervals as f64;
        let inner: f64 = (1..intervals)
            .map(|i| f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
            .sum();
        (f(a) + inner + f(b)) * h / 3.0
    }

    /// P(F(d1, d2) > x) by integrating the F density over [x, inf), substituted
    /// t = x / v^2 (v in (0, 1]) so the integrand is smooth and vanishes at v = 0 for d2 >= 1.
    pub fn f_tail(x: f64, d1: u32, d2: u32) -> f64 {
        let (a, b) = (f64::from(d1) / 2.0, f64::from(d2) / 2.0);
        let ln_beta = ln_gamma_half(d1) + ln_gamma_half(d2) - ln_gamma_half(d1 + d2);
        let ln_density = |t: f64| {
            (a - 1.0) * t.ln() + a * (2.0 * a / (2.0 * b)).ln()
                - (a + b) * (1.0 + a * t / b).ln()
                - ln_beta
        };
        simpson(
            |v| {
                if v == 0.0 {
                    0.0
                } else {
                    let t = x / (v * v);
                    (ln_density(t)).exp() * 2.0 * x / (v * v * v)
                }
            },
            0.0,
            1.0,
            200_000,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::reference::f_tail;
    use super::*;
    use nalgebra::DVector;

    /// Deterministic, irregular values (a linear congruential generator): inputs, not results.
    fn noise(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    struct Data {
        between: Vec<Between>,
        within: Vec<Within>,
        values: Vec<Vec<f64>>,
    }

    /// Scene (2) x instruction (2) between with 2, 3, 2 and 4 participants; norm (2) x time (3)
    /// within; effects of scene, norm, time and scene x norm plus noise.
    fn unbalanced() -> Data {
        let sizes = [2, 3, 2, 4];
        let mut seed = 7;
        let (mut scene, mut instruction, mut values) = (Vec::new(), Vec::new(), Vec::new());
        for (g, &size) in sizes.iter().enumerate() {
            for _ in 0..size {
                let (a, b) = (g / 2, g % 2);
                scene.push(["wide", "conflict"][a].to_string());
                instruction.push(["anywhere", "largest"][b].to_string());
                let person = noise(&mut seed);
                let mut row = Vec::new();
                for norm in 0..2 {
                    for time in 0..3 {
                        row.push(
                            person + a as f64 * 0.8 + norm as f64 * (0.3 + 0.5 * a as f64)
                                - 0.2 * time as f64
                                + noise(&mut seed),
                        );
                    }
                }
                values.push(row);
            }
        }
        Data {
            between: vec![
                Between {
                    name: "scene".into(),
                    levels: scene,
                },
                Between {
                    name: "instruction".into(),
                    levels: instruction,
                },
            ],
            within: vec![
                Within {
                    name: "norm".into(),
                    levels: vec!["euclidean".into(), "velocity".into()],
                },
                Within {
                    name: "time".into(),
                    levels: (0..3).map(|t| t.to_string()).collect(),
                },
            ],
            values,
        }
    }

    /// Effect-coded columns of a factor with `k` levels over observations at `levels`.
    fn effect_coded(levels: &[usize], k: usize) -> Vec<Vec<f64>> {
        (0..k - 1)
            .map(|j| {
                levels
                    .iter()
                    .map(|&l| {
                        if l == j {
                            1.0
                        } else if l == k - 1 {
                            -1.0
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// Every product of one column from each of `groups`.
    fn products(groups: &[Vec<Vec<f64>>], rows: usize) -> Vec<Vec<f64>> {
        groups.iter().fold(vec![vec![1.0; rows]], |acc, group| {
            acc.iter()
                .flat_map(|a| {
                    group
                        .iter()
                        .map(move |c| a.iter().zip(c).map(|(x, y)| x * y).collect())
                })
                .collect()
        })
    }

    fn rss(columns: &[&Vec<f64>], y: &DVector<f64>) -> f64 {
        let x = DMatrix::from_fn(y.len(), columns.len(), |i, j| columns[j][i]);
        let beta = x.clone().svd(true, true).solve(y, 1e-10).unwrap();
        (y - x * beta).norm_squared()
    }

    /// The ANOVA as least-squares model comparisons on the long data: a saturated model with
    /// effect-coded fixed effects, participants within groups and their interactions with the
    /// within effects; the sum of squares of a term is the residual of the model without it.
    #[test]
    fn sums_of_squares_match_least_squares_model_comparisons() {
        let d = unbalanced();
        let table = split_plot(&d.between, &d.within, &d.values).unwrap();
        let n = d.values.len();
        let level = |b: &Between, s: usize| {
            let mut l = b.levels.clone();
            l.sort();
            l.dedup();
            l.binary_search(&b.levels[s]).unwrap()
        };
        // Long data: participant-major, then norm, then time.
        let (mut ys, mut a, mut b, mut norm, mut time, mut who) =
            (vec![], vec![], vec![], vec![], vec![], vec![]);
        for s in 0..n {
            for c in 0..6 {
                ys.push(d.values[s][c]);
                a.push(level(&d.between[0], s));
                b.push(level(&d.between[1], s));
                norm.push(c / 3);
                time.push(c % 3);
                who.push(s);
            }
        }
        let rows = ys.len();
        let y = DVector::from_vec(ys);
        let factor_columns = [
            effect_coded(&a, 2),
            effect_coded(&b, 2),
            effect_coded(&norm, 2),
            effect_coded(&time, 3),
        ];
        // Participants within groups: s - (the last of its group), for every other s.
        let group_of = |s: usize| level(&d.between[0], s) * 2 + level(&d.between[1], s);
        let mut subjects: Vec<Vec<f64>> = Vec::new();
        for g in 0..4 {
            let members: Vec<usize> = (0..n).filter(|&s| group_of(s) == g).collect();
            let last = *members.last().unwrap();
            for &s in &members[..members.len() - 1] {
                subjects.push(
                    who.iter()
                        .map(|&w| f64::from(u8::from(w == s)) - f64::from(u8::from(w == last)))
                        .collect(),
                );
            }
        }
        // Terms: (name, columns). Fixed effects over masks of the four factors.
        let names = ["scene", "instruction", "norm", "time"];
        let mut terms: Vec<(String, Vec<Vec<f64>>)> = Vec::new();
        for mask in 0..16usize {
            let chosen: Vec<Vec<Vec<f64>>> = (0..4)
                .filter(|i| mask & (1 << i) != 0)
                .map(|i| factor_columns[i].clone())
                .collect();
            let name = (0..4)
                .filter(|i| mask & (1 << i) != 0)
                .map(|i| names[i])
                .collect::<Vec<_>>()
                .join(" x ");
            terms.push((name, products(&chosen, rows)));
        }
        for (name, within) in [
            ("participants within groups", vec![]),
            ("norm x participants within groups", vec![2]),
            ("time x participants within groups", vec![3]),
            ("norm x time x participants within groups", vec![2, 3]),
        ] {
            let mut groups = vec![subjects.clone()];
            groups.extend(within.iter().map(|&i| factor_columns[i].clone()));
            terms.push((name.to_string(), products(&groups, rows)));
        }
        let all: Vec<&Vec<f64>> = terms.iter().flat_map(|(_, c)| c).collect();
        assert_eq!(all.len(), rows, "the model is saturated");
        assert!(rss(&all, &y) < 1e-18 * y.norm_squared());
        let without = |name: &str| {
            let kept: Vec<&Vec<f64>> = terms
                .iter()
                .filter(|(n, _)| n != name)
                .flat_map(|(_, c)| c)
                .collect();
            rss(&kept, &y)
        };
        assert_eq!(table.effects.len(), 15);
        for e in &table.effects {
            let ss = without(&e.name);
            let ss_error = without(&e.error);
            assert!(
                (e.ss - ss).abs() <= 1e-9 * ss.max(1e-3),
                "{}: {} vs {ss}",
                e.name,
                e.ss
            );
            assert!(
                (e.ss_error - ss_error).abs() <= 1e-9 * ss_error,
                "{}: {} vs {ss_error}",
                e.error,
                e.ss_error
            );
            let columns = |name: &str| terms.iter().find(|(n, _)| n == name).unwrap().1.len();
            assert_eq!(e.df, columns(&e.name) as f64, "{}", e.name);
            assert_eq!(e.df_error, columns(&e.error) as f64, "{}", e.error);
            let f = (ss / e.df) / (ss_error / e.df_error);
            assert!((e.f - f).abs() <= 1e-9 * f.max(1e-3), "{}", e.name);
            let p = f_tail(f, e.df as u32, e.df_error as u32);
            assert!((e.p - p).abs() < 1e-8, "{}: p {} vs {p}", e.name, e.p);
            let eta = ss / (ss + ss_error);
            assert!((e.partial_eta_squared - eta).abs() < 1e-9, "{}", e.name);
        }
        // The scores' error terms: (N - G) df(S) with N = 11 and G = 4.
        let norm = table.effect("norm").unwrap();
        assert_eq!((norm.df, norm.df_error), (1.0, 7.0));
        let time = table.effect("scene x instruction x norm x time").unwrap();
        assert_eq!((time.df, time.df_error), (2.0, 14.0));
    }

    #[test]
    fn the_f_tail_integration_against_its_closed_form() {
        // F(2, d2): P(F > x) = (1 + 2x / d2)^(-d2 / 2).
        for (x, d2) in [(0.5, 3), (3.0, 7), (19.0, 6)] {
            let exact = (1.0 + 2.0 * x / f64::from(d2)).powf(-f64::from(d2) / 2.0);
            assert!((f_tail(x, 2, d2) - exact).abs() < 1e-10, "{x} {d2}");
        }
    }

    #[test]
    fn the_papers_design_has_its_between_degrees_of_freedom() {
        // 26 participants in 4 cells (7, 7, 6, 6), 2 norms x 6 iterations. Between effects
        // against participants within groups: 26 - 4 = 22, as the paper's F(1, 22).
        let mut seed = 3;
        let mut between = vec![Vec::new(), Vec::new()];
        let mut values = Vec::new();
        for (g, size) in [7, 7, 6, 6].into_iter().enumerate() {
            for _ in 0..size {
                between[0].push(format!("scene{}", g / 2));
                between[1].push(format!("instruction{}", g % 2));
                values.push((0..12).map(|_| noise(&mut seed)).collect());
            }
        }
        let between: Vec<Between> = ["scene", "instruction"]
            .iter()
            .zip(between)
            .map(|(n, levels)| Between {
                name: n.to_string(),
                levels,
            })
            .collect();
        let within = vec![
            Within {
                name: "norm".into(),
                levels: vec!["e".into(), "v".into()],
            },
            Within {
                name: "time".into(),
                levels: (0..6).map(|t| t.to_string()).collect(),
            },
        ];
        let t = split_plot(&between, &within, &values).unwrap();
        let df = |name: &str| {
            let e = t.effect(name).unwrap();
            (e.df, e.df_error)
        };
        assert_eq!(df("scene"), (1.0, 22.0));
        assert_eq!(df("instruction"), (1.0, 22.0));
        assert_eq!(df("norm"), (1.0, 22.0));
        assert_eq!(df("scene x norm"), (1.0, 22.0));
        assert_eq!(df("time"), (5.0, 110.0));
        assert_eq!(df("norm x time"), (5.0, 110.0));
    }

    #[test]
    fn what_the_data_cannot_support_is_said() {
        let d = unbalanced();
        // One participant alone in a cell.
        let mut between = d.between.clone();
        between[0].levels[0] = "third".into();
        let err = split_plot(&between, &d.within, &d.values).unwrap_err();
        assert!(
            matches!(
                err,
                Unsupported::SmallCell {
                    participants: 0 | 1,
                    ..
                }
            ),
            "{err:?}"
        );
        assert!(err.to_string().contains("needs at least 2"), "{err}");
        // A participant short of a within cell.
        let mut values = d.values.clone();
        values[3].pop();
        let err = split_plot(&d.between, &d.within, &values).unwrap_err();
        assert_eq!(
            err,
            Unsupported::WrongCells {
                row: 3,
                participant: None,
                values: 5,
                expected: 6
            }
        );
        // Every participant the same shape, shifted: no residual between norms.
        let flat: Vec<Vec<f64>> = (0..d.values.len())
            .map(|s| (0..6).map(|c| s as f64 + (c / 3) as f64).collect())
            .collect();
        let err = split_plot(
            &d.between[..0],
            &d.within[..1]
                .iter()
                .cloned()
                .chain([Within {
                    name: "time".into(),
                    levels: vec!["0".into(), "1".into(), "2".into()],
                }])
                .collect::<Vec<_>>(),
            &flat,
        )
        .unwrap_err();
        assert!(matches!(err, Unsupported::NoResidual { .. }), "{err:?}");
        // A single level everywhere.
        let one = vec![Within {
            name: "norm".into(),
            levels: vec!["e".into()],
        }];
        let err = split_plot(&d.between[..0], &one, &vec![vec![1.0]; 3]).unwrap_err();
        assert_eq!(err, Unsupported::NothingToTest);
    }

    /// `naming` puts the label of the row into the reasons that name a participant, and the
    /// message then says it; other reasons and rows past the labels are left as they were.
    #[test]
    fn naming_replaces_the_row_with_the_label() {
        let labels = vec!["P01".to_string(), "P07".to_string()];
        let within = [Within {
            name: "norm".into(),
            levels: vec!["a".into(), "b".into()],
        }];
        let short = split_plot(&[], &within, &[vec![1.0, 2.0], vec![3.0]]).unwrap_err();
        assert!(short.to_string().contains("row 1"), "{short}");
        let named = short.naming(&labels);
        assert_eq!(
            named,
            Unsupported::WrongCells {
                row: 1,
                participant: Some("P07".into()),
                values: 1,
                expected: 2,
            }
        );
        assert!(named.to_string().contains("participant P07"), "{named}");
        let nan = split_plot(&[], &within, &[vec![f64::NAN, 2.0]]).unwrap_err();
        let named = nan.naming(&labels);
        assert!(named.to_string().contains("participant P01"), "{named}");
        // A row past the labels keeps its number; a reason without a row is unchanged.
        let past = Unsupported::NotFinite {
            row: 5,
            participant: None,
        }
        .naming(&labels);
        assert!(past.to_string().contains("row 5"), "{past}");
        assert_eq!(
            Unsupported::NothingToTest.naming(&labels),
            Unsupported::NothingToTest
        );
    }
}
