//! Integration tests of amend-robot: one binary, one module per concern.

mod common;
mod ik;
mod jaco2;
mod kinematics;
mod scenes;
mod urdf_errors;
