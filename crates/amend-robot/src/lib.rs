//! The robot side of amend: URDF kinematics, the JACO2, inverse kinematics, scenes, collision
//! distances and task features with exact gradients.
#![warn(missing_docs)]

mod builtin_scenes;
mod capsule;
mod collision;
mod error;
mod fast_trig;
pub mod features;
mod geometry;
mod ik;
mod integration;
mod joint;
mod kinematics;
mod rigid;
mod robot;
mod scene;
mod scene_toml;
mod simd;
mod urdf_chain;

pub use builtin_scenes::{BUILTIN_SCENES, STUDY_SCENE_NAMES, builtin_scene};
pub use capsule::Capsule;
pub use collision::{CollisionModel, Contact, Contacts};
pub use error::{Result, RobotError};
pub use features::{Feature, FeatureSet, FeatureWorkspace, Integration, TipSamples};
pub use geometry::AxisBox;
pub use ik::{IkSettings, IkSolution, IkTarget};
pub use joint::{Joint, JointKind, Limits};
pub use kinematics::{Frames, IsometryMatrix3, TrajectoryFrames};
pub use robot::{JACO2_BASE, JACO2_TIP, JACO2_URDF, Robot};
pub use scene::{FeatureSettings, Human, HumanShape, Laptop, Obstacle, Scene, SceneObject};
