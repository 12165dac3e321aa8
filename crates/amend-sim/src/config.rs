//! Experiment configurations (`experiments/*.toml`): every field, its meaning and its default.

use amend_core::{Interpretation, LearnerSpec, Norm};
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::user::UserModel;

/// The built-in experiment profiles (name, TOML): `amend sim --profile NAME`. The repository's
/// `experiments/` folder holds the same files, kept equal by a test.
pub const PROFILES: [(&str, &str); 3] = [
    ("paper", include_str!("../experiments/paper.toml")),
    ("quick", include_str!("../experiments/quick.toml")),
    ("learners", include_str!("../experiments/learners.toml")),
];

/// A simulation study. Every field has a default: an empty file is the paper's study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Seeds every random choice (environments, true weights, noise). Default 2019.
    pub seed: u64,
    /// Waypoints per trajectory, n = T + 1. Default 21.
    pub waypoints: usize,
    /// Corrections per learning run, N. Default 10.
    pub iterations: usize,
    /// Random environments per (object types, instances) cell. Default 25, the paper's.
    pub environments: usize,
    /// Numbers of object types K (one proximity feature each). Default [1, 3, 5].
    pub types: Vec<usize>,
    /// Instances M of each type. Default [1, 2, 3].
    pub instances: Vec<usize>,
    /// Interpretations compared: fixed norms and `adaptive` (a belief over the list's fixed
    /// norms, learned from the corrections; `adaptive:NORM,NORM,...` names its candidates).
    /// Default: the paper's euclidean, velocity, rbf:1, rbf:3, rbf:5, plus acceleration and
    /// adaptive.
    pub norms: Vec<Interpretation>,
    /// Learners compared (`gradient`, `kalman`, `one-feature`, `confidence`,
    /// `passive-aggressive`, `passive-aggressive-i`, `passive-aggressive-ii`), in the random
    /// environments and the study alike. Default ["gradient", "passive-aggressive"]: the
    /// paper's update with its tuned beta, and the one
    /// whose step each correction sets, which nothing tunes (docs/LEARNERS.md), for every
    /// interpretation, `adaptive` included (docs/ADAPTIVE.md).
    pub learners: Vec<LearnerSpec>,
    /// Numbers of hidden object types H: object types the simulated user cares about (their
    /// proximity is in the true cost) that the robot has no feature for: a misspecified
    /// feature space. Default [0], the paper's (the robot has every feature that matters).
    pub hidden: Vec<usize>,
    /// Simulated user models. Default ["largest"], the paper's.
    pub users: Vec<UserModel>,
    /// Standard deviation (radians) of Gaussian noise on every corrected joint. Default 0.
    pub noise: f64,
    /// True weights are drawn uniformly with magnitudes in [min, max] and random signs, with
    /// both signs present when there are two or more types. Default [0.5, 2.0].
    pub weight_magnitude: [f64; 2],
    /// Which random environments: `paper` (the default: objects up to 12 cm from the straight
    /// line's tip path, weights of both signs) or `detour` (every object centred within 2 cm of
    /// that path and every weight positive, so that avoiding them means leaving the path).
    pub family: Family,
    /// What the path features integrate over: `time` (the default, the paper's: the tip at
    /// evenly timed waypoints, so hurrying past an object lowers its cost) or `path-length`
    /// (the tip's path, so only leaving the path does).
    pub integration: FeatureIntegration,
    /// How beta is tuned per norm.
    pub tuning: TuningConfig,
    /// The planner.
    pub planner: PlannerConfig,
    /// The user-study analogue in the two study scenes.
    pub study: StudyConfig,
}

/// What the path features integrate over (amend_robot::Integration, named for configs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FeatureIntegration {
    /// Time.
    #[default]
    Time,
    /// The tip's path length.
    PathLength,
}

impl From<FeatureIntegration> for amend_robot::Integration {
    fn from(i: FeatureIntegration) -> Self {
        match i {
            FeatureIntegration::Time => amend_robot::Integration::Time,
            FeatureIntegration::PathLength => amend_robot::Integration::PathLength,
        }
    }
}

/// The family of random environments.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Family {
    /// The paper's: objects around the path, true weights of random sign.
    #[default]
    Paper,
    /// Objects on the path, true weights positive: the optimum must leave the path.
    Detour,
}

/// beta is tuned per norm on environments separate from the evaluation ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TuningConfig {
    /// Tuning environments per cell (seeds disjoint from the evaluation). Default 5.
    pub environments: usize,
    /// Successive halving: every grid value is scored on each cell's first tuning environment,
    /// and only the `finalists` best of them (per learner and norm, and per cell with `scope =
    /// "cell"`) on the other environments; the choice is the best finalist over all of them.
    /// Default 3; a count of at least `beta_count` scores every value on every environment.
    pub finalists: usize,
    /// Smallest beta of the log-spaced grid. Default 0.1.
    pub beta_min: f64,
    /// Largest beta of the grid. Default 10000 (a single corrected waypoint changes integrated
    /// features by a few hundredths, so the Euclidean norm needs large rates).
    pub beta_max: f64,
    /// Grid points. Default 11 (half a decade apart).
    pub beta_count: usize,
    /// Where one beta holds: `shared` (one per learner and norm across all cells, the paper's
    /// wording and the default), `cell` (one per learner, norm and (types, instances, hidden)
    /// cell, tuned on that cell's tuning environments) or `environment` (an oracle: each run's
    /// best beta on its own evaluation environment, an upper bound of what tuning can do).
    pub scope: TuningScope,
    /// How a beta is scored on the tuning environments: `mean` (the mean over environments of
    /// each run's mean normalised cost over iterations 1..N, the default), `median` (their
    /// median), or `clipped-mean` (the mean, with every normalised cost clipped to [0, 1]
    /// first, so that one run that diverges does not decide).
    pub criterion: TuningCriterion,
}

/// Where one tuned beta holds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TuningScope {
    /// One beta per learner and norm, shared by every cell.
    #[default]
    Shared,
    /// One beta per learner, norm and cell.
    Cell,
    /// An oracle, the upper bound of any tuning: every run of the random environments tries
    /// every beta of the grid on its own environment and keeps the one with the lowest score
    /// there (the smaller on a tie), so nothing is tuned beforehand. The study analogue is
    /// tuned as with `shared`.
    Environment,
}

/// How the tuning scores a beta.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TuningCriterion {
    /// The mean over tuning environments.
    #[default]
    Mean,
    /// The median over tuning environments.
    Median,
    /// The mean, every normalised cost clipped to [0, 1] first.
    ClippedMean,
}

/// Planner settings for the study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// lambda, the fixed weight of the efficiency term. Default 1.
    pub smoothness: f64,
    /// Via-point seeds, besides the straight line, when planning the optimal trajectory.
    /// Default 6.
    pub restarts: usize,
    /// Via-point seeds, besides the straight line and the previous plan, when the learner
    /// plans with its weights. Default 0, the paper's one-seed planner; `restarts` plans the
    /// learner from the same seeds as xi*.
    pub learner_restarts: usize,
    /// Plan with the precise planner (`amend_plan::Settings::precise`: tolerance 1e-6 and the
    /// polish) instead of the default (tolerance 1e-4). Default false.
    pub precise: bool,
}

/// The user-study analogue: the two study scenes, each learning run with a simulated user.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StudyConfig {
    /// Whether to run it. Default true.
    pub enabled: bool,
    /// Norms compared, as in the paper's study (`adaptive` here weighs the study's fixed
    /// norms). Default ["euclidean", "velocity"].
    pub norms: Vec<Interpretation>,
    /// Location instructions. Default ["largest", "anywhere"].
    pub users: Vec<UserModel>,
    /// Simulated participants per (scene, user) condition; they differ by their noise draws.
    /// Default 6.
    pub participants: usize,
    /// Their correction noise (radians). Default 0.03.
    pub noise: f64,
    /// Corrections per norm, at most. Default 5, the paper's.
    pub iterations: usize,
}

/// The fixed norms of a list of interpretations: the candidates of a bare `adaptive` in it.
pub fn fixed_norms(list: &[Interpretation]) -> Vec<Norm> {
    list.iter().filter_map(|i| i.fixed().cloned()).collect()
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self {
            seed: 2019,
            waypoints: 21,
            iterations: 10,
            environments: 25,
            types: vec![1, 3, 5],
            instances: vec![1, 2, 3],
            norms: amend_core::default_candidates()
                .into_iter()
                .map(Interpretation::Fixed)
                .chain([Interpretation::adaptive()])
                .collect(),
            learners: vec![LearnerSpec::Gradient, LearnerSpec::PassiveAggressive],
            hidden: vec![0],
            users: vec![UserModel::Largest],
            noise: 0.0,
            weight_magnitude: [0.5, 2.0],
            family: Family::Paper,
            integration: FeatureIntegration::Time,
            tuning: TuningConfig::default(),
            planner: PlannerConfig::default(),
            study: StudyConfig::default(),
        }
    }
}

impl Default for TuningConfig {
    fn default() -> Self {
        Self {
            environments: 5,
            finalists: 3,
            beta_min: 0.1,
            beta_max: 10000.0,
            beta_count: 11,
            scope: TuningScope::Shared,
            criterion: TuningCriterion::Mean,
        }
    }
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            smoothness: 1.0,
            restarts: 6,
            learner_restarts: 0,
            precise: false,
        }
    }
}

impl Default for StudyConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            norms: vec![
                Interpretation::Fixed(Norm::euclidean()),
                Interpretation::Fixed(Norm::velocity()),
            ],
            users: vec![UserModel::Largest, UserModel::Anywhere],
            participants: 6,
            noise: 0.03,
            iterations: 5,
        }
    }
}

impl TuningConfig {
    /// The log-spaced grid of beta values.
    pub fn betas(&self) -> Vec<f64> {
        if self.beta_count == 1 {
            return vec![self.beta_min];
        }
        let (lo, hi) = (self.beta_min.ln(), self.beta_max.ln());
        (0..self.beta_count)
            .map(|k| (lo + (hi - lo) * k as f64 / (self.beta_count - 1) as f64).exp())
            .collect()
    }
}

impl ExperimentConfig {
    /// Parses and checks a config; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, SimError> {
        let config: Self = toml::from_str(text).map_err(|e| SimError::ConfigSyntax {
            file: file.to_string(),
            message: e.to_string(),
        })?;
        config.check(file)?;
        Ok(config)
    }

    /// A built-in profile by name.
    pub fn profile(name: &str) -> Result<Self, SimError> {
        let (_, text) =
            PROFILES
                .iter()
                .find(|(n, _)| *n == name)
                .ok_or_else(|| SimError::UnknownProfile {
                    name: name.to_string(),
                    known: PROFILES
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", "),
                })?;
        Self::from_toml_str(text, &format!("the built-in profile {name}"))
    }

    /// Checks every field's range.
    pub fn check(&self, file: &str) -> Result<(), SimError> {
        let bad = |field: &str, value: String, expected: &str| {
            Err(SimError::Config {
                file: file.to_string(),
                field: field.to_string(),
                value,
                expected: expected.to_string(),
            })
        };
        if self.waypoints < 3 {
            return bad("waypoints", self.waypoints.to_string(), "at least 3");
        }
        if self.iterations == 0 {
            return bad("iterations", "0".into(), "a positive count");
        }
        if self.environments == 0 {
            return bad("environments", "0".into(), "a positive count");
        }
        for (field, list) in [("types", &self.types), ("instances", &self.instances)] {
            if list.is_empty() {
                return bad(field, "[]".into(), "a non-empty list of positive counts");
            }
            if let Some(v) = list.iter().find(|v| **v == 0) {
                return bad(field, format!("{list:?} (contains {v})"), "positive counts");
            }
        }
        if self.norms.is_empty() {
            return bad("norms", "[]".into(), "a non-empty list of norms");
        }
        for (field, norms) in [("norms", &self.norms), ("study.norms", &self.study.norms)] {
            if let Some(twice) = norms
                .iter()
                .enumerate()
                .find(|(k, n)| norms[..*k].contains(n))
            {
                return bad(field, format!("'{}' twice", twice.1), "each norm once");
            }
            if norms.contains(&Interpretation::adaptive()) && fixed_norms(norms).is_empty() {
                return bad(
                    field,
                    format!(
                        "{:?}",
                        norms.iter().map(|n| n.to_string()).collect::<Vec<_>>()
                    ),
                    "fixed norms beside a bare 'adaptive' (it weighs the list's fixed norms), or candidates named: adaptive:euclidean,velocity",
                );
            }
        }
        if self.learners.is_empty() {
            return bad("learners", "[]".into(), "a non-empty list of learners");
        }
        if let Some(twice) = self
            .learners
            .iter()
            .enumerate()
            .find(|(k, l)| self.learners[..*k].contains(l))
        {
            return bad(
                "learners",
                format!("'{}' twice", twice.1),
                "each learner once",
            );
        }
        if self.hidden.is_empty() {
            return bad(
                "hidden",
                "[]".into(),
                "a non-empty list of counts (0 for none)",
            );
        }
        if self.users.is_empty() {
            return bad("users", "[]".into(), "a non-empty list of user models");
        }
        if !(self.noise >= 0.0 && self.noise.is_finite()) {
            return bad("noise", self.noise.to_string(), "a finite number >= 0");
        }
        let [lo, hi] = self.weight_magnitude;
        if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
            return bad(
                "weight_magnitude",
                format!("[{lo}, {hi}]"),
                "[min, max] with 0 < min <= max",
            );
        }
        let t = &self.tuning;
        if t.environments == 0 {
            return bad("tuning.environments", "0".into(), "a positive count");
        }
        if t.finalists == 0 {
            return bad("tuning.finalists", "0".into(), "a positive count");
        }
        if !(t.beta_min > 0.0 && t.beta_max >= t.beta_min && t.beta_max.is_finite()) {
            return bad(
                "tuning.beta_min / beta_max",
                format!("{} / {}", t.beta_min, t.beta_max),
                "0 < beta_min <= beta_max",
            );
        }
        if t.beta_count == 0 {
            return bad("tuning.beta_count", "0".into(), "a positive count");
        }
        if !(self.planner.smoothness > 0.0 && self.planner.smoothness.is_finite()) {
            return bad(
                "planner.smoothness",
                self.planner.smoothness.to_string(),
                "a finite number > 0",
            );
        }
        let s = &self.study;
        if s.enabled {
            if s.norms.is_empty() || s.users.is_empty() {
                return bad("study.norms / study.users", "[]".into(), "non-empty lists");
            }
            if s.participants == 0 || s.iterations == 0 {
                return bad(
                    "study.participants / study.iterations",
                    "0".into(),
                    "positive counts",
                );
            }
            if !(s.noise >= 0.0 && s.noise.is_finite()) {
                return bad("study.noise", s.noise.to_string(), "a finite number >= 0");
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_default_and_round_trips() {
        let config = ExperimentConfig::from_toml_str("", "empty.toml").unwrap();
        assert_eq!(config, ExperimentConfig::default());
        let text = toml::to_string(&config).unwrap();
        assert_eq!(ExperimentConfig::from_toml_str(&text, "x").unwrap(), config);
        let betas = config.tuning.betas();
        assert_eq!(betas.len(), 11);
        assert!((betas[0] - 0.1).abs() < 1e-15 && (betas[10] - 10000.0).abs() < 1e-8);
    }

    /// A learner's settings come from the config's text, as on the command line.
    #[test]
    fn learner_settings_from_a_config() {
        let text = "learners = [\"kalman:prior=2,noise=0.5\", \"kalman:0.01\", \"confidence:2\"]";
        let config = ExperimentConfig::from_toml_str(text, "settings.toml").unwrap();
        let labels: Vec<String> = config.learners.iter().map(|l| l.label()).collect();
        assert_eq!(
            labels,
            ["kalman:prior=2,noise=0.5", "kalman:0.01", "confidence:2"]
        );
        let err = ExperimentConfig::from_toml_str("learners = [\"kalman:prior=0\"]", "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("kalman prior") && err.contains("bad.toml"),
            "{err}"
        );
    }

    #[test]
    fn bad_values_are_named() {
        let cases = [
            ("norms = [\"manhattan\"]", "unknown norm 'manhattan'"),
            ("learners = [\"bayes\"]", "unknown learner 'bayes'"),
            ("learners = []", "learners is []"),
            ("hidden = []", "hidden is []"),
            (
                "norms = [\"velocity\", \"velocity\"]",
                "norms is 'velocity' twice",
            ),
            (
                "norms = [\"adaptive\"]",
                "fixed norms beside a bare 'adaptive'",
            ),
            (
                "norms = [\"adaptive:velocity,velocity\"]",
                "'velocity' is a candidate twice",
            ),
            ("users = [\"lazy\"]", "unknown variant `lazy`"),
            ("types = []", "types is []"),
            ("instances = [1, 0]", "instances is [1, 0] (contains 0)"),
            (
                "environments = 0",
                "environments is 0, expected a positive count",
            ),
            ("iterations = 0", "iterations is 0"),
            ("colour = 3", "unknown field `colour`"),
            ("waypoints = \"many\"", "invalid type"),
            (
                "[tuning]\nbeta_min = -1.0",
                "tuning.beta_min / beta_max is -1 / 10000",
            ),
            (
                "[tuning]\nfinalists = 0",
                "tuning.finalists is 0, expected a positive count",
            ),
        ];
        for (text, needle) in cases {
            let err = ExperimentConfig::from_toml_str(text, "bad.toml")
                .unwrap_err()
                .to_string();
            assert!(err.contains(needle), "{text}: {err}");
            assert!(err.contains("bad.toml"), "{err}");
        }
    }
}

#[cfg(test)]
mod shipped {
    use super::*;

    /// The built-in profiles parse, paper is exactly the defaults it documents, and the
    /// repository's experiments/ files are the built-in ones byte for byte.
    #[test]
    fn built_in_profiles_parse_and_match_the_repository() {
        assert_eq!(
            ExperimentConfig::profile("paper").unwrap(),
            ExperimentConfig::default()
        );
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments");
        for (name, text) in PROFILES {
            ExperimentConfig::profile(name).unwrap();
            let file = dir.join(format!("{name}.toml"));
            let on_disk = std::fs::read_to_string(&file)
                .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
            assert_eq!(
                on_disk,
                text,
                "{} differs from the built-in profile",
                file.display()
            );
        }
        // The ablations (and any other experiment file in the repository) parse too.
        let ablations = dir.join("ablations");
        let mut parsed = 0;
        for entry in std::fs::read_dir(&ablations).unwrap() {
            let path = entry.unwrap().path();
            let text = std::fs::read_to_string(&path).unwrap();
            ExperimentConfig::from_toml_str(&text, &path.display().to_string())
                .unwrap_or_else(|e| panic!("{e}"));
            parsed += 1;
        }
        assert!(
            parsed >= 2,
            "{parsed} ablation configs in {}",
            ablations.display()
        );
        let err = ExperimentConfig::profile("papr").unwrap_err().to_string();
        assert!(err.contains("'papr'") && err.contains("paper"), "{err}");
    }
}
