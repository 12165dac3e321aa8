//! amend-sim
