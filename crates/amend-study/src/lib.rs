//! A user study of amend, below any user interface: the protocol ([`Protocol`], TOML: norms
//! within subjects in counterbalanced order, location instruction and scene between subjects,
//! ratings and statements), balanced assignment of participants to its cells ([`assignment`]),
//! the intake (consent and demographics, [`intake`]), the SQLite store every event goes to as it
//! happens ([`store`]), what a finished study's database holds read back for analysis
//! ([`study_data`]), tidy CSV ([`export`]) and the analysis ([`analysis`]: per-condition means,
//! a repeated-measures ANOVA on the norm, the paper's factorial design as a split-plot ANOVA with
//! partial eta squared and Tukey HSD).
//!
//! The studio (`amend-studio`, the web page a participant corrects the robot on), the ROS
//! bridge (`amend-ros`, a real arm) and `amend study` (export and analysis) all use it; it knows
//! nothing of HTTP or ROS.
#![warn(missing_docs)]

pub mod analysis;
pub mod assignment;
mod checkpoint;
mod error;
pub mod export;
pub mod intake;
mod phase;
pub mod protocol;
mod scene;
pub mod store;
pub mod study_data;

pub use error::{Result, StudyError};
pub use phase::Phase;
pub use protocol::{Instruction, PAPER_PROTOCOL, Protocol};
pub use scene::resolve_scene;
