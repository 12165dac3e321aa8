//! Learners: how a correction changes the weights of the cost w . phi(xi).
//!
//! A learner sees the features of the planned trajectory xi and of the extrapolated one xibar,
//! and moves its estimate. Four rules from the literature sit behind one trait, chosen by a
//! [`LearnerSpec`] parsed once at the edge (`gradient`, `kalman`, `one-feature`, `confidence`):
//!
//! | learner | file | rule | source |
//! | --- | --- | --- | --- |
//! | [`GradientLearner`] | `gradient.rs` | w <- w - beta (phi(xibar) - phi(xi)) | Zhang and Dragan 2019 |
//! | [`KalmanLearner`] | `kalman.rs` | Gaussian belief over w, Kalman update | Losey and O'Malley 2018 |
//! | [`OneFeatureLearner`] | `one_feature.rs` | update only the inferred feature | Bajcsy et al. 2018 |
//! | [`ConfidenceLearner`] | `confidence.rs` | step scaled by how well phi explains it | Bobu et al. 2018, 2020 |
//! | [`PassiveAggressiveLearner`] | `passive_aggressive.rs` | the smallest step that prefers the correction (PA), capped (PA-I) or shrunk (PA-II) | Crammer et al. 2006 |
//!
//! Each takes one positive rate `beta`, tuned by the experiment sweeps on a log grid (for PA-I
//! and PA-II it is the aggressiveness C), except `passive-aggressive`, whose step the
//! correction sets (beta = 1, untuned:
//! [`LearnerSpec::tunes_rate`]); what it means for each learner is in its own documentation
//! and in `docs/LEARNERS.md`.
//!
//! A belief-based learner fits the same trait by returning its mean from [`Learner::weights`]
//! (the planning cost is linear in w, so planning with the mean is planning with the
//! expectation) and exposing its covariance through [`Learner::covariance`].
//!
//! # What the caller passes
//! [`Observation::new`]`(phi(xi), phi(xibar))` is all that `gradient` and `kalman` need.
//! `confidence` also needs [`Observation::with_deformation`] and [`Observation::with_scales`]
//! (or scales given at construction); `one-feature` reads [`Observation::with_ranges`] (or
//! ranges given at construction, all 1 otherwise). The passive-aggressive learners need
//! [`Observation::with_efficiency_change`]. A learner
//! that needs a field that was not given refuses the observation with
//! [`Error::MissingObservation`] and changes nothing.

mod confidence;
mod gradient;
mod kalman;
mod one_feature;
mod passive_aggressive;

use std::fmt;
use std::hash::{Hash, Hasher};
use std::str::FromStr;

use nalgebra::DMatrix;

pub use confidence::ConfidenceLearner;
pub use gradient::{GradientLearner, UpdateRule};
pub use kalman::KalmanLearner;
pub use one_feature::OneFeatureLearner;
pub use passive_aggressive::{Aggressiveness, PassiveAggressiveLearner};

use crate::error::{Error, Result, check_finite};

/// What a learner is told after one correction.
///
/// Built as `Observation::new(planned, corrected)` plus the optional fields a learner needs:
/// ```
/// use amend_core::Observation;
/// let phi = [1.0, 0.0];
/// let phi_bar = [0.2, 0.4];
/// let scales = [1.0, 0.5];
/// let observation = Observation::new(&phi, &phi_bar)
///     .with_deformation(0.3) // ||xibar - xi||_A^2, summed over joints
///     .with_scales(&scales); // ||grad phi_k(xi)|| in the dual norm, one per feature
/// assert_eq!(observation.deformation, Some(0.3));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Observation<'a> {
    /// phi(xi): features of the trajectory the robot planned (with [`Learner::weights`]).
    pub planned: &'a [f64],
    /// phi(xibar): features of the extrapolated, intended trajectory.
    pub corrected: &'a [f64],
    /// ||xibar - xi||_A^2: the squared size of the deformation in the norm's inner product,
    /// summed over joints, sum_j (xibar_j - xi_j)^T A (xibar_j - xi_j). Required by
    /// `confidence`.
    pub deformation: Option<f64>,
    /// Per-feature scales s_k > 0: how much feature k changes per unit deformation, ideally
    /// the dual norm of its gradient at xi, s_k^2 = sum_j g_kj^T A^{-1} g_kj with g_kj the
    /// gradient of phi_k with respect to joint j's column of xi. Required by `confidence`
    /// (unless given at construction), where they must be in units that make sum_k (d_k /
    /// s_k)^2 comparable with `deformation`.
    pub scales: Option<&'a [f64]>,
    /// Per-feature ranges r_k > 0: the size of feature k's range over the workspace, fixed
    /// for a task (never a derivative at the plan, which can vanish). Read by `one-feature`,
    /// which compares |d_k| / r_k (all 1 when neither given here nor at construction).
    pub ranges: Option<&'a [f64]>,
    /// lambda (E(xibar) - E(xi)): the change of the cost that is not learned (efficiency).
    /// Required by `passive-aggressive`.
    pub efficiency_change: Option<f64>,
}

impl<'a> Observation<'a> {
    /// An observation from the planned and the corrected features.
    pub fn new(planned: &'a [f64], corrected: &'a [f64]) -> Self {
        Self {
            planned,
            corrected,
            deformation: None,
            scales: None,
            ranges: None,
            efficiency_change: None,
        }
    }

    /// Adds per-feature ranges (see [`Observation::ranges`]).
    pub fn with_ranges(mut self, ranges: &'a [f64]) -> Self {
        self.ranges = Some(ranges);
        self
    }

    /// Adds lambda (E(xibar) - E(xi)) (see [`Observation::efficiency_change`]).
    pub fn with_efficiency_change(mut self, change: f64) -> Self {
        self.efficiency_change = Some(change);
        self
    }

    /// Adds ||xibar - xi||_A^2 (see [`Observation::deformation`]).
    pub fn with_deformation(mut self, squared_norm: f64) -> Self {
        self.deformation = Some(squared_norm);
        self
    }

    /// Adds per-feature scales (see [`Observation::scales`]).
    pub fn with_scales(mut self, scales: &'a [f64]) -> Self {
        self.scales = Some(scales);
        self
    }

    /// Checks both feature vectors (and the optional fields, when given) against the learner's
    /// feature count and for finiteness.
    pub fn check(&self, features: usize) -> Result<()> {
        for (what, phi) in [
            ("phi(planned)", self.planned),
            ("phi(corrected)", self.corrected),
        ] {
            if phi.len() != features {
                return Err(Error::FeatureCount {
                    what,
                    len: phi.len(),
                    expected: features,
                });
            }
            for (k, &v) in phi.iter().enumerate() {
                check_finite(v, || format!("{what} feature {k}"))?;
            }
        }
        if let Some(d) = self.deformation
            && !(d.is_finite() && d >= 0.0)
        {
            return Err(Error::InvalidSetting {
                what: "observation deformation ||xibar - xi||_A^2".into(),
                value: d,
                expected: "a finite number >= 0 (a squared norm)",
            });
        }
        if let Some(e) = self.efficiency_change {
            check_finite(e, || {
                "observation efficiency change lambda (E(xibar) - E(xi))".into()
            })?;
        }
        for (values, what, each) in [
            (self.scales, "observation scales", "observation scale"),
            (self.ranges, "observation ranges", "observation range"),
        ] {
            if let Some(values) = values {
                if values.len() != features {
                    return Err(Error::FeatureCount {
                        what,
                        len: values.len(),
                        expected: features,
                    });
                }
                check_scales(values, each)?;
            }
        }
        Ok(())
    }

    /// phi(xibar) - phi(xi).
    pub(crate) fn difference(&self) -> Vec<f64> {
        self.corrected
            .iter()
            .zip(self.planned)
            .map(|(c, p)| c - p)
            .collect()
    }
}

/// Fails unless every scale is finite and > 0.
pub(crate) fn check_scales(scales: &[f64], what: &str) -> Result<()> {
    for (k, &s) in scales.iter().enumerate() {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::InvalidSetting {
                what: format!("{what} of feature {k}"),
                value: s,
                expected: "a finite number > 0",
            });
        }
    }
    Ok(())
}

/// Fails unless `beta` is finite and > 0.
pub(crate) fn check_beta(beta: f64) -> Result<()> {
    if beta.is_finite() && beta > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidSetting {
            what: "learning rate beta".into(),
            value: beta,
            expected: "a finite number > 0",
        })
    }
}

/// Fails unless `values` has one finite entry per feature.
pub(crate) fn check_vector(what: &'static str, values: &[f64], features: usize) -> Result<()> {
    if values.len() != features {
        return Err(Error::FeatureCount {
            what,
            len: values.len(),
            expected: features,
        });
    }
    for (k, &v) in values.iter().enumerate() {
        check_finite(v, || format!("{what}[{k}]"))?;
    }
    Ok(())
}

/// What one observation did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub struct Update {
    /// The change of the weights.
    pub change: Vec<f64>,
    /// The confidence the learner placed in this correction (confidence learner), else None.
    pub confidence: Option<f64>,
    /// The single feature updated (one-feature learner), else None.
    pub feature: Option<usize>,
    /// Each feature's score |d_k| / r_k, whose argmax is the feature updated (one-feature
    /// learner), else None.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scores: Option<Vec<f64>>,
    /// The correction's loss l = w . d + e under the weights before it (passive-aggressive
    /// learners), else None. Negative when the plan was not the optimum of its own cost.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub loss: Option<f64>,
    /// The step size tau of w <- w - tau d (passive-aggressive learners), else None.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_size: Option<f64>,
}

impl Update {
    /// An update that changed the weights by `change`, with no confidence and no feature.
    pub fn new(change: Vec<f64>) -> Self {
        Self {
            change,
            confidence: None,
            feature: None,
            scores: None,
            loss: None,
            step_size: None,
        }
    }
}

/// A rule that turns corrections into weights.
pub trait Learner: Send + Sync {
    /// The number of features.
    fn feature_count(&self) -> usize;

    /// The weights to plan with (for a belief, its mean).
    fn weights(&self) -> &[f64];

    /// Takes one correction into account. A refused observation changes nothing.
    fn observe(&mut self, observation: &Observation<'_>) -> Result<Update>;

    /// The covariance of the belief over w (k x k), for learners that keep one (kalman).
    fn covariance(&self) -> Option<&DMatrix<f64>> {
        None
    }

    /// Whether this learner reads the correction's geometry ([`Observation::deformation`] and
    /// [`Observation::scales`]), which costs the caller the features' gradients and a dense
    /// solve to compute; learners that read only phi leave it false.
    fn wants_geometry(&self) -> bool {
        false
    }

    /// Whether this learner reads [`Observation::ranges`] (one-feature), which the caller
    /// takes from the task (`Task::feature_ranges`).
    fn wants_ranges(&self) -> bool {
        false
    }

    /// Whether this learner reads [`Observation::efficiency_change`] (passive-aggressive).
    fn wants_efficiency(&self) -> bool {
        false
    }

    /// A copy of this learner with its state, so that a caller can step a copy and keep the
    /// original until the step is recorded.
    fn clone_box(&self) -> Box<dyn Learner>;
}

/// The learners by name, with their parameters; parsed once at the edge like [`crate::Norm`].
///
/// | text | spec |
/// | --- | --- |
/// | `gradient` | [`LearnerSpec::Gradient`] |
/// | `kalman`, `kalman:DRIFT`, `kalman:prior=P,noise=R,drift=Q` | [`LearnerSpec::Kalman`] (prior 1, noise 1, drift 0 by default; any subset of the keys) |
/// | `one-feature` | [`LearnerSpec::OneFeature`] |
/// | `confidence`, `confidence:THRESHOLD` | [`LearnerSpec::Confidence`] (threshold 1 by default) |
/// | `passive-aggressive` | [`LearnerSpec::PassiveAggressive`] |
/// | `passive-aggressive-i` | [`LearnerSpec::PassiveAggressiveI`] |
/// | `passive-aggressive-ii` | [`LearnerSpec::PassiveAggressiveII`] |
///
/// # Examples
/// ```
/// use amend_core::{Learner, LearnerSpec, Observation};
/// let spec: LearnerSpec = "kalman".parse().unwrap();
/// assert_eq!(spec.to_string(), "kalman");
/// let mut learner = spec.build(2, 0.5, &[0.0, 0.0]).unwrap();
/// learner.observe(&Observation::new(&[1.0, 0.0], &[0.0, 0.0])).unwrap();
/// assert!(learner.covariance().is_some());
/// let err = "kalmn".parse::<LearnerSpec>().unwrap_err().to_string();
/// assert!(err.contains("did you mean 'kalman'"), "{err}");
/// ```
#[derive(Debug, Clone, Default)]
pub enum LearnerSpec {
    /// The paper's gradient step, [`GradientLearner`].
    #[default]
    Gradient,
    /// A Gaussian belief updated by a Kalman filter, [`KalmanLearner`].
    Kalman {
        /// Process noise Q = drift I added to the covariance before each correction: 0 for
        /// weights that never change (the default).
        drift: f64,
        /// The prior covariance Sigma_0 = prior I (1 by default: one weight unit of standard
        /// deviation, the scale of the simulated true weights).
        prior: f64,
        /// The observation noise R = noise I (1 by default: a correction trusted as much as
        /// the prior).
        noise: f64,
    },
    /// Only the feature the correction is about moves, [`OneFeatureLearner`].
    OneFeature,
    /// The step is scaled by the confidence that the features explain the correction,
    /// [`ConfidenceLearner`].
    Confidence {
        /// tau > 0: the ratio of explained to unexplained deformation energy at which the
        /// confidence is 1/2 (1 by default, where the confidence is the explained fraction;
        /// larger is stricter).
        threshold: f64,
    },
    /// The step is the smallest that makes the correction preferred,
    /// [`PassiveAggressiveLearner`]; its rate is not tuned.
    PassiveAggressive,
    /// PA-I: the passive-aggressive step capped at the aggressiveness C = beta (tuned).
    PassiveAggressiveI,
    /// PA-II: the passive-aggressive step shrunk by 1 / (2 C), C = beta (tuned).
    PassiveAggressiveII,
}

/// The default drift of `kalman`.
const DEFAULT_DRIFT: f64 = 0.0;
/// The default prior variance of `kalman` (Sigma_0 = I).
const DEFAULT_PRIOR: f64 = 1.0;
/// The default observation noise variance of `kalman` (R = I).
const DEFAULT_NOISE: f64 = 1.0;
/// The default threshold of `confidence`.
const DEFAULT_THRESHOLD: f64 = 1.0;

/// The learner names, for errors and suggestions.
const NAMES: [&str; 7] = [
    "gradient",
    "kalman",
    "one-feature",
    "confidence",
    "passive-aggressive",
    "passive-aggressive-i",
    "passive-aggressive-ii",
];

impl LearnerSpec {
    /// `kalman` with its defaults (prior 1, noise 1, drift 0).
    pub fn kalman() -> Self {
        LearnerSpec::Kalman {
            drift: DEFAULT_DRIFT,
            prior: DEFAULT_PRIOR,
            noise: DEFAULT_NOISE,
        }
    }

    /// `confidence` with its default threshold (1).
    pub fn confidence() -> Self {
        LearnerSpec::Confidence {
            threshold: DEFAULT_THRESHOLD,
        }
    }

    /// The learners with their default parameters, for help texts and errors.
    pub fn all() -> Vec<LearnerSpec> {
        vec![
            LearnerSpec::Gradient,
            LearnerSpec::kalman(),
            LearnerSpec::OneFeature,
            LearnerSpec::confidence(),
            LearnerSpec::PassiveAggressive,
            LearnerSpec::PassiveAggressiveI,
            LearnerSpec::PassiveAggressiveII,
        ]
    }

    /// One line on what the learner does, for `--help` and the README.
    pub fn summary(&self) -> &'static str {
        match self {
            LearnerSpec::Gradient => "w <- w - beta d, the paper's step (Zhang and Dragan 2019)",
            LearnerSpec::Kalman { .. } => {
                "a Gaussian belief over w, updated by a Kalman filter (Losey and O'Malley 2018)"
            }
            LearnerSpec::OneFeature => {
                "only the feature the correction changed most for its range moves (Bajcsy et al. 2018)"
            }
            LearnerSpec::Confidence { .. } => {
                "the step scaled by how well the features explain the correction (Bobu et al. 2018)"
            }
            LearnerSpec::PassiveAggressive => {
                "PA: the smallest step after which the correction is preferred; untuned (Crammer et al. 2006)"
            }
            LearnerSpec::PassiveAggressiveI => {
                "PA-I: the PA step capped at the aggressiveness C = beta, for a noisy person"
            }
            LearnerSpec::PassiveAggressiveII => {
                "PA-II: the PA step shrunk smoothly by 1 / (2C), C = beta, for a noisy person"
            }
        }
    }

    /// Whether the experiment sweeps tune this learner's rate beta (every learner but
    /// `passive-aggressive`, which runs at beta = 1: its step is set by each correction).
    pub fn tunes_rate(&self) -> bool {
        !matches!(self, LearnerSpec::PassiveAggressive)
    }

    /// A stable name: `gradient`, `kalman`, `one-feature`, `confidence`, with a `:PARAM` suffix
    /// only for a non-default parameter (`kalman:0.01`, `confidence:2`). Parses back to `self`.
    pub fn label(&self) -> String {
        match self {
            LearnerSpec::Gradient => "gradient".into(),
            LearnerSpec::Kalman {
                drift,
                prior,
                noise,
            } => {
                let set: Vec<String> = [
                    ("prior", prior, DEFAULT_PRIOR),
                    ("noise", noise, DEFAULT_NOISE),
                ]
                .into_iter()
                .filter(|(_, v, d)| v.to_bits() != d.to_bits())
                .map(|(k, v, _)| format!("{k}={v}"))
                .collect();
                match (set.is_empty(), drift.to_bits() == DEFAULT_DRIFT.to_bits()) {
                    (true, true) => "kalman".into(),
                    // The drift alone keeps its short form, `kalman:0.01`.
                    (true, false) => format!("kalman:{drift}"),
                    (false, true) => format!("kalman:{}", set.join(",")),
                    (false, false) => format!("kalman:{},drift={drift}", set.join(",")),
                }
            }
            LearnerSpec::OneFeature => "one-feature".into(),
            LearnerSpec::Confidence { threshold }
                if threshold.to_bits() == DEFAULT_THRESHOLD.to_bits() =>
            {
                "confidence".into()
            }
            LearnerSpec::Confidence { threshold } => format!("confidence:{threshold}"),
            LearnerSpec::PassiveAggressive => Aggressiveness::Unbounded.label().into(),
            LearnerSpec::PassiveAggressiveI => Aggressiveness::Capped.label().into(),
            LearnerSpec::PassiveAggressiveII => Aggressiveness::Smoothed.label().into(),
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        match *self {
            LearnerSpec::Kalman { drift, .. } if !(drift.is_finite() && drift >= 0.0) => {
                Err(Error::InvalidSetting {
                    what: "kalman drift (process noise per correction)".into(),
                    value: drift,
                    expected: "a finite number >= 0 (0: the weights never change)",
                })
            }
            LearnerSpec::Kalman { prior, .. } if !(prior.is_finite() && prior > 0.0) => {
                Err(Error::InvalidSetting {
                    what: "kalman prior (the prior variance of each weight, Sigma_0 = prior I)"
                        .into(),
                    value: prior,
                    expected: "a finite number > 0 (1 by default)",
                })
            }
            LearnerSpec::Kalman { noise, .. } if !(noise.is_finite() && noise > 0.0) => {
                Err(Error::InvalidSetting {
                    what: "kalman noise (the observation noise variance, R = noise I)".into(),
                    value: noise,
                    expected: "a finite number > 0 (1 by default)",
                })
            }
            LearnerSpec::Confidence { threshold }
                if !(threshold.is_finite() && threshold > 0.0) =>
            {
                Err(Error::InvalidSetting {
                    what: "confidence threshold".into(),
                    value: threshold,
                    expected: "a finite number > 0 (1: the confidence is the explained fraction)",
                })
            }
            _ => Ok(()),
        }
    }

    /// A learner over `features` features with rate `beta` (> 0, finite), starting from
    /// w_0 = `initial` (len == features).
    pub fn build(&self, features: usize, beta: f64, initial: &[f64]) -> Result<Box<dyn Learner>> {
        self.validate()?;
        Ok(match *self {
            LearnerSpec::Gradient => {
                Box::new(GradientLearner::new(features, beta)?.with_initial(initial)?)
            }
            LearnerSpec::Kalman {
                drift,
                prior,
                noise,
            } => Box::new(
                KalmanLearner::new(features, beta)?
                    .with_initial(initial)?
                    .with_drift(drift)?
                    .with_prior_covariance(DMatrix::from_diagonal_element(
                        features, features, prior,
                    ))?
                    .with_noise_covariance(DMatrix::from_diagonal_element(
                        features, features, noise,
                    ))?,
            ),
            LearnerSpec::OneFeature => {
                Box::new(OneFeatureLearner::new(features, beta)?.with_initial(initial)?)
            }
            LearnerSpec::Confidence { threshold } => Box::new(
                ConfidenceLearner::new(features, beta)?
                    .with_initial(initial)?
                    .with_threshold(threshold)?,
            ),
            LearnerSpec::PassiveAggressive => {
                Box::new(PassiveAggressiveLearner::new(features, beta)?.with_initial(initial)?)
            }
            LearnerSpec::PassiveAggressiveI => Box::new(
                PassiveAggressiveLearner::with_aggressiveness(
                    features,
                    beta,
                    Aggressiveness::Capped,
                )?
                .with_initial(initial)?,
            ),
            LearnerSpec::PassiveAggressiveII => Box::new(
                PassiveAggressiveLearner::with_aggressiveness(
                    features,
                    beta,
                    Aggressiveness::Smoothed,
                )?
                .with_initial(initial)?,
            ),
        })
    }
}

impl PartialEq for LearnerSpec {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (LearnerSpec::Gradient, LearnerSpec::Gradient)
            | (LearnerSpec::OneFeature, LearnerSpec::OneFeature)
            | (LearnerSpec::PassiveAggressive, LearnerSpec::PassiveAggressive)
            | (LearnerSpec::PassiveAggressiveI, LearnerSpec::PassiveAggressiveI)
            | (LearnerSpec::PassiveAggressiveII, LearnerSpec::PassiveAggressiveII) => true,
            (
                LearnerSpec::Kalman {
                    drift: a,
                    prior: pa,
                    noise: na,
                },
                LearnerSpec::Kalman {
                    drift: b,
                    prior: pb,
                    noise: nb,
                },
            ) => [(a, b), (pa, pb), (na, nb)]
                .iter()
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            (
                LearnerSpec::Confidence { threshold: a },
                LearnerSpec::Confidence { threshold: b },
            ) => a.to_bits() == b.to_bits(),
            _ => false,
        }
    }
}

/// Parameters compare by their bits, so `Eq` and `Hash` agree with `PartialEq`.
impl Eq for LearnerSpec {}

impl Hash for LearnerSpec {
    fn hash<H: Hasher>(&self, state: &mut H) {
        std::mem::discriminant(self).hash(state);
        match self {
            LearnerSpec::Kalman {
                drift,
                prior,
                noise,
            } => {
                for p in [drift, prior, noise] {
                    p.to_bits().hash(state);
                }
            }
            LearnerSpec::Confidence { threshold: p } => p.to_bits().hash(state),
            LearnerSpec::Gradient
            | LearnerSpec::OneFeature
            | LearnerSpec::PassiveAggressive
            | LearnerSpec::PassiveAggressiveI
            | LearnerSpec::PassiveAggressiveII => {}
        }
    }
}

impl fmt::Display for LearnerSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.label())
    }
}

impl FromStr for LearnerSpec {
    type Err = Error;
    /// Parses `gradient`, `kalman[:DRIFT | :prior=P,noise=R,drift=Q]`, `one-feature`, `confidence[:THRESHOLD]`,
    /// `passive-aggressive`, `passive-aggressive-i`, `passive-aggressive-ii`.
    fn from_str(s: &str) -> Result<Self> {
        let text = s.trim();
        let (name, param) = match text.split_once(':') {
            Some((name, param)) => (name.trim(), Some(param.trim())),
            None => (text, None),
        };
        let number = |what: &'static str, expected: &'static str| -> Result<Option<f64>> {
            param
                .map(|p| {
                    p.parse::<f64>().map_err(|_| Error::LearnerParameter {
                        given: s.to_string(),
                        parameter: what,
                        text: p.to_string(),
                        expected,
                    })
                })
                .transpose()
        };
        let no_param = |spec: LearnerSpec| match param {
            None => Ok(spec),
            Some(p) => Err(Error::LearnerParameter {
                given: s.to_string(),
                parameter: "parameter",
                text: p.to_string(),
                expected: "no parameter: this learner takes none",
            }),
        };
        let spec = match name {
            "gradient" => no_param(LearnerSpec::Gradient)?,
            "one-feature" => no_param(LearnerSpec::OneFeature)?,
            "passive-aggressive" => no_param(LearnerSpec::PassiveAggressive)?,
            "passive-aggressive-i" => no_param(LearnerSpec::PassiveAggressiveI)?,
            "passive-aggressive-ii" => no_param(LearnerSpec::PassiveAggressiveII)?,
            "kalman" => kalman_settings(s, param)?,
            "confidence" => LearnerSpec::Confidence {
                threshold: number("threshold", "a number > 0, e.g. confidence:2")?
                    .unwrap_or(DEFAULT_THRESHOLD),
            },
            _ => {
                return Err(Error::UnknownLearner {
                    given: s.to_string(),
                    suggestion: suggest(name),
                });
            }
        };
        spec.validate()?;
        Ok(spec)
    }
}

/// `kalman`'s settings: none, a bare number (the drift, `kalman:0.01`), or `key=value` pairs
/// separated by commas, keys `prior`, `noise` and `drift`, each at most once.
fn kalman_settings(given: &str, param: Option<&str>) -> Result<LearnerSpec> {
    let (mut drift, mut prior, mut noise) = (DEFAULT_DRIFT, DEFAULT_PRIOR, DEFAULT_NOISE);
    let bad =
        |text: &str, parameter: &'static str, expected: &'static str| Error::LearnerParameter {
            given: given.to_string(),
            parameter,
            text: text.to_string(),
            expected,
        };
    const KEYS: &str = "prior=P, noise=R and/or drift=Q (numbers), e.g. kalman:prior=2,noise=0.5";
    let Some(param) = param else {
        return Ok(LearnerSpec::kalman());
    };
    if !param.contains('=') {
        drift = param.parse().map_err(|_| {
            bad(
                param,
                "drift",
                "a number >= 0, e.g. kalman:0.01, or key=value settings",
            )
        })?;
        return Ok(LearnerSpec::Kalman {
            drift,
            prior,
            noise,
        });
    }
    let mut seen: Vec<&str> = Vec::new();
    for pair in param.split(',') {
        let (key, value) = pair
            .split_once('=')
            .map(|(k, v)| (k.trim(), v.trim()))
            .ok_or_else(|| bad(pair.trim(), "setting", KEYS))?;
        let slot = match key {
            "prior" => &mut prior,
            "noise" => &mut noise,
            "drift" => &mut drift,
            _ => return Err(bad(key, "setting", KEYS)),
        };
        if seen.contains(&key) {
            return Err(bad(
                key,
                "setting",
                "each of prior, noise and drift at most once",
            ));
        }
        seen.push(key);
        *slot = value
            .parse()
            .map_err(|_| bad(value, "setting value", "a number"))?;
    }
    Ok(LearnerSpec::Kalman {
        drift,
        prior,
        noise,
    })
}

/// The learner name closest to `name`, if it is a plausible typo (edit distance <= 2, or a
/// prefix of at least 3 characters).
fn suggest(name: &str) -> Option<&'static str> {
    crate::names::closest(&name.to_ascii_lowercase().replace('_', "-"), &NAMES)
}

impl serde::Serialize for LearnerSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.label())
    }
}

impl<'de> serde::Deserialize<'de> for LearnerSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}
