//! Tidy CSV of a study: one row per observation (participant x norm x iteration x measure).
//!
//! Columns: `participant, session, protocol, scene, instruction, cell, position, label, norm,
//! iteration, measure, value, participant_status, part_status, keying`. `position` is the
//! norm's place in the participant's order, `label` what the participant called it.
//! `participant_status` is where the session ended, on every row of it: `finished` (every part),
//! `interrupted` (a part begun, not every part finished), `not-started` (no part begun) or
//! `voided` (voided by the experimenter: in the export, left out of `amend study analyze`).
//! `part_status` is where the part ended, on every row of it: `finished`, `stopped-early`
//! ("It's right now" before the last allowed correction, the statements in), `interrupted`
//! (begun, the statements not in) or `not-started`; empty on the per-participant rows.
//! `keying` is `forward` or `reverse` on the statement rows (the protocol's
//! `[text] reverse`; `value` is always the rating as given, and `amend study analyze` scores a
//! reverse-keyed statement as scale + 1 - value), empty elsewhere. Per-iteration measures have `iteration` 0 (the
//! plan before any correction) or k (correction k and the plan after it); per-norm measures
//! leave it empty. Measures:
//!
//! | measure | iteration | value |
//! |---|---|---|
//! | `normalized_cost` | 0..k | the plan's cost by the taught weights, goal 0, straight line 1 |
//! | `true_cost` | 0..k | the plan's cost by the taught weights |
//! | `weight_error` | 0..k | cosine distance of the weights to the taught ones |
//! | `corrected_waypoint` | 1..k | the waypoint corrected |
//! | `rating_corrected` | 1..k | "The corrected trajectory matches ..." (1..scale) |
//! | `rating_planned` | 1..k | "The planned trajectory matches ..." (1..scale) |
//! | `correction_ms` | 1..k | ms from when plan k - 1 could be corrected to correction k's commit |
//! | `drags` | 1..k | previews (drag moves the server answered) since the previous correction |
//! | `drag_distance_m` | 1..k | the cup's path over those cup drags, metres |
//! | `drag_distance_rad` | 1..k | the configuration's path over those joint-slider drags, radians |
//! | `rating_ms` | 1..k | ms from correction k's commit to its ratings |
//! | `frame_ms` | 1..k | the median over correction k's drags of ms from the move to the browser presenting the frame that drew its answer (when the page reported it) |
//! | `preview_live` | 1..k | 1 if the interpretation was drawn while dragging (the protocol's `preview = "live"`), 0 if only once the cup was released |
//! | `belief:NORM` | 1..k | under an adaptive norm: P(NORM) after correction k (and its query's answer) |
//! | `chose:NORM` | 1..k | after a query about correction k that showed NORM: 1 if the person chose it, else 0 |
//! | `statement_1` .. `statement_6` | empty | the statements after the norm (1..scale) |
//! | `corrections` | empty | corrections given under the norm |
//! | `stopped_early` | empty | 1 if "It's right now" ended them, else 0 |
//! | `consented` | empty | 1 if the participant acknowledged the protocol's consent text (per participant) |
//! | `demographic:ID` | empty | the answer to demographics question ID (per participant: a number, or the text or choice given) |
//!
//! The per-participant rows (`consented`, `demographic:ID`) leave `position`, `label`, `norm`
//! and `iteration` empty; a participant who gave no intake (a session of a protocol that asks
//! none, or from before schema version 4) has none of them.
//!
//! Only study sessions are exported; exploration sessions are not part of the study, nor is
//! the practice round (its rows stay in the database, marked `blocks.practice`). The
//! durations and drags are derived from the rows' times ([`crate::study_data::effort`]).

use std::io::Write;

use crate::error::{Result, StudyError};
use crate::study_data::ParticipantData;

/// The header line.
pub const COLUMNS: [&str; 15] = [
    "participant",
    "session",
    "protocol",
    "scene",
    "instruction",
    "cell",
    "position",
    "label",
    "norm",
    "iteration",
    "measure",
    "value",
    "participant_status",
    "part_status",
    "keying",
];

/// Writes the participants' results as tidy CSV; returns the number of data rows.
pub fn write_csv(participants: &[ParticipantData], out: impl Write) -> Result<usize> {
    let mut writer = csv::Writer::from_writer(out);
    let fail = |e: csv::Error| StudyError::Io {
        context: "cannot write the CSV".into(),
        source: std::io::Error::other(e),
    };
    writer.write_record(COLUMNS).map_err(fail)?;
    let mut rows = 0;
    for p in participants {
        // The participant's six columns, the same on every one of their rows.
        let cell = p.cell.map(|c| c.to_string()).unwrap_or_default();
        let who = [
            p.participant.as_str(),
            p.session.as_str(),
            p.protocol.as_str(),
            p.scene.as_str(),
            p.instruction.as_str(),
            cell.as_str(),
        ];
        let participant_status = p.status().name();
        for b in &p.blocks {
            let part_status = b.status().name();
            let mut emit_keyed =
                |iteration: Option<usize>, measure: &str, value: String, keying: &str| {
                    rows += 1;
                    let position = b.position.to_string();
                    let iteration = iteration.map(|i| i.to_string()).unwrap_or_default();
                    writer.write_record(who.iter().copied().chain([
                        position.as_str(),
                        b.label.as_str(),
                        b.norm.as_str(),
                        iteration.as_str(),
                        measure,
                        value.as_str(),
                        participant_status,
                        part_status,
                        keying,
                    ]))
                };
            let mut emit = |iteration: Option<usize>, measure: &str, value: String| {
                emit_keyed(iteration, measure, value, "")
            };
            for (i, cost) in b.costs.iter().enumerate() {
                for (measure, value) in [
                    ("normalized_cost", cost),
                    ("true_cost", &b.true_costs[i]),
                    ("weight_error", &b.weight_errors[i]),
                ] {
                    if let Some(v) = value {
                        emit(Some(i), measure, v.to_string()).map_err(fail)?;
                    }
                }
            }
            for (k, waypoint) in b.waypoints.iter().enumerate() {
                emit(Some(k + 1), "corrected_waypoint", waypoint.to_string()).map_err(fail)?;
            }
            for (k, (corrected, planned)) in b.ratings.iter().enumerate() {
                emit(Some(k + 1), "rating_corrected", corrected.to_string()).map_err(fail)?;
                emit(Some(k + 1), "rating_planned", planned.to_string()).map_err(fail)?;
            }
            for (k, e) in b.effort.corrections.iter().enumerate() {
                if let Some(ms) = e.ms {
                    emit(Some(k + 1), "correction_ms", ms.to_string()).map_err(fail)?;
                }
                emit(Some(k + 1), "drags", e.drags.to_string()).map_err(fail)?;
                emit(Some(k + 1), "drag_distance_m", e.cup_m.to_string()).map_err(fail)?;
                emit(Some(k + 1), "drag_distance_rad", e.joints_rad.to_string()).map_err(fail)?;
                if let Some(ms) = e.frame_ms {
                    emit(Some(k + 1), "frame_ms", ms.to_string()).map_err(fail)?;
                }
                emit(
                    Some(k + 1),
                    "preview_live",
                    u8::from(p.preview_live).to_string(),
                )
                .map_err(fail)?;
            }
            for (k, ms) in b.effort.rating_ms.iter().enumerate() {
                if let Some(ms) = ms {
                    emit(Some(k + 1), "rating_ms", ms.to_string()).map_err(fail)?;
                }
            }
            for (k, belief) in b.beliefs.iter().enumerate() {
                for (norm, p) in belief {
                    emit(Some(k + 1), &format!("belief:{norm}"), p.to_string()).map_err(fail)?;
                }
            }
            for answer in &b.answers {
                for (option, norm) in answer.shown.iter().enumerate() {
                    let chosen = u8::from(usize::from(answer.choice) == option);
                    emit(
                        Some(answer.correction),
                        &format!("chose:{norm}"),
                        chosen.to_string(),
                    )
                    .map_err(fail)?;
                }
            }
            for (k, rating) in b.statements.iter().enumerate() {
                let keying = if p.reverse.contains(&(k + 1)) {
                    "reverse"
                } else {
                    "forward"
                };
                emit_keyed(
                    None,
                    &format!("statement_{}", k + 1),
                    rating.to_string(),
                    keying,
                )
                .map_err(fail)?;
            }
            let corrections = b.waypoints.len().to_string();
            emit_keyed(None, "corrections", corrections, "").map_err(fail)?;
            let stopped = u8::from(b.stopped_early).to_string();
            emit_keyed(None, "stopped_early", stopped, "").map_err(fail)?;
        }
        if let Some(intake) = &p.intake {
            let mut emit = |measure: &str, value: &str| {
                rows += 1;
                writer.write_record(who.iter().copied().chain([
                    "",
                    "",
                    "",
                    "",
                    measure,
                    value,
                    participant_status,
                    "",
                    "",
                ]))
            };
            if intake.consented {
                emit("consented", "1").map_err(fail)?;
            }
            for (id, answer) in &intake.answers {
                emit(&format!("demographic:{id}"), answer).map_err(fail)?;
            }
        }
    }
    writer.flush().map_err(|source| StudyError::Io {
        context: "cannot write the CSV".into(),
        source,
    })?;
    Ok(rows)
}
