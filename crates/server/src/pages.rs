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
        rooms.rules.humans,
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
pub const RESEARCHER_JS: &str = r#"// adviser: the researcher page's script. Everything the server sends is
// put into the page as text (textContent), except the overview fragment and
// the analysis report, which the server escapes, and the plots, which it draws.
"use strict";
const key = "adviser-researcher-token";
const $ = (id) => document.getElementById(id);
const form = $("token-form");
const error = $("error");
const overview = $("overview");
const views = ["funnel-view", "sessions-view", "analysis-view"];
const REFRESH_MS = 5000;
const page = { offset: 0, limit: 50, total: 0 };
let refresher = null;
function token() { return sessionStorage.getItem(key); }
async function call(path, init = {}) {
  init.headers = Object.assign({ Authorization: "Bearer " + token() }, init.headers || {});
  const r = await fetch(path, init);
  if (r.status === 401) {
    sessionStorage.removeItem(key);
    form.hidden = false;
    overview.textContent = "";
    for (const v of views) $(v).hidden = true;
    throw new Error("The token is not right.");
  }
  if (!r.ok) { let m = r.statusText; try { m = (await r.json()).message; } catch (e) {} throw new Error(m); }
  return r;
}
function cell(tr, text, cls) {
  const td = document.createElement("td");
  td.textContent = text;
  if (cls) td.className = cls;
  tr.appendChild(td);
  return td;
}
function seconds(s) {
  if (s === null || s === undefined) return "";
  return s < 90 ? `${s.toFixed(0)} s` : `${(s / 60).toFixed(1)} min`;
}
async function loadOverview() {
  const r = await call("/api/researcher/overview");
  overview.innerHTML = await r.text();
}
async function loadFunnel() {
  const f = await (await call("/api/researcher/funnel")).json();
  const body = $("funnel").querySelector("tbody");
  body.textContent = "";
  const rows = Object.entries(f.conditions).concat([["all", f.all]]);
  for (const [name, c] of rows) {
    const tr = document.createElement("tr");
    tr.dataset.condition = name;
    cell(tr, name, name === "all" ? "total" : "");
    for (const s of c.stages) {
      const share = c.sessions ? ` (${Math.round((100 * s.count) / c.sessions)}%)` : "";
      const td = cell(tr, `${s.count}${share}`);
      td.dataset.stage = s.stage;
      if (s.left_here) td.title = `${s.left_here} left at this stage`;
      if (s.median_s_to_next !== null) {
        const m = document.createElement("small");
        m.textContent = ` \u2192 ${seconds(s.median_s_to_next)}`;
        td.appendChild(m);
      }
    }
    body.appendChild(tr);
  }
  $("funnel-updated").textContent = new Date(f.now_ms).toLocaleTimeString();
}
async function loadSessions() {
  const q = new URLSearchParams({ offset: page.offset, limit: page.limit });
  for (const name of ["condition", "status", "pilot"]) {
    const v = $("filter-" + name).value;
    if (v) q.set(name, v);
  }
  const d = await (await call("/api/researcher/sessions?" + q)).json();
  page.total = d.total;
  const body = $("sessions").querySelector("tbody");
  body.textContent = "";
  for (const s of d.sessions) {
    const tr = document.createElement("tr");
    tr.dataset.session = s.session;
    cell(tr, s.started);
    const pid = cell(tr, s.participant_id, "pid");
    if (s.pilot) {
      const b = document.createElement("span");
      b.className = "badge";
      b.textContent = "pilot";
      pid.append(" ", b);
    }
    cell(tr, s.condition);
    cell(tr, s.status);
    cell(tr, String(s.steps));
    cell(tr, String(s.violations));
    cell(tr, String(s.lines));
    const td = cell(tr, "");
    const w = document.createElement("button");
    w.type = "button";
    w.textContent = "Withdraw";
    w.dataset.withdraw = s.session;
    w.dataset.pid = s.participant_id;
    td.appendChild(w);
    body.appendChild(tr);
  }
  const last = Math.min(page.offset + d.sessions.length, d.total);
  $("page-info").textContent = d.total ? `${page.offset + 1}\u2013${last} of ${d.total}` : "no sessions";
  $("prev").disabled = page.offset === 0;
  $("next").disabled = last >= d.total;
}
async function runAnalysis() {
  const out = $("analysis");
  out.textContent = "Computing\u2026";
  const a = await (await call("/api/researcher/analysis")).json();
  out.textContent = "";
  const note = document.createElement("p");
  note.className = "note";
  note.textContent = `${a.finished} finished session(s), pilot sessions not included.`;
  out.appendChild(note);
  if (!a.ready) {
    const p = document.createElement("p");
    p.textContent = `Not yet: ${a.message}`;
    out.appendChild(p);
    return;
  }
  const report = document.createElement("div");
  report.className = "report";
  report.innerHTML = a.report_html;
  out.appendChild(report);
  for (const p of a.plots) {
    const fig = document.createElement("figure");
    fig.className = "plot";
    fig.dataset.plot = p.name;
    fig.innerHTML = p.svg || "";
    out.appendChild(fig);
  }
}
async function load() {
  if (!token()) { form.hidden = false; return; }
  try {
    await loadOverview();
    form.hidden = true;
    for (const v of views) $(v).hidden = false;
    await Promise.all([loadFunnel(), loadSessions()]);
    error.textContent = "";
    if (!refresher) {
      refresher = setInterval(() => {
        Promise.all([loadOverview(), loadFunnel()]).catch((e) => { error.textContent = e.message; });
      }, REFRESH_MS);
    }
  } catch (e) { error.textContent = e.message; }
}
async function fillConditions() {
  try {
    const s = await (await fetch("/api/study")).json();
    for (const c of s.conditions) {
      const o = document.createElement("option");
      o.value = c;
      o.textContent = c;
      $("filter-condition").appendChild(o);
    }
  } catch (e) { /* the filter offers "all" only */ }
}
form.addEventListener("submit", (e) => {
  e.preventDefault();
  sessionStorage.setItem(key, $("token").value.trim());
  load();
});
$("filter").addEventListener("change", () => { page.offset = 0; loadSessions().catch((e) => { error.textContent = e.message; }); });
$("prev").addEventListener("click", () => { page.offset = Math.max(0, page.offset - page.limit); loadSessions().catch((e) => { error.textContent = e.message; }); });
$("next").addEventListener("click", () => { page.offset += page.limit; loadSessions().catch((e) => { error.textContent = e.message; }); });
$("run-analysis").addEventListener("click", () => { runAnalysis().catch((e) => { error.textContent = e.message; }); });
document.addEventListener("click", async (e) => {
  const b = e.target.closest("button");
  if (!b) return;
  try {
    if (b.dataset.export) {
      const r = await call("/api/export/" + b.dataset.export);
      const url = URL.createObjectURL(await r.blob());
      const a = document.createElement("a");
      a.href = url; a.download = b.dataset.name || b.dataset.export; document.body.appendChild(a); a.click(); a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 10000);
    } else if (b.dataset.removePilot !== undefined) {
      if (!confirm("Remove every pilot session? Their stored lines and answers are deleted.")) return;
      const d = await (await call("/api/pilot-sessions", { method: "DELETE" })).json();
      error.textContent = "";
      await load();
      overview.dataset.removed = String(d.deleted);
    } else if (b.dataset.withdraw) {
      if (!confirm("Withdraw participant " + b.dataset.pid + "? Every stored line and answer of this session is deleted.")) return;
      await call("/api/sessions/" + b.dataset.withdraw, { method: "DELETE" });
      await load();
    }
  } catch (err) { error.textContent = err.message; }
});
fillConditions();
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
.note { color: #555; font-size: 0.9em; }
#funnel td small { color: #555; }
#funnel .total { font-weight: 600; }
#filter label { margin-right: 1rem; }
.plot svg { max-width: 100%; height: auto; border: 1px solid #ddd; margin: 0.5rem 0; }
.report table { font-size: 0.9em; }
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
<section id="funnel-view" hidden>
<h3>Funnel</h3>
<p class="note">How many reached each stage (share of those who consented); the arrow is the median time to the next
stage; hover a count for how many left there. Pilot sessions are not included. Updated <span id="funnel-updated"></span>.</p>
<table id="funnel"><thead><tr><th>condition</th><th>consented</th><th>started the game</th><th>finished the game</th>
<th>answered</th><th>got the code</th></tr></thead><tbody></tbody></table>
</section>
<section id="sessions-view" hidden>
<h3>Sessions</h3>
<form id="filter">
  <label>Condition <select id="filter-condition"><option value="">all</option></select></label>
  <label>State <select id="filter-status"><option value="">all</option><option>consented</option><option>playing</option>
    <option>questionnaire</option><option>finished</option><option>abandoned</option></select></label>
  <label>Pilot <select id="filter-pilot"><option value="">all</option><option value="false">not pilot</option>
    <option value="true">pilot only</option></select></label>
</form>
<table id="sessions"><thead><tr><th>started</th><th>participant</th><th>condition</th><th>state</th><th>steps</th>
<th>violations</th><th>lines</th><th></th></tr></thead><tbody></tbody></table>
<p><button type="button" id="prev">Previous</button> <span id="page-info"></span> <button type="button" id="next">Next</button></p>
</section>
<section id="analysis-view" hidden>
<h3>Analysis</h3>
<p class="note">The paper's statistics (Table I, the ANOVAs with Tukey's comparisons, the Poisson regression) on the
finished sessions so far, as <code>adviser analyze</code> computes them from <code>sessions.csv</code>.</p>
<p><button type="button" id="run-analysis">Run the analysis</button></p>
<div id="analysis"></div>
</section>
<script src="/researcher.js" defer></script>
</body>
</html>
"#;
