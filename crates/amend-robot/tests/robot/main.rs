//! Integration tests of amend-robot: one binary, one module per concern.

mod collision;
mod common;
mod features;
mod ik;
mod jaco2;
mod kinematics;
mod preferences;
mod scenes;
mod urdf_errors;
