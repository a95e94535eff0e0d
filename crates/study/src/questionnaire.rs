//! The paper's post-game questionnaire: its columns (named as in the
//! original study's data), their allowed values, and validation of one
//! participant's answers.

use std::collections::BTreeMap;

use serde_json::Value;

/// A semantic-differential item: CSV column and its two pole words (1 and 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Item {
    /// Column name, e.g. `IncompetentCompetent`.
    pub column: &'static str,
    /// The word at 1.
    pub low: &'static str,
    /// The word at 5.
    pub high: &'static str,
}

/// The eleven items, in the order the page shows them (Godspeed IV, V, then hindrance).
pub const ITEMS: [Item; 11] = [
    Item { column: "IncompetentCompetent", low: "Incompetent", high: "Competent" },
    Item { column: "IgnorantKnowledgeable", low: "Ignorant", high: "Knowledgeable" },
    Item { column: "IrresponsibleResponsible", low: "Irresponsible", high: "Responsible" },
    Item { column: "UnintelligentIntelligent", low: "Unintelligent", high: "Intelligent" },
    Item { column: "FoolishSensible", low: "Foolish", high: "Sensible" },
    Item { column: "AnxiousRelaxed", low: "Anxious", high: "Relaxed" },
    Item { column: "AgitatedCalm", low: "Agitated", high: "Calm" },
    Item { column: "QuiescentSurprised", low: "Quiescent", high: "Surprised" },
    Item { column: "UnpredictablePredictable", low: "Unpredictable", high: "Predictable" },
    Item { column: "IncompliantCompliant", low: "Incompliant", high: "Compliant" },
    Item { column: "UnrestrictiveRestrictive", low: "Unrestrictive", high: "Restrictive" },
];

/// Gender answers.
pub const GENDERS: [&str; 4] = ["Female", "Male", "NonBinary", "PreferNotToSay"];
/// Language fluency answers.
pub const FLUENCY: [&str; 4] = ["Native", "Native-Like", "Fluent", "Basic"];
/// Video-game habit answers.
pub const VIDEO_GAME_HABIT: [&str; 4] = ["Daily", "Weekly", "Monthly", "Never"];
/// The longest free-text comment, in characters.
pub const MAX_COMMENT_CHARS: usize = 10_000;

/// Every column of the questionnaire, in the export's order (the original's, then `comments`).
pub const COLUMNS: [&str; 17] = [
    "attention_check",
    "AgitatedCalm",
    "AnxiousRelaxed",
    "FoolishSensible",
    "IgnorantKnowledgeable",
    "IncompetentCompetent",
    "IncompliantCompliant",
    "IrresponsibleResponsible",
    "UnpredictablePredictable",
    "QuiescentSurprised",
    "UnrestrictiveRestrictive",
    "UnintelligentIntelligent",
    "Age",
    "Gender",
    "Fluency",
    "VideoGameHabit",
    "comments",
];

/// A validated answer.
#[derive(Clone, Debug, PartialEq)]
pub enum Answer {
    /// An integer answer.
    Int(i64),
    /// A choice or free text.
    Text(String),
}

impl Answer {
    /// As a CSV cell.
    pub fn cell(&self) -> String {
        match self {
            Answer::Int(i) => i.to_string(),
            Answer::Text(t) => t.clone(),
        }
    }

    /// As JSON.
    pub fn json(&self) -> Value {
        match self {
            Answer::Int(i) => Value::from(*i),
            Answer::Text(t) => Value::from(t.clone()),
        }
    }
}

/// Why answers are refused: the field and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{field}`: {message}")]
pub struct AnswerError {
    /// The field (column) at fault.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

fn int_in(field: &str, v: &Value, lo: i64, hi: i64) -> Result<Answer, AnswerError> {
    match v.as_i64() {
        Some(i) if (lo..=hi).contains(&i) && !v.is_f64() => Ok(Answer::Int(i)),
        _ => Err(AnswerError {
            field: field.into(),
            message: format!("expected a whole number from {lo} to {hi}, got {v}"),
        }),
    }
}

fn choice(field: &str, v: &Value, allowed: &[&str]) -> Result<Answer, AnswerError> {
    match v.as_str() {
        Some(s) if allowed.contains(&s) => Ok(Answer::Text(s.to_string())),
        _ => Err(AnswerError {
            field: field.into(),
            message: format!("expected one of {}, got {v}", allowed.join(", ")),
        }),
    }
}

/// A complete, valid set of answers (every item `item`, the attention check
/// `minutes`, and fixed demographics): for simulated participants, load
/// generation and tests.
pub fn example_answers(item: i64, minutes: i64) -> serde_json::Map<String, Value> {
    let mut a = serde_json::Map::new();
    for i in ITEMS {
        a.insert(i.column.into(), item.clamp(1, 5).into());
    }
    a.insert("attention_check".into(), minutes.clamp(1, 3).into());
    a.insert("Age".into(), 30.into());
    a.insert("Gender".into(), GENDERS[3].into());
    a.insert("Fluency".into(), FLUENCY[2].into());
    a.insert("VideoGameHabit".into(), VIDEO_GAME_HABIT[1].into());
    a
}

/// Validate answers: every item, the attention check and the demographics
/// are required; `comments` is optional free text (stored verbatim). Unknown
/// fields are refused.
pub fn validate(answers: &serde_json::Map<String, Value>) -> Result<BTreeMap<String, Answer>, AnswerError> {
    let mut out = BTreeMap::new();
    for (k, v) in answers {
        let a = if let Some(item) = ITEMS.iter().find(|i| i.column == k) {
            int_in(item.column, v, 1, 5)?
        } else {
            match k.as_str() {
                "attention_check" => int_in(k, v, 1, 3)?,
                "Age" => int_in(k, v, 18, 99)?,
                "Gender" => choice(k, v, &GENDERS)?,
                "Fluency" => choice(k, v, &FLUENCY)?,
                "VideoGameHabit" => choice(k, v, &VIDEO_GAME_HABIT)?,
                "comments" => match v.as_str() {
                    Some(s) if s.chars().count() <= MAX_COMMENT_CHARS => Answer::Text(s.to_string()),
                    Some(_) => {
                        return Err(AnswerError {
                            field: k.clone(),
                            message: format!("longer than {MAX_COMMENT_CHARS} characters"),
                        });
                    }
                    None => return Err(AnswerError { field: k.clone(), message: format!("expected text, got {v}") }),
                },
                _ => {
                    return Err(AnswerError {
                        field: k.clone(),
                        message: format!("unknown field; the questionnaire has {}", COLUMNS.join(", ")),
                    });
                }
            }
        };
        out.insert(k.clone(), a);
    }
    for c in COLUMNS {
        if c != "comments" && !out.contains_key(c) {
            return Err(AnswerError { field: c.into(), message: "missing (required)".into() });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn full() -> serde_json::Map<String, Value> {
        example_answers(3, 2)
    }

    #[test]
    fn complete_answers_pass() {
        let a = validate(&full()).unwrap();
        assert_eq!(a.len(), 16);
        let mut m = full();
        m.insert("comments".into(), "'); DROP TABLE sessions;-- <b>hi</b>".into());
        assert_eq!(validate(&m).unwrap()["comments"].cell(), "'); DROP TABLE sessions;-- <b>hi</b>");
    }

    #[test]
    fn each_bad_answer_names_its_field() {
        let cases: [(&str, Value); 9] = [
            ("AgitatedCalm", 0.into()),
            ("AgitatedCalm", 6.into()),
            ("AgitatedCalm", 2.5.into()),
            ("AgitatedCalm", "3".into()),
            ("attention_check", 4.into()),
            ("Age", 17.into()),
            ("Gender", "female".into()),
            ("Fluency", Value::Null),
            ("bogus", 1.into()),
        ];
        for (field, v) in cases {
            let mut m = full();
            m.insert(field.into(), v.clone());
            let e = validate(&m).unwrap_err();
            assert_eq!(e.field, field, "{v}");
        }
        let mut m = full();
        m.remove("VideoGameHabit");
        assert_eq!(validate(&m).unwrap_err().field, "VideoGameHabit");
    }
}
