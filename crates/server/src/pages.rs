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
use study::language::Texts;
use study::questionnaire::{Choice, ChoiceValue, Item, Kind, Questionnaire};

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

/// A group of radio buttons (or check boxes), one per option.
fn choices(out: &mut String, item: &Item, legend: &str, options: &[Choice], multiple: bool) {
    let id = &item.id;
    let int = options.iter().all(|o| matches!(o.value, ChoiceValue::Int(_)));
    let (class, kind, input) =
        if multiple { ("choice multiple", "multiple", "checkbox") } else { ("choice", "single", "radio") };
    out.push_str(&format!("<fieldset class=\"{class}\"{}><legend>{}</legend>", data(item, kind, int), escape(legend)));
    if let Kind::Multiple { min, max, .. } = &item.kind {
        out.push_str(&format!("<span class=\"hint\" data-min=\"{min}\" data-max=\"{max}\"></span>"));
    }
    let required = if item.required && !multiple { " required" } else { "" };
    for (i, o) in options.iter().enumerate() {
        let eid = format!("q-{id}-{i}");
        out.push_str(&format!(
            "<label for=\"{eid}\"><input type=\"{input}\" id=\"{eid}\" name=\"{id}\" value=\"{v}\"{required}> {l}</label>",
            v = escape(&o.value.cell()),
            l = escape(&o.label)
        ));
    }
    out.push_str("</fieldset>\n");
}

/// The data attributes the page's script reads an item's answer by.
fn data(item: &Item, kind: &str, int: bool) -> String {
    format!(
        " data-item=\"{}\" data-kind=\"{kind}\"{}{}",
        escape(&item.id),
        if int { " data-int" } else { "" },
        if item.required { " data-required" } else { "" }
    )
}

/// A rating scale: the pole words at the ends, one radio button per point.
fn scale(out: &mut String, item: &Item, points: u8, poles: (&str, &str), midpoint: Option<&str>, texts: &Texts) {
    let (low, high) = poles;
    let legend = match &item.prompt {
        Some(p) => escape(p),
        None => escape(texts.get("questionnaire", "poles"))
            .replace("{low}", &format!("<span class=\"pole\">{}</span>", escape(low)))
            .replace("{high}", &format!("<span class=\"pole\">{}</span>", escape(high))),
    };
    let between = texts.get("questionnaire", "between");
    let mid = (points % 2 == 1).then_some(points / 2 + 1);
    // A shown midpoint label: the points line up at the top.
    let class = if mid.is_some() && midpoint.is_some() { "scale has-mid" } else { "scale" };
    out.push_str(&format!(
        "<fieldset class=\"{class}\"{}><legend>{legend}</legend><span class=\"pole-low\" aria-hidden=\"true\">{}</span>",
        data(item, "scale", true),
        escape(low)
    ));
    for v in 1..=points {
        let id = format!("q-{}-{v}", item.id);
        let p = match v {
            1 => low,
            _ if v == points => high,
            _ if Some(v) == mid => midpoint.unwrap_or(between),
            _ => between,
        };
        // The middle point's label is shown under its number.
        let mid_label = match midpoint {
            Some(m) if Some(v) == mid => format!("<span class=\"mid\" aria-hidden=\"true\">{}</span>", escape(m)),
            _ => String::new(),
        };
        out.push_str(&format!(
            "<label for=\"{id}\"><input type=\"radio\" id=\"{id}\" name=\"{c}\" value=\"{v}\"{r} \
             aria-label=\"{v} ({p})\"><span>{v}</span>{mid_label}</label>",
            c = item.id,
            r = if item.required { " required" } else { "" },
            p = escape(p)
        ));
    }
    out.push_str(&format!("<span class=\"pole-high\" aria-hidden=\"true\">{}</span></fieldset>\n", escape(high)));
}

fn item_html(out: &mut String, item: &Item, texts: &Texts) {
    let id = &item.id;
    let prompt = item.prompt.as_deref().unwrap_or(id);
    let required = if item.required { " required" } else { "" };
    match &item.kind {
        Kind::Scale { points, low, high, midpoint, .. } => {
            scale(out, item, *points, (low, high), midpoint.as_deref(), texts)
        }
        Kind::Single { options } => choices(out, item, prompt, options, false),
        Kind::Multiple { options, .. } => choices(out, item, prompt, options, true),
        Kind::Number { min, max } => out.push_str(&format!(
            "<p{}><label for=\"q-{id}\">{}</label> \
             <input type=\"number\" id=\"q-{id}\" name=\"{id}\" min=\"{min}\" max=\"{max}\" step=\"1\"{required}></p>\n",
            data(item, "number", true),
            escape(prompt)
        )),
        Kind::Text { max_chars, lines: 1 } => out.push_str(&format!(
            "<p{}><label for=\"q-{id}\">{}</label> \
             <input type=\"text\" id=\"q-{id}\" name=\"{id}\" maxlength=\"{max_chars}\"{required}></p>\n",
            data(item, "text", false),
            escape(prompt)
        )),
        Kind::Text { max_chars, lines } => out.push_str(&format!(
            "<p{}><label for=\"q-{id}\">{}</label><br>\
             <textarea id=\"q-{id}\" name=\"{id}\" rows=\"{lines}\" cols=\"60\" maxlength=\"{max_chars}\"{required}></textarea></p>\n",
            data(item, "text", false),
            escape(prompt)
        )),
    }
}

/// The questionnaire as a plain HTML form (`id="questionnaire"`, one submit
/// button): every page a section (shown one at a time with Back and Next,
/// or all on one form), every control named by its item's id; its buttons
/// in `texts`' language.
pub fn questionnaire_form(q: &Questionnaire, texts: &Texts) -> String {
    let word = |key: &str| escape(texts.get("questionnaire", key));
    let mut out = format!("<form id=\"questionnaire\" novalidate{}>\n", if q.one_page { " data-one-page" } else { "" });
    let last = q.pages.len() - 1;
    for (i, page) in q.pages.iter().enumerate() {
        if !q.one_page {
            out.push_str(&format!(
                "<section class=\"q-page\" data-page=\"{}\"{}>\n",
                i + 1,
                if i > 0 { " hidden" } else { "" }
            ));
        }
        out.push_str(&format!("<h2>{}</h2>\n", escape(&page.title)));
        if let Some(intro) = &page.intro {
            out.push_str(&format!("<p>{}</p>\n", escape(intro)));
        }
        for item in &page.items {
            item_html(&mut out, item, texts);
        }
        if !q.one_page {
            if i < last {
                let back = if i > 0 {
                    format!("<button type=\"button\" data-q=\"back\">{}</button> ", word("back"))
                } else {
                    String::new()
                };
                out.push_str(&format!(
                    "<p class=\"q-nav\">{back}<button type=\"button\" data-q=\"next\">{}</button></p>\n",
                    word("next")
                ));
            } else if i > 0 {
                out.push_str(&format!(
                    "<p class=\"q-nav\"><button type=\"button\" data-q=\"back\">{}</button></p>\n",
                    word("back")
                ));
            }
            out.push_str("</section>\n");
        }
    }
    out.push_str(&format!(
        "<p class=\"form-error\" role=\"alert\" id=\"questionnaire-error\"></p>\n\
         <p><button type=\"submit\">{}</button></p>\n</form>\n",
        word("submit")
    ));
    out
}

/// The study's scenario versions: which one new sessions get, where each
/// came from, and its text to download (`data-version`).
fn versions_table(rows: &[store::ScenarioVersion], current: &str) -> String {
    let mut out = String::from(
        "<table id=\"versions\"><thead><tr><th>version</th><th>scenario</th><th>tables</th><th>from</th>\
         <th>recorded</th><th>current since</th><th></th></tr></thead><tbody>\n",
    );
    for v in rows {
        let now = if v.tables_hash == current { " <span class=\"badge\">new sessions</span>" } else { "" };
        out.push_str(&format!(
            "<tr data-version=\"{n}\"><td>{n}{now}</td><td><code>{}</code></td><td><code>{}</code></td><td>{}</td>\
             <td>{}</td><td>{}</td><td><button type=\"button\" data-scenario-version=\"{n}\">scenario {n}.toml\
             </button></td></tr>\n",
            escape(&v.scenario),
            escape(&v.tables_hash),
            match v.origin {
                store::VersionOrigin::StudyFile => "study file",
                store::VersionOrigin::Studio => "studio",
            },
            study::rows::iso8601(v.recorded_ms),
            study::rows::iso8601(v.current_ms),
            n = v.number,
        ));
    }
    out.push_str("</tbody></table>\n");
    out
}

/// `GET /api/researcher/overview`: the researcher page's content (HTML fragment).
pub async fn overview(_: Researcher, State(state): State<Arc<AppState>>) -> Result<Html<String>, AppError> {
    let st = &state.study;
    let cutoff = st.abandoned_before(study::ids::now_ms());
    let counts = state.store.counts(&st.id, cutoff).await?;
    let current = state.versions.current();
    let mut out = format!(
        "<h2>{} <small>({})</small></h2>\n<p>Scenario <code>{}</code> (version {}), {} s per session, tables \
         <code>{}</code>.</p>\n",
        escape(&st.title),
        escape(&st.id),
        escape(&current.row.scenario),
        current.row.number,
        st.duration_s,
        escape(current.hash())
    );
    out.push_str(&versions_table(&state.store.scenario_versions(&st.id).await?, current.hash()));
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
    if st.bonus.is_some() {
        out.push_str(
            "<button type=\"button\" data-export=\"bonuses.csv\">bonuses.csv (Prolific's bulk bonus list)</button> ",
        );
    }
    for (file, label) in [
        ("sessions.csv", "sessions.csv (one row per participant)"),
        ("steps.csv", "steps.csv (one row per step)"),
        ("sessions.json", "sessions.json"),
        ("questionnaire.toml", "questionnaire.toml (what participants were asked)"),
        ("declines.csv", "declines.csv (who declined consent)"),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The researcher page's state filter offers every status the store
    /// filters by, and nothing else.
    #[test]
    fn the_state_filter_lists_every_session_status() {
        let at = RESEARCHER_PAGE.find("id=\"filter-status\"").expect("the state filter");
        let select = &RESEARCHER_PAGE[at..at + RESEARCHER_PAGE[at..].find("</select>").unwrap()];
        let mut offered: Vec<&str> =
            select.split("<option>").skip(1).map(|o| o.split("</option>").next().unwrap()).collect();
        let mut all: Vec<&str> = study::rows::SessionStatus::ALL.iter().map(|s| s.name()).collect();
        offered.sort_unstable();
        all.sort_unstable();
        assert_eq!(offered, all);
    }

    /// The paper's questionnaire renders as the form it had when it was
    /// compiled in (the same controls, names, values and labels), plus the
    /// data attributes the page's script reads answers by.
    #[test]
    fn the_paper_questionnaire_renders_as_its_golden_form() {
        let got = questionnaire_form(&Questionnaire::paper(), study::language::english());
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/paper-questionnaire.html");
        if std::env::var_os("ADVISER_BLESS").is_some() {
            std::fs::write(path, &got).unwrap();
        }
        assert_eq!(got, std::fs::read_to_string(path).unwrap(), "ADVISER_BLESS=1 rewrites {path}");
    }
}
