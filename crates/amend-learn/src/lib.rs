//! The learning loop of amend, in one place: what every front end (the simulated study, the
//! studio, the `amend step` command, the bindings) calls.
//!
//! - [`Task`]: an environment the loop runs in (plan with weights, features, the efficiency
//!   part of the cost), and [`SceneTask`], a robot in a scene learning some of its features;
//! - the built-in scenes ([`builtin_scene`], from amend-robot, which owns scenes);
//! - [`Reference`]: the true weights, the optimal trajectory and the paper's normalisation,
//!   with the metrics ([`metrics`]);
//! - [`step`]: one iteration of Algorithm 1 after a correction (extrapolate under a norm,
//!   featurise, let a learner observe, replan warm-started), returning all a caller logs.
//!
//! ```text
//! scene -> plan (w_i) -> correction -> extrapolate (norm) -> phi(xi), phi(xibar)
//!       -> learner observes -> w_{i+1} -> replan (warm-started)
//! ```
#![warn(missing_docs)]

mod error;
mod geometry;
pub mod metrics;
mod reference;
mod scene_task;
mod step;
mod task;

pub use amend_robot::{BUILTIN_SCENES, STUDY_SCENE_NAMES, builtin_scene};
pub use error::LearnError;
pub use geometry::{Geometry, geometry};
pub use reference::{Reference, Score};
pub use scene_task::{PreferenceTask, SceneTask};
pub use step::{
    BeliefState, Observed, Step, check_weights, efficiency_change_for, geometry_for, learn,
    ranges_for, step, step_interpreted,
};
pub use task::Task;
