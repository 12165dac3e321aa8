//! amend-studio
