//! Starting a session: exploration with the studio's scene, or a study participant assigned to
//! a balanced condition.

use std::sync::{Arc, Mutex};

use serde::Deserialize;

use super::{Block, Mode, Phase, Session, SessionLearner, with_store};
use crate::assignment;
use crate::error::{Result, StudioError};
use crate::protocol::Protocol;
use crate::store::{NewBlock, NewSession, PlanRow, Store, TakenLabel};
use crate::world::{SceneWorld, plan_ms};

/// `POST /api/sessions`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreateRequest {
    /// "explore" or "study".
    pub mode: String,
    /// The participant's label (study only): 1 to 40 letters, digits, spaces, '.', '_' or '-'.
    #[serde(default)]
    pub participant: Option<String>,
}

/// A fresh random token: 128 bits from the operating system's generator, in hex.
fn new_token() -> String {
    format!("{:032x}", rand::random::<u128>())
}

fn check_participant(label: &str) -> Result<&str> {
    let label = label.trim();
    let ok = (1..=40).contains(&label.chars().count())
        && label
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, ' ' | '.' | '_' | '-'));
    if ok {
        Ok(label)
    } else {
        Err(StudioError::BadRequest(format!(
            "participant '{}' is not a valid label: expected 1 to 40 letters, digits, spaces, '.', '_' or '-'",
            label.chars().take(60).collect::<String>()
        )))
    }
}

/// Why `label` cannot start a session: `taken` has it, up to case. Plain words, for the
/// experimenter at the start screen.
fn label_taken(label: &str, taken: &TakenLabel) -> String {
    let same = if taken.label == label {
        format!("The label '{label}' is taken: participant '{label}' already has a session.")
    } else {
        format!(
            "The label '{label}' is taken: it is the same as '{}', who already has a session (labels count as the same whatever their capitals).",
            taken.label
        )
    };
    if taken.voided {
        format!(
            "{same} That session was voided; give this session another label, e.g. '{label}-2'."
        )
    } else {
        format!(
            "{same} To go on with it, choose Resume next to '{}'; for a new participant, use another label.",
            taken.label
        )
    }
}

/// The participant-facing name of the block at `position`: "A", "B", ...
fn label(position: usize) -> String {
    let letter = (b'A' + (position % 26) as u8) as char;
    letter.to_string()
}

impl Session {
    /// Starts a session as `request` asks: `explore` in `explore_world`, or `study` in the
    /// condition the balanced assignment gives the next participant (`study_worlds` are the
    /// protocol's scenes, in order; `practice_world` the practice round's, if it has one).
    pub fn create(
        request: &CreateRequest,
        protocol: &Arc<Protocol>,
        explore_world: &Arc<SceneWorld>,
        study_worlds: &[Arc<SceneWorld>],
        practice_world: Option<&Arc<SceneWorld>>,
        store: &Mutex<Store>,
    ) -> Result<Session> {
        match request.mode.as_str() {
            "explore" => {
                if request.participant.is_some() {
                    return Err(StudioError::BadRequest(
                        "participant: exploration sessions have no participant; leave it out"
                            .into(),
                    ));
                }
                Self::create_explore(protocol, explore_world, store)
            }
            "study" => {
                let participant = request.participant.as_deref().ok_or_else(|| {
                    StudioError::BadRequest(
                        "participant is missing: a study session needs the participant's label"
                            .into(),
                    )
                })?;
                Self::create_study(
                    protocol,
                    study_worlds,
                    practice_world,
                    check_participant(participant)?,
                    store,
                )
            }
            other => Err(StudioError::BadRequest(format!(
                "mode '{}' is unknown, expected 'explore' or 'study'",
                other.chars().take(60).collect::<String>()
            ))),
        }
    }

    fn create_explore(
        protocol: &Arc<Protocol>,
        world: &Arc<SceneWorld>,
        store: &Mutex<Store>,
    ) -> Result<Session> {
        let first = protocol.explore_norms[0].clone();
        let blocks = vec![Block {
            norm: first,
            label: String::new(),
            world: Arc::clone(world),
            practice: false,
        }];
        with_store(store, |s| {
            Self::start_with(Mode::Explore, None, None, protocol, world, blocks, s)
        })
    }

    fn create_study(
        protocol: &Arc<Protocol>,
        worlds: &[Arc<SceneWorld>],
        practice_world: Option<&Arc<SceneWorld>>,
        participant: &str,
        store: &Mutex<Store>,
    ) -> Result<Session> {
        if worlds.len() != protocol.scenes.len() {
            return Err(StudioError::SceneCount {
                loaded: worlds.len(),
                expected: protocol.scenes.len(),
            });
        }
        let practice = match (&protocol.practice, practice_world) {
            (None, _) => None,
            (Some(practice), Some(world)) => Some(Block {
                norm: practice.norm.clone(),
                label: "practice".into(),
                world: Arc::clone(world),
                practice: true,
            }),
            (Some(practice), None) => {
                return Err(StudioError::Scene {
                    name: practice.scene.clone(),
                    message: "the practice round's scene is not loaded".into(),
                });
            }
        };
        // Assignment and creation under one lock, so that two participants enrolled at once
        // cannot both take the same emptiest cell.
        let mut guard = store.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(taken) = guard.participant_session(&protocol.name, participant)? {
            return Err(StudioError::Conflict(label_taken(participant, &taken)));
        }
        let counts = guard.cell_counts(&protocol.name)?;
        let condition = assignment::next(protocol, &counts);
        let world = &worlds[condition.scene];
        let parts = condition
            .order
            .iter()
            .enumerate()
            .map(|(position, &k)| Block {
                norm: protocol.norms[k].clone(),
                label: label(position),
                world: Arc::clone(world),
                practice: false,
            });
        let blocks = practice.into_iter().chain(parts).collect();
        Self::start_with(
            Mode::Study,
            Some(participant),
            Some((condition.instruction, condition.cell)),
            protocol,
            world,
            blocks,
            &mut guard,
        )
    }

    /// Records and starts a session in `world` (its scene) with `blocks`; the first block
    /// may be the practice round, on a scene of its own.
    fn start_with(
        mode: Mode,
        participant: Option<&str>,
        condition: Option<(crate::protocol::Instruction, usize)>,
        protocol: &Arc<Protocol>,
        world: &Arc<SceneWorld>,
        blocks: Vec<Block>,
        store: &mut Store,
    ) -> Result<Session> {
        let token = new_token();
        let first_world = &blocks[0].world;
        let weights = vec![0.0; first_world.feature_names().len()];
        let learner = SessionLearner::new(protocol, &blocks[0].norm, &weights)?;
        let first = first_world.first_plan()?;
        let instruction_text = condition.map(|(i, _)| i.to_string());
        let new = NewSession {
            token: &token,
            mode: mode.as_str(),
            participant,
            protocol: (&protocol.name, &protocol.source),
            scene: (world.name(), world.toml()),
            condition: condition.map(|(_, cell)| (instruction_text.as_deref().unwrap_or(""), cell)),
            waypoints: world.waypoints(),
            features: world.feature_names(),
            truth: world.truth(),
            goal: world.goal(),
            blocks: blocks
                .iter()
                .map(|b| NewBlock {
                    norm: &b.norm.name,
                    label: &b.label,
                    beta: b.norm.beta,
                    practice: b.practice.then(|| (b.world.name(), b.world.toml())),
                })
                .collect(),
        };
        let row = PlanRow {
            block: 0,
            iteration: 0,
            weights: &weights,
            trajectory: &first.trajectory,
            status: &first.status,
            score: first_world.score(&weights, &first.trajectory),
            ms: plan_ms(&first),
        };
        let id = store.create_session(&new, &row)?;
        let phase = match mode {
            Mode::Explore => {
                store.begin_block(id, 0)?;
                Phase::Correct
            }
            Mode::Study => Phase::Goal,
        };
        Ok(Session {
            id,
            token,
            mode,
            participant: participant.map(String::from),
            instruction: condition.map(|(i, _)| i),
            protocol: Arc::clone(protocol),
            blocks,
            block: 0,
            phase,
            iteration: 0,
            plan: first.trajectory,
            weights,
            learner,
            corrected: None,
            query: None,
            intake_given: false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn participant_labels_are_checked() {
        assert_eq!(check_participant("  P07 ").unwrap(), "P07");
        assert!(check_participant("").is_err());
        let err = check_participant("<script>").unwrap_err().to_string();
        assert!(err.contains("'<script>'"), "{err}");
        assert!(check_participant(&"x".repeat(41)).is_err());
    }

    #[test]
    fn a_taken_label_is_refused_in_plain_words() {
        let taken = |label: &str, voided| TakenLabel {
            token: "0".repeat(32),
            label: label.into(),
            voided,
        };
        let exact = label_taken("P10", &taken("P10", false));
        assert!(exact.starts_with("The label 'P10' is taken"), "{exact}");
        assert!(exact.contains("Resume next to 'P10'"), "{exact}");
        let case = label_taken("p10", &taken("P10", false));
        assert!(
            case.contains("the same as 'P10'") && case.contains("whatever their capitals"),
            "{case}"
        );
        let voided = label_taken("p10", &taken("P10", true));
        assert!(
            voided.contains("was voided") && voided.contains("'p10-2'"),
            "{voided}"
        );
        assert!(!voided.contains("Resume"), "{voided}");
    }

    #[test]
    fn blocks_are_lettered() {
        assert_eq!(label(0), "A");
        assert_eq!(label(1), "B");
    }
}
