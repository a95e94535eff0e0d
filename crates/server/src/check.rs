//! The comprehension check before the game: its page for one session (the
//! condition's legend and questions, with the game's own pictures drawn as
//! SVG from `kitchen::glyphs`, options in a per-session order), and the
//! grading of each try (`GET`/`POST /api/sessions/{key}/check`).

use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, State};
use kitchen::glyphs::{self, Shape};
use kitchen::words::Language;
use kitchen::{Arrow, Condition};
use serde::Deserialize;
use serde_json::{Value, json};
use study::comprehension::{CheckQuestion, Comprehension, Glyph, grade, legend_text, option_order};
use study::ids::now_ms;
use study::language::Texts;
use study::outcome::Outcome;

use crate::app::AppState;
use crate::body::{JsonBody, MAX_BODY};
use crate::ending::{ending_json, refuse_if_ended};
use crate::error::{AppError, ErrorCode};
use crate::live::Live;
use crate::pages::escape;
use store::{CheckRecord, SessionRow};
use study::ids::fresh_code;

/// The study's comprehension check, or 404 when it has none.
/// The check of a session in `lang` (its questions in that language).
fn check_of(state: &AppState, lang: Language) -> Result<&Comprehension, AppError> {
    state
        .study
        .questionnaire_in(lang)
        .comprehension
        .as_ref()
        .ok_or_else(|| AppError::new(ErrorCode::NotFound, "this study has no comprehension check"))
}

/// Whether `row` still has to pass the study's check before it plays.
pub(crate) fn check_pending(state: &AppState, row: &SessionRow) -> bool {
    state.study.questionnaire_in(row.language).comprehension.is_some()
        && row.check.as_ref().is_none_or(|c| c.passed != Some(true))
}

fn shapes_of(g: &Glyph) -> Vec<Shape> {
    match g {
        Glyph::Person => glyphs::person(glyphs::INK),
        Glyph::Cross => glyphs::cross(),
        Glyph::HelpArrow => glyphs::arrow([1.0, 0.0], glyphs::GREEN),
        Glyph::Move(a) => {
            let dir = match a {
                Arrow::Up => [0.0, -1.0],
                Arrow::Down => [0.0, 1.0],
                Arrow::Left => [-1.0, 0.0],
                _ => [1.0, 0.0],
            };
            glyphs::arrow(dir, glyphs::INK)
        }
        Glyph::Wait => glyphs::wait(),
        Glyph::Ingredient(name) => glyphs::ingredient(name),
    }
}

/// A picture: its glyphs left to right, one cell each, 48 pixels a cell.
pub fn picture_svg(picture: &[Glyph], label: &str) -> String {
    let n = picture.len().max(1) as f32;
    let mut out = format!(
        "<svg class=\"glyphs\" viewBox=\"-0.5 -0.5 {} 1\" width=\"{}\" height=\"48\" role=\"img\" aria-label=\"{}\">",
        glyphs::svg_number(n),
        (48.0 * n) as u32,
        escape(label)
    );
    for (i, g) in picture.iter().enumerate() {
        for s in shapes_of(g) {
            glyphs::svg_shape(&mut out, &s, i as f32);
        }
    }
    out.push_str("</svg>");
    out
}

/// The condition's legend, as the game's start screen shows it, in `texts`' language.
fn legend_html(condition: Condition, layout: &layout::Layout, texts: &Texts) -> String {
    let plain = layout.trays.iter().find(|t| !t.needs_help).map(|t| t.ingredient.clone());
    let helped = layout.trays.iter().find(|t| t.needs_help).map(|t| t.ingredient.clone());
    let row = |key: &str| texts.get("check", key).to_string();
    let mut rows: Vec<(Vec<Glyph>, String)> = Vec::new();
    match condition {
        Condition::LeastLimiting => {
            if let Some(x) = plain {
                rows.push((vec![Glyph::Person, Glyph::Cross, Glyph::Ingredient(x)], row("row_cross")));
            }
            if let Some(h) = helped {
                rows.push((vec![Glyph::Person, Glyph::HelpArrow, Glyph::Ingredient(h)], row("row_help")));
            }
        }
        Condition::NextMove => {
            rows.push((vec![Glyph::Person, Glyph::Move(Arrow::Down)], row("row_move")));
            rows.push((vec![Glyph::Person, Glyph::Wait], row("row_wait")));
        }
        _ => {}
    }
    let mut out = format!("<div class=\"check-legend\"><p>{}</p>", escape(legend_text(condition, texts)));
    if condition == Condition::Text {
        let (forbid, help) = kitchen::words::examples_in(texts.language, layout);
        for s in forbid.into_iter().chain(help) {
            out.push_str(&format!(
                "<blockquote>{}</blockquote>",
                escape(&texts.fill("check", "quote", &[("sentence", &s)]))
            ));
        }
    }
    for (picture, says) in rows {
        out.push_str(&format!("<p class=\"legend-row\">{} {}</p>", picture_svg(&picture, &says), escape(&says)));
    }
    out.push_str("</div>");
    out
}

fn question_html(out: &mut String, q: &CheckQuestion, seed: u64, texts: &Texts) {
    let id = escape(&q.id);
    out.push_str(&format!("<fieldset class=\"check-q\" data-check=\"{id}\"><legend>{}</legend>", escape(&q.prompt)));
    if !q.picture.is_empty() {
        let label = texts.get("check", "picture_label");
        out.push_str(&format!("<div class=\"check-picture\">{}</div>", picture_svg(&q.picture, label)));
    }
    if let Some(quote) = &q.quote {
        out.push_str(&format!(
            "<blockquote>{}</blockquote>",
            escape(&texts.fill("check", "quote", &[("sentence", quote)]))
        ));
    }
    for i in option_order(q.options.len(), seed, &q.id) {
        let eid = format!("c-{id}-{i}");
        out.push_str(&format!(
            "<label for=\"{eid}\"><input type=\"radio\" id=\"{eid}\" name=\"c-{id}\" value=\"{i}\"> {}</label>",
            escape(&q.options[i])
        ));
    }
    if !q.explanation.is_empty() {
        out.push_str(&format!("<p class=\"check-explanation\" hidden>{}</p>", escape(&q.explanation)));
    }
    out.push_str("</fieldset>\n");
}

/// The check's page for a session in `condition` with `seed`, in `texts`' language.
pub fn check_html(
    check: &Comprehension,
    condition: Condition,
    layout: &layout::Layout,
    seed: u64,
    texts: &Texts,
) -> String {
    let questions = check.questions_for(condition, layout, texts);
    let tries = match check.tries {
        1 => texts.get("check", "tries_one").to_string(),
        n => texts.fill("check", "tries_many", &[("n", &n.to_string())]),
    };
    let intro = check.intro.clone().unwrap_or_else(|| texts.get("check", "intro").to_string());
    let mut out = format!(
        "<form id=\"check-form\" novalidate>\n<h1>{}</h1>\n<p>{} {}</p>\n{}\n",
        escape(texts.get("check", "heading")),
        escape(&intro),
        escape(&tries),
        legend_html(condition, layout, texts)
    );
    for q in &questions {
        question_html(&mut out, q, seed, texts);
    }
    out.push_str(&format!(
        "<p class=\"form-error\" role=\"alert\" id=\"check-error\"></p>\n<p><button type=\"submit\">{}</button></p>\n</form>\n",
        escape(texts.get("check", "continue"))
    ));
    out
}

fn tries_left(check: &Comprehension, row: &SessionRow) -> u32 {
    check.tries.saturating_sub(row.check.as_ref().map_or(0, |c| c.tries))
}

/// `GET /api/sessions/{key}/check`: the page and where the session stands.
pub(crate) async fn get_check(
    State(state): State<Arc<AppState>>,
    Path(key): Path<String>,
) -> Result<Json<Value>, AppError> {
    check_of(&state, state.study.default_language())?;
    let s = Arc::clone(&state);
    state
        .live
        .with(&key, async move |live: &mut Live| {
            refuse_if_ended(&s, live).await?;
            let row = &live.row;
            let check = check_of(&s, row.language)?;
            let kitchen = session_kitchen(&s, live);
            Ok(Json(json!({
                "html": check_html(check, row.condition, kitchen.layout(), row.seed, s.study.texts(row.language)),
                "passed": row.check.as_ref().is_some_and(|c| c.passed == Some(true)),
                "tries": check.tries,
                "tries_left": tries_left(check, row),
            })))
        })
        .await
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CheckBody {
    answers: serde_json::Map<String, Value>,
}

/// `POST /api/sessions/{key}/check`: grade one try. Right: the game may
/// start. Wrong with tries left: which questions were wrong. Wrong at the
/// last try: the session ends as `failed-check`, with that outcome's code.
pub(crate) async fn post_check(
    State(state): State<Arc<AppState>>,
    Path(key): Path<String>,
    JsonBody(body): JsonBody<CheckBody, MAX_BODY>,
) -> Result<Json<Value>, AppError> {
    check_of(&state, state.study.default_language())?;
    let s = Arc::clone(&state);
    state
        .live
        .with(&key, async move |live: &mut Live| {
            refuse_if_ended(&s, live).await?;
            let lang = live.row.language;
            let check = check_of(&s, lang)?;
            if live.row.check.as_ref().is_some_and(|c| c.passed == Some(true)) {
                return Ok(Json(json!({ "passed": true, "wrong": [], "tries_left": tries_left(check, &live.row) })));
            }
            if live.row.finished_ms.is_some() {
                return Err(AppError::new(ErrorCode::Finished, "the session is finished"));
            }
            let kitchen = session_kitchen(&s, live);
            let questions = check.questions_for(live.row.condition, kitchen.layout(), s.study.texts(lang));
            let g = grade(&questions, &body.answers).map_err(|e| {
                AppError::new(ErrorCode::InvalidAnswer, e.to_string()).with(json!({ "field": e.field }))
            })?;
            let before = live.row.check.clone();
            let tries = before.as_ref().map_or(0, |c| c.tries) + 1;
            let passed = if g.passed() {
                Some(true)
            } else if tries >= check.tries {
                Some(false)
            } else {
                None
            };
            let record = CheckRecord {
                tries,
                passed,
                first_right: before.as_ref().map_or(g.right.len() as u32, |c| c.first_right),
                answers: serde_json::to_string(&body.answers).expect("answers serialise"),
            };
            let code = (passed == Some(false)).then(|| s.study.code_for(Outcome::FailedCheck, &fresh_code())).flatten();
            let now = now_ms();
            if !s.store.save_check(&live.row.session, record.clone(), code.clone(), now).await? {
                return Err(AppError::unknown_session());
            }
            live.row.check = Some(record);
            live.row.last_seen_ms = now;
            let mut v = json!({
                "passed": passed == Some(true),
                "wrong": g.wrong,
                "tries_left": tries_left(check, &live.row),
            });
            if passed == Some(false) {
                live.row.outcome = Some(Outcome::FailedCheck);
                live.row.outcome_ms = Some(now);
                live.row.completion_code = code.clone();
                v["ending"] = ending_json(&s, Outcome::FailedCheck, code.as_deref(), lang);
            }
            Ok(Json(v))
        })
        .await
}

/// The kitchen the session plays (its scenario version's; the current one
/// for a session whose tables the study has no version of, which cannot
/// play anyway).
fn session_kitchen(state: &AppState, live: &Live) -> Arc<kitchen::Kitchen> {
    live.kitchen.clone().unwrap_or_else(|| Arc::clone(state.versions.current().kitchen()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_pictures_are_svg_of_every_glyph() {
        let svg = picture_svg(&[Glyph::Person, Glyph::Cross, Glyph::Ingredient("tomato".into())], "x < y");
        assert!(svg.starts_with("<svg class=\"glyphs\" viewBox=\"-0.5 -0.5 3 1\" width=\"144\""), "{svg}");
        assert!(svg.contains("aria-label=\"x &lt; y\""), "{svg}");
        // The cross is two red lines in the second cell, the tomato a disc in the third.
        assert_eq!(svg.matches("stroke=\"#d91a1a\"").count(), 2, "{svg}");
        assert!(svg.contains("<circle cx=\"2\" cy=\"0\" r=\"0.36\" fill=\"#e63326\"/>"), "{svg}");
        assert!(svg.ends_with("</svg>"));
    }
}
