//! The paper's factorial analysis of one measure: scene and location instruction between
//! subjects, norm (and, for the cost, time: the plans 0..max_corrections) within, with every
//! interaction ([`split_plot`]); Tukey's HSD of the norms within each scene (the paper's
//! environment x norm follow-up); and the order term, the same design with the participant's
//! order of the norms as a third between factor, whose interaction with the norm is the
//! effect of a norm's position (first or second) in the sequence.

use serde::Serialize;

use super::Model;
use super::pooled::{Pooled, pooled};
use super::split_plot::{Between, Effect, SplitPlot, TimeGroup, Unsupported, Within, split_plot};
use super::tukey::{Comparison, Mean, tukey_hsd};
use crate::study_data::ParticipantData;

/// A design's table, or why the data cannot support it.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Outcome<T> {
    /// Run.
    Done {
        /// The result.
        result: T,
    },
    /// Not run.
    Unsupported {
        /// Why, as data.
        why: Unsupported,
        /// Why, in words.
        message: String,
    },
}

impl<T> Outcome<T> {
    fn from(result: Result<T, Unsupported>) -> Self {
        match result {
            Ok(result) => Outcome::Done { result },
            Err(why) => Outcome::Unsupported {
                message: why.to_string(),
                why,
            },
        }
    }

    /// The result, if run.
    pub fn done(&self) -> Option<&T> {
        match self {
            Outcome::Done { result } => Some(result),
            Outcome::Unsupported { .. } => None,
        }
    }
}

/// Tukey's HSD of the norms within one scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneComparisons {
    /// The scene.
    pub scene: String,
    /// Its participants in the design.
    pub participants: usize,
    /// The norms' means over them (and over time).
    pub means: Vec<(String, f64)>,
    /// Every pair of norms.
    pub comparisons: Vec<Comparison>,
}

/// The factorial analysis of one measure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Factorial {
    /// Participants with a value in every within cell (the others are left out).
    pub participants: usize,
    /// Participants left out for a missing within cell (a norm not finished).
    pub left_out: usize,
    /// The split-plot ANOVA.
    pub design: Outcome<SplitPlot>,
    /// The norms within each scene, against the norm's error term of the design.
    pub tukey: Vec<SceneComparisons>,
    /// The effects involving the order of the norms, from the design with the order as a third
    /// between factor; "order x norm" is the effect of the norm's position.
    pub order: Outcome<Vec<Effect>>,
    /// The paper's model, one pooled residual ([`super::pooled`]), when asked for
    /// (`--model paper`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paper_model: Option<Outcome<Pooled>>,
}

impl Factorial {
    /// A factorial analysis not run, for `why`, with each of its designs saying so.
    pub fn not_run(participants: usize, why: &str, model: Model) -> Self {
        let reason = || Unsupported::UnusableValue {
            message: why.to_string(),
        };
        Factorial {
            participants,
            left_out: 0,
            design: Outcome::from(Err(reason())),
            tukey: Vec::new(),
            order: Outcome::from(Err(reason())),
            paper_model: (model == Model::Paper).then(|| Outcome::from(Err(reason()))),
        }
    }
}

/// One participant's values: per norm, one value per time level.
pub type Row = Vec<Vec<f64>>;

/// The participant's order of the norms ("euclidean > velocity").
pub fn order_of(p: &ParticipantData) -> String {
    let mut blocks: Vec<_> = p.blocks.iter().collect();
    blocks.sort_by_key(|b| b.position);
    blocks
        .iter()
        .map(|b| b.norm.as_str())
        .collect::<Vec<_>>()
        .join(" > ")
}

/// Why the kept participants' rows make no one time factor, if their numbers of plans differ.
fn mixed_times(kept: &[(&ParticipantData, &Row)]) -> Option<Unsupported> {
    let mut groups: Vec<TimeGroup> = Vec::new();
    for (p, row) in kept {
        let plans = row.first().map_or(0, Vec::len);
        let at = match groups.iter().position(|g| g.plans == plans) {
            Some(at) => at,
            None => {
                groups.push(TimeGroup {
                    plans,
                    protocols: Vec::new(),
                    participants: Vec::new(),
                });
                groups.len() - 1
            }
        };
        let group = &mut groups[at];
        group.participants.push(p.participant.clone());
        if !group.protocols.contains(&p.protocol) {
            group.protocols.push(p.protocol.clone());
        }
    }
    if groups.len() < 2 {
        return None;
    }
    groups.sort_by_key(|g| (g.participants.len(), g.plans));
    Some(Unsupported::MixedTimes { groups })
}

/// The factorial analysis of `rows` (None: the participant lacks a within cell), over
/// `norms` and `times` levels of time (1: no time factor).
pub fn factorial(
    participants: &[ParticipantData],
    rows: &[Option<Row>],
    norms: &[String],
    times: usize,
    model: Model,
) -> Factorial {
    let kept: Vec<(&ParticipantData, &Row)> = participants
        .iter()
        .zip(rows)
        .filter_map(|(p, r)| Some((p, r.as_ref()?)))
        .collect();
    if let Some(why) = mixed_times(&kept) {
        return Factorial {
            participants: kept.len(),
            left_out: rows.len() - kept.len(),
            design: Outcome::from(Err(why.clone())),
            tukey: Vec::new(),
            paper_model: (model == Model::Paper).then(|| Outcome::from(Err(why.clone()))),
            order: Outcome::from(Err(why)),
        };
    }
    let values: Vec<Vec<f64>> = kept
        .iter()
        .map(|(_, row)| row.iter().flatten().copied().collect())
        .collect();
    let factor = |name: &str, level: fn(&ParticipantData) -> String| Between {
        name: name.into(),
        levels: kept.iter().map(|(p, _)| level(p)).collect(),
    };
    let mut between = vec![
        factor("scene", |p| p.scene.clone()),
        factor("instruction", |p| p.instruction.clone()),
    ];
    let mut within = vec![Within {
        name: "norm".into(),
        levels: norms.to_vec(),
    }];
    if times > 1 {
        within.push(Within {
            name: "time".into(),
            levels: (0..times).map(|t| t.to_string()).collect(),
        });
    }
    let labels: Vec<String> = kept.iter().map(|(p, _)| p.participant.clone()).collect();
    let run = |between: &[Between]| {
        split_plot(between, &within, &values).map_err(|why| why.naming(&labels))
    };
    let design = Outcome::from(run(&between));
    let paper_model = (model == Model::Paper).then(|| {
        Outcome::from(pooled(&between, &within, &values).map_err(|why| why.naming(&labels)))
    });
    let tukey = design
        .done()
        .and_then(|t| t.effect("norm"))
        .map(|norm| {
            let mse = norm.ss_error / norm.df_error;
            let mut scenes: Vec<&str> = kept.iter().map(|(p, _)| p.scene.as_str()).collect();
            scenes.sort();
            scenes.dedup();
            scenes
                .into_iter()
                .map(|scene| {
                    let members: Vec<&Row> = kept
                        .iter()
                        .filter(|(p, _)| p.scene == scene)
                        .map(|(_, r)| *r)
                        .collect();
                    let n = members.len() * times;
                    let means: Vec<Mean> = norms
                        .iter()
                        .enumerate()
                        .map(|(k, name)| Mean {
                            name: name.clone(),
                            value: members.iter().flat_map(|r| &r[k]).sum::<f64>() / n as f64,
                            n,
                        })
                        .collect();
                    SceneComparisons {
                        scene: scene.to_string(),
                        participants: members.len(),
                        means: means.iter().map(|m| (m.name.clone(), m.value)).collect(),
                        comparisons: tukey_hsd(&means, mse, norm.df_error),
                    }
                })
                .collect()
        })
        .unwrap_or_default();
    between.push(factor("order", order_of));
    let order = Outcome::from(run(&between).map(|t| {
        t.effects
            .into_iter()
            .filter(|e| e.between.iter().any(|b| b == "order"))
            .collect()
    }));
    Factorial {
        participants: kept.len(),
        left_out: rows.len() - kept.len(),
        design,
        tukey,
        order,
        paper_model,
    }
}
