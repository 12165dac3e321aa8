//! The consent and demographics of a session (`intake`, schema version 4): written once,
//! before the first part, read back on resume and by the export.

use rusqlite::{OptionalExtension, params};

use super::Store;
use crate::error::{Result, StudyError};

/// A session's intake as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredIntake {
    /// The consent text the participant acknowledged, if the protocol asked for consent.
    pub consent: Option<String>,
    /// The answers: a JSON object by question id.
    pub answers: String,
    /// When it was given (UTC, ISO 8601).
    pub created_at: String,
}

impl Store {
    /// Records session `session`'s intake; refuses a second one (409).
    pub fn insert_intake(
        &mut self,
        session: i64,
        consent: Option<&str>,
        answers: &str,
    ) -> Result<()> {
        let tx = self
            .conn
            .transaction()
            .map_err(StudyError::db("begin the intake"))?;
        let given: bool = tx
            .query_row(
                "SELECT EXISTS (SELECT 1 FROM intake WHERE session_id = ?1)",
                [session],
                |r| r.get(0),
            )
            .map_err(StudyError::db("read the intake"))?;
        if given {
            return Err(StudyError::Conflict(
                "the consent and the answers are given already: they are asked once".into(),
            ));
        }
        tx.execute(
            "INSERT INTO intake (session_id, consent, answers) VALUES (?1, ?2, ?3)",
            params![session, consent, answers],
        )
        .map_err(StudyError::db("record the intake"))?;
        tx.commit().map_err(StudyError::db("commit the intake"))
    }

    /// Session `session`'s intake, if given.
    pub fn intake(&self, session: i64) -> Result<Option<StoredIntake>> {
        self.conn
            .query_row(
                "SELECT consent, answers, created_at FROM intake WHERE session_id = ?1",
                [session],
                |r| {
                    Ok(StoredIntake {
                        consent: r.get(0)?,
                        answers: r.get(1)?,
                        created_at: r.get(2)?,
                    })
                },
            )
            .optional()
            .map_err(StudyError::db("read the intake"))
    }
}
