//! Integration tests of amend-robot: one binary, one module per concern.

mod common;
mod jaco2;
mod kinematics;
mod urdf_errors;
