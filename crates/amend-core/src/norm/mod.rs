//! Inner products on trajectories: the A of min ||xibar - xi||_A^2.
//!
//! A norm acts on the time index and is the same for every joint: an SPD n x n matrix A, or
//! equivalently its inverse, the kernel G = A^{-1}. Each norm lives in its own file and
//! implements [`InnerProduct`]; [`Norm`] names the built-ins and the custom matrices so that
//! they can be parsed from `euclidean`, `velocity`, `rbf:3`, ... and passed around by value.
//!
//! What a norm must provide is its *influence*: for the pinned set S of a [`Constraints`], the
//! change of the whole trajectory caused by a unit change at each corrected waypoint while every
//! other pinned waypoint stays put. Extrapolation is then xibar = xi + P (c_C - xi_C).

mod custom;
mod euclidean;
mod finite_difference;
mod kernel_solve;
mod rbf;
mod rbf_fraction;

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use nalgebra::DMatrix;

pub use custom::{CustomKernel, CustomMetric};
pub use euclidean::Euclidean;
pub use finite_difference::FiniteDifference;
pub use rbf::Rbf;
pub use rbf_fraction::RbfFraction;

pub(crate) use kernel_solve::Kernel;

use crate::constraints::Constraints;
use crate::error::{Error, Result};
use crate::names;

/// The dense form a norm is naturally given in.
#[derive(Debug, Clone, PartialEq)]
pub enum DenseForm {
    /// The metric A itself (Euclidean, finite differences, custom A).
    Metric(DMatrix<f64>),
    /// The kernel G = A^{-1} (Gaussian, custom kernel); A may be too ill-conditioned to form.
    Kernel(DMatrix<f64>),
}

/// An inner product on trajectories of n waypoints.
pub trait InnerProduct: fmt::Debug + Send + Sync {
    /// A short name: `euclidean`, `velocity`, `rbf:3`, ...
    fn label(&self) -> String;

    /// The influence matrix P (n x m, m = number of corrections, columns in the order of
    /// `constraints.corrected()`): column j is the change of every waypoint caused by a unit
    /// change at corrected waypoint j, with every other pinned waypoint held fixed. Rows of
    /// pinned waypoints are exactly 0 or 1.
    fn influence(&self, constraints: &Constraints) -> Result<DMatrix<f64>>;

    /// The norm for `n` waypoints as a dense matrix, in the form it is defined in (for tests,
    /// plots and the dense baseline; never on the extrapolation path of a built-in norm).
    fn dense(&self, n: usize) -> Result<DenseForm>;
}

/// The norms by name, plus custom matrices.
///
/// # Examples
/// ```
/// use amend_core::Norm;
/// let norm: Norm = "rbf:3".parse().unwrap();
/// assert_eq!(norm.to_string(), "rbf:3");
/// assert!("rbf:-1".parse::<Norm>().unwrap_err().to_string().contains("sigma is -1"));
/// ```
#[derive(Debug, Clone)]
pub enum Norm {
    /// A = I.
    Euclidean(Euclidean),
    /// A = D_k^T D_k for k = 1 (velocity), 2 (acceleration), 3 (jerk).
    FiniteDifference(FiniteDifference),
    /// G[i, j] = exp(-(i - j)^2 / (2 sigma^2)).
    Rbf(Rbf),
    /// The same with sigma a share of the trajectory: percent x (n - 1) / 100 waypoints.
    RbfFraction(RbfFraction),
    /// A user-supplied SPD metric A.
    CustomMetric(Arc<CustomMetric>),
    /// A user-supplied SPD kernel G.
    CustomKernel(Arc<CustomKernel>),
}

impl Norm {
    /// The finite-difference norm of order 1, the paper's "velocities" matrix.
    pub fn velocity() -> Self {
        Norm::FiniteDifference(FiniteDifference::VELOCITY)
    }

    /// The Euclidean norm, A = I.
    pub fn euclidean() -> Self {
        Norm::Euclidean(Euclidean)
    }

    /// The Gaussian kernel of width `sigma` waypoints.
    pub fn rbf(sigma: f64) -> Result<Self> {
        Rbf::new(sigma).map(Norm::Rbf)
    }

    fn inner(&self) -> &dyn InnerProduct {
        match self {
            Norm::Euclidean(n) => n,
            Norm::FiniteDifference(n) => n,
            Norm::Rbf(n) => n,
            Norm::RbfFraction(n) => n,
            Norm::CustomMetric(n) => n.as_ref(),
            Norm::CustomKernel(n) => n.as_ref(),
        }
    }
}

impl InnerProduct for Norm {
    fn label(&self) -> String {
        self.inner().label()
    }
    fn influence(&self, constraints: &Constraints) -> Result<DMatrix<f64>> {
        self.inner().influence(constraints)
    }
    fn dense(&self, n: usize) -> Result<DenseForm> {
        self.inner().dense(n)
    }
}

/// Norms are equal when they are the same inner product: the same kind and parameters, or
/// custom matrices with equal entries.
impl PartialEq for Norm {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Norm::Euclidean(a), Norm::Euclidean(b)) => a == b,
            (Norm::FiniteDifference(a), Norm::FiniteDifference(b)) => a == b,
            (Norm::Rbf(a), Norm::Rbf(b)) => a == b,
            (Norm::RbfFraction(a), Norm::RbfFraction(b)) => a == b,
            (Norm::CustomMetric(a), Norm::CustomMetric(b)) => a == b,
            (Norm::CustomKernel(a), Norm::CustomKernel(b)) => a == b,
            _ => false,
        }
    }
}

impl fmt::Display for Norm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.label())
    }
}

impl FromStr for Norm {
    type Err = Error;
    /// Parses `euclidean`, `velocity`, `acceleration`, `jerk`, `rbf:SIGMA` (sigma in
    /// waypoints) or `rbf:PERCENT%` (sigma a share of the trajectory).
    fn from_str(s: &str) -> Result<Self> {
        const NAMES: [&str; 5] = ["euclidean", "velocity", "acceleration", "jerk", "rbf"];
        let unknown = || Error::UnknownNorm {
            given: s.to_string(),
            suggestion: names::closest(&s.trim().to_ascii_lowercase(), &NAMES)
                .filter(|n| *n != "rbf"),
        };
        match s.trim() {
            "euclidean" => Ok(Norm::euclidean()),
            "velocity" => Ok(Norm::velocity()),
            "acceleration" => Ok(Norm::FiniteDifference(FiniteDifference::ACCELERATION)),
            "jerk" => Ok(Norm::FiniteDifference(FiniteDifference::JERK)),
            "rbf" | "rbf:" => Err(Error::RbfWithoutSigma {
                given: s.to_string(),
            }),
            other => {
                let sigma = other.strip_prefix("rbf:").ok_or_else(unknown)?.trim();
                if let Some(percent) = sigma.strip_suffix('%') {
                    let percent: f64 = percent.trim().parse().map_err(|_| unknown())?;
                    return RbfFraction::new(percent).map(Norm::RbfFraction);
                }
                let sigma: f64 = sigma.parse().map_err(|_| unknown())?;
                Norm::rbf(sigma)
            }
        }
    }
}

impl serde::Serialize for Norm {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.label())
    }
}

impl<'de> serde::Deserialize<'de> for Norm {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_display() {
        for name in [
            "euclidean",
            "velocity",
            "acceleration",
            "jerk",
            "rbf:1",
            "rbf:2.5",
            "rbf:15%",
            "rbf:2.5%",
        ] {
            let norm: Norm = name.parse().unwrap();
            assert_eq!(norm.to_string(), name);
        }
        let err = "manhattan".parse::<Norm>().unwrap_err().to_string();
        assert!(err.contains("unknown norm 'manhattan'"), "{err}");
        assert!(err.contains("rbf:SIGMA"), "{err}");
        let err = "velocty".parse::<Norm>().unwrap_err().to_string();
        assert!(err.contains("(did you mean 'velocity'?)"), "{err}");
        for bare in ["rbf", "rbf:"] {
            let err = bare.parse::<Norm>().unwrap_err().to_string();
            assert!(err.contains("needs its width: rbf:SIGMA"), "{err}");
        }
        let err = "rbf:wide".parse::<Norm>().unwrap_err().to_string();
        assert!(err.contains("unknown norm 'rbf:wide'"), "{err}");
        for bad in ["rbf:0", "rbf:-2", "rbf:NaN", "rbf:inf"] {
            let err = bad.parse::<Norm>().unwrap_err().to_string();
            assert!(err.contains("expected a finite number > 0"), "{bad}: {err}");
        }
        for bad in ["rbf:0%", "rbf:-5%", "rbf:NaN%", "rbf:inf%"] {
            let err = bad.parse::<Norm>().unwrap_err().to_string();
            assert!(
                err.contains("expected a finite percentage > 0"),
                "{bad}: {err}"
            );
        }
        let err = "rbf:wide%".parse::<Norm>().unwrap_err().to_string();
        assert!(err.contains("unknown norm 'rbf:wide%'"), "{err}");
        assert_ne!("rbf:15%".parse::<Norm>().unwrap(), Norm::rbf(3.0).unwrap());
    }
}
