//! Server-rendered HTML: the questionnaire form (every control named by its
//! CSV column), the researcher page shell and its overview (counts per
//! condition, recent sessions, exports, withdrawal). Everything a
//! participant typed is escaped here.

use std::sync::Arc;

use axum::extract::State;
use axum::response::Html;

use crate::app::AppState;
use crate::auth::Researcher;
use crate::error::AppError;
use study::questionnaire::{FLUENCY, GENDERS, ITEMS, VIDEO_GAME_HABIT};

/// Escape text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

fn label_of(choice: &str) -> &str {
    match choice {
        "NonBinary" => "Non-binary",
        "PreferNotToSay" => "Prefer not to say",
        "Native-Like" => "Native-like",
        c => c,
    }
}

fn radios(out: &mut String, name: &str, legend: &str, choices: &[(&str, &str)]) {
    out.push_str(&format!("<fieldset class=\"choice\"><legend>{}</legend>", escape(legend)));
    for (i, (value, label)) in choices.iter().enumerate() {
        let id = format!("q-{name}-{i}");
        out.push_str(&format!(
            "<label for=\"{id}\"><input type=\"radio\" id=\"{id}\" name=\"{name}\" value=\"{v}\" required> {l}</label>",
            v = escape(value),
            l = escape(label)
        ));
    }
    out.push_str("</fieldset>\n");
}

/// The questionnaire as a plain HTML form (`id="questionnaire"`, one submit button).
pub fn questionnaire_form() -> String {
    let mut out = String::from(
        "<form id=\"questionnaire\" novalidate>\n<h2>About the robot</h2>\n\
         <p>How did you perceive the robot? Choose one point on each scale.</p>\n",
    );
    for item in ITEMS {
        out.push_str(&format!(
            "<fieldset class=\"scale\"><legend><span class=\"pole\">{}</span> to <span class=\"pole\">{}</span></legend>\
             <span class=\"pole-low\" aria-hidden=\"true\">{}</span>",
            item.low, item.high, item.low
        ));
        for v in 1..=5 {
            let id = format!("q-{}-{v}", item.column);
            out.push_str(&format!(
                "<label for=\"{id}\"><input type=\"radio\" id=\"{id}\" name=\"{c}\" value=\"{v}\" required \
                 aria-label=\"{v} ({p})\"><span>{v}</span></label>",
                c = item.column,
                p = match v {
                    1 => item.low,
                    5 => item.high,
                    _ => "between",
                }
            ));
        }
        out.push_str(&format!("<span class=\"pole-high\" aria-hidden=\"true\">{}</span></fieldset>\n", item.high));
    }
    out.push_str("<h2>About the game and you</h2>\n");
    radios(
        &mut out,
        "attention_check",
        "How long did the game last?",
        &[("1", "1 minute"), ("2", "2 minutes"), ("3", "3 minutes")],
    );
    out.push_str(
        "<p><label for=\"q-Age\">Age (years)</label> \
         <input type=\"number\" id=\"q-Age\" name=\"Age\" min=\"18\" max=\"99\" step=\"1\" required></p>\n",
    );
    let pairs = |xs: &[&'static str]| xs.iter().map(|&x| (x, label_of(x))).collect::<Vec<_>>();
    radios(&mut out, "Gender", "Gender", &pairs(&GENDERS));
    radios(&mut out, "Fluency", "How well do you speak English?", &pairs(&FLUENCY));
    radios(&mut out, "VideoGameHabit", "How often do you play video games?", &pairs(&VIDEO_GAME_HABIT));
    out.push_str(
        "<p><label for=\"q-comments\">Comments (optional)</label><br>\
         <textarea id=\"q-comments\" name=\"comments\" rows=\"4\" cols=\"60\" maxlength=\"10000\"></textarea></p>\n\
         <p class=\"form-error\" role=\"alert\" id=\"questionnaire-error\"></p>\n\
         <p><button type=\"submit\">Submit answers</button></p>\n</form>\n",
    );
    out
}

/// `GET /api/researcher/overview`: the researcher page's content (HTML fragment).
pub async fn overview(_: Researcher, State(state): State<Arc<AppState>>) -> Result<Html<String>, AppError> {
    let st = &state.study;
    let cutoff = st.abandoned_before(study::ids::now_ms());
    let counts = state.store.counts(&st.id, cutoff).await?;
    let mut out = format!(
        "<h2>{} <small>({})</small></h2>\n<p>Scenario <code>{}</code>, {} s per session, tables <code>{}</code>.</p>\n",
        escape(&st.title),
        escape(&st.id),
        escape(&st.scenario),
        st.duration_s,
        escape(&state.kitchen.tables().content_hash)
    );
    out.push_str(
        "<table id=\"counts\"><thead><tr><th>condition</th><th>started</th><th>finished</th><th>abandoned</th>\
         <th>pilot</th></tr></thead><tbody>\n",
    );
    for c in &st.conditions {
        let k = counts.iter().find(|e| e.0 == *c).map(|e| e.1.clone()).unwrap_or_default();
        out.push_str(&format!(
            "<tr data-condition=\"{c}\"><td>{c}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            k.started, k.finished, k.abandoned, k.pilot
        ));
    }
    let pilots: u32 = counts.iter().map(|e| e.1.pilot).sum();
    out.push_str("</tbody></table>\n");
    if let Some(rooms) = &state.rooms {
        out.push_str(&rooms_overview(&state, rooms).await?);
    }
    out.push_str("<h3>Exports</h3>\n<p class=\"exports\">");
    if state.rooms.is_some() {
        out.push_str("<button type=\"button\" data-export=\"rooms.csv\">rooms.csv (one row per room)</button> ");
    }
    for (file, label) in [
        ("sessions.csv", "sessions.csv (one row per participant)"),
        ("steps.csv", "steps.csv (one row per step)"),
        ("sessions.json", "sessions.json"),
        ("study.sqlite", "study.sqlite (consistent copy of the database)"),
    ] {
        out.push_str(&format!("<button type=\"button\" data-export=\"{file}\">{label}</button> "));
    }
    out.push_str("</p>\n");
    out.push_str(&format!(
        "<p>Pilot sessions (from the pilot links; not counted, marked in every export): <span id=\"pilot-count\">{pilots}</span> \
         <button type=\"button\" data-remove-pilot{}>Remove pilot sessions</button></p>\n",
        if pilots == 0 { " disabled" } else { "" }
    ));
    Ok(Html(out))
}

/// The rooms of a study with several humans: how many wait, play and have
/// finished per condition, the lobby and rooms of this instance, and the
/// latest rooms with their logs.
async fn rooms_overview(state: &AppState, rooms: &crate::rooms::Rooms) -> Result<String, AppError> {
    let all = state.store.rooms(&state.study.id, false).await?;
    let mut out = format!(
        "<h3>Rooms</h3>\n<p>{} humans per room; <span id=\"lobby-waiting\">{}</span> waiting in this instance's \
         lobby, <span id=\"rooms-running\">{}</span> rooms running here.</p>\n\
         <table id=\"rooms\"><thead><tr><th>condition</th><th>waiting</th><th>playing</th><th>finished</th>\
         <th>with a simulated partner</th><th>pilot</th></tr></thead><tbody>\n",
        rooms.ctx.rules.humans,
        rooms.waiting(),
        rooms.running()
    );
    for c in &state.study.conditions {
        let of: Vec<_> = all.iter().filter(|r| r.condition == *c).collect();
        let n = |st: &str| of.iter().filter(|r| !r.pilot && r.status() == st).count();
        out.push_str(&format!(
            "<tr data-condition=\"{c}\"><td>{c}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            n("waiting"),
            n("playing"),
            n("finished"),
            of.iter().filter(|r| !r.pilot && r.simulated() > 0).count(),
            of.iter().filter(|r| r.pilot).count(),
        ));
    }
    out.push_str(
        "</tbody></table>\n<table id=\"room-list\"><thead><tr><th>room</th><th>condition</th><th>status</th>\
         <th>participants</th><th>rounds</th><th>log</th></tr></thead><tbody>\n",
    );
    for r in all.iter().rev().take(20) {
        let ids: Vec<String> = r.seats.iter().map(|s| escape(&s.participant_id)).collect();
        out.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td><button type=\"button\" data-export=\"rooms/{}/log\" data-name=\"room-{}.jsonl\">log</button></td></tr>\n",
            &r.room[..8],
            r.condition,
            r.status(),
            ids.join(", "),
            r.stored.saturating_sub(1 + u32::from(r.ended_ms.is_some())),
            r.room,
            r.room
        ));
    }
    out.push_str("</tbody></table>\n");
    Ok(out)
}

/// The researcher page's script (served as `/researcher.js`: the page's
/// Content-Security-Policy allows no inline script).
pub const RESEARCHER_JS: &str = include_str!("../pages/researcher.js");

/// The researcher page: asks for the token once (kept for the tab's
/// session), then loads the overview and offers exports and withdrawal.
pub const RESEARCHER_PAGE: &str = include_str!("../pages/researcher.html");
