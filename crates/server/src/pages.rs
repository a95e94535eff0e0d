//! Server-rendered HTML: the questionnaire form (every control named by its
//! CSV column), the researcher page shell and its overview (counts per
//! condition, recent sessions, exports, withdrawal). Everything a
//! participant typed is escaped here.

use std::sync::Arc;

use axum::extract::State;
use axum::response::Html;

use crate::AppState;
use crate::auth::Researcher;
use crate::error::AppError;
use crate::questionnaire::{FLUENCY, GENDERS, ITEMS, VIDEO_GAME_HABIT};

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
    let cutoff = crate::now_ms() - st.abandon_after_s as i64 * 1000;
    let counts = state.store.counts(&st.id, cutoff).await?;
    let recent = state.store.recent(&st.id, 50).await?;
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
    out.push_str("</tbody></table>\n<h3>Exports</h3>\n<p class=\"exports\">");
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
    out.push_str("<h3>Latest sessions</h3>\n");
    out.push_str(
        "<table id=\"sessions\"><thead><tr><th>started</th><th>participant</th><th>condition</th><th>state</th>\
         <th>steps</th><th>violations</th><th>lines</th><th></th></tr></thead><tbody>\n",
    );
    for r in &recent {
        out.push_str(&format!(
            "<tr data-session=\"{s}\"><td>{}</td><td class=\"pid\">{}{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td><button type=\"button\" data-withdraw=\"{s}\" data-pid=\"{pid}\">Withdraw</button></td></tr>\n",
            r.created_iso8601(),
            escape(&r.participant_id),
            if r.pilot { " <span class=\"badge\">pilot</span>" } else { "" },
            r.condition,
            r.status(cutoff),
            r.progress.steps,
            r.progress.violations,
            r.stored,
            s = escape(&r.session),
            pid = escape(&r.participant_id),
        ));
    }
    out.push_str("</tbody></table>\n");
    Ok(Html(out))
}

/// The researcher page's script (served as `/researcher.js`: the page's
/// Content-Security-Policy allows no inline script).
pub const RESEARCHER_JS: &str = r#"// adviser: the researcher page's script.
"use strict";
const key = "adviser-researcher-token";
const form = document.getElementById("token-form");
const error = document.getElementById("error");
const overview = document.getElementById("overview");
function token() { return sessionStorage.getItem(key); }
async function call(path, init = {}) {
  init.headers = Object.assign({ Authorization: "Bearer " + token() }, init.headers || {});
  const r = await fetch(path, init);
  if (r.status === 401) { sessionStorage.removeItem(key); form.hidden = false; overview.textContent = ""; throw new Error("The token is not right."); }
  if (!r.ok) { let m = r.statusText; try { m = (await r.json()).message; } catch (e) {} throw new Error(m); }
  return r;
}
async function load() {
  if (!token()) { form.hidden = false; return; }
  try {
    const r = await call("/api/researcher/overview");
    overview.innerHTML = await r.text();
    form.hidden = true;
    error.textContent = "";
  } catch (e) { error.textContent = e.message; }
}
form.addEventListener("submit", (e) => {
  e.preventDefault();
  sessionStorage.setItem(key, document.getElementById("token").value.trim());
  load();
});
overview.addEventListener("click", async (e) => {
  const b = e.target.closest("button");
  if (!b) return;
  try {
    if (b.dataset.export) {
      const r = await call("/api/export/" + b.dataset.export);
      const url = URL.createObjectURL(await r.blob());
      const a = document.createElement("a");
      a.href = url; a.download = b.dataset.export; document.body.appendChild(a); a.click(); a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 10000);
    } else if (b.dataset.removePilot !== undefined) {
      if (!confirm("Remove every pilot session? Their stored lines and answers are deleted.")) return;
      const r = await call("/api/pilot-sessions", { method: "DELETE" });
      const d = await r.json();
      error.textContent = "";
      load();
      overview.dataset.removed = String(d.deleted);
    } else if (b.dataset.withdraw) {
      if (!confirm("Withdraw participant " + b.dataset.pid + "? Every stored line and answer of this session is deleted.")) return;
      await call("/api/sessions/" + b.dataset.withdraw, { method: "DELETE" });
      load();
    }
  } catch (err) { error.textContent = err.message; }
});
load();
"#;

/// The researcher page: asks for the token once (kept for the tab's
/// session), then loads the overview and offers exports and withdrawal.
pub const RESEARCHER_PAGE: &str = r#"<!doctype html>
<!-- adviser: the researcher page. Data comes from /api/researcher/overview with the token. -->
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>adviser: researcher</title>
<link rel="icon" href="data:,">
<style>
body { font: 16px/1.45 system-ui, sans-serif; margin: 2rem auto; max-width: 70rem; padding: 0 1rem; color: #222; }
table { border-collapse: collapse; margin: 0.5rem 0 1.5rem; }
th, td { border: 1px solid #bbb; padding: 0.25rem 0.6rem; text-align: left; }
th { background: #eee; }
button { font: inherit; margin: 0.15rem; }
#error { color: #a00; }
.pid { font-family: monospace; }
.badge { background: #fde68a; border: 1px solid #b45309; border-radius: 0.3rem; font-size: 0.8em; padding: 0 0.3rem; margin-left: 0.3rem; }
</style>
</head>
<body>
<h1>Researcher page</h1>
<form id="token-form" hidden>
  <p><label for="token">Researcher token (from <code>DATA/researcher-token</code>)</label><br>
  <input id="token" name="token" type="password" size="70" autocomplete="off" required></p>
  <p><button type="submit">Open</button></p>
</form>
<p id="error" role="alert"></p>
<div id="overview"></div>
<script src="/researcher.js" defer></script>
</body>
</html>
"#;
