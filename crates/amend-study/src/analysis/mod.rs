//! The study's analysis: per-condition means, the paper's factorial ANOVA, Tukey's HSD of the
//! norms within each scene, the order term, and the answers to the queries.
//!
//! Each participant contributes one value per norm and measure (below), from the norms whose
//! statements are in; for the cost also one per plan 0..max_corrections (the last plan carried
//! forward after "It's right now"). Means are over participants per (scene, instruction,
//! norm). Per measure:
//!
//! - a one-way repeated-measures ANOVA on the norm alone, over the participants with a value
//!   under every norm (anofox-statistics' `repeated_measures_anova`; with two norms its
//!   F(1, n - 1) is the square of the paired t);
//! - the paper's factorial design ([`factorial`](mod@factorial)): scene and instruction between subjects,
//!   norm (and for the cost, time) within, every interaction, Type III sums of squares, F, p
//!   and partial eta squared ([`split_plot`]); Tukey's HSD of the norms within each scene
//!   ([`tukey`]); the order of the norms as a third between factor, whose interaction with the
//!   norm is the effect of a norm's position. When the data cannot support a design (a between
//!   cell with fewer than 2 participants, no residual variance) it says why instead.
//!
//! Statements the protocol declares reverse-keyed (`text.reverse`) are scored reversed,
//! scale + 1 - rating, and flagged.
//!
//! The answers to "which one did you mean?" (adaptive parts with `ask = true`) measure the
//! paper's H2 per person: for every candidate norm, each participant's share of the queries
//! showing it in which they chose it, summarised per (scene, instruction), and a two-sided
//! exact sign test over participants of whether that share is above or below one half.

pub mod factorial;
pub mod pooled;
pub mod split_plot;
pub mod tukey;

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

use anofox_statistics::repeated_measures_anova;
use serde::Serialize;
use serde_json::{Value, json};

use crate::error::{Result, StudyError};
use crate::study_data::{BlockData, ParticipantData};
use factorial::{Factorial, Outcome, factorial};

/// The model of the factorial design: the split-plot (the default, right for this design), or
/// also the paper's single pooled residual ([`pooled`]) for a table to put beside the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Model {
    /// The split-plot alone.
    #[default]
    SplitPlot,
    /// The split-plot and the paper's pooled model.
    Paper,
}

/// A per-participant, per-norm value.
#[derive(Debug, Clone, Copy)]
pub struct Measure {
    /// Its name.
    pub name: &'static str,
    /// What it is.
    pub description: &'static str,
    /// The statement it is (1-based), for the statements: they may be reverse-keyed.
    pub statement: Option<usize>,
    value: fn(&BlockData, &ParticipantData) -> Option<f64>,
    /// Per time level (plan 0..max_corrections), when the measure has one: then the
    /// factorial design has time as a within factor.
    series: Option<SeriesFn>,
}

/// A measure's values per time level, if the participant has them.
type SeriesFn = fn(&BlockData, &ParticipantData) -> Option<Vec<f64>>;

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// The normalised cost of plans 0..=max, the last plan carried forward when the participant
/// stopped earlier (the robot keeps its last plan).
fn carried_costs(b: &BlockData, max: usize) -> Option<Vec<f64>> {
    let costs: Option<Vec<f64>> = b.costs.iter().copied().collect();
    let costs = costs?;
    let last = *costs.last()?;
    Some(
        (0..=max)
            .map(|i| costs.get(i).copied().unwrap_or(last))
            .collect(),
    )
}

/// Mean normalised cost of the plans after corrections 1..=max, the last plan carried forward.
fn carried_cost(b: &BlockData, max: usize) -> Option<f64> {
    mean(carried_costs(b, max)?.into_iter().skip(1))
}

/// Statement `k`'s rating as analysed: reversed (scale + 1 - rating) if the participant's
/// protocol declares it reverse-keyed.
fn statement_score(b: &BlockData, p: &ParticipantData, k: usize) -> Option<f64> {
    let rating = f64::from(*b.statements.get(k - 1)?);
    Some(if p.reverse.contains(&k) {
        f64::from(p.scale) + 1.0 - rating
    } else {
        rating
    })
}

macro_rules! statement {
    ($k:literal, $name:literal) => {
        Measure {
            name: $name,
            description: concat!("agreement with statement ", $k),
            statement: Some($k),
            value: |b, p| statement_score(b, p, $k),
            series: None,
        }
    };
}

/// The measures analysed, in the order printed.
pub const MEASURES: [Measure; 10] = [
    Measure {
        name: "cost",
        description: "mean normalised cost of the plans after corrections 1..5 (last carried forward); its factorial ANOVA has time (plans 0..5) within",
        statement: None,
        value: |b, p| carried_cost(b, p.max_corrections),
        series: Some(|b, p| carried_costs(b, p.max_corrections)),
    },
    Measure {
        name: "final_cost",
        description: "normalised cost of the last plan",
        statement: None,
        value: |b, _| b.costs.last().copied().flatten(),
        series: None,
    },
    Measure {
        name: "rating_corrected",
        description: "mean rating: the corrected trajectory matches what I had in mind",
        statement: None,
        value: |b, _| mean(b.ratings.iter().map(|r| f64::from(r.0))),
        series: None,
    },
    Measure {
        name: "rating_planned",
        description: "mean rating: the planned trajectory matches what I had in mind",
        statement: None,
        value: |b, _| mean(b.ratings.iter().map(|r| f64::from(r.1))),
        series: None,
    },
    statement!(1, "statement_1"),
    statement!(2, "statement_2"),
    statement!(3, "statement_3"),
    statement!(4, "statement_4"),
    statement!(5, "statement_5"),
    statement!(6, "statement_6"),
];

/// Mean, standard deviation (n - 1) and count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (NaN for one value; null in JSON).
    pub sd: f64,
    /// Number of participants.
    pub n: usize,
}

fn summary(values: &[f64]) -> Summary {
    let n = values.len();
    let m = values.iter().sum::<f64>() / n as f64;
    let var = values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n as f64 - 1.0);
    Summary {
        mean: m,
        sd: if n > 1 { var.sqrt() } else { f64::NAN },
        n,
    }
}

/// A one-way repeated-measures ANOVA.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RmAnova {
    /// F of the within-subjects factor.
    pub f: f64,
    /// Its degrees of freedom, k - 1.
    pub df_effect: f64,
    /// The error's, (n - 1)(k - 1).
    pub df_error: f64,
    /// P(F(df_effect, df_error) > f).
    pub p: f64,
    /// Mean per condition.
    pub means: Vec<f64>,
}

/// The ANOVA of `rows` (one row per subject, one column per condition).
pub fn rm_anova(rows: &[Vec<f64>]) -> Result<RmAnova> {
    let slices: Vec<&[f64]> = rows.iter().map(Vec::as_slice).collect();
    let result = repeated_measures_anova(&slices, false)
        .map_err(|e| StudyError::BadRequest(format!("repeated-measures ANOVA: {e}")))?;
    let scale = result.total.ss.abs().max(f64::MIN_POSITIVE);
    if result.error.ss <= 1e-12 * scale {
        return Err(StudyError::BadRequest(
            "repeated-measures ANOVA: no residual variance (every participant differs between norms by the same amount), so F is undefined".into(),
        ));
    }
    let within = &result.within_subjects;
    Ok(RmAnova {
        f: within.f_statistic.unwrap_or(f64::NAN),
        df_effect: within.df,
        df_error: result.error.df,
        p: within.p_value.unwrap_or(f64::NAN),
        means: result.condition_means,
    })
}

/// One measure's results.
#[derive(Debug, Clone)]
pub struct MeasureResult {
    /// The measure.
    pub measure: Measure,
    /// Whether it is a statement some participant's protocol declares reverse-keyed (its
    /// values are then reversed, scale + 1 - rating).
    pub reversed: bool,
    /// Per (scene, instruction) and norm.
    pub means: BTreeMap<(String, String), BTreeMap<String, Summary>>,
    /// The one-way ANOVA on the norm, or why there is none.
    pub anova: std::result::Result<(usize, RmAnova), String>,
    /// The factorial design, its post-hoc comparisons and the order term.
    pub factorial: Factorial,
}
/// The answers to the queries, per candidate norm.
#[derive(Debug, Clone, PartialEq)]
pub struct QueryAnalysis {
    /// Answered queries, over all participants.
    pub answers: usize,
    /// The candidate norms shown in any query, sorted.
    pub norms: Vec<String>,
    /// Per (scene, instruction) and norm: each participant's share of the queries showing the
    /// norm in which they chose it, summarised.
    pub shares: BTreeMap<(String, String), BTreeMap<String, Summary>>,
    /// Per norm: the sign test over all participants.
    pub tests: BTreeMap<String, SignTest>,
}

/// A two-sided exact sign test of participants' shares against one half.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SignTest {
    /// Participants who chose the norm in more than half of the queries showing it.
    pub more: usize,
    /// Those who chose it in fewer than half.
    pub fewer: usize,
    /// Those at exactly half (left out of the test).
    pub ties: usize,
    /// P(a split at least as uneven | each participant above or below with probability 1/2).
    pub p: f64,
}

/// The two-sided exact sign test of `more` against `fewer`: twice the binomial(n, 1/2) tail
/// at the smaller count, at most 1 (1 when n = 0).
pub fn sign_test(more: usize, fewer: usize) -> f64 {
    let n = more + fewer;
    let k = more.min(fewer);
    // sum_{i <= k} C(n, i) / 2^n, each term from the last: C(n, i + 1) = C(n, i) (n - i) / (i + 1).
    let mut term = 0.5f64.powi(n as i32);
    let mut tail = 0.0;
    for i in 0..=k {
        tail += term;
        term *= (n - i) as f64 / (i + 1) as f64;
    }
    (2.0 * tail).min(1.0)
}

/// The query analysis of the participants' finished parts, None if no query was answered.
pub fn analyze_queries(participants: &[ParticipantData]) -> Option<QueryAnalysis> {
    let mut answers = 0;
    let mut shares: BTreeMap<(String, String), BTreeMap<String, Vec<f64>>> = BTreeMap::new();
    let mut all: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for p in participants {
        // norm -> (times chosen, times shown)
        let mut counts: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
        for b in p.blocks.iter().filter(|b| b.finished) {
            for a in &b.answers {
                answers += 1;
                for (option, norm) in a.shown.iter().enumerate() {
                    let c = counts.entry(norm.as_str()).or_default();
                    c.1 += 1;
                    if usize::from(a.choice) == option {
                        c.0 += 1;
                    }
                }
            }
        }
        for (norm, (chosen, shown)) in counts {
            let share = chosen as f64 / shown as f64;
            shares
                .entry((p.scene.clone(), p.instruction.clone()))
                .or_default()
                .entry(norm.to_string())
                .or_default()
                .push(share);
            all.entry(norm.to_string()).or_default().push(share);
        }
    }
    if answers == 0 {
        return None;
    }
    let tests = all
        .iter()
        .map(|(norm, values)| {
            let more = values.iter().filter(|&&v| v > 0.5).count();
            let fewer = values.iter().filter(|&&v| v < 0.5).count();
            let test = SignTest {
                more,
                fewer,
                ties: values.len() - more - fewer,
                p: sign_test(more, fewer),
            };
            (norm.clone(), test)
        })
        .collect();
    Some(QueryAnalysis {
        answers,
        norms: all.keys().cloned().collect(),
        shares: shares
            .into_iter()
            .map(|(k, by_norm)| {
                (
                    k,
                    by_norm.into_iter().map(|(n, v)| (n, summary(&v))).collect(),
                )
            })
            .collect(),
        tests,
    })
}

/// Everything `amend study analyze` prints.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// Study sessions in the database.
    pub participants: usize,
    /// Of them, finished.
    pub finished: usize,
    /// The norms, sorted.
    pub norms: Vec<String>,
    /// One per measure with data.
    pub results: Vec<MeasureResult>,
    /// The answers to the queries, if any were answered.
    pub queries: Option<QueryAnalysis>,
}

/// Analyses the participants' results.
pub fn analyze(participants: &[ParticipantData]) -> Analysis {
    analyze_with(participants, Model::SplitPlot)
}

/// [`analyze`] with the paper's pooled model beside the split-plot when `model` asks for it.
pub fn analyze_with(participants: &[ParticipantData], model: Model) -> Analysis {
    let norms: Vec<String> = participants
        .iter()
        .flat_map(|p| p.blocks.iter().map(|b| b.norm.clone()))
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    let mut results = Vec::new();
    for measure in MEASURES {
        let mut cells: BTreeMap<(String, String), BTreeMap<String, Vec<f64>>> = BTreeMap::new();
        let mut rows: Vec<Vec<f64>> = Vec::new();
        // Per participant: per norm, one value per time level; None if a norm is missing.
        let mut series: Vec<Option<factorial::Row>> = Vec::new();
        for p in participants {
            let finished = || p.blocks.iter().filter(|b| b.finished);
            let values: BTreeMap<&str, f64> = finished()
                .filter_map(|b| Some((b.norm.as_str(), (measure.value)(b, p)?)))
                .collect();
            for (norm, v) in &values {
                cells
                    .entry((p.scene.clone(), p.instruction.clone()))
                    .or_default()
                    .entry(norm.to_string())
                    .or_default()
                    .push(*v);
            }
            let row: Option<Vec<f64>> = norms
                .iter()
                .map(|n| values.get(n.as_str()).copied())
                .collect();
            series.push(match measure.series {
                Some(by_time) => norms
                    .iter()
                    .map(|n| by_time(finished().find(|b| b.norm == *n)?, p))
                    .collect(),
                None => row.as_ref().map(|r| r.iter().map(|v| vec![*v]).collect()),
            });
            rows.extend(row);
        }
        if cells.is_empty() {
            continue;
        }
        let unusable = unusable_value(participants, &measure);
        let anova = if let Some(why) = &unusable {
            Err(why.clone())
        } else if norms.len() < 2 {
            Err("one norm only: nothing to compare".to_string())
        } else if rows.len() < 2 {
            Err(format!(
                "{} participant(s) with a value under every norm; the ANOVA needs 2 or more",
                rows.len()
            ))
        } else {
            rm_anova(&rows)
                .map(|a| (rows.len(), a))
                .map_err(|e| e.to_string())
        };
        let times = series
            .iter()
            .flatten()
            .next()
            .and_then(|r| r.first())
            .map_or(1, Vec::len);
        let means = cells
            .into_iter()
            .map(|(k, by_norm)| {
                (
                    k,
                    by_norm.into_iter().map(|(n, v)| (n, summary(&v))).collect(),
                )
            })
            .collect();
        results.push(MeasureResult {
            measure,
            reversed: measure
                .statement
                .is_some_and(|k| participants.iter().any(|p| p.reverse.contains(&k))),
            means,
            anova,
            factorial: match &unusable {
                Some(why) => Factorial::not_run(participants.len(), why, model),
                None => factorial(participants, &series, &norms, times, model),
            },
        });
    }
    Analysis {
        participants: participants.len(),
        finished: participants.iter().filter(|p| p.finished()).count(),
        norms,
        results,
        queries: analyze_queries(participants),
    }
}

/// Values whose squares overflow: beyond this the sums of squares are not finite.
const LARGEST_USABLE: f64 = 1e150;

/// Why `measure` cannot be tested, if a participant's value is not a finite number or too
/// large to square (a hand-edited database: the studio never stores either): the first such
/// value, named by participant and norm.
fn unusable_value(participants: &[ParticipantData], measure: &Measure) -> Option<String> {
    for p in participants {
        for b in p.blocks.iter().filter(|b| b.finished) {
            let mut values: Vec<f64> = (measure.value)(b, p).into_iter().collect();
            if let Some(series) = measure.series {
                values.extend(series(b, p).into_iter().flatten());
            }
            for v in values {
                if !v.is_finite() {
                    return Some(format!(
                        "participant {}'s {} under {} is {v}, not a finite number; no test of this measure is run (the studio never stores such a value: was the database edited?)",
                        p.participant, measure.name, b.norm
                    ));
                }
                if v.abs() > LARGEST_USABLE {
                    return Some(format!(
                        "participant {}'s {} under {} is {}, too large to square (the sums of squares would overflow past 1e300); no test of this measure is run",
                        p.participant,
                        measure.name,
                        b.norm,
                        num(v, 3)
                    ));
                }
            }
        }
    }
    None
}

/// Cells keyed by (scene, instruction) as a JSON list.
fn cells_json(cells: &BTreeMap<(String, String), BTreeMap<String, Summary>>) -> Value {
    cells
        .iter()
        .map(|((scene, instruction), by_norm)| {
            json!({"scene": scene, "instruction": instruction, "by_norm": by_norm})
        })
        .collect()
}

impl Analysis {
    /// Everything, as JSON (`amend study analyze --json`): what the text shows and the full
    /// tables (sums of squares, error terms, cells). Non-finite numbers are null.
    pub fn to_json(&self) -> Value {
        let results: Vec<Value> = self
            .results
            .iter()
            .map(|r| {
                json!({
                    "measure": r.measure.name,
                    "description": r.measure.description,
                    "reverse_keyed": r.reversed,
                    "means": cells_json(&r.means),
                    "one_way_anova": match &r.anova {
                        Ok((n, a)) => json!({"status": "done", "participants": n, "result": a}),
                        Err(why) => json!({"status": "unsupported", "message": why}),
                    },
                    "factorial": r.factorial,
                })
            })
            .collect();
        let queries = self.queries.as_ref().map(|q| {
            json!({
                "answers": q.answers,
                "norms": q.norms,
                "shares": cells_json(&q.shares),
                "sign_tests": q.tests,
            })
        });
        json!({
            "participants": self.participants,
            "finished": self.finished,
            "norms": self.norms,
            "results": results,
            "queries": queries,
        })
    }
}

/// `x` with `digits` decimals, in scientific notation when that would print more than a dozen
/// digits or lose every significant one (a cost of 1e308 edited into a database prints as
/// 1.000e308, not as 309 digits).
fn num(x: f64, digits: usize) -> String {
    if x.is_finite() && x != 0.0 && !(1e-3..1e9).contains(&x.abs()) {
        format!("{x:.digits$e}")
    } else {
        format!("{x:.digits$}")
    }
}

fn p_text(p: f64) -> String {
    if p < 1e-4 {
        "p < 0.0001".into()
    } else {
        format!("p = {p:.4}")
    }
}

/// "F(1, 22) = 4.7184, p = 0.0410, partial eta^2 = 0.177".
fn effect_text(e: &split_plot::Effect) -> String {
    format!(
        "F({}, {}) = {}, {}, partial eta^2 = {:.3}",
        e.df,
        e.df_error,
        num(e.f, 4),
        p_text(e.p),
        e.partial_eta_squared
    )
}

fn write_factorial(f: &mut fmt::Formatter<'_>, x: &Factorial) -> fmt::Result {
    let left_out = if x.left_out > 0 {
        format!(
            ", {} left out for a missing within cell (a norm not finished)",
            x.left_out
        )
    } else {
        String::new()
    };
    match &x.design {
        Outcome::Unsupported { message, .. } => {
            writeln!(
                f,
                "  factorial ANOVA ({} participants{left_out}): not run: {message}",
                x.participants
            )?;
        }
        Outcome::Done { result } => {
            writeln!(
                f,
                "  factorial ANOVA, {} participants{left_out}; between: {}; within: {}{}",
                x.participants,
                if result.between.is_empty() {
                    "none".to_string()
                } else {
                    factors(&result.between)
                },
                factors(&result.within),
                if result.dropped.is_empty() {
                    String::new()
                } else {
                    format!("; one level only, left out: {}", result.dropped.join(", "))
                }
            )?;
            for e in &result.effects {
                writeln!(f, "    {:<40} {}", e.name, effect_text(e))?;
            }
        }
    }
    for scene in &x.tukey {
        for c in &scene.comparisons {
            writeln!(
                f,
                "  Tukey HSD in {} ({} participants): {} - {} = {}, q({}, {}) = {}, {}; HSD at 0.05 = {}",
                scene.scene,
                scene.participants,
                c.second,
                c.first,
                num(c.difference, 4),
                scene.means.len(),
                c.df,
                num(c.q, 4),
                p_text(c.p),
                num(c.hsd, 4)
            )?;
        }
    }
    match &x.order {
        Outcome::Unsupported { message, .. } => {
            writeln!(f, "  order term: not run: {message}")
        }
        Outcome::Done { result } if result.is_empty() => {
            writeln!(f, "  order term: every participant had the same order")
        }
        Outcome::Done { result } => {
            writeln!(
                f,
                "  order term (the order of the norms as a third between factor; order x norm is the norm's position; its interactions with scene and instruction in --json):"
            )?;
            for e in result.iter().filter(|e| e.between == ["order"]) {
                writeln!(f, "    {:<40} {}", e.name, effect_text(e))?;
            }
            Ok(())
        }
    }?;
    match &x.paper_model {
        None => Ok(()),
        Some(Outcome::Unsupported { message, .. }) => {
            writeln!(f, "  the paper's model: not run: {message}")
        }
        Some(Outcome::Done { result }) => {
            writeln!(
                f,
                "  the paper's model ({} observations of {} participants; to compare with the paper's table, not the right model here): between effects against the participants within groups, every within effect against one pooled within-participant residual; crossed: {}{}",
                result.observations,
                result.participants,
                factors(&result.crossed),
                if result.main_only.is_empty() {
                    String::new()
                } else {
                    format!("; main effect only: {}", factors(&result.main_only))
                }
            )?;
            for e in &result.effects {
                writeln!(f, "    {:<40} {}", e.name, effect_text(e))?;
            }
            Ok(())
        }
    }
}

impl fmt::Display for Analysis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} study participants, {} finished; norms: {}",
            self.participants,
            self.finished,
            self.norms.join(", ")
        )?;
        writeln!(
            f,
            "values per participant and norm, from norms whose statements are in; cells: mean (sd, n)"
        )?;
        for r in &self.results {
            let flag = if r.reversed {
                " [reverse-keyed: scored scale + 1 - rating]"
            } else {
                ""
            };
            writeln!(f, "\n{}: {}{flag}", r.measure.name, r.measure.description)?;
            write_cells(f, &self.norms, &r.means)?;
            match &r.anova {
                Ok((n, a)) => writeln!(
                    f,
                    "  repeated-measures ANOVA on the norm alone, {n} participants: F({}, {}) = {}, {}",
                    a.df_effect,
                    a.df_error,
                    num(a.f, 4),
                    p_text(a.p)
                )?,
                Err(why) => writeln!(f, "  no one-way ANOVA: {why}")?,
            }
            write_factorial(f, &r.factorial)?;
        }
        if let Some(q) = &self.queries {
            writeln!(
                f,
                "\nqueries: which interpretation participants meant, {} answers from finished parts; cells: each participant's share of the queries showing the norm in which they chose it, mean (sd, n)",
                q.answers
            )?;
            write_cells(f, &q.norms, &q.shares)?;
            for (norm, t) in &q.tests {
                writeln!(
                    f,
                    "  sign test, {norm} chosen in more than half / fewer than half of its queries: {} / {} participants ({} at half), {}",
                    t.more,
                    t.fewer,
                    t.ties,
                    p_text(t.p)
                )?;
            }
        }
        Ok(())
    }
}

/// A table of (scene, instruction) rows by norm, each cell "mean (sd, n)" or "-".
fn write_cells(
    f: &mut fmt::Formatter<'_>,
    norms: &[String],
    cells: &BTreeMap<(String, String), BTreeMap<String, Summary>>,
) -> fmt::Result {
    write!(f, "  {:<16} {:<11}", "scene", "instruction")?;
    for n in norms {
        write!(f, " {n:>22}")?;
    }
    writeln!(f)?;
    for ((scene, instruction), by_norm) in cells {
        write!(f, "  {scene:<16} {instruction:<11}")?;
        for n in norms {
            match by_norm.get(n) {
                Some(s) => write!(
                    f,
                    " {:>22}",
                    format!(
                        "{} ({}, {})",
                        num(s.mean, 3),
                        // No sd of one value, nor of values whose squares overflow.
                        if s.n > 1 && s.sd.is_finite() {
                            num(s.sd, 3)
                        } else {
                            "-".into()
                        },
                        s.n
                    )
                )?,
                None => write!(f, " {:>22}", "-")?,
            }
        }
        writeln!(f)?;
    }
    Ok(())
}

/// "norm (2) x time (5)": factors with their level counts, as the printed report names them.
fn factors(list: &[(String, Vec<String>)]) -> String {
    list.iter()
        .map(|(n, l)| format!("{n} ({})", l.len()))
        .collect::<Vec<_>>()
        .join(" x ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_conditions_against_sums_of_squares_by_hand() {
        // By hand: grand mean 38/12; condition means 2, 3, 4.5 give SS_norm = 12.6667;
        // subject means 2, 11/3, 4, 3 give SS_subjects = 7; SS_total = 142 - 38^2/12 = 21.6667;
        // SS_error = 2. F = (12.6667 / 2) / (2 / 6) = 19 exactly, and for F(2, 6) the tail is
        // (1 + 2F/6)^(-3) = (3/22)^3.
        let rows = vec![
            vec![1.0, 2.0, 3.0],
            vec![2.0, 4.0, 5.0],
            vec![3.0, 3.0, 6.0],
            vec![2.0, 3.0, 4.0],
        ];
        let a = rm_anova(&rows).unwrap();
        assert!((a.f - 19.0).abs() < 1e-10, "{a:?}");
        assert_eq!((a.df_effect, a.df_error), (2.0, 6.0));
        assert!((a.p - (3.0f64 / 22.0).powi(3)).abs() < 1e-10, "{a:?}");
        assert_eq!(a.means, [2.0, 3.0, 4.5]);
    }

    #[test]
    fn two_conditions_are_the_square_of_the_paired_t() {
        // The paired t-test, computed here directly: d = a - b per subject, t = mean(d) /
        // (sd(d) / sqrt(n)); F(1, n - 1) = t^2 and both tails agree.
        let a = [5.0, 6.0, 4.0, 7.0, 6.0, 5.0, 3.0];
        let b = [4.0, 4.0, 4.0, 5.0, 5.0, 3.0, 3.0];
        let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
        let n = d.len() as f64;
        let md = d.iter().sum::<f64>() / n;
        let sd = (d.iter().map(|v| (v - md).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let t = md / (sd / n.sqrt());
        let rows: Vec<Vec<f64>> = a.iter().zip(&b).map(|(x, y)| vec![*x, *y]).collect();
        let anova = rm_anova(&rows).unwrap();
        assert!(
            (anova.f - t * t).abs() < 1e-9 * t * t,
            "{} vs {}",
            anova.f,
            t * t
        );
        assert_eq!((anova.df_effect, anova.df_error), (1.0, 6.0));
        // d = 1, 2, 0, 2, 1, 2, 0: mean 8/7, sd^2 = (sum d^2 - 7 mean^2) / 6 = (14 - 64/7) / 6.
        let by_hand = (8.0f64 / 7.0) / (((14.0f64 - 64.0 / 7.0) / 6.0).sqrt() / 7f64.sqrt());
        assert!((t - by_hand).abs() < 1e-12);
    }

    #[test]
    fn no_residual_variance_is_reported_not_divided_by() {
        let rows = vec![vec![1.0, 2.0], vec![3.0, 4.0], vec![5.0, 6.0]];
        let err = rm_anova(&rows).unwrap_err().to_string();
        assert!(err.contains("no residual variance"), "{err}");
    }

    fn block(norm: &str, costs: &[f64], ratings: &[(u8, u8)], finished: bool) -> BlockData {
        BlockData {
            position: 0,
            norm: norm.into(),
            label: "A".into(),
            costs: costs.iter().map(|c| Some(*c)).collect(),
            true_costs: costs.iter().map(|c| Some(*c)).collect(),
            weight_errors: costs.iter().map(|_| Some(0.5)).collect(),
            waypoints: (0..costs.len().saturating_sub(1)).map(|k| k + 1).collect(),
            ratings: ratings.to_vec(),
            statements: vec![4; 6],
            stopped_early: costs.len() < 6,
            started: true,
            finished,
            beliefs: Vec::new(),
            answers: Vec::new(),
            effort: Default::default(),
        }
    }

    #[test]
    fn the_sign_test_by_hand() {
        // 9 of 10 one way: 2 (C(10, 0) + C(10, 1)) / 2^10 = 22 / 1024.
        assert!((sign_test(9, 1) - 22.0 / 1024.0).abs() < 1e-15);
        assert!((sign_test(1, 9) - 22.0 / 1024.0).abs() < 1e-15);
        // 3 to 2: 2 (1 + 5 + 10) / 32 = 1.
        assert_eq!(sign_test(3, 2), 1.0);
        // 5 to 0: 2 / 32.
        assert!((sign_test(5, 0) - 1.0 / 16.0).abs() < 1e-15);
        assert_eq!(sign_test(0, 0), 1.0);
    }

    #[test]
    fn query_shares_per_participant() {
        use crate::study_data::Answer;
        let answer = |correction: usize, shown: [&str; 2], choice: u8| Answer {
            correction,
            shown: shown.map(String::from),
            choice,
        };
        let person = |name: &str, answers: Vec<Answer>, finished: bool| {
            let mut b = block("adaptive", &[1.0, 0.5], &[(4, 4)], finished);
            b.answers = answers;
            ParticipantData {
                participant: name.into(),
                session: name.into(),
                protocol: "paper".into(),
                scene: "wide".into(),
                instruction: "largest".into(),
                cell: Some(0),
                max_corrections: 3,
                scale: 7,
                reverse: Vec::new(),
                preview_live: true,
                blocks: vec![b],
                intake: None,
                voided: false,
            }
        };
        let (e, v, r) = ("euclidean", "velocity", "rbf:3");
        let people = vec![
            // Velocity twice of two, rbf:3 never (of one), Euclidean once of three.
            person(
                "P1",
                vec![
                    answer(1, [e, v], 1),
                    answer(2, [v, e], 0),
                    answer(3, [r, e], 1),
                ],
                true,
            ),
            // Euclidean both times.
            person("P2", vec![answer(1, [v, e], 1), answer(2, [e, v], 0)], true),
            // Not finished: left out.
            person("P3", vec![answer(1, [v, e], 0)], false),
        ];
        let q = analyze_queries(&people).unwrap();
        assert_eq!(q.answers, 5);
        assert_eq!(q.norms, ["euclidean", "rbf:3", "velocity"]);
        let cell = &q.shares[&("wide".to_string(), "largest".to_string())];
        // Euclidean: P1 1/3, P2 1; velocity: P1 1, P2 0; rbf:3: P1 0.
        assert!((cell["euclidean"].mean - (1.0 / 3.0 + 1.0) / 2.0).abs() < 1e-15);
        assert_eq!(cell["velocity"].mean, 0.5);
        assert_eq!((cell["rbf:3"].mean, cell["rbf:3"].n), (0.0, 1));
        assert_eq!(
            q.tests["euclidean"],
            SignTest {
                more: 1,
                fewer: 1,
                ties: 0,
                p: 1.0
            }
        );
        assert_eq!(q.tests["rbf:3"].fewer, 1);
        let text = analyze(&people).to_string();
        assert!(
            text.contains("queries: which interpretation participants meant, 5 answers"),
            "{text}"
        );
        assert!(text.contains("sign test, velocity chosen"), "{text}");
        assert!(
            analyze_queries(&people[2..]).is_none(),
            "no finished answers"
        );
    }

    #[test]
    fn cost_carries_the_last_plan_forward() {
        let b = block("velocity", &[1.0, 0.5, 0.2], &[(5, 4), (6, 6)], true);
        // Plans after corrections 1..5: 0.5, 0.2, then 0.2 three more times.
        assert!((carried_cost(&b, 5).unwrap() - 1.3 / 5.0).abs() < 1e-12);
    }

    #[test]
    fn means_per_condition_and_unfinished_norms_left_out() {
        let person = |name: &str, scene: &str, e: f64, v: f64, finished: bool| ParticipantData {
            participant: name.into(),
            session: name.into(),
            protocol: "paper".into(),
            scene: scene.into(),
            instruction: "largest".into(),
            cell: Some(0),
            max_corrections: 1,
            scale: 7,
            reverse: Vec::new(),
            preview_live: true,
            blocks: vec![
                block("euclidean", &[1.0, e], &[(3, 3)], true),
                block("velocity", &[1.0, v], &[(5, 5)], finished),
            ],
            intake: None,
            voided: false,
        };
        let people = vec![
            person("P1", "wide", 0.8, 0.4, true),
            person("P2", "wide", 0.6, 0.3, true),
            person("P3", "wide", 0.7, 0.1, false),
        ];
        let a = analyze(&people);
        assert_eq!((a.participants, a.finished), (3, 2));
        let cost = a.results.iter().find(|r| r.measure.name == "cost").unwrap();
        let cell = &cost.means[&("wide".to_string(), "largest".to_string())];
        assert_eq!(cell["euclidean"].n, 3);
        assert!((cell["euclidean"].mean - 0.7).abs() < 1e-12);
        assert_eq!(cell["velocity"].n, 2);
        assert!((cell["velocity"].mean - 0.35).abs() < 1e-12);
        // Only P1 and P2 have both norms finished.
        let (n, anova) = cost.anova.as_ref().unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(*n, 2);
        assert_eq!(anova.df_error, 1.0);
        // The factorial design leaves P3 out (a missing within cell) and says so; with one
        // scene and one instruction only the norm is left, on 2 - 1 = 1 df.
        assert_eq!(
            (cost.factorial.participants, cost.factorial.left_out),
            (2, 1)
        );
        let table = cost.factorial.design.done().unwrap();
        assert_eq!(table.dropped, ["scene", "instruction"]);
        let norm = table.effect("norm").unwrap();
        assert_eq!((norm.df, norm.df_error), (1.0, 1.0));
        let text = a.to_string();
        assert!(text.contains("F(1, 1)"), "{text}");
        assert!(
            text.contains("1 left out for a missing within cell"),
            "{text}"
        );
    }
}
