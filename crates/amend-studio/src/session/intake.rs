//! The consent and demographics before a study's first part ([`crate::intake`]): asked while
//! the session is at the first part's goal, once.

use std::sync::Mutex;

use super::{Mode, Phase, Session, with_store};
use crate::error::{Result, StudioError};
use crate::intake::{self, IntakeRequest, IntakeView};
use crate::store::Store;

impl Session {
    /// What the page asks before the first part, while it is still to be given: a study
    /// session whose protocol asks something, at the first part's goal, without an intake in
    /// the database. Once the participant has begun, it is no longer asked (a session from
    /// before schema version 4 has none and goes on as it was).
    pub(super) fn pending_intake(&self) -> Option<IntakeView> {
        let p = &self.protocol;
        let pending = self.mode == Mode::Study
            && !self.intake_given
            && self.block == 0
            && self.phase == Phase::Goal
            && intake::asks(&p.consent, &p.demographics);
        pending.then(|| {
            let consent = (!p.consent.text.trim().is_empty()).then(|| p.consent.text.clone());
            IntakeView {
                acknowledge: consent.as_ref().map(|_| p.consent.acknowledge.clone()),
                consent,
                questions: p.demographics.clone(),
            }
        })
    }

    /// Records the consent and the answers (`POST .../intake`): refused (409) when nothing is
    /// pending, and (400, nothing written) when the acknowledgement is missing or an answer
    /// does not fit its question.
    pub fn give_intake(&mut self, request: &IntakeRequest, store: &Mutex<Store>) -> Result<()> {
        if self.mode == Mode::Explore {
            return Err(StudioError::Conflict(
                "an exploration session asks no consent or questions".into(),
            ));
        }
        if self.intake_given {
            return Err(StudioError::Conflict(
                "the consent and the answers are given already: they are asked once".into(),
            ));
        }
        if self.pending_intake().is_none() {
            return Err(StudioError::Conflict(format!(
                "cannot give the consent and answers now: they are asked at the first part's goal, and the session is in part {} at phase '{}'",
                self.block + 1,
                super::phase_name(self.phase)
            )));
        }
        let p = &self.protocol;
        let answers = intake::check_answers(&p.consent, &p.demographics, request)?;
        let answers = serde_json::to_string(&answers)
            .map_err(|e| StudioError::Corrupt(format!("the answers as JSON: {e}")))?;
        let consent = (!p.consent.text.trim().is_empty()).then_some(p.consent.text.as_str());
        with_store(store, |s| s.insert_intake(self.id, consent, &answers))?;
        self.intake_given = true;
        Ok(())
    }
}
