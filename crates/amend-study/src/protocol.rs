//! The study protocol: a TOML file that mirrors the paper's design, checked on loading.
//!
//! Every field has a default, and the defaults are the paper's design, so an empty file means
//! the same as `protocols/paper.toml` (tested). Unknown fields and bad values are refused with
//! the field named.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;
use std::str::FromStr;

use amend_core::{Interpretation, Interpreter, LearnerSpec, Norm, default_candidates};
use serde::{Deserialize, Serialize};

use crate::error::{Result, StudyError};
use crate::intake::{self, Consent, Question};

/// The paper's design, compiled in: `amend studio` uses it unless given `--protocol`.
pub const PAPER_PROTOCOL: &str = include_str!("../protocols/paper.toml");

/// The location instruction a participant gets (between subjects).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Instruction {
    /// No instruction: correct where it makes sense to you.
    Anywhere,
    /// Correct where the plan and the goal differ most.
    Largest,
}

impl fmt::Display for Instruction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Instruction::Anywhere => "anywhere",
            Instruction::Largest => "largest",
        })
    }
}

impl FromStr for Instruction {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "anywhere" => Ok(Instruction::Anywhere),
            "largest" => Ok(Instruction::Largest),
            other => Err(format!(
                "unknown instruction '{other}', expected 'anywhere' or 'largest'"
            )),
        }
    }
}

/// What participants read. Every text is shown verbatim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Texts {
    /// The task, shown throughout.
    pub task: String,
    /// Shown with the optimal trajectory at the start of every norm.
    pub goal: String,
    /// The "anywhere" location instruction.
    pub anywhere: String,
    /// The "largest" location instruction.
    pub largest: String,
    /// The first rating after each correction.
    pub corrected: String,
    /// The second rating after each correction.
    pub planned: String,
    /// Rated after each norm.
    pub statements: Vec<String>,
    /// The statements (1-based) worded against the scale's direction, where agreeing means the
    /// method did worse ("I had to keep correcting the robot."): the analysis scores them
    /// reversed, scale + 1 - rating, and says so. Participants see them as written.
    pub reverse: Vec<usize>,
    /// The label of the lowest point of every scale.
    pub disagree: String,
    /// The label of the highest point of every scale.
    pub agree: String,
}

impl Default for Texts {
    fn default() -> Self {
        Texts {
            task: "Teach the robot how to carry the cup: close to the table, over the table, \
                   and away from the laptop."
                .into(),
            goal: "This is how the robot should carry the cup. Watch it, then teach the robot \
                   to move like this."
                .into(),
            anywhere: "Pick any waypoint you think needs correcting and drag the cup to where \
                       it should be."
                .into(),
            largest: "Pick the waypoint where the robot's motion and the goal motion differ \
                      the most, and drag the cup to where the goal has it."
                .into(),
            corrected: "The corrected trajectory matches the trajectory that I had in mind.".into(),
            planned: "The planned trajectory matches the trajectory that I had in mind.".into(),
            statements: vec![
                "By the end, the robot understood how I wanted it to do the task.".into(),
                "The robot's performance improved over time.".into(),
                "I had to keep correcting the robot.".into(),
                "It was easy to anticipate how the robot would respond to my corrections.".into(),
                "It was easy to interact with the robot.".into(),
                "I knew what to do to get the robot to perform the task correctly.".into(),
            ],
            reverse: Vec::new(),
            disagree: "strongly disagree".into(),
            agree: "strongly agree".into(),
        }
    }
}

/// The free exploration page (not part of the study).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Explore {
    /// The norms offered for comparison, by name.
    pub norms: Vec<String>,
}

impl Default for Explore {
    fn default() -> Self {
        Explore {
            norms: ["euclidean", "velocity", "acceleration", "rbf:3", "adaptive"]
                .map(String::from)
                .to_vec(),
        }
    }
}

/// The practice round before the parts, as written (`[practice]`): off unless it names a
/// scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PracticeFile {
    /// A built-in scene (`practice`) or a scene file; empty: no practice round.
    pub scene: String,
    /// The norm the practice interprets corrections with (not analysed; by default one that
    /// is not compared, so that no method is rehearsed).
    pub norm: String,
    /// Corrections at most.
    pub max_corrections: usize,
    /// The task, shown throughout the practice.
    pub task: String,
    /// Shown when the practice is over, before the first part.
    pub done: String,
}

impl Default for PracticeFile {
    fn default() -> Self {
        PracticeFile {
            scene: String::new(),
            norm: "rbf:3".into(),
            max_corrections: 2,
            task: "Practice round: teach the robot to carry the cup close to the table. \
                   Try dragging the cup, the views and the buttons; this round is not part \
                   of the study."
                .into(),
            done: "The practice is over. The study starts now: the robot, the scene and the \
                   task change, and the robot forgets what it learned."
                .into(),
        }
    }
}

/// When the participant sees the extrapolated trajectory of a drag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preview {
    /// Redrawn while the cup moves (the studio's default).
    Live,
    /// Only once the cup is released: a participant cannot steer the interpretation while
    /// dragging.
    OnRelease,
}

impl Preview {
    /// As written in the protocol and the export.
    pub fn as_str(self) -> &'static str {
        match self {
            Preview::Live => "live",
            Preview::OnRelease => "on-release",
        }
    }
}

/// The protocol as written in TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct ProtocolFile {
    name: String,
    waypoints: usize,
    max_corrections: usize,
    scale: u8,
    norms: Vec<String>,
    instructions: Vec<String>,
    scenes: Vec<String>,
    show_weights: bool,
    ask: bool,
    ask_reliability: f64,
    learner: LearnerSpec,
    beta: BTreeMap<String, f64>,
    explore: Explore,
    text: Texts,
    consent: Consent,
    demographics: Vec<Question>,
    preview: Preview,
    practice: PracticeFile,
}

impl Default for ProtocolFile {
    fn default() -> Self {
        ProtocolFile {
            name: "paper".into(),
            waypoints: 21,
            max_corrections: 5,
            scale: 7,
            norms: vec!["euclidean".into(), "velocity".into()],
            instructions: vec!["anywhere".into(), "largest".into()],
            scenes: vec!["study-wide".into(), "study-conflict".into()],
            show_weights: false,
            ask: false,
            ask_reliability: DEFAULT_RELIABILITY,
            learner: LearnerSpec::Gradient,
            beta: DEFAULT_BETA
                .iter()
                .map(|(n, b)| (n.to_string(), *b))
                .collect(),
            explore: Explore::default(),
            text: Texts::default(),
            consent: Consent::default(),
            demographics: intake::default_demographics(),
            preview: Preview::Live,
            practice: PracticeFile::default(),
        }
    }
}

/// The default learning rates, per norm: measured with simulated participants on the study
/// scenes (`crates/amend-sim/examples/study_beta.rs`; the figures are in docs/STUDIO.md). A
/// protocol's `[beta]` entries replace these for the norms they name; the others keep theirs.
const DEFAULT_BETA: [(&str, f64); 5] = [
    ("euclidean", 1000.0),
    ("velocity", 100.0),
    ("acceleration", 100.0),
    ("rbf:3", 200.0),
    ("adaptive", 200.0),
];

/// How often a person asked "which one did you mean?" picks the interpretation they meant,
/// when it is one of the two shown (`ask_reliability`; docs/STUDIO.md, "In the studio").
pub const DEFAULT_RELIABILITY: f64 = 0.9;

/// A norm (or the adaptive interpretation) with the name it was given by.
#[derive(Debug, Clone)]
pub struct NamedNorm {
    /// As written in the protocol (and stored in the database).
    pub name: String,
    /// The norm, or the adaptive interpretation with its candidates resolved (a bare
    /// `adaptive` weighs the fixed norms of its list, else [`default_candidates`]).
    pub interpretation: Interpretation,
    /// Its learning rate.
    pub beta: f64,
}

impl NamedNorm {
    /// The fixed norm, if this is one.
    pub fn fixed(&self) -> Option<&Norm> {
        self.interpretation.fixed()
    }

    /// Whether this is the adaptive interpretation.
    pub fn is_adaptive(&self) -> bool {
        self.interpretation.is_adaptive()
    }

    /// A fresh interpreter: the fixed norm, or a uniform belief over the candidates.
    pub fn start(&self) -> Result<Interpreter> {
        // The candidates were resolved and checked when the protocol was read.
        self.interpretation
            .start(&[])
            .map_err(|e| amend_learn::LearnError::from(e).into())
    }
}

/// `name` read as an interpretation; a bare `adaptive` gets `fixed` (the fixed norms of its
/// list) as candidates, or [`default_candidates`] when the list has none.
fn interpretation(name: &str, fixed: &[Norm]) -> std::result::Result<Interpretation, String> {
    let parsed: Interpretation = name.parse().map_err(|e| format!("{e}"))?;
    Ok(match parsed {
        Interpretation::Adaptive { candidates: None } => Interpretation::Adaptive {
            candidates: Some(if fixed.is_empty() {
                default_candidates()
            } else {
                fixed.to_vec()
            }),
        },
        other => other,
    })
}

/// The fixed norms of a list of names (those that parse as norms).
fn fixed_norms(names: &[String]) -> Vec<Norm> {
    names
        .iter()
        .filter_map(|n| n.parse::<Norm>().ok())
        .collect()
}

/// A checked protocol.
#[derive(Debug, Clone)]
pub struct Protocol {
    /// Names the study in the database; balance is kept among sessions of the same name.
    pub name: String,
    /// Waypoints n of every trajectory.
    pub waypoints: usize,
    /// Corrections per norm at most (the paper: 5).
    pub max_corrections: usize,
    /// Points of every rating scale (the paper: 7).
    pub scale: u8,
    /// The norms compared within subjects, each with its beta.
    pub norms: Vec<NamedNorm>,
    /// The location instructions assigned between subjects.
    pub instructions: Vec<Instruction>,
    /// The scenes assigned between subjects: built-in names or scene files.
    pub scenes: Vec<String>,
    /// Whether participants see the learned weights as bars.
    pub show_weights: bool,
    /// Whether study participants are asked, after each correction under an adaptive norm,
    /// which of the belief's two most probable interpretations they meant.
    pub ask: bool,
    /// How often an answer is taken to name the interpretation the person meant, in (0.5, 1).
    pub ask_reliability: f64,
    /// How corrections become weights (its rate is each norm's beta).
    pub learner: LearnerSpec,
    /// The norms of the exploration page, each with its beta.
    pub explore_norms: Vec<NamedNorm>,
    /// What participants read.
    pub text: Texts,
    /// The consent text the participant acknowledges before anything else (an empty text
    /// asks for none).
    pub consent: Consent,
    /// The demographics questions asked after the consent, before the first part.
    pub demographics: Vec<Question>,
    /// When a drag's extrapolation is shown to study participants.
    pub preview: Preview,
    /// The practice round before the parts, if any.
    pub practice: Option<Practice>,
    /// The TOML this was read from, kept with every session.
    pub source: String,
}

/// A checked practice round.
#[derive(Debug, Clone)]
pub struct Practice {
    /// Its scene: a built-in name or a scene file.
    pub scene: String,
    /// Its norm, with its beta.
    pub norm: NamedNorm,
    /// Corrections at most.
    pub max_corrections: usize,
    /// The task shown throughout.
    pub task: String,
    /// Shown when it is over.
    pub done: String,
}

fn bad(file: &str, message: String) -> StudyError {
    StudyError::Protocol {
        file: file.to_string(),
        message,
    }
}

impl Protocol {
    /// The paper's design (the compiled-in `protocols/paper.toml`).
    pub fn paper() -> Self {
        Self::from_toml_str(PAPER_PROTOCOL, "built-in paper protocol")
            .expect("the built-in protocol is valid (tested)")
    }

    /// Reads and checks a protocol file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| StudyError::Io {
            context: format!("cannot read the protocol {}", path.display()),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses and checks protocol TOML; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self> {
        let raw: ProtocolFile =
            toml::from_str(text).map_err(|e| bad(file, e.message().to_string()))?;
        let fail = |m: String| bad(file, m);
        if raw.name.trim().is_empty() {
            return Err(fail("name is empty, expected a name for the study".into()));
        }
        if !(3..=201).contains(&raw.waypoints) {
            return Err(fail(format!(
                "waypoints is {}, expected 3 to 201",
                raw.waypoints
            )));
        }
        if !(1..=50).contains(&raw.max_corrections) {
            return Err(fail(format!(
                "max_corrections is {}, expected 1 to 50",
                raw.max_corrections
            )));
        }
        if !(2..=11).contains(&raw.scale) {
            return Err(fail(format!(
                "scale is {}, expected 2 to 11 points",
                raw.scale
            )));
        }
        for (name, beta) in &raw.beta {
            if !(beta.is_finite() && *beta > 0.0) {
                return Err(fail(format!(
                    "beta.\"{name}\" is {beta}, expected a finite number > 0"
                )));
            }
        }
        let mut betas: BTreeMap<String, f64> = DEFAULT_BETA
            .iter()
            .map(|(n, b)| (n.to_string(), *b))
            .collect();
        betas.extend(raw.beta.iter().map(|(n, b)| (n.clone(), *b)));
        let named = |field: &str, names: &[String]| -> Result<Vec<NamedNorm>> {
            if names.is_empty() {
                return Err(fail(format!(
                    "{field} is empty, expected at least one norm"
                )));
            }
            let fixed = fixed_norms(names);
            let mut out: Vec<NamedNorm> = Vec::new();
            for name in names {
                let interpretation =
                    interpretation(name, &fixed).map_err(|e| fail(format!("{field}: {e}")))?;
                if out.iter().any(|n| n.name == *name) {
                    return Err(fail(format!("{field} names '{name}' twice")));
                }
                let beta = *betas.get(name).ok_or_else(|| {
                    fail(format!(
                        "{field} names '{name}' but beta has no \"{name}\" entry (the learning rate of that norm)"
                    ))
                })?;
                out.push(NamedNorm {
                    name: name.clone(),
                    interpretation,
                    beta,
                });
            }
            Ok(out)
        };
        let norms = named("norms", &raw.norms)?;
        let explore_norms = named("explore.norms", &raw.explore.norms)?;
        if !(raw.ask_reliability > 0.5 && raw.ask_reliability < 1.0) {
            return Err(fail(format!(
                "ask_reliability is {}, expected a probability in (0.5, 1): how often an answer names the interpretation the person meant",
                raw.ask_reliability
            )));
        }
        if raw.ask && !norms.iter().any(NamedNorm::is_adaptive) {
            return Err(fail(format!(
                "ask is true but norms ({}) has no adaptive norm: only an adaptive part has interpretations to ask about",
                raw.norms.join(", ")
            )));
        }
        if raw.instructions.is_empty() {
            return Err(fail(
                "instructions is empty, expected \"anywhere\", \"largest\" or both".into(),
            ));
        }
        let mut instructions = Vec::new();
        for text in &raw.instructions {
            let instruction: Instruction = text
                .parse()
                .map_err(|e| fail(format!("instructions: {e}")))?;
            if instructions.contains(&instruction) {
                return Err(fail(format!("instructions names '{text}' twice")));
            }
            instructions.push(instruction);
        }
        if raw.scenes.is_empty() {
            return Err(fail("scenes is empty, expected at least one scene".into()));
        }
        for (k, scene) in raw.scenes.iter().enumerate() {
            if raw.scenes[..k].contains(scene) {
                return Err(fail(format!("scenes names '{scene}' twice")));
            }
        }
        let t = &raw.text;
        for (field, value) in [
            ("text.task", &t.task),
            ("text.goal", &t.goal),
            ("text.anywhere", &t.anywhere),
            ("text.largest", &t.largest),
            ("text.corrected", &t.corrected),
            ("text.planned", &t.planned),
            ("text.disagree", &t.disagree),
            ("text.agree", &t.agree),
        ] {
            if value.trim().is_empty() {
                return Err(fail(format!("{field} is empty, expected the text to show")));
            }
        }
        if t.statements.len() > 20 || t.statements.iter().any(|s| s.trim().is_empty()) {
            return Err(fail(format!(
                "text.statements has {} entries, expected at most 20 non-empty statements",
                t.statements.len()
            )));
        }
        for (k, &item) in t.reverse.iter().enumerate() {
            if !(1..=t.statements.len()).contains(&item) {
                return Err(fail(format!(
                    "text.reverse names statement {item}, expected a statement number from 1 to {} (text.statements has {})",
                    t.statements.len(),
                    t.statements.len()
                )));
            }
            if t.reverse[..k].contains(&item) {
                return Err(fail(format!("text.reverse names statement {item} twice")));
            }
        }
        intake::check_protocol(&raw.consent, &raw.demographics).map_err(fail)?;
        let practice = Self::check_practice(&raw.practice, &betas).map_err(fail)?;
        Ok(Protocol {
            name: raw.name,
            waypoints: raw.waypoints,
            max_corrections: raw.max_corrections,
            scale: raw.scale,
            norms,
            instructions,
            scenes: raw.scenes,
            show_weights: raw.show_weights,
            ask: raw.ask,
            ask_reliability: raw.ask_reliability,
            learner: raw.learner,
            explore_norms,
            text: raw.text,
            consent: raw.consent,
            demographics: raw.demographics,
            preview: raw.preview,
            practice,
            source: text.to_string(),
        })
    }

    /// The practice round, if `[practice]` names a scene.
    fn check_practice(
        raw: &PracticeFile,
        betas: &BTreeMap<String, f64>,
    ) -> std::result::Result<Option<Practice>, String> {
        if raw.scene.trim().is_empty() {
            return Ok(None);
        }
        let norm: Norm = raw.norm.parse().map_err(|e| {
            format!("practice.norm: {e} (the practice takes a fixed norm, not adaptive)")
        })?;
        let beta = *betas.get(&raw.norm).ok_or_else(|| {
            format!(
                "practice.norm is '{}' but beta has no \"{}\" entry (the learning rate of that norm)",
                raw.norm, raw.norm
            )
        })?;
        if !(1..=50).contains(&raw.max_corrections) {
            return Err(format!(
                "practice.max_corrections is {}, expected 1 to 50",
                raw.max_corrections
            ));
        }
        for (field, value) in [("practice.task", &raw.task), ("practice.done", &raw.done)] {
            if value.trim().is_empty() {
                return Err(format!("{field} is empty, expected the text to show"));
            }
        }
        Ok(Some(Practice {
            scene: raw.scene.clone(),
            norm: NamedNorm {
                name: raw.norm.clone(),
                interpretation: Interpretation::Fixed(norm),
                beta,
            },
            max_corrections: raw.max_corrections,
            task: raw.task.clone(),
            done: raw.done.clone(),
        }))
    }

    /// The text of an instruction.
    pub fn instruction_text(&self, instruction: Instruction) -> &str {
        match instruction {
            Instruction::Anywhere => &self.text.anywhere,
            Instruction::Largest => &self.text.largest,
        }
    }

    /// The norm named `name` as a session stored it, with the rate `beta` stored beside it:
    /// a bare `adaptive` weighs the fixed norms of the list it came from (the exploration
    /// norms when `explore`, else the study's).
    pub fn stored_norm(
        &self,
        name: &str,
        beta: f64,
        explore: bool,
    ) -> std::result::Result<NamedNorm, String> {
        let list = if explore {
            &self.explore_norms
        } else {
            &self.norms
        };
        let fixed: Vec<Norm> = list.iter().filter_map(|n| n.fixed().cloned()).collect();
        Ok(NamedNorm {
            name: name.to_string(),
            interpretation: interpretation(name, &fixed)?,
            beta,
        })
    }

    /// The exploration norm named `name`.
    pub fn explore_norm(&self, name: &str) -> Result<&NamedNorm> {
        self.explore_norms
            .iter()
            .find(|n| n.name == name)
            .ok_or_else(|| {
                StudyError::BadRequest(format!(
                    "unknown norm '{name}', expected one of: {}",
                    self.explore_norms
                        .iter()
                        .map(|n| n.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(text: &str, needle: &str) {
        let err = Protocol::from_toml_str(text, "test.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains(needle), "{err:?} lacks {needle:?}");
        assert!(err.contains("test.toml"), "{err}");
    }

    #[test]
    fn the_paper_file_spells_out_the_defaults() {
        let file: ProtocolFile = toml::from_str(PAPER_PROTOCOL).unwrap();
        assert_eq!(file, ProtocolFile::default());
        let empty: ProtocolFile = toml::from_str("").unwrap();
        assert_eq!(empty, ProtocolFile::default());
    }

    #[test]
    fn the_paper_design() {
        let p = Protocol::paper();
        let norms: Vec<&str> = p.norms.iter().map(|n| n.name.as_str()).collect();
        assert_eq!(norms, ["euclidean", "velocity"]);
        assert_eq!(
            p.instructions,
            [Instruction::Anywhere, Instruction::Largest]
        );
        assert_eq!(p.scenes, ["study-wide", "study-conflict"]);
        assert_eq!((p.max_corrections, p.scale), (5, 7));
        assert_eq!(p.text.statements.len(), 6);
    }

    #[test]
    fn bad_values_are_named() {
        refused("waypoints = 2", "waypoints is 2");
        refused("max_corrections = 0", "max_corrections is 0");
        refused("scale = 1", "scale is 1");
        refused("norms = [\"manhattan\"]", "unknown norm 'manhattan'");
        refused(
            "norms = [\"velocity\", \"velocity\"]",
            "names 'velocity' twice",
        );
        refused("norms = [\"jerk\"]", "beta has no \"jerk\" entry");
        refused(
            "[[demographics]]\nid = \"x\"\nlabel = \"X\"\nkind = \"choice\"",
            "demographics[0] ('x').choices has 0 options, expected at least 2",
        );
        refused(
            "[[demographics]]\nid = \"x\"\nlabel = \"X\"\nkind = \"date\"",
            "unknown variant `date`",
        );
        refused(
            "[[demographics]]\nid = \"a b\"\nlabel = \"X\"\nkind = \"text\"",
            "demographics[0].id is 'a b'",
        );
        refused(
            "[consent]\ntext = \"Agree?\"\nacknowledge = \"\"",
            "consent.acknowledge is empty",
        );
        refused("beta = { euclidean = -1.0 }", "beta.\"euclidean\" is -1");
        refused(
            "instructions = [\"nowhere\"]",
            "unknown instruction 'nowhere'",
        );
        refused("instructions = []", "instructions is empty");
        refused("scenes = []", "scenes is empty");
        refused("colour = \"red\"", "unknown field `colour`");
        refused("[text]\ntask = \"\"", "text.task is empty");
        refused("name = \"\"", "name is empty");
        refused("learner = \"bayes\"", "unknown learner 'bayes'");
        refused(
            "norms = [\"adaptive:velocity,velocity\"]",
            "'velocity' is a candidate twice",
        );
        refused(
            "norms = [\"adaptive:velocity,manhattan\"]",
            "unknown norm 'manhattan'",
        );
        refused(
            "ask = true",
            "ask is true but norms (euclidean, velocity) has no adaptive norm",
        );
        refused(
            "norms = [\"adaptive\"]\nask_reliability = 0.5",
            "ask_reliability is 0.5, expected a probability in (0.5, 1)",
        );
        refused("ask_reliability = 1.0", "ask_reliability is 1");
        refused(
            "[text]\nreverse = [7]",
            "text.reverse names statement 7, expected a statement number from 1 to 6",
        );
        refused(
            "[text]\nreverse = [0]",
            "text.reverse names statement 0, expected a statement number from 1 to 6",
        );
        refused(
            "[text]\nreverse = [3, 3]",
            "text.reverse names statement 3 twice",
        );
        refused(
            "[text]\nstatements = [\"One.\"]\nreverse = [2]",
            "expected a statement number from 1 to 1",
        );
    }

    #[test]
    fn the_practice_round_and_the_preview() {
        let p = Protocol::paper();
        assert!(p.practice.is_none(), "the paper has no practice round");
        assert_eq!(p.preview, Preview::Live);
        let p = Protocol::from_toml_str(
            "preview = \"on-release\"\n[practice]\nscene = \"practice\"\n",
            "t",
        )
        .unwrap();
        assert_eq!(p.preview, Preview::OnRelease);
        let practice = p.practice.unwrap();
        assert_eq!(
            (practice.scene.as_str(), practice.norm.name.as_str()),
            ("practice", "rbf:3")
        );
        assert_eq!((practice.norm.beta, practice.max_corrections), (200.0, 2));
        let on = "[practice]\nscene = \"practice\"\n";
        refused(&format!("{on}norm = \"adaptive\""), "practice.norm: ");
        refused(
            &format!("{on}norm = \"jerk\""),
            "practice.norm is 'jerk' but beta has no \"jerk\" entry",
        );
        refused(
            &format!("{on}max_corrections = 0"),
            "practice.max_corrections is 0",
        );
        refused(&format!("{on}done = \" \""), "practice.done is empty");
        refused("preview = \"later\"", "unknown variant `later`");
    }

    #[test]
    fn reverse_keyed_statements_are_read() {
        let p = Protocol::from_toml_str("[text]\nreverse = [3, 1]\n", "t").unwrap();
        assert_eq!(p.text.reverse, [3, 1]);
        assert!(Protocol::paper().text.reverse.is_empty());
    }

    fn candidates(norm: &NamedNorm) -> Vec<String> {
        match &norm.interpretation {
            Interpretation::Adaptive {
                candidates: Some(c),
            } => c.iter().map(Norm::to_string).collect(),
            other => panic!("{other:?} is not resolved adaptive"),
        }
    }

    #[test]
    fn a_bare_adaptive_weighs_the_fixed_norms_of_its_list() {
        let text = "norms = [\"euclidean\", \"adaptive\", \"velocity\"]\nask = true\n";
        let p = Protocol::from_toml_str(text, "t").unwrap();
        assert!(p.ask && !p.norms[0].is_adaptive() && p.norms[1].is_adaptive());
        assert_eq!(candidates(&p.norms[1]), ["euclidean", "velocity"]);
        assert_eq!(p.norms[1].beta, 200.0, "the default beta of adaptive");
        assert_eq!(p.ask_reliability, DEFAULT_RELIABILITY);
        // The exploration page's adaptive weighs the page's fixed norms.
        let explore = p.explore_norm("adaptive").unwrap();
        assert_eq!(
            candidates(explore),
            ["euclidean", "velocity", "acceleration", "rbf:3"]
        );
        // Alone, it weighs the default candidates; named ones are kept.
        let alone = Protocol::from_toml_str("norms = [\"adaptive\"]", "t").unwrap();
        let defaults: Vec<String> = default_candidates().iter().map(Norm::to_string).collect();
        assert_eq!(candidates(&alone.norms[0]), defaults);
        let named = "norms = [\"adaptive:rbf:1,jerk\"]\n[beta]\n\"adaptive:rbf:1,jerk\" = 5.0\n";
        let named = Protocol::from_toml_str(named, "t").unwrap();
        assert_eq!(candidates(&named.norms[0]), ["rbf:1", "jerk"]);
        assert_eq!(named.norms[0].beta, 5.0);
        // A stored session's norm resolves as it did when the session started.
        let stored = p.stored_norm("adaptive", 7.0, false).unwrap();
        assert_eq!(candidates(&stored), ["euclidean", "velocity"]);
        assert_eq!(stored.beta, 7.0);
        let stored = p.stored_norm("adaptive", 7.0, true).unwrap();
        assert_eq!(candidates(&stored).len(), 4);
    }

    #[test]
    fn beta_entries_replace_only_the_defaults_they_name() {
        let p = Protocol::from_toml_str("[beta]\nvelocity = 50.0\n", "t").unwrap();
        let beta = |name: &str| p.explore_norm(name).unwrap().beta;
        assert_eq!(beta("velocity"), 50.0);
        assert_eq!(beta("euclidean"), 1000.0);
        assert_eq!(beta("adaptive"), 200.0);
    }
}
