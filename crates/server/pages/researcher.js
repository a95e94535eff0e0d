// adviser: the researcher page's script. Everything the server sends is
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
  const r = await call("api/researcher/overview");
  overview.innerHTML = await r.text();
}
async function loadFunnel() {
  const f = await (await call("api/researcher/funnel")).json();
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
    // How the sessions ended (declined consents: in the total only, they have no condition).
    const o = c.outcomes || {};
    const ends = [["finished", o.finished], ["partner lost", o["partner-lost"]], ["failed the check", o["failed-check"]],
      ["could not hear the sound check", o["cannot-take-part"]], ["timed out", o["timed-out"]], ["room failed", o["room-failed"]]];
    if (name === "all") ends.push(["declined consent", o.declined]);
    const td = cell(tr, ends.filter(([, n]) => n).map(([what, n]) => `${n} ${what}`).join(", "));
    td.dataset.outcomes = JSON.stringify(o);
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
  const d = await (await call("api/researcher/sessions?" + q)).json();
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
    cell(tr, s.version ? String(s.version) : "\u2013", "version").title = s.tables_hash;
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
  const a = await (await call("api/researcher/analysis")).json();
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
    const s = await (await fetch("api/study")).json();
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
      const r = await call("api/export/" + b.dataset.export);
      const url = URL.createObjectURL(await r.blob());
      const a = document.createElement("a");
      a.href = url; a.download = b.dataset.name || b.dataset.export; document.body.appendChild(a); a.click(); a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 10000);
    } else if (b.dataset.scenarioVersion) {
      const v = await (await call("api/researcher/versions/" + b.dataset.scenarioVersion)).json();
      const url = URL.createObjectURL(new Blob([v.scenario_toml], { type: "application/toml" }));
      const a = document.createElement("a");
      a.href = url; a.download = `${v.scenario}-v${v.number}.toml`; document.body.appendChild(a); a.click(); a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 10000);
    } else if (b.dataset.removePilot !== undefined) {
      if (!confirm("Remove every pilot session? Their stored lines and answers are deleted.")) return;
      const d = await (await call("api/pilot-sessions", { method: "DELETE" })).json();
      error.textContent = "";
      await load();
      overview.dataset.removed = String(d.deleted);
    } else if (b.dataset.withdraw) {
      if (!confirm("Withdraw participant " + b.dataset.pid + "? Every stored line and answer of this session is deleted.")) return;
      await call("api/sessions/" + b.dataset.withdraw, { method: "DELETE" });
      await load();
    }
  } catch (err) { error.textContent = err.message; }
});
fillConditions();
load();
