//! The paper's simulation study: the learning loop (Algorithm 1), simulated users, random
//! environments, sweeps over them with results written as they finish, and the figures.
#![warn(missing_docs)]

pub mod compare;
pub mod config;
mod error;
pub mod experiment;
pub mod figures;
pub mod in_memory;
pub mod machine;
pub mod median;
pub mod optima;
pub mod planning_set;
pub mod results;
pub mod robot_world;
pub mod runner;
mod seeds;
pub mod sweep;
pub mod task;
pub mod toy_world;
pub mod user;

pub use amend_learn::{Reference, Task, metrics};
pub use config::ExperimentConfig;
pub use error::SimError;
pub use runner::{IterationRecord, Learning, Observer, run};
pub use user::{SimulatedUser, UserModel};
