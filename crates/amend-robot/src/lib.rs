//! amend-robot
