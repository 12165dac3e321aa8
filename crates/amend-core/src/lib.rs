//! The math of "Learning from Extrapolated Corrections" (Zhang and Dragan, ICRA 2019).
//!
//! A trajectory xi = (q_0, ..., q_T) is n = T + 1 waypoints of D joint values. A person
//! corrects waypoint t to c_t; the robot infers the trajectory the person intended by solving
//!
//! ```text
//! min_xibar 1/2 ||xibar - xi||_A^2   s.t.  xibar(t) = c_t,  xibar(0) = xi(0),  xibar(T) = xi(T)
//! ```
//!
//! for an SPD inner product A on the time index. With G = A^{-1} and S the pinned indices, the
//! solution is xibar = xi + G[:, S] (G[S, S])^{-1} (c_S - xi[S]). Then it updates the weights of
//! its cost w . phi(xi) by w <- w - beta (phi(xibar) - phi(xi)).
//!
//! This crate holds exactly that, with no I/O, robot or planner:
//! - [`Trajectory`], checked on construction;
//! - the norms ([`Euclidean`], [`FiniteDifference`] of order 1 to 3, [`Rbf`], [`CustomMetric`],
//!   [`CustomKernel`]) behind [`InnerProduct`], named by [`Norm`];
//! - [`extrapolate`] and [`propagation`], exact, O(n D) per correction for the built-in norms;
//! - learners behind [`Learner`]: the paper's [`GradientLearner`] and the prior art's variants;
//! - [`Interpretation`]: a fixed norm, or `adaptive`, a [`Belief`] over norms learned from the
//!   person's corrections.
//!
//! ```
//! use amend_core::*;
//! let xi = Trajectory::straight_line(&[0.0, 0.0], &[1.0, 1.0], 21).unwrap();
//! let correction = Correction::new(10, vec![0.5, 0.9]);
//! let norm: Norm = "rbf:3".parse().unwrap();
//! let xibar = extrapolate(&xi, &[correction], &norm, Goal::Fixed).unwrap();
//! assert_eq!(xibar.waypoint(10), &[0.5, 0.9]);
//! assert_eq!(xibar.goal(), xi.goal());
//! ```
#![warn(missing_docs)]

mod banded;
mod belief;
mod constraints;
mod double_double;
mod error;
mod extrapolate;
mod interpretation;
mod learner;
mod names;
pub mod norm;
mod prior;
mod trajectory;

pub use belief::{Belief, default_candidates};
pub use constraints::{Constraints, Correction, Goal, check_corrections};
pub use error::{Error, Result};
pub use extrapolate::{extrapolate, propagation};
pub use interpretation::{Interpretation, Interpreter};
pub use learner::{
    Aggressiveness, ConfidenceLearner, GradientLearner, KalmanLearner, Learner, LearnerSpec,
    Observation, OneFeatureLearner, PassiveAggressiveLearner, Update, UpdateRule,
};
pub use names::closest;
pub use norm::{
    CustomKernel, CustomMetric, DenseForm, Euclidean, FiniteDifference, InnerProduct, Norm, Rbf,
};
pub use trajectory::Trajectory;
