//! Questionnaires: pages of items read from a TOML file (the study file's
//! `questionnaire`, else the paper's, shipped in
//! `assets/questionnaires/paper.toml`), validation of one participant's
//! answers against them, and their CSV cells.
//!
//! ```
//! let q = study::questionnaire::Questionnaire::paper();
//! assert_eq!(q.columns()[0], "attention_check");
//! let answers = study::questionnaire::example_answers(4, 2);
//! assert!(q.validate(&answers).is_ok());
//! ```

mod parse;

use std::collections::BTreeMap;

use serde_json::Value;

pub use parse::{
    CHECK_COLUMNS, KINDS, LANGUAGE_COLUMN, MAX_TEXT_CHARS, SESSION_COLUMNS_AFTER, SESSION_COLUMNS_BEFORE,
    SOUND_COLUMNS, is_reserved_column, parse_questionnaire,
};

/// The paper's questionnaire file, as shipped.
pub const PAPER_TOML: &str = include_str!("../../../../assets/questionnaires/paper.toml");
/// The paper's questionnaire in German (the same shape as [`PAPER_TOML`]).
pub const PAPER_DE_TOML: &str = include_str!("../../../../assets/questionnaires/paper.de.toml");

/// A questionnaire: its pages, in order, and the order of its columns.
#[derive(Clone, Debug, PartialEq)]
pub struct Questionnaire {
    /// Every page on one form (each page a heading), instead of one page at a time.
    pub one_page: bool,
    /// The pages.
    pub pages: Vec<Page>,
    /// The items' ids in the export's order.
    columns: Vec<String>,
    /// The file it was read from (exported beside the answers).
    pub source: String,
    /// `[comprehension]`: the check before the game, if the file has one.
    pub comprehension: Option<crate::comprehension::Comprehension>,
}

/// A page of items.
#[derive(Clone, Debug, PartialEq)]
pub struct Page {
    /// Its heading.
    pub title: String,
    /// A sentence under the heading.
    pub intro: Option<String>,
    /// Its items, in order.
    pub items: Vec<Item>,
}

/// One question.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    /// Its id, the CSV column.
    pub id: String,
    /// The question (a scale's pole words name it when there is none).
    pub prompt: Option<String>,
    /// Whether an answer is required.
    pub required: bool,
    /// What kind of answer it takes.
    pub kind: Kind,
    /// How the answer is checked, if it is a check.
    pub check: Option<Check>,
}

/// The style of a rating scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScaleStyle {
    /// Two opposite words at the ends (Godspeed).
    SemanticDifferential,
    /// A statement, agreement from one end to the other.
    Likert,
}

/// What kind of answer an item takes.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// A rating from 1 to `points`.
    Scale {
        /// Semantic differential or Likert.
        style: ScaleStyle,
        /// Number of points (2 to 11).
        points: u8,
        /// The word at 1.
        low: String,
        /// The word at `points`.
        high: String,
        /// The label of the middle point (odd `points` only).
        midpoint: Option<String>,
    },
    /// One of the options.
    Single {
        /// The options.
        options: Vec<Choice>,
    },
    /// Some of the options.
    Multiple {
        /// The options.
        options: Vec<Choice>,
        /// At least this many chosen (when answered).
        min: u32,
        /// At most this many chosen.
        max: u32,
    },
    /// A whole number in a range.
    Number {
        /// The smallest allowed.
        min: i64,
        /// The largest allowed.
        max: i64,
    },
    /// Free text.
    Text {
        /// The longest answer, in characters.
        max_chars: u32,
        /// Lines of the input box (1: a single line).
        lines: u32,
    },
}

/// An option's value: a whole number or a word (the answer's JSON type).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ChoiceValue {
    /// A whole number.
    Int(i64),
    /// A word.
    Text(String),
}

impl ChoiceValue {
    /// As the form's value attribute and a CSV cell.
    pub fn cell(&self) -> String {
        match self {
            ChoiceValue::Int(i) => i.to_string(),
            ChoiceValue::Text(t) => t.clone(),
        }
    }

    /// As JSON: a number or a string.
    pub fn json(&self) -> Value {
        match self {
            ChoiceValue::Int(i) => Value::from(*i),
            ChoiceValue::Text(t) => Value::from(t.clone()),
        }
    }

    fn matches(&self, v: &Value) -> bool {
        match self {
            ChoiceValue::Int(i) => v.as_i64() == Some(*i) && !v.is_f64(),
            ChoiceValue::Text(t) => v.as_str() == Some(t),
        }
    }
}

/// One option of a choice item.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Choice {
    /// What is stored.
    pub value: ChoiceValue,
    /// What the participant reads.
    pub label: String,
}

/// How an item's answer is checked; its column then holds `True` or `False`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Check {
    /// The answer is the session's length in whole minutes (the paper's
    /// recall check); the answer itself goes to `attention_minutes`.
    SessionMinutes,
    /// An instructed response: the answer must be this value.
    Expect(ChoiceValue),
}

/// A validated answer.
#[derive(Clone, Debug, PartialEq)]
pub enum Answer {
    /// An integer answer.
    Int(i64),
    /// A choice or free text.
    Text(String),
    /// The options chosen of a multiple-choice item, in the options' order.
    List(Vec<ChoiceValue>),
}

impl Answer {
    /// As a CSV cell (a multiple choice's values joined with `;`).
    pub fn cell(&self) -> String {
        match self {
            Answer::Int(i) => i.to_string(),
            Answer::Text(t) => t.clone(),
            Answer::List(l) => l.iter().map(ChoiceValue::cell).collect::<Vec<_>>().join(";"),
        }
    }

    /// As JSON.
    pub fn json(&self) -> Value {
        match self {
            Answer::Int(i) => Value::from(*i),
            Answer::Text(t) => Value::from(t.clone()),
            Answer::List(l) => Value::Array(l.iter().map(ChoiceValue::json).collect()),
        }
    }
}

pub use crate::answer::AnswerError;

fn refuse(field: &str, message: String) -> AnswerError {
    AnswerError { field: field.into(), message }
}

fn int_in(field: &str, v: &Value, lo: i64, hi: i64) -> Result<Answer, AnswerError> {
    match v.as_i64() {
        Some(i) if (lo..=hi).contains(&i) && !v.is_f64() => Ok(Answer::Int(i)),
        _ => Err(refuse(field, format!("expected a whole number from {lo} to {hi}, got {v}"))),
    }
}

fn one_of(field: &str, v: &Value, options: &[Choice]) -> Result<ChoiceValue, AnswerError> {
    match options.iter().find(|c| c.value.matches(v)) {
        Some(c) => Ok(c.value.clone()),
        None => {
            let all: Vec<String> = options.iter().map(|c| c.value.cell()).collect();
            Err(refuse(field, format!("expected one of {}, got {v}", all.join(", "))))
        }
    }
}

impl Item {
    /// Validate this item's answer.
    pub fn validate(&self, v: &Value) -> Result<Answer, AnswerError> {
        let id = self.id.as_str();
        match &self.kind {
            Kind::Scale { points, .. } => int_in(id, v, 1, *points as i64),
            Kind::Number { min, max } => int_in(id, v, *min, *max),
            Kind::Single { options } => Ok(match one_of(id, v, options)? {
                ChoiceValue::Int(i) => Answer::Int(i),
                ChoiceValue::Text(t) => Answer::Text(t),
            }),
            Kind::Multiple { options, min, max } => {
                let Some(list) = v.as_array() else {
                    return Err(refuse(id, format!("expected a list of options, got {v}")));
                };
                let mut chosen = vec![false; options.len()];
                for x in list {
                    let c = one_of(id, x, options)?;
                    let at = options.iter().position(|o| o.value == c).expect("found above");
                    if chosen[at] {
                        return Err(refuse(id, format!("{x} is chosen twice")));
                    }
                    chosen[at] = true;
                }
                let n = list.len() as u32;
                if n < *min || n > *max {
                    return Err(refuse(id, format!("choose from {min} to {max} options, not {n}")));
                }
                Ok(Answer::List(options.iter().zip(&chosen).filter(|x| *x.1).map(|x| x.0.value.clone()).collect()))
            }
            Kind::Text { max_chars, .. } => match v.as_str() {
                Some(s) if s.chars().count() <= *max_chars as usize => Ok(Answer::Text(s.to_string())),
                Some(_) => Err(refuse(id, format!("longer than {max_chars} characters"))),
                None => Err(refuse(id, format!("expected text, got {v}"))),
            },
        }
    }

    /// Whether a stored answer passes the item's check (`minutes`: the
    /// session's length), or `None` when the item is no check.
    pub fn passes(&self, v: &Value, minutes: u32) -> Option<bool> {
        match self.check.as_ref()? {
            Check::SessionMinutes => Some(v.as_u64() == Some(minutes as u64)),
            Check::Expect(want) => Some(want.matches(v)),
        }
    }
}

/// The same kind of answer: the same points, option values (labels may
/// differ), ranges and lengths.
fn same_kind(a: &Kind, b: &Kind) -> bool {
    let values = |o: &[Choice]| o.iter().map(|c| c.value.clone()).collect::<Vec<_>>();
    match (a, b) {
        (
            Kind::Scale { style: s1, points: p1, midpoint: m1, .. },
            Kind::Scale { style: s2, points: p2, midpoint: m2, .. },
        ) => s1 == s2 && p1 == p2 && m1.is_some() == m2.is_some(),
        (Kind::Single { options: o1 }, Kind::Single { options: o2 }) => values(o1) == values(o2),
        (Kind::Multiple { options: o1, min: a1, max: b1 }, Kind::Multiple { options: o2, min: a2, max: b2 }) => {
            values(o1) == values(o2) && a1 == a2 && b1 == b2
        }
        (Kind::Number { .. }, Kind::Number { .. }) | (Kind::Text { .. }, Kind::Text { .. }) => a == b,
        _ => false,
    }
}

impl Questionnaire {
    /// The paper's questionnaire (the default).
    pub fn paper() -> Questionnaire {
        static PAPER: std::sync::OnceLock<Questionnaire> = std::sync::OnceLock::new();
        PAPER.get_or_init(|| parse_questionnaire(PAPER_TOML).expect("the shipped questionnaire parses")).clone()
    }

    /// The paper's questionnaire in `language`.
    pub fn paper_in(language: kitchen::words::Language) -> Questionnaire {
        use kitchen::words::Language;
        static DE: std::sync::OnceLock<Questionnaire> = std::sync::OnceLock::new();
        match language {
            Language::English => Questionnaire::paper(),
            Language::German => DE
                .get_or_init(|| parse_questionnaire(PAPER_DE_TOML).expect("the shipped German questionnaire parses"))
                .clone(),
        }
    }

    /// Whether `other` asks the same as this in other words: the same
    /// pages, item ids, kinds, points, option values, ranges, required
    /// items, checks and columns, and the same comprehension questions with
    /// their answers (so answers to either validate and export alike).
    /// `Err` names the first difference.
    pub fn same_shape(&self, other: &Questionnaire) -> Result<(), String> {
        if self.one_page != other.one_page {
            return Err("`one_page` differs".into());
        }
        if self.pages.len() != other.pages.len() {
            return Err(format!("it has {} pages, not {}", other.pages.len(), self.pages.len()));
        }
        for (i, (a, b)) in self.pages.iter().zip(&other.pages).enumerate() {
            let ids = |p: &Page| p.items.iter().map(|i| i.id.clone()).collect::<Vec<_>>();
            if ids(a) != ids(b) {
                return Err(format!("page {} has the items {:?}, not {:?}", i + 1, ids(b), ids(a)));
            }
            for (x, y) in a.items.iter().zip(&b.items) {
                if x.required != y.required || x.check != y.check || !same_kind(&x.kind, &y.kind) {
                    return Err(format!("item `{}` differs in kind, points, values, range, `required` or check", x.id));
                }
            }
        }
        if self.columns != other.columns {
            return Err("`columns` differs".into());
        }
        let questions = |q: &Questionnaire| {
            q.comprehension.as_ref().map(|c| {
                let qs: Vec<_> = c
                    .questions
                    .iter()
                    .map(|q| (q.id.clone(), q.options.len(), q.answer, q.conditions.clone()))
                    .collect();
                (c.tries, c.generated, qs)
            })
        };
        if questions(self) != questions(other) {
            return Err("the comprehension check differs in tries, questions, their options or answers".into());
        }
        Ok(())
    }

    /// Every item, page by page.
    pub fn items(&self) -> impl Iterator<Item = &Item> {
        self.pages.iter().flat_map(|p| p.items.iter())
    }

    /// The item with id `id`.
    pub fn item(&self, id: &str) -> Option<&Item> {
        self.items().find(|i| i.id == id)
    }

    /// The items' ids in the export's order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The item whose answer is the session's length (its answer is also
    /// exported as `attention_minutes`), if any.
    pub fn minutes_item(&self) -> Option<&Item> {
        self.items().find(|i| i.check == Some(Check::SessionMinutes))
    }

    /// Validate answers: each answer must belong to an item and be allowed
    /// by it; every required item must be answered.
    pub fn validate(&self, answers: &serde_json::Map<String, Value>) -> Result<BTreeMap<String, Answer>, AnswerError> {
        let mut out = BTreeMap::new();
        for (k, v) in answers {
            let Some(item) = self.item(k) else {
                return Err(refuse(k, format!("unknown field; the questionnaire has {}", self.columns.join(", "))));
            };
            out.insert(k.clone(), item.validate(v)?);
        }
        for c in &self.columns {
            let item = self.item(c).expect("every column is an item");
            if item.required && !out.contains_key(c) {
                return Err(refuse(c, "missing (required)".into()));
            }
        }
        Ok(out)
    }

    /// A complete, valid set of answers for any questionnaire: `rating` on
    /// every scale (clamped to it), `minutes` for the session-length check,
    /// the expected answer of instructed items, the first options and the
    /// middle of a number's range, a word of text.
    pub fn example_answers(&self, rating: i64, minutes: i64) -> serde_json::Map<String, Value> {
        let mut a = serde_json::Map::new();
        for item in self.items() {
            let v: Value = match (&item.check, &item.kind) {
                (Some(Check::Expect(want)), _) => want.json(),
                (Some(Check::SessionMinutes), Kind::Number { min, max }) => minutes.clamp(*min, *max).into(),
                (Some(Check::SessionMinutes), Kind::Single { options }) => {
                    options.iter().find(|c| c.value == ChoiceValue::Int(minutes)).unwrap_or(&options[0]).value.json()
                }
                (_, Kind::Scale { points, .. }) => rating.clamp(1, *points as i64).into(),
                (_, Kind::Number { min, max }) => (min + (max - min) / 2).into(),
                (_, Kind::Single { options }) => options[0].value.json(),
                (_, Kind::Multiple { options, min, .. }) => {
                    Value::Array(options.iter().take((*min).max(1) as usize).map(|c| c.value.json()).collect())
                }
                (_, Kind::Text { .. }) => "ok".into(),
            };
            a.insert(item.id.clone(), v);
        }
        a
    }
}

/// A complete, valid set of answers to the paper's questionnaire (every
/// item `item`, the attention check `minutes`, fixed demographics): for
/// simulated participants, load generation and tests.
pub fn example_answers(item: i64, minutes: i64) -> serde_json::Map<String, Value> {
    let mut a = serde_json::Map::new();
    for i in Questionnaire::paper().items() {
        if let Kind::Scale { .. } = i.kind {
            a.insert(i.id.clone(), item.clamp(1, 5).into());
        }
    }
    a.insert("attention_check".into(), minutes.clamp(1, 3).into());
    a.insert("Age".into(), 30.into());
    a.insert("Gender".into(), "PreferNotToSay".into());
    a.insert("Fluency".into(), "Fluent".into());
    a.insert("VideoGameHabit".into(), "Weekly".into());
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_german_paper_questionnaire_has_the_shape_of_the_english_one() {
        let (en, de) = (Questionnaire::paper(), Questionnaire::paper_in(kitchen::words::Language::German));
        assert_eq!(en.same_shape(&de), Ok(()));
        assert_ne!(en.pages[0].title, de.pages[0].title, "in other words");
        let answers = example_answers(4, 2);
        assert_eq!(en.validate(&answers).unwrap(), de.validate(&answers).unwrap(), "the same answers, the same cells");
        // A changed value, a changed item, a missing page: each named.
        let mut other = de.clone();
        if let Kind::Single { options } = &mut other.pages[1].items[2].kind {
            options[0].value = ChoiceValue::Text("F".into());
        }
        assert!(en.same_shape(&other).unwrap_err().contains("item `Gender`"), "{:?}", en.same_shape(&other));
        let mut other = de.clone();
        other.pages[1].items.pop();
        assert!(en.same_shape(&other).unwrap_err().contains("page 2 has the items"));
        let mut other = de.clone();
        other.pages.pop();
        assert!(en.same_shape(&other).unwrap_err().contains("1 pages, not 2"));
    }

    fn full() -> serde_json::Map<String, Value> {
        example_answers(3, 2)
    }

    fn validate(m: &serde_json::Map<String, Value>) -> Result<BTreeMap<String, Answer>, AnswerError> {
        Questionnaire::paper().validate(m)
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
        let cases: [(&str, Value); 10] = [
            ("AgitatedCalm", 0.into()),
            ("AgitatedCalm", 6.into()),
            ("AgitatedCalm", 2.5.into()),
            ("AgitatedCalm", "3".into()),
            ("attention_check", 4.into()),
            ("attention_check", "2".into()),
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
        let mut m = full();
        m.insert("comments".into(), "x".repeat(10_001).into());
        assert_eq!(validate(&m).unwrap_err().message, "longer than 10000 characters");
    }

    /// The paper's file is the questionnaire the server compiled in before
    /// questionnaires were files: its messages, its columns in the export's
    /// order, its allowed values.
    #[test]
    fn the_paper_questionnaire_keeps_the_compiled_in_one() {
        let q = Questionnaire::paper();
        let columns = [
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
        assert_eq!(q.columns(), columns);
        assert!(q.one_page);
        let e = validate(&[("AgitatedCalm".to_string(), Value::from(7))].into_iter().collect()).unwrap_err();
        assert_eq!(e.to_string(), "`AgitatedCalm`: expected a whole number from 1 to 5, got 7");
        let e = validate(&[("Gender".to_string(), Value::from("x"))].into_iter().collect()).unwrap_err();
        assert_eq!(e.to_string(), "`Gender`: expected one of Female, Male, NonBinary, PreferNotToSay, got \"x\"");
        assert_eq!(q.minutes_item().map(|i| i.id.as_str()), Some("attention_check"));
        let only_comments_optional: Vec<&str> = q.items().filter(|i| !i.required).map(|i| i.id.as_str()).collect();
        assert_eq!(only_comments_optional, ["comments"]);
        assert_eq!(q.item("attention_check").unwrap().passes(&Value::from(2), 2), Some(true));
        assert_eq!(q.item("attention_check").unwrap().passes(&Value::from(3), 2), Some(false));
        assert_eq!(q.item("Age").unwrap().passes(&Value::from(3), 2), None);
        // The generic example answers pass too.
        assert!(q.validate(&q.example_answers(2, 2)).is_ok());
    }
}
