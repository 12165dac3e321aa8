//! Where a study session is, as the studio's live session and the store's reading of its rows
//! both name it.

use serde::Serialize;

/// Where a session is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Showing the optimal trajectory before a block's corrections.
    Goal,
    /// Waiting for a correction (or "It's right now").
    Correct,
    /// Waiting for the two ratings of the last correction.
    Rate,
    /// Waiting for the answer to "which one did you mean?" about the last correction.
    Ask,
    /// Waiting for the block's statements.
    Statements,
    /// Every block is done.
    Done,
}
