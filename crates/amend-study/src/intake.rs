//! Consent and demographics: what a participant acknowledges and answers before the study's
//! first part, as the protocol declares them (`[consent]`, `[[demographics]]`).
//!
//! The protocol's questions are checked when it is read ([`check_protocol`]); a participant's
//! answers when they are sent ([`check_answers`]), each refusal naming the field and what was
//! expected. The page asks for them before anything else; the server stores them once per
//! session (`intake` table, schema version 4) and does not make `begin` wait for them, so
//! that scripts driving sessions through the API need not answer.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::{Result, StudyError};

/// The longest text answer, in characters.
pub const TEXT_LIMIT: usize = 500;

/// The consent text and its acknowledgement. An empty `text` asks for no consent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Consent {
    /// What the participant reads before anything else (paragraphs split by blank lines).
    pub text: String,
    /// The statement the participant ticks to go on.
    pub acknowledge: String,
}

impl Default for Consent {
    fn default() -> Self {
        Consent {
            text: "This study is about how a robot learns from people's corrections. You will \
                   watch a robot arm's motion on the screen, correct it with the mouse, and \
                   answer a few questions about it. It takes about 20 minutes.\n\nYour answers \
                   are stored under a participant label, never your name. You may stop at any \
                   time without giving a reason: just tell the experimenter. Please ask the \
                   experimenter if anything is unclear."
                .into(),
            acknowledge: "I have read this, my questions have been answered, and I agree to \
                          take part."
                .into(),
        }
    }
}

/// What kind of answer a question takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QuestionKind {
    /// A number, within the question's `min` and `max` if given.
    Number,
    /// One of the question's `choices`.
    Choice,
    /// Free text, up to [`TEXT_LIMIT`] characters.
    Text,
}

/// One demographics question.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Question {
    /// Names the answer in the database and the export (`demographic:ID`): letters, digits
    /// and `_`, 1 to 40.
    pub id: String,
    /// What the participant reads.
    pub label: String,
    /// The kind of answer.
    pub kind: QuestionKind,
    /// The options of a `choice` question (at least two, none repeated); none otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub choices: Vec<String>,
    /// Whether the participant must answer it.
    #[serde(default)]
    pub required: bool,
    /// The smallest number a `number` question accepts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// The largest number a `number` question accepts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
}

/// The paper protocol's questions: age, gender and experience with robots.
pub fn default_demographics() -> Vec<Question> {
    let choice = |id: &str, label: &str, choices: &[&str], required: bool| Question {
        id: id.into(),
        label: label.into(),
        kind: QuestionKind::Choice,
        choices: choices.iter().map(|c| c.to_string()).collect(),
        required,
        min: None,
        max: None,
    };
    vec![
        Question {
            id: "age".into(),
            label: "Your age, in years".into(),
            kind: QuestionKind::Number,
            choices: Vec::new(),
            required: true,
            min: Some(18.0),
            max: Some(120.0),
        },
        choice(
            "gender",
            "Your gender",
            &["woman", "man", "another gender", "prefer not to say"],
            false,
        ),
        choice(
            "robots",
            "How often have you used or programmed a robot?",
            &["never", "a few times", "regularly"],
            true,
        ),
    ]
}

/// Checks the protocol's consent and questions; the message names the field.
pub fn check_protocol(consent: &Consent, questions: &[Question]) -> Result<(), String> {
    if !consent.text.trim().is_empty() && consent.acknowledge.trim().is_empty() {
        return Err(
            "consent.acknowledge is empty, expected the statement the participant ticks to agree"
                .into(),
        );
    }
    for (k, q) in questions.iter().enumerate() {
        let field = format!("demographics[{k}]");
        let id_ok = (1..=40).contains(&q.id.len())
            && q.id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !id_ok {
            return Err(format!(
                "{field}.id is '{}', expected 1 to 40 letters, digits or '_'",
                q.id
            ));
        }
        if questions[..k].iter().any(|p| p.id == q.id) {
            return Err(format!("{field}.id '{}' is used twice", q.id));
        }
        if q.label.trim().is_empty() {
            return Err(format!(
                "{field}.label is empty, expected the question the participant reads"
            ));
        }
        let field = format!("{field} ('{}')", q.id);
        match q.kind {
            QuestionKind::Choice => {
                if q.choices.len() < 2 {
                    return Err(format!(
                        "{field}.choices has {} options, expected at least 2 for a choice",
                        q.choices.len()
                    ));
                }
                for (j, c) in q.choices.iter().enumerate() {
                    if c.trim().is_empty() {
                        return Err(format!("{field}.choices[{j}] is empty"));
                    }
                    if q.choices[..j].contains(c) {
                        return Err(format!("{field}.choices names '{c}' twice"));
                    }
                }
            }
            QuestionKind::Number | QuestionKind::Text if !q.choices.is_empty() => {
                return Err(format!(
                    "{field}.choices is given, but only a question of kind \"choice\" has choices"
                ));
            }
            _ => {}
        }
        if q.kind != QuestionKind::Number && (q.min.is_some() || q.max.is_some()) {
            return Err(format!(
                "{field}: min and max are for a question of kind \"number\" only"
            ));
        }
        for (name, bound) in [("min", q.min), ("max", q.max)] {
            if bound.is_some_and(|b| !b.is_finite()) {
                return Err(format!("{field}.{name} is not a finite number"));
            }
        }
        if let (Some(lo), Some(hi)) = (q.min, q.max)
            && lo > hi
        {
            return Err(format!("{field}: min {lo} is above max {hi}"));
        }
    }
    Ok(())
}

/// `POST /api/sessions/{token}/intake`: the acknowledgement and the answers by question id.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntakeRequest {
    /// The acknowledgement ticked; must be true when the protocol asks for consent.
    #[serde(default)]
    pub consent: bool,
    /// The answers, by question id: a number for `number`, one of the choices for `choice`,
    /// text for `text`. Unanswered optional questions are left out (or null).
    #[serde(default)]
    pub answers: BTreeMap<String, Value>,
}

/// What the page shows before the first part, while the intake is not given.
#[derive(Debug, Clone, Serialize)]
pub struct IntakeView {
    /// The consent text, if the protocol asks for consent.
    pub consent: Option<String>,
    /// The statement to tick.
    pub acknowledge: Option<String>,
    /// The questions, in order.
    pub questions: Vec<Question>,
}

/// Whether the protocol asks for anything before the first part.
pub fn asks(consent: &Consent, questions: &[Question]) -> bool {
    !consent.text.trim().is_empty() || !questions.is_empty()
}

/// Checks `request` against the protocol; the answers to store (a JSON object by id, the
/// unanswered optional ones left out).
pub fn check_answers(
    consent: &Consent,
    questions: &[Question],
    request: &IntakeRequest,
) -> Result<BTreeMap<String, Value>> {
    let bad = |m: String| Err(StudyError::BadRequest(m));
    if !consent.text.trim().is_empty() && !request.consent {
        return bad(format!(
            "consent is {}, expected true: the participant must tick \"{}\"",
            request.consent, consent.acknowledge
        ));
    }
    if let Some(id) = request
        .answers
        .keys()
        .find(|id| !questions.iter().any(|q| &q.id == *id))
    {
        let ids: Vec<&str> = questions.iter().map(|q| q.id.as_str()).collect();
        return bad(format!(
            "answers.{}: no such question, expected one of: {}",
            id.chars().take(40).collect::<String>(),
            ids.join(", ")
        ));
    }
    let mut out = BTreeMap::new();
    for q in questions {
        let field = format!("answers.{} ({})", q.id, q.label);
        let value = match request.answers.get(&q.id) {
            None | Some(Value::Null) => {
                if q.required {
                    return bad(format!("{field} is missing, and the question is required"));
                }
                continue;
            }
            Some(v) => v,
        };
        let stored = match (q.kind, value) {
            (QuestionKind::Number, Value::Number(n)) => {
                let x = n.as_f64().filter(|x| x.is_finite());
                let Some(x) = x else {
                    return bad(format!("{field} is {n}, expected a finite number"));
                };
                if q.min.is_some_and(|lo| x < lo) || q.max.is_some_and(|hi| x > hi) {
                    return bad(format!(
                        "{field} is {x}, expected a number from {} to {}",
                        q.min.map_or("any".into(), |v| v.to_string()),
                        q.max.map_or("any".into(), |v| v.to_string())
                    ));
                }
                value.clone()
            }
            (QuestionKind::Choice, Value::String(s)) if q.choices.contains(s) => value.clone(),
            (QuestionKind::Choice, _) => {
                return bad(format!(
                    "{field} is {}, expected one of: {}",
                    short(value),
                    q.choices.join(", ")
                ));
            }
            (QuestionKind::Text, Value::String(s)) => {
                let s = s.trim();
                if s.chars().count() > TEXT_LIMIT || s.chars().any(char::is_control) {
                    return bad(format!(
                        "{field} has {} characters, expected at most {TEXT_LIMIT} and no control characters",
                        s.chars().count()
                    ));
                }
                if s.is_empty() {
                    if q.required {
                        return bad(format!("{field} is empty, and the question is required"));
                    }
                    continue;
                }
                Value::String(s.to_string())
            }
            (kind, _) => {
                return bad(format!(
                    "{field} is {}, expected {}",
                    short(value),
                    match kind {
                        QuestionKind::Number => "a number",
                        _ => "text",
                    }
                ));
            }
        };
        out.insert(q.id.clone(), stored);
    }
    Ok(out)
}

/// A value as the start of its JSON, for a message.
fn short(value: &Value) -> String {
    value.to_string().chars().take(60).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn request(consent: bool, answers: Value) -> IntakeRequest {
        serde_json::from_value(json!({"consent": consent, "answers": answers})).unwrap()
    }

    #[test]
    fn the_defaults_are_valid() {
        check_protocol(&Consent::default(), &default_demographics()).unwrap();
    }

    #[test]
    fn good_answers_are_kept_and_optional_ones_left_out() {
        let stored = check_answers(
            &Consent::default(),
            &default_demographics(),
            &request(true, json!({"age": 34, "robots": "never", "gender": null})),
        )
        .unwrap();
        assert_eq!(
            serde_json::to_value(&stored).unwrap(),
            json!({"age": 34, "robots": "never"})
        );
    }

    #[test]
    fn bad_answers_name_the_field() {
        let consent = Consent::default();
        let questions = default_demographics();
        let refused = |consent_given: bool, answers: Value| {
            check_answers(&consent, &questions, &request(consent_given, answers))
                .unwrap_err()
                .to_string()
        };
        let good = json!({"age": 34, "robots": "never"});
        assert!(refused(false, good.clone()).starts_with("consent is false"));
        assert!(refused(true, json!({"robots": "never"})).contains("answers.age"));
        assert!(refused(true, json!({"age": 12, "robots": "never"})).contains("from 18 to 120"));
        assert!(refused(true, json!({"age": "34", "robots": "never"})).contains("a number"));
        assert!(refused(true, json!({"age": 34, "robots": "often"})).contains("never, a few"));
        assert!(
            refused(true, json!({"age": 34, "robots": "never", "shoe": 1}))
                .contains("answers.shoe: no such question")
        );
    }

    #[test]
    fn bad_questions_name_the_field() {
        let consent = Consent::default();
        let mut q = default_demographics();
        q[1].choices.truncate(1);
        assert!(
            check_protocol(&consent, &q)
                .unwrap_err()
                .starts_with("demographics[1] ('gender').choices has 1 options")
        );
        let mut q = default_demographics();
        q[2].id = "age".into();
        assert_eq!(
            check_protocol(&consent, &q).unwrap_err(),
            "demographics[2].id 'age' is used twice"
        );
        let mut q = default_demographics();
        q[0].min = Some(200.0);
        assert!(
            check_protocol(&consent, &q)
                .unwrap_err()
                .contains("min 200 is above max 120")
        );
        let no_ack = Consent {
            acknowledge: " ".into(),
            ..Consent::default()
        };
        assert!(
            check_protocol(&no_ack, &[])
                .unwrap_err()
                .starts_with("consent.acknowledge is empty")
        );
    }
}
