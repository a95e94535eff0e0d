//! Questionnaire files (TOML): pages of items, each checked against its
//! kind's keys; errors carry a byte span and render as `FILE:LINE:COL`.

use std::collections::HashMap;
use std::ops::Range;

use layout::ScenarioError;
use serde::Deserialize;
use toml::Spanned;

use super::{Check, Choice, ChoiceValue, Item, Kind, Page, Questionnaire, ScaleStyle};

/// The columns of `sessions.csv` before the questionnaire's (the original
/// study's session columns).
pub const SESSION_COLUMNS_BEFORE: [&str; 6] =
    ["participant_id", "adviser_mode", "steps_taken", "safety_violated", "human_burgers", "robot_burgers"];

/// The columns of `sessions.csv` after the questionnaire's.
pub const SESSION_COLUMNS_AFTER: [&str; 19] = [
    "attention_minutes",
    "condition",
    "status",
    "seed",
    "session",
    "study_id",
    "session_id",
    "started",
    "finished",
    "WorkTimeInSeconds",
    "stored_lines",
    "collisions",
    "advice_shown",
    "advice_followed",
    "duration_ms",
    "pauses",
    "paused_ms",
    "user_agent",
    "pilot",
];

/// The columns of `sessions.csv` after those, when the questionnaire has a
/// comprehension check: tries made, passed (`True`, `False`, empty while
/// trying), questions right at the first try.
pub const CHECK_COLUMNS: [&str; 3] = ["check_tries", "check_passed", "check_first_right"];

/// The columns of `sessions.csv` after those, when the study has a sound
/// check (a `sound` condition): tries made, heard (`True`, `False`, empty
/// while trying or for another condition), the page's audio state at the
/// last try (`running`, or why audio could not start).
pub const SOUND_COLUMNS: [&str; 3] = ["sound_tries", "sound_heard", "sound_audio"];

/// The column of `sessions.csv` after those, when the study runs in a
/// language other than English: the participant's language's code.
pub const LANGUAGE_COLUMN: &str = "language";

/// Whether `id` is one of `sessions.csv`'s own columns, which no item may take.
pub fn is_reserved_column(id: &str) -> bool {
    SESSION_COLUMNS_BEFORE.contains(&id)
        || SESSION_COLUMNS_AFTER.contains(&id)
        || CHECK_COLUMNS.contains(&id)
        || SOUND_COLUMNS.contains(&id)
        || id == LANGUAGE_COLUMN
}

/// The item kinds a file may name.
pub const KINDS: [&str; 7] =
    ["semantic-differential", "likert", "instructed", "single-choice", "multiple-choice", "number", "text"];

/// The longest free text an item may allow, in characters.
pub const MAX_TEXT_CHARS: u32 = 10_000;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawQuestionnaire {
    one_page: Option<bool>,
    columns: Option<Spanned<Vec<Spanned<String>>>>,
    pages: Spanned<Vec<Spanned<RawPage>>>,
    comprehension: Option<Spanned<crate::comprehension::RawComprehension>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPage {
    title: Spanned<String>,
    intro: Option<Spanned<String>>,
    items: Option<Spanned<Vec<Spanned<RawItem>>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawItem {
    id: Spanned<String>,
    kind: Spanned<String>,
    prompt: Option<Spanned<String>>,
    required: Option<Spanned<bool>>,
    points: Option<Spanned<i64>>,
    low: Option<Spanned<String>>,
    high: Option<Spanned<String>>,
    midpoint: Option<Spanned<String>>,
    options: Option<Spanned<Vec<Spanned<RawChoice>>>>,
    min: Option<Spanned<i64>>,
    max: Option<Spanned<i64>>,
    max_chars: Option<Spanned<i64>>,
    lines: Option<Spanned<i64>>,
    check: Option<Spanned<String>>,
    expect: Option<Spanned<RawValue>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawChoice {
    value: Spanned<RawValue>,
    label: Spanned<String>,
}

#[derive(Deserialize, Clone)]
#[serde(untagged)]
enum RawValue {
    Int(i64),
    Text(String),
}

impl RawValue {
    fn value(&self) -> ChoiceValue {
        match self {
            RawValue::Int(i) => ChoiceValue::Int(*i),
            RawValue::Text(t) => ChoiceValue::Text(t.clone()),
        }
    }
}

fn at(span: Range<usize>, message: impl Into<String>) -> ScenarioError {
    ScenarioError::at(span, message)
}

fn id_ok(s: &str) -> bool {
    !s.is_empty() && s.len() <= 64 && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// Parse a questionnaire file.
pub fn parse_questionnaire(src: &str) -> Result<Questionnaire, ScenarioError> {
    let raw: RawQuestionnaire = toml::from_str(src).map_err(|e| match e.span() {
        Some(span) => ScenarioError::at(span, e.message().to_string()),
        None => ScenarioError::whole(e.message().to_string()),
    })?;
    if raw.pages.get_ref().is_empty() {
        return Err(at(raw.pages.span(), "`pages` needs at least one page"));
    }
    let mut pages = Vec::new();
    let mut first_seen: HashMap<String, usize> = HashMap::new();
    for (p, page) in raw.pages.get_ref().iter().enumerate() {
        let rp = page.get_ref();
        if rp.title.get_ref().trim().is_empty() {
            return Err(at(rp.title.span(), "a page's `title` is empty"));
        }
        let Some(raw_items) = rp.items.as_ref().filter(|i| !i.get_ref().is_empty()) else {
            return Err(at(page.span(), format!("page {} has no items", p + 1)));
        };
        let mut items = Vec::new();
        for raw_item in raw_items.get_ref() {
            let item = item_of(raw_item)?;
            if let Some(first) = first_seen.get(&item.id) {
                return Err(at(
                    raw_item.get_ref().id.span(),
                    format!("item id `{}` is used twice (first on page {})", item.id, first + 1),
                ));
            }
            first_seen.insert(item.id.clone(), p);
            items.push(item);
        }
        pages.push(Page {
            title: rp.title.get_ref().clone(),
            intro: rp.intro.as_ref().map(|i| i.get_ref().clone()),
            items,
        });
    }
    let in_order: Vec<String> = pages.iter().flat_map(|p| p.items.iter().map(|i| i.id.clone())).collect();
    let columns = match &raw.columns {
        None => in_order,
        Some(cols) => {
            let mut seen: Vec<String> = Vec::new();
            for c in cols.get_ref() {
                if !first_seen.contains_key(c.get_ref()) {
                    return Err(at(c.span(), format!("`columns` names `{}`, which is no item", c.get_ref())));
                }
                if seen.contains(c.get_ref()) {
                    return Err(at(c.span(), format!("`columns` names `{}` twice", c.get_ref())));
                }
                seen.push(c.get_ref().clone());
            }
            if let Some(missing) = in_order.iter().find(|i| !seen.contains(i)) {
                return Err(at(cols.span(), format!("`columns` misses the item `{missing}` (list every item once)")));
            }
            seen
        }
    };
    let minutes_items = pages.iter().flat_map(|p| &p.items).filter(|i| i.check == Some(Check::SessionMinutes)).count();
    if minutes_items > 1 {
        return Err(ScenarioError::whole("only one item may have `check = \"session-minutes\"`"));
    }
    let comprehension =
        raw.comprehension.as_ref().map(|c| crate::comprehension::comprehension_of(c, &columns)).transpose()?;
    Ok(Questionnaire {
        one_page: raw.one_page.unwrap_or(false),
        pages,
        columns,
        source: src.to_string(),
        comprehension,
    })
}

/// One item: its kind's keys present, the others absent.
fn item_of(raw: &Spanned<RawItem>) -> Result<Item, ScenarioError> {
    let span = raw.span();
    let r = raw.get_ref();
    let id = r.id.get_ref().clone();
    if !id_ok(&id) {
        return Err(at(r.id.span(), "an item's `id` must be 1 to 64 letters, digits, '-' or '_' (it is a CSV column)"));
    }
    if is_reserved_column(&id) {
        return Err(at(r.id.span(), format!("`{id}` is a column of sessions.csv already; choose another id")));
    }
    let kind_name = r.kind.get_ref().as_str();
    if !KINDS.contains(&kind_name) {
        return Err(at(r.kind.span(), format!("unknown item kind `{kind_name}`; the kinds are {}", KINDS.join(", "))));
    }
    // Which optional keys this kind takes.
    let allowed: &[&str] = match kind_name {
        "semantic-differential" => &["points", "low", "high", "midpoint"],
        "likert" => &["points", "low", "high", "midpoint"],
        "instructed" => &["points", "low", "high", "midpoint", "expect"],
        "single-choice" => &["options", "check"],
        "multiple-choice" => &["options", "min", "max"],
        "number" => &["min", "max", "check"],
        _ => &["max_chars", "lines"],
    };
    let present: [(&str, Option<Range<usize>>); 11] = [
        ("points", r.points.as_ref().map(Spanned::span)),
        ("low", r.low.as_ref().map(Spanned::span)),
        ("high", r.high.as_ref().map(Spanned::span)),
        ("midpoint", r.midpoint.as_ref().map(Spanned::span)),
        ("options", r.options.as_ref().map(Spanned::span)),
        ("min", r.min.as_ref().map(Spanned::span)),
        ("max", r.max.as_ref().map(Spanned::span)),
        ("max_chars", r.max_chars.as_ref().map(Spanned::span)),
        ("lines", r.lines.as_ref().map(Spanned::span)),
        ("check", r.check.as_ref().map(Spanned::span)),
        ("expect", r.expect.as_ref().map(Spanned::span)),
    ];
    for (key, s) in present {
        if let Some(s) = s
            && !allowed.contains(&key)
        {
            return Err(at(s, format!("`{key}` is not a key of a {kind_name} item (it takes {})", allowed.join(", "))));
        }
    }
    let prompt = r.prompt.as_ref().map(|p| p.get_ref().clone());
    if let Some(p) = &r.prompt
        && p.get_ref().trim().is_empty()
    {
        return Err(at(p.span(), "`prompt` is empty"));
    }
    let mut check = None;
    let kind = match kind_name {
        "semantic-differential" | "likert" | "instructed" => {
            let (kind, expect) = scale_of(r, span.clone(), &id, kind_name, prompt.is_some())?;
            check = expect;
            kind
        }
        "single-choice" | "multiple-choice" => {
            let options = options_of(r, span.clone(), &id, kind_name)?;
            if kind_name == "single-choice" {
                Kind::Single { options }
            } else {
                let n = options.len() as i64;
                let min = match &r.min {
                    Some(m) if !(0..=n).contains(m.get_ref()) => {
                        return Err(at(m.span(), format!("`min` must be from 0 to the {n} options")));
                    }
                    Some(m) => *m.get_ref(),
                    None => 0,
                };
                let max = match &r.max {
                    Some(m) if !(min.max(1)..=n).contains(m.get_ref()) => {
                        return Err(at(m.span(), format!("`max` must be from {} to the {n} options", min.max(1))));
                    }
                    Some(m) => *m.get_ref(),
                    None => n,
                };
                Kind::Multiple { options, min: min as u32, max: max as u32 }
            }
        }
        "number" => {
            let (Some(min), Some(max)) = (&r.min, &r.max) else {
                return Err(at(span, format!("item `{id}`: a number item needs `min` and `max`")));
            };
            if max.get_ref() < min.get_ref() {
                return Err(at(max.span(), "`max` is below `min`"));
            }
            Kind::Number { min: *min.get_ref(), max: *max.get_ref() }
        }
        _ => text_of(r)?,
    };
    if let Some(c) = &r.check {
        if c.get_ref() != "session-minutes" {
            return Err(at(c.span(), format!("`check` must be \"session-minutes\", not {:?}", c.get_ref())));
        }
        let numeric = match &kind {
            Kind::Number { .. } => true,
            Kind::Single { options } => options.iter().all(|o| matches!(o.value, ChoiceValue::Int(_))),
            _ => false,
        };
        if !numeric {
            return Err(at(c.span(), "`check = \"session-minutes\"` needs whole-number answers (minutes)"));
        }
        check = Some(Check::SessionMinutes);
    }
    let required = r.required.as_ref().is_none_or(|x| *x.get_ref());
    if prompt.is_none() && !matches!(kind, Kind::Scale { .. }) {
        return Err(at(span, format!("item `{id}`: a {kind_name} item needs a `prompt`")));
    }
    Ok(Item { id, prompt, required, kind, check })
}

/// A rating scale's keys (`semantic-differential`, `likert`, `instructed`):
/// its kind, and an instructed item's expected point.
fn scale_of(
    r: &RawItem,
    span: Range<usize>,
    id: &str,
    kind_name: &str,
    has_prompt: bool,
) -> Result<(Kind, Option<Check>), ScenarioError> {
    let mut expect = None;
    let style =
        if kind_name == "semantic-differential" { ScaleStyle::SemanticDifferential } else { ScaleStyle::Likert };
    if kind_name != "semantic-differential" && !has_prompt {
        return Err(at(span, format!("item `{id}`: a {kind_name} item needs a `prompt` (its statement)")));
    }
    let points = match &r.points {
        Some(p) if !(2..=11).contains(p.get_ref()) => {
            return Err(at(p.span(), "`points` must be from 2 to 11"));
        }
        Some(p) => *p.get_ref() as u8,
        None => 5,
    };
    let pole = |v: &Option<Spanned<String>>, key: &str, what: &str| -> Result<String, ScenarioError> {
        match v {
            None => Err(at(span.clone(), format!("item `{id}`: a {kind_name} item needs `{key}` ({what})"))),
            Some(w) if w.get_ref().trim().is_empty() => Err(at(w.span(), format!("`{key}` is empty"))),
            Some(w) => Ok(w.get_ref().clone()),
        }
    };
    let low = pole(&r.low, "low", "the word at 1")?;
    let high = pole(&r.high, "high", "the word at the last point")?;
    let midpoint = match &r.midpoint {
        Some(m) if points % 2 == 0 => {
            return Err(at(m.span(), format!("`midpoint` needs an odd number of points, not {points}")));
        }
        Some(m) => Some(m.get_ref().clone()),
        None => None,
    };
    if kind_name == "instructed" {
        let Some(e) = &r.expect else {
            return Err(at(span, format!("item `{id}`: an instructed item needs `expect` (the point to choose)")));
        };
        match e.get_ref() {
            RawValue::Int(i) if (1..=points as i64).contains(i) => expect = Some(Check::Expect(ChoiceValue::Int(*i))),
            _ => return Err(at(e.span(), format!("`expect` must be a point from 1 to {points}"))),
        }
    }
    Ok((Kind::Scale { style, points, low, high, midpoint }, expect))
}

/// A text item's keys: its longest answer (default 1,000 characters) and its lines.
fn text_of(r: &RawItem) -> Result<Kind, ScenarioError> {
    let max_chars = match &r.max_chars {
        Some(m) if !(1..=MAX_TEXT_CHARS as i64).contains(m.get_ref()) => {
            return Err(at(m.span(), format!("`max_chars` must be from 1 to {MAX_TEXT_CHARS}")));
        }
        Some(m) => *m.get_ref() as u32,
        None => 1000,
    };
    let lines = match &r.lines {
        Some(l) if !(1..=20).contains(l.get_ref()) => return Err(at(l.span(), "`lines` must be from 1 to 20")),
        Some(l) => *l.get_ref() as u32,
        None => 1,
    };
    Ok(Kind::Text { max_chars, lines })
}

/// A choice item's options: at least two, values of one type, none twice.
fn options_of(r: &RawItem, span: Range<usize>, id: &str, kind: &str) -> Result<Vec<Choice>, ScenarioError> {
    let Some(raw) = &r.options else {
        return Err(at(span, format!("item `{id}`: a {kind} item needs `options`")));
    };
    if raw.get_ref().len() < 2 {
        return Err(at(raw.span(), "`options` needs at least two options"));
    }
    let mut out: Vec<Choice> = Vec::new();
    for o in raw.get_ref() {
        let value = o.get_ref().value.get_ref().value();
        if let ChoiceValue::Text(t) = &value
            && t.is_empty()
        {
            return Err(at(o.get_ref().value.span(), "an option's `value` is empty"));
        }
        if out.iter().any(|c| c.value == value) {
            return Err(at(o.get_ref().value.span(), format!("option value `{}` is used twice", value.cell())));
        }
        if let Some(first) = out.first()
            && std::mem::discriminant(&first.value) != std::mem::discriminant(&value)
        {
            return Err(at(o.get_ref().value.span(), "an item's option values are all whole numbers or all words"));
        }
        if o.get_ref().label.get_ref().trim().is_empty() {
            return Err(at(o.get_ref().label.span(), "an option's `label` is empty"));
        }
        out.push(Choice { value, label: o.get_ref().label.get_ref().clone() });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = r#"
[[pages]]
title = "One"
items = [
  { id = "a", kind = "likert", prompt = "I liked it.", points = 7, low = "Disagree", high = "Agree", midpoint = "Neither" },
  { id = "b", kind = "instructed", prompt = "Choose 'Agree' here.", low = "Disagree", high = "Agree", expect = 5 },
]
[[pages]]
title = "Two"
items = [
  { id = "c", kind = "multiple-choice", prompt = "Which?", options = [{ value = "x", label = "X" }, { value = "y", label = "Y" }], max = 1 },
  { id = "d", kind = "text", prompt = "Why?", required = false, max_chars = 200, lines = 3 },
  { id = "e", kind = "number", prompt = "How many?", min = 0, max = 10, check = "session-minutes" },
]
"#;

    #[test]
    fn every_kind_parses() {
        let q = parse_questionnaire(OK).unwrap();
        assert_eq!(q.columns(), ["a", "b", "c", "d", "e"]);
        assert!(!q.one_page);
        assert_eq!(q.item("b").unwrap().check, Some(Check::Expect(ChoiceValue::Int(5))));
        assert!(matches!(q.item("c").unwrap().kind, Kind::Multiple { min: 0, max: 1, .. }));
        assert!(!q.item("d").unwrap().required);
        assert!(q.validate(&q.example_answers(4, 2)).is_ok());
    }

    /// Each mistake is reported at the place it is, with what is wrong.
    #[test]
    fn a_comprehension_check_parses_and_its_mistakes_are_refused_where_they_are() {
        let base = "[[pages]]\ntitle = \"P\"\n[[pages.items]]\nid = \"a\"\nkind = \"number\"\nprompt = \"N?\"\nmin = 0\nmax = 9\n";
        let good = format!(
            "{base}[comprehension]\ntries = 3\n[[comprehension.questions]]\nid = \"goal\"\nprompt = \"Goal?\"\n\
             options = [\"Burgers\", \"Racing\"]\nanswer = \"Burgers\"\nconditions = [\"next-move\"]\n"
        );
        let q = parse_questionnaire(&good).unwrap();
        let c = q.comprehension.expect("a check");
        assert_eq!((c.tries, c.generated, c.questions.len(), c.questions[0].answer), (3, true, 1, 0));
        assert_eq!(c.questions[0].conditions, Some(vec![kitchen::Condition::NextMove]));
        assert!(parse_questionnaire(base).unwrap().comprehension.is_none());
        for (bad, want) in [
            (good.replace("tries = 3", "tries = 9"), "`tries` must be from 1 to 5"),
            (good.replace("answer = \"Burgers\"", "answer = \"burgers\""), "one of the question's `options`"),
            (good.replace("id = \"goal\"", "id = \"a\""), "the id `a` is used twice"),
            (good.replace("id = \"goal\"", "id = \"legend-cross\""), "the id of a generated question"),
            (good.replace("\"Racing\"", "\"Burgers\""), "listed twice"),
            (good.replace("next-move", "nextmove"), "unknown condition"),
            (good.replace("prompt = \"Goal?\"", "promt = \"Goal?\""), "unknown field `promt`"),
            (format!("{base}[comprehension]\ngenerated = false\n"), "needs `[[comprehension.questions]]`"),
        ] {
            let e = parse_questionnaire(&bad).unwrap_err();
            assert!(e.message.contains(want), "{}", e.message);
            assert!(e.line_column(&bad).0 >= 9, "in the [comprehension] part: {}", e.message);
        }
    }

    #[test]
    fn mistakes_are_refused_where_they_are() {
        let cases: [(&str, &str, &str); 12] = [
            ("kind = \"likert\"", "kind = \"slider\"", "unknown item kind `slider`"),
            ("id = \"c\"", "id = \"a\"", "item id `a` is used twice (first on page 1)"),
            ("low = \"Disagree\", high = \"Agree\", midpoint", "high = \"Agree\", midpoint", "needs `low`"),
            ("points = 7", "points = 12", "`points` must be from 2 to 11"),
            ("points = 7", "points = 6", "`midpoint` needs an odd number of points"),
            ("expect = 5", "expect = 9", "`expect` must be a point from 1 to 5"),
            ("max = 1 }", "max = 1, lines = 2 }", "`lines` is not a key of a multiple-choice item"),
            ("{ value = \"y\"", "{ value = \"x\"", "option value `x` is used twice"),
            ("min = 0, max = 10", "min = 5, max = 1", "`max` is below `min`"),
            ("id = \"d\"", "id = \"pilot\"", "`pilot` is a column of sessions.csv already"),
            ("max_chars = 200", "max_chars = 20000", "`max_chars` must be from 1 to 10000"),
            ("check = \"session-minutes\"", "check = \"age\"", "`check` must be \"session-minutes\""),
        ];
        for (from, to, want) in cases {
            assert!(OK.contains(from), "{from}");
            let src = OK.replacen(from, to, 1);
            let e = parse_questionnaire(&src).unwrap_err();
            assert!(e.message.contains(want), "{to}: {}", e.message);
            let span = e.span.clone().expect("a place");
            let line = &src[..span.start];
            assert!(!line.is_empty(), "{to}");
            // The place is the changed key's line (or the item holding it).
            let (l, _) = e.line_column(&src);
            let changed = src.lines().position(|x| x.contains(to.split(' ').next().unwrap())).unwrap() + 1;
            assert!(l == changed || src.lines().nth(l - 1).unwrap().contains(to), "{to}: line {l}, changed {changed}");
        }
        let e = parse_questionnaire("[[pages]]\ntitle = \"x\"\nitems = []\n").unwrap_err();
        assert!(e.message.contains("has no items"), "{}", e.message);
        let e = parse_questionnaire(&format!("columns = [\"a\"]\n{OK}")).unwrap_err();
        assert!(e.message.contains("`columns` misses the item `b`"), "{}", e.message);
        let e = parse_questionnaire(&format!("colours = 1\n{OK}")).unwrap_err();
        assert_eq!(e.line_column(&format!("colours = 1\n{OK}")), (1, 1), "{}", e.message);
    }
}
