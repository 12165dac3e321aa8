//! amend-plan
