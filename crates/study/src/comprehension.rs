//! The comprehension check before the game: questions on the game's rule
//! and on the assigned condition's legend, generated from the condition and
//! the kitchen (with the pictures the robot's bubble shows), or written in
//! the questionnaire file's `[comprehension]` table; a set number of tries,
//! and the grading of one try.
//!
//! ```
//! use kitchen::Condition;
//! let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenarios/burger-study.toml")).unwrap();
//! let layout::RobotModel::Grid(grid) = layout::parse_scenario(&src).unwrap().robot else { unreachable!() };
//! let layout = grid.layout;
//! let check = study::comprehension::Comprehension::generated_only(2);
//! let questions = check.questions_for(Condition::LeastLimiting, &layout, study::language::english());
//! assert_eq!(questions[0].id, "rule-collide");
//! assert!(questions.iter().any(|q| q.id == "legend-cross"));
//! // The right answers pass.
//! let answers: serde_json::Map<String, serde_json::Value> =
//!     questions.iter().map(|q| (q.id.clone(), q.answer.into())).collect();
//! assert!(study::comprehension::grade(&questions, &answers).unwrap().passed());
//! ```

use std::ops::Range;

use kitchen::{Arrow, Condition};
use layout::{Layout, ScenarioError};
use serde::Deserialize;
use serde_json::Value;
use toml::Spanned;

use crate::answer::AnswerError;
use crate::language::Texts;

/// The most tries a check may allow.
pub const MAX_TRIES: u32 = 5;

/// The ids of the generated questions (no question of the file may take one).
pub const GENERATED_IDS: [&str; 6] =
    ["rule-collide", "legend-cross", "legend-help", "legend-move", "legend-wait", "legend-sentence"];

/// A comprehension check: its tries, whether the condition's questions are
/// generated, and the file's own questions.
#[derive(Clone, Debug, PartialEq)]
pub struct Comprehension {
    /// Tries a participant has before the check is failed (1 to [`MAX_TRIES`]).
    pub tries: u32,
    /// The rule's and the condition's legend questions come first.
    pub generated: bool,
    /// A sentence above the questions (the page has one if not).
    pub intro: Option<String>,
    /// The file's questions, in order.
    pub questions: Vec<CheckQuestion>,
}

/// One part of a question's picture, drawn with `kitchen::glyphs`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Glyph {
    /// The participant.
    Person,
    /// The red cross.
    Cross,
    /// The green arrow (help).
    HelpArrow,
    /// The black arrow of a next move.
    Move(Arrow),
    /// The wait symbol.
    Wait,
    /// An ingredient.
    Ingredient(String),
}

/// One multiple-choice question with one right answer.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckQuestion {
    /// Its id (the answer's key, and the stored answers').
    pub id: String,
    /// The question.
    pub prompt: String,
    /// A picture above it, left to right (empty: none).
    pub picture: Vec<Glyph>,
    /// Something the robot says, shown quoted (the `text` condition's).
    pub quote: Option<String>,
    /// The options, in the file's order (a page shows them in a per-session order).
    pub options: Vec<String>,
    /// The right option's index in `options`.
    pub answer: usize,
    /// Shown under the question after a wrong answer.
    pub explanation: String,
    /// Only for these conditions (`None`: every condition).
    pub conditions: Option<Vec<Condition>>,
}

/// The result of one try.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Grade {
    /// The questions answered right, in order.
    pub right: Vec<String>,
    /// The questions answered wrong, in order.
    pub wrong: Vec<String>,
}

impl Grade {
    /// Every question answered right.
    pub fn passed(&self) -> bool {
        self.wrong.is_empty()
    }
}

impl Comprehension {
    /// A check of the generated questions only, with `tries` tries.
    pub fn generated_only(tries: u32) -> Comprehension {
        Comprehension { tries, generated: true, intro: None, questions: Vec::new() }
    }

    /// The questions a participant in `condition` answers, in the
    /// kitchen `layout`, in `texts`' language: the generated ones (if on),
    /// then the file's for that condition.
    pub fn questions_for(&self, condition: Condition, layout: &Layout, texts: &Texts) -> Vec<CheckQuestion> {
        let mut out = if self.generated { generated(condition, layout, texts) } else { Vec::new() };
        out.extend(
            self.questions.iter().filter(|q| q.conditions.as_ref().is_none_or(|c| c.contains(&condition))).cloned(),
        );
        out
    }
}

/// What the condition's legend says, as one paragraph (shown above the
/// questions, and again after a wrong answer).
pub fn legend_text(condition: Condition, texts: &Texts) -> &str {
    let key = match condition {
        Condition::LeastLimiting => "legend_least_limiting",
        Condition::NextMove => "legend_next_move",
        Condition::Text => "legend_text",
        Condition::Light => "legend_light",
        Condition::Sound => "legend_sound",
        Condition::NoAdvice => "legend_none",
    };
    texts.get("check", key)
}

/// A generated question from the `[check]` keys `{stem}_right`,
/// `{stem}_wrong_1..3` and `{stem}_explanation`, `{ingredient}` filled.
fn question(texts: &Texts, id: &str, prompt: &str, stem: &str, picture: Vec<Glyph>, ingredient: &str) -> CheckQuestion {
    let say = |suffix: &str| texts.fill("check", &format!("{stem}_{suffix}"), &[("ingredient", ingredient)]);
    CheckQuestion {
        id: id.into(),
        prompt: texts.fill("check", prompt, &[("ingredient", ingredient)]),
        picture,
        quote: None,
        options: vec![say("right"), say("wrong_1"), say("wrong_2"), say("wrong_3")],
        answer: 0,
        explanation: say("explanation"),
        conditions: None,
    }
}

/// The generated questions: the collision rule, then the condition's legend
/// (the kitchen's first tray without help for the cross, its first help tray
/// for the help arrow), in `texts`' language. The right answer is the first
/// option.
pub fn generated(condition: Condition, layout: &Layout, texts: &Texts) -> Vec<CheckQuestion> {
    let lang = texts.language;
    let plain = layout.trays.iter().find(|t| !t.needs_help).map(|t| t.ingredient.clone());
    let helped = layout.trays.iter().find(|t| t.needs_help).map(|t| t.ingredient.clone());
    let with = |x: &str| kitchen::words::ingredient_with(lang, x);
    let mut out = vec![question(texts, "rule-collide", "rule_prompt", "rule", Vec::new(), "")];
    match condition {
        Condition::LeastLimiting => {
            if let Some(x) = &plain {
                let picture = vec![Glyph::Person, Glyph::Cross, Glyph::Ingredient(x.clone())];
                out.push(question(texts, "legend-cross", "picture_prompt", "cross", picture, &with(x)));
            }
            if let Some(h) = &helped {
                let picture = vec![Glyph::Person, Glyph::HelpArrow, Glyph::Ingredient(h.clone())];
                out.push(question(texts, "legend-help", "picture_prompt", "help", picture, &with(h)));
            }
        }
        Condition::NextMove => {
            let picture = vec![Glyph::Person, Glyph::Move(Arrow::Down)];
            out.push(question(texts, "legend-move", "picture_prompt", "move", picture, ""));
            out.push(question(texts, "legend-wait", "picture_prompt", "wait", vec![Glyph::Person, Glyph::Wait], ""));
        }
        Condition::Text => {
            if let (Some(x), (Some(sentence), _)) = (&plain, kitchen::words::examples_in(lang, layout)) {
                out.push(CheckQuestion {
                    quote: Some(sentence),
                    ..question(texts, "legend-sentence", "sentence_prompt", "sentence", Vec::new(), &with(x))
                });
            }
        }
        // Light and sound have no picture to show: the prompt describes the
        // signal (on the kitchen's own trays for light).
        Condition::Light => {
            if let Some(x) = &plain {
                out.push(question(texts, "legend-glow", "glow_prompt", "glow", Vec::new(), &with(x)));
            }
            if let Some(h) = &helped {
                out.push(question(texts, "legend-pulse", "pulse_prompt", "pulse", Vec::new(), &with(h)));
            }
        }
        Condition::Sound => {
            out.push(question(texts, "legend-buzz", "buzz_prompt", "buzz", Vec::new(), ""));
            out.push(question(texts, "legend-call", "call_prompt", "call", Vec::new(), ""));
        }
        Condition::NoAdvice => {}
    }
    out
}

/// Grade one try: every question answered with an option's index (any other
/// value, a missing answer or an unknown key is refused with its id).
pub fn grade(questions: &[CheckQuestion], answers: &serde_json::Map<String, Value>) -> Result<Grade, AnswerError> {
    if let Some(k) = answers.keys().find(|k| !questions.iter().any(|q| &q.id == *k)) {
        return Err(AnswerError { field: k.clone(), message: format!("`{k}` is not a question of this check") });
    }
    let mut grade = Grade::default();
    for q in questions {
        let Some(v) = answers.get(&q.id) else {
            return Err(AnswerError { field: q.id.clone(), message: format!("`{}` is not answered", q.id) });
        };
        let Some(i) = v.as_u64().filter(|&i| (i as usize) < q.options.len()) else {
            return Err(AnswerError {
                field: q.id.clone(),
                message: format!("`{}` must be an option's number from 0 to {}", q.id, q.options.len() - 1),
            });
        };
        if i as usize == q.answer { grade.right.push(q.id.clone()) } else { grade.wrong.push(q.id.clone()) }
    }
    Ok(grade)
}

/// The order a page shows `n` options in for a session's `seed` and a
/// question's `id`: a permutation, the same every time for the same inputs.
pub fn option_order(n: usize, seed: u64, id: &str) -> Vec<usize> {
    let mut h = id.bytes().fold(seed ^ 0x9e37_79b9_7f4a_7c15, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3));
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        h ^= h >> 33;
        h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
        h ^= h >> 33;
        order.swap(i, (h % (i as u64 + 1)) as usize);
    }
    order
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawComprehension {
    tries: Option<Spanned<i64>>,
    generated: Option<bool>,
    intro: Option<Spanned<String>>,
    questions: Option<Vec<Spanned<RawCheckQuestion>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCheckQuestion {
    id: Spanned<String>,
    prompt: Spanned<String>,
    options: Spanned<Vec<Spanned<String>>>,
    answer: Spanned<String>,
    explanation: Option<Spanned<String>>,
    conditions: Option<Vec<Spanned<String>>>,
}

fn at(span: Range<usize>, message: impl Into<String>) -> ScenarioError {
    ScenarioError::at(span, message)
}

/// The `[comprehension]` table of a questionnaire file; `item_ids` are the
/// questionnaire's item ids (a question may not take one).
pub(crate) fn comprehension_of(
    raw: &Spanned<RawComprehension>,
    item_ids: &[String],
) -> Result<Comprehension, ScenarioError> {
    let r = raw.get_ref();
    let tries = match &r.tries {
        Some(t) if !(1..=MAX_TRIES as i64).contains(t.get_ref()) => {
            return Err(at(t.span(), format!("`tries` must be from 1 to {MAX_TRIES}")));
        }
        Some(t) => *t.get_ref() as u32,
        None => 2,
    };
    let generated = r.generated.unwrap_or(true);
    let mut questions: Vec<CheckQuestion> = Vec::new();
    for q in r.questions.iter().flatten() {
        let rq = q.get_ref();
        let id = rq.id.get_ref();
        let id_ok =
            !id.is_empty() && id.len() <= 64 && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !id_ok {
            return Err(at(rq.id.span(), "a question's `id` must be 1 to 64 letters, digits, '-' or '_'"));
        }
        if GENERATED_IDS.contains(&id.as_str()) {
            return Err(at(rq.id.span(), format!("`{id}` is the id of a generated question; choose another")));
        }
        if questions.iter().any(|o| &o.id == id) || item_ids.contains(id) {
            return Err(at(rq.id.span(), format!("the id `{id}` is used twice")));
        }
        if rq.prompt.get_ref().trim().is_empty() {
            return Err(at(rq.prompt.span(), "a question's `prompt` is empty"));
        }
        let options: Vec<String> = rq.options.get_ref().iter().map(|o| o.get_ref().clone()).collect();
        if !(2..=8).contains(&options.len()) {
            return Err(at(rq.options.span(), "a question has 2 to 8 `options`"));
        }
        for (i, o) in rq.options.get_ref().iter().enumerate() {
            if o.get_ref().trim().is_empty() {
                return Err(at(o.span(), "an option is empty"));
            }
            if options[..i].contains(o.get_ref()) {
                return Err(at(o.span(), format!("the option `{}` is listed twice", o.get_ref())));
            }
        }
        let Some(answer) = options.iter().position(|o| o == rq.answer.get_ref()) else {
            return Err(at(rq.answer.span(), "`answer` must be one of the question's `options`, word for word"));
        };
        let conditions = match &rq.conditions {
            None => None,
            Some(list) => {
                let mut cs = Vec::new();
                for c in list {
                    let cond: Condition =
                        c.get_ref().parse().map_err(|e: kitchen::UnknownCondition| at(c.span(), e.to_string()))?;
                    cs.push(cond);
                }
                Some(cs)
            }
        };
        questions.push(CheckQuestion {
            id: id.clone(),
            prompt: rq.prompt.get_ref().clone(),
            picture: Vec::new(),
            quote: None,
            options,
            answer,
            explanation: rq.explanation.as_ref().map_or_else(String::new, |e| e.get_ref().clone()),
            conditions,
        });
    }
    if !generated && questions.is_empty() {
        return Err(at(raw.span(), "`[comprehension]` with `generated = false` needs `[[comprehension.questions]]`"));
    }
    Ok(Comprehension { tries, generated, intro: r.intro.as_ref().map(|i| i.get_ref().clone()), questions })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout() -> Layout {
        let src =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenarios/burger-study.toml"))
                .unwrap();
        let layout::RobotModel::Grid(grid) = layout::parse_scenario(&src).unwrap().robot else { panic!("a kitchen") };
        grid.layout
    }

    #[test]
    fn each_condition_gets_the_rule_and_its_own_legend() {
        let l = layout();
        let ids = |c| generated(c, &l, en()).into_iter().map(|q| q.id).collect::<Vec<_>>();
        assert_eq!(ids(Condition::LeastLimiting), ["rule-collide", "legend-cross", "legend-help"]);
        assert_eq!(ids(Condition::NextMove), ["rule-collide", "legend-move", "legend-wait"]);
        assert_eq!(ids(Condition::Text), ["rule-collide", "legend-sentence"]);
        assert_eq!(ids(Condition::NoAdvice), ["rule-collide"]);
        assert_eq!(ids(Condition::Light), ["rule-collide", "legend-glow", "legend-pulse"]);
        assert_eq!(ids(Condition::Sound), ["rule-collide", "legend-buzz", "legend-call"]);
        let glow = &generated(Condition::Light, &l, en())[1];
        let plain = &l.trays.iter().find(|t| !t.needs_help).unwrap().ingredient;
        assert_eq!(glow.prompt, format!("The {plain} tray glows steadily orange. What does that mean?"));
        assert!(legend_text(Condition::Sound, en()).contains("buzz"));
        let cross = &generated(Condition::LeastLimiting, &l, en())[1];
        let Glyph::Ingredient(x) = &cross.picture[2] else { panic!("an ingredient") };
        assert!(l.trays.iter().any(|t| &t.ingredient == x && !t.needs_help), "the cross is on a tray without help");
        assert!(cross.options[cross.answer].contains(x.as_str()));
        let text = &generated(Condition::Text, &l, en())[1];
        assert!(text.quote.as_deref().is_some_and(|s| s.starts_with("Please don't reach into")), "{text:?}");
        assert_eq!(cross.options[0], format!("Do not reach into the {x} tray now."), "the English words as before");
    }

    fn en() -> &'static Texts {
        crate::language::english()
    }

    #[test]
    fn the_generated_questions_are_made_in_the_sessions_language() {
        let l = layout();
        let de = Texts::shipped(kitchen::words::Language::German);
        for c in Condition::ALL {
            let (english, german) = (generated(c, &l, en()), generated(c, &l, de));
            let shape = |qs: &[CheckQuestion]| {
                qs.iter().map(|q| (q.id.clone(), q.options.len(), q.answer, q.picture.clone())).collect::<Vec<_>>()
            };
            assert_eq!(shape(&english), shape(&german), "{c}: the same questions and answers");
            for (e, g) in english.iter().zip(&german) {
                assert_ne!(e.prompt, g.prompt);
                for (a, b) in e.options.iter().zip(&g.options) {
                    assert_ne!(a, b, "{c} {}: an option left in English", e.id);
                    assert!(!b.contains('{'), "{b}: a placeholder left");
                }
            }
        }
        let cross = &generated(Condition::LeastLimiting, &l, de)[1];
        let Glyph::Ingredient(x) = &cross.picture[2] else { panic!("an ingredient") };
        let dative = kitchen::words::ingredient_with(kitchen::words::Language::German, x);
        assert_eq!(cross.options[0], format!("Greif jetzt nicht ins Fach mit {dative}."));
        let text = &generated(Condition::Text, &l, de)[1];
        assert!(text.quote.as_deref().is_some_and(|s| s.starts_with("Bitte greif jetzt nicht")), "{text:?}");
    }

    #[test]
    fn a_try_is_graded_and_bad_answers_name_their_question() {
        let qs = generated(Condition::LeastLimiting, &layout(), en());
        let mut answers: serde_json::Map<String, Value> = qs.iter().map(|q| (q.id.clone(), 0.into())).collect();
        assert!(grade(&qs, &answers).unwrap().passed());
        answers.insert("legend-help".into(), 2.into());
        let g = grade(&qs, &answers).unwrap();
        assert_eq!((g.right.len(), g.wrong.as_slice()), (2, ["legend-help".to_string()].as_slice()));
        answers.insert("legend-help".into(), 4.into());
        assert_eq!(grade(&qs, &answers).unwrap_err().field, "legend-help");
        answers.insert("legend-help".into(), "0".into());
        assert_eq!(grade(&qs, &answers).unwrap_err().field, "legend-help");
        answers.remove("legend-help");
        assert_eq!(grade(&qs, &answers).unwrap_err().field, "legend-help");
        answers.insert("legend-help".into(), 0.into());
        answers.insert("extra".into(), 0.into());
        assert_eq!(grade(&qs, &answers).unwrap_err().field, "extra");
    }

    #[test]
    fn option_orders_are_permutations_fixed_by_seed_and_question() {
        for n in [2, 4, 8] {
            for seed in 0..50u64 {
                let mut o = option_order(n, seed, "legend-cross");
                assert_eq!(o, option_order(n, seed, "legend-cross"));
                o.sort_unstable();
                assert_eq!(o, (0..n).collect::<Vec<_>>());
            }
        }
        let firsts: std::collections::BTreeSet<usize> =
            (0..64u64).map(|s| option_order(4, s, "rule-collide")[0]).collect();
        assert_eq!(firsts.len(), 4, "the right answer is not always shown first");
    }
}
