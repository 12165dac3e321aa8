//! How a correction is read: with one norm fixed in advance, or adaptively, with a belief over
//! candidate norms learned from the person's corrections ([`Belief`]).
//!
//! [`Interpretation`] is the name, parsed once at the edge wherever a norm is taken:
//! `euclidean`, `rbf:3`, ... or `adaptive` (the context's candidates: an experiment's fixed
//! norms, else [`default_candidates`]) or `adaptive:NORM,NORM,...`. [`Interpreter`] is the
//! state a session keeps: nothing for a fixed norm, the belief for an adaptive one.

use std::fmt;
use std::str::FromStr;

use crate::belief::{Belief, default_candidates};
use crate::constraints::{Correction, Goal};
use crate::error::{Error, Result};
use crate::extrapolate::extrapolate;
use crate::names;
use crate::norm::Norm;
use crate::trajectory::Trajectory;

/// A way of reading corrections, by name.
///
/// # Examples
/// ```
/// use amend_core::{Interpretation, Norm};
/// let fixed: Interpretation = "rbf:3".parse().unwrap();
/// assert_eq!(fixed, Interpretation::Fixed(Norm::rbf(3.0).unwrap()));
/// let adaptive: Interpretation = "adaptive:euclidean,rbf:3".parse().unwrap();
/// assert_eq!(adaptive.to_string(), "adaptive:euclidean,rbf:3");
/// assert_eq!("adaptive".parse::<Interpretation>().unwrap().to_string(), "adaptive");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum Interpretation {
    /// One norm, chosen in advance (the paper).
    Fixed(Norm),
    /// A belief over candidate norms, updated by every correction.
    Adaptive {
        /// The candidates, or None for the context's default (an experiment's fixed norms,
        /// else [`default_candidates`]).
        candidates: Option<Vec<Norm>>,
    },
}

impl Interpretation {
    /// `adaptive` over the context's default candidates.
    pub fn adaptive() -> Self {
        Interpretation::Adaptive { candidates: None }
    }

    /// The fixed norm, if this is one.
    pub fn fixed(&self) -> Option<&Norm> {
        match self {
            Interpretation::Fixed(norm) => Some(norm),
            Interpretation::Adaptive { .. } => None,
        }
    }

    /// Whether this interpretation learns.
    pub fn is_adaptive(&self) -> bool {
        matches!(self, Interpretation::Adaptive { .. })
    }

    /// The interpreter a session starts with. `defaults` are the candidates of a bare
    /// `adaptive` (an empty slice means [`default_candidates`]).
    pub fn start(&self, defaults: &[Norm]) -> Result<Interpreter> {
        Ok(match self {
            Interpretation::Fixed(norm) => Interpreter::Fixed(norm.clone()),
            Interpretation::Adaptive { candidates } => {
                let candidates = match candidates {
                    Some(given) => given.clone(),
                    None if defaults.is_empty() => default_candidates(),
                    None => defaults.to_vec(),
                };
                Interpreter::Adaptive(Belief::new(candidates)?)
            }
        })
    }

    /// `euclidean`, `rbf:3`, ..., `adaptive`, `adaptive:euclidean,rbf:3`: parses back to self.
    pub fn label(&self) -> String {
        match self {
            Interpretation::Fixed(norm) => norm.to_string(),
            Interpretation::Adaptive { candidates: None } => "adaptive".into(),
            Interpretation::Adaptive {
                candidates: Some(given),
            } => {
                let names: Vec<String> = given.iter().map(Norm::to_string).collect();
                format!("adaptive:{}", names.join(","))
            }
        }
    }
}

impl From<Norm> for Interpretation {
    fn from(norm: Norm) -> Self {
        Interpretation::Fixed(norm)
    }
}

impl fmt::Display for Interpretation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.label())
    }
}

impl FromStr for Interpretation {
    type Err = Error;
    /// Parses a norm, `adaptive`, or `adaptive:NORM,NORM,...`.
    fn from_str(s: &str) -> Result<Self> {
        let text = s.trim();
        if text == "adaptive" {
            return Ok(Interpretation::adaptive());
        }
        if let Some(list) = text.strip_prefix("adaptive:") {
            if list.trim().is_empty() {
                return Err(Error::NoCandidates);
            }
            let candidates = list
                .split(',')
                .map(|name| name.parse::<Norm>())
                .collect::<Result<Vec<_>>>()?;
            // Refuse an empty or repeated candidate list here, where the text is at hand.
            Belief::new(candidates.clone())?;
            return Ok(Interpretation::Adaptive {
                candidates: Some(candidates),
            });
        }
        text.parse::<Norm>()
            .map(Interpretation::Fixed)
            .map_err(|err| match err {
                Error::UnknownNorm {
                    given,
                    suggestion: None,
                } => Error::UnknownNorm {
                    suggestion: names::closest(&given.to_ascii_lowercase(), &["adaptive"]),
                    given,
                },
                other => other,
            })
    }
}

impl serde::Serialize for Interpretation {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.label())
    }
}

impl<'de> serde::Deserialize<'de> for Interpretation {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// The state of reading one person's corrections: a fixed norm, or a belief that learns.
#[derive(Debug, Clone, PartialEq)]
pub enum Interpreter {
    /// Every correction is extrapolated under this norm.
    Fixed(Norm),
    /// Every correction updates the belief and is extrapolated under its mixture.
    Adaptive(Belief),
}

impl Interpreter {
    /// The intended trajectory, given corrections of `xi`; an adaptive interpreter first takes
    /// them as evidence. A refused correction changes nothing.
    pub fn interpret(
        &mut self,
        xi: &Trajectory,
        corrections: &[Correction],
        goal: Goal,
    ) -> Result<Trajectory> {
        match self {
            Interpreter::Fixed(norm) => extrapolate(xi, corrections, norm, goal),
            Interpreter::Adaptive(belief) => belief.interpret(xi, corrections, goal),
        }
    }

    /// The norm a learner's geometry is measured in: the fixed norm, or the belief's mode.
    pub fn norm(&self) -> &Norm {
        match self {
            Interpreter::Fixed(norm) => norm,
            Interpreter::Adaptive(belief) => belief.mode(),
        }
    }

    /// The belief, for an adaptive interpreter.
    pub fn belief(&self) -> Option<&Belief> {
        match self {
            Interpreter::Fixed(_) => None,
            Interpreter::Adaptive(belief) => Some(belief),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_label_and_refusals() {
        for text in [
            "velocity",
            "adaptive",
            "adaptive:euclidean,velocity,rbf:2.5",
        ] {
            let parsed: Interpretation = text.parse().unwrap();
            assert_eq!(parsed.to_string(), text);
        }
        let msg = |t: &str| t.parse::<Interpretation>().unwrap_err().to_string();
        for empty in ["adaptive:", "adaptive: "] {
            assert!(
                msg(empty).contains("needs at least one candidate norm"),
                "{}",
                msg(empty)
            );
        }
        assert!(msg("adaptive:velocity,velocity").contains("'velocity' is a candidate twice"));
        assert!(msg("adaptive:velocity,rbf").contains("needs its width"));
        assert!(
            msg("adaptve").contains("did you mean 'adaptive'"),
            "{}",
            msg("adaptve")
        );
        assert!(msg("velocty").contains("did you mean 'velocity'"));
    }

    #[test]
    fn a_bare_adaptive_takes_the_context_candidates() {
        let bare = Interpretation::adaptive();
        let from_context = bare.start(&[Norm::euclidean(), Norm::velocity()]).unwrap();
        assert_eq!(
            from_context.belief().unwrap().candidates(),
            &[Norm::euclidean(), Norm::velocity()]
        );
        let from_default = bare.start(&[]).unwrap();
        assert_eq!(
            from_default.belief().unwrap().candidates(),
            default_candidates().as_slice()
        );
        let fixed = Interpretation::Fixed(Norm::velocity()).start(&[]).unwrap();
        assert_eq!(fixed.norm(), &Norm::velocity());
        assert!(fixed.belief().is_none());
    }
}
