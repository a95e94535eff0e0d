// The studio: a kitchen drawn in the editor (kitchen.js) becomes a
// scenario file (the studio wasm's `draft`), the task formula comes from
// the kitchen in the study's pattern or from the researcher (checked on
// every key, with its caret), and the scenario is synthesized by the
// synthesis crate compiled to wasm (`studio_wasm.js`, never loaded by the
// participant's page) on every change, with the same tables and messages
// as `adviser synth`; a mistake in the map is marked at its cell.
// `window.__studio` is the browser tests' hook.

import init, { synthesize, check_formula, draft, ingredient_icon, preview, Play } from "./studio_wasm.js";
import { KitchenEditor, emptyKitchen, studyKitchen } from "./kitchen.js";
import { PlayBoard, moveWord } from "./play.js";

const $ = (id) => document.getElementById(id);
const hook = { ready: false, runs: 0, last: null };
window.__studio = hook;

let file = "scenario.toml";
let timer = 0;

function row(name, value) {
  const tr = document.createElement("tr");
  const th = document.createElement("th");
  th.textContent = name;
  const td = document.createElement("td");
  td.textContent = value;
  tr.append(th, td);
  return tr;
}

function states(s) {
  return `${s.player1} player-1, ${s.player2} player-2, ${s.random} random`;
}

function show(r) {
  const status = $("status");
  $("error").hidden = r.ok;
  $("summary").hidden = !r.ok;
  $("humans").hidden = $("humans-title").hidden = !(r.ok && r.humans);
  $("download-tables").disabled = !r.ok;
  $("pt-start").disabled = !r.ok;
  $("publish").disabled = !r.ok;
  if (!r.ok) {
    status.className = "status bad";
    status.textContent = r.limit ? "Over the size limit" : `A mistake at line ${r.line}, column ${r.column}`;
    $("error").textContent = r.rendered;
    if (!r.limit) {
      // Place it: the text area selects what the message is about.
      const area = $("scenario");
      area.setSelectionRange(r.start, Math.max(r.end, r.start + 1));
    }
    return;
  }
  const s = r.summary;
  status.className = "status ok";
  status.textContent = `Synthesized ${r.scenario} in ${r.page_ms.toFixed(1)} ms`;
  const body = $("summary").tBodies[0];
  body.replaceChildren(
    row("scenario", `${r.scenario} (${r.title})`),
    row("DFA states", s.dfa_states),
    row("robot", `${s.robot_states} states, ${s.robot_actions} actions`),
    row("game (Def. 9)", states(s.states)),
    row("after safety", states(s.states_after_safety)),
    row(
      "safety assumption",
      s.robot_wins_alone ? "none needed: the robot wins alone" : `${s.safety_edges} edges at ${s.safety_states} player-2 states`,
    ),
    row(
      "fairness assumption",
      s.robot_wins_alone
        ? "none needed"
        : `${s.fairness_edges} edges${s.fairness_proven_minimum === true ? " (proven minimum)" : s.fairness_proven_minimum === false ? " (minimum not proven within the budget)" : " (locally minimal)"}`,
    ),
    row("NextMove", r.next_move_error ? `none: ${r.next_move_error}` : "planned"),
    row("content hash", r.content_hash),
    row(
      "timings (ms)",
      Object.entries(r.timings_ms)
        .map(([k, v]) => `${k} ${v.toFixed(1)}`)
        .join(", "),
    ),
  );
  if (r.humans) $("humans").textContent = JSON.stringify(r.humans, null, 2);
}

function run() {
  const src = $("scenario").value;
  const t0 = performance.now();
  const r = JSON.parse(synthesize(src, file));
  r.page_ms = performance.now() - t0;
  hook.runs += 1;
  hook.last = r;
  show(r);
  runPreview(r);
  return r;
}

// --- the advice, step by step -----------------------------------------------
const PREVIEW_STEPS = 60;
let previewed = null;

function runPreview(r) {
  previewed = null;
  $("preview").tBodies[0].replaceChildren();
  if (!r.ok) {
    $("pv-message").textContent = "";
    editor.markHere(null);
    return;
  }
  const p = JSON.parse(preview(r.tables, $("pv-bot").value, 7, PREVIEW_STEPS));
  hook.preview = p;
  if (!p.ok) {
    $("pv-message").textContent = p.message;
    editor.markHere(null);
    return;
  }
  $("pv-message").textContent = "";
  previewed = p;
  $("pv-step").max = String(p.steps.length - 1);
  showStep();
}

function listed(xs) {
  return xs && xs.length ? xs.join(", ") : "";
}

function adviceText(condition, a, arrow) {
  if (!a || a.kind === "none") return arrow ? `arrow: ${arrow}` : "nothing";
  if (a.kind === "next-move") return `black arrow: ${arrow ?? moveWord(a.human_move)}`;
  const parts = [];
  if (a.forbidden?.length) parts.push(`red cross on ${listed(a.forbidden)}`);
  if (a.encouraged?.length) parts.push(`green arrow to ${listed(a.encouraged)}`);
  if (condition === "text") return `"${a.sentence}"` + (parts.length ? ` (${parts.join("; ")})` : "");
  return parts.join("; ") || "nothing";
}

function pose(p) {
  const at = `(${p.pos.x},${p.pos.y})`;
  if (!p.reach) return at;
  return `${at} reaching into ${p.reach === "plate" ? "the plate" : `tray ${p.reach.tray ?? JSON.stringify(p.reach)}`}`;
}

function showStep() {
  if (!previewed) return;
  const i = Math.min(Number($("pv-step").value), previewed.steps.length - 1);
  $("pv-at").textContent = String(i);
  const s = previewed.steps[i];
  const v = s.view;
  const rows = [];
  // One human: the view's `human`; several: `humans`, and each condition's advice per human.
  const humans = v.humans ?? [v.human];
  const held = v.human_inventories ?? [v.human_inventory];
  humans.forEach((h, k) => {
    const who = humans.length > 1 ? `human ${k + 1}` : "the participant";
    rows.push(row(who, `${pose(h)}, holding ${listed(held[k]) || "nothing"}`));
  });
  rows.push(row("the robot", `${pose(v.robot)}, next: ${v.robot_next}`));
  const per = (c, advice, arrow) =>
    Array.isArray(advice)
      ? advice.map((a, k) => `${k + 1}: ${adviceText(c, a, null)}`).join(" | ")
      : adviceText(c, advice, arrow);
  for (const c of ["least-limiting", "text", "no-advice"]) rows.push(row(c, per(c, s.shown[c].advice, s.shown[c].arrow)));
  const n = s.shown["next-move"];
  if (n.message) rows.push(row("next-move", `not shown: ${n.message}`));
  else {
    const where = n.humans ? n.humans.map(pose).join(", ") : pose(n.human);
    rows.push(row("next-move", `${per("next-move", n.advice, n.arrow)} (its participants at ${where})`));
  }
  if ("why" in s) {
    const w = s.why;
    const cubes = (f, e) =>
      [f.length ? `never now ${f.map((c) => `(${c})`).join(", ")}` : "",
       e.length ? `eventually one of ${e.map((c) => `(${c})`).join(", ")}` : ""]
        .filter(Boolean).join("; ") || "nothing";
    rows.push(row(
      "why",
      w
        ? `the assumption at robot ${w.robot}, ${w.action}, DFA state ${w.dfa}: ${cubes(w.forbidden, w.encouraged)}`
        : `the robot assumes nothing of the ${humans.length > 1 ? "humans" : "participant"} here`,
    ));
    // Several humans: each one's part of the split (in the order the step uses).
    if (w && w.humans) {
      const order = w.order === null || w.order === undefined ? "the same in every order" : `order ${w.order}`;
      w.humans.forEach((p, k) => rows.push(row(`why, human ${k + 1}`, `its part (${order}): ${cubes(p.forbidden, p.encouraged)}`)));
    }
  }
  $("preview").tBodies[0].replaceChildren(...rows);
  editor.markHere([humans[0].pos.x, humans[0].pos.y]);
}

function download(name, text, type) {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

// --- publish to the study server ---------------------------------------------
/** Send the scenario to the server this page came from (`POST publish`,
 * with the studio's cookie); what it answered is shown and kept in the hook. */
async function publish() {
  const out = $("publish-status");
  const detail = $("publish-error");
  detail.hidden = true;
  out.className = "status";
  out.textContent = "Publishing…";
  const bad = (text, more) => {
    out.className = "status bad";
    out.textContent = text;
    detail.hidden = !more;
    detail.textContent = more || "";
  };
  let r;
  try {
    r = await fetch("publish", {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      credentials: "same-origin",
      body: JSON.stringify({ scenario_toml: $("scenario").value, file }),
    });
  } catch (e) {
    hook.published = { status: 0 };
    return bad(`The study server cannot be reached (${e.message}); nothing was published.`);
  }
  let d = {};
  try { d = await r.json(); } catch (e) { d = {}; }
  hook.published = { status: r.status, ...d };
  if (r.ok) {
    out.className = "status ok";
    out.textContent = d.new
      ? `Published as version ${d.number} of the study's scenario: new sessions get it from now on.`
      : `The study had these tables already (version ${d.number}); new sessions get it again from now on.`;
  } else if (r.status === 401) {
    bad("The researcher token is not valid (it was renewed?): open /studio/ again and give the token. Nothing was published.");
  } else if (d.code) {
    bad(`The server refused it (${d.code}); nothing was published.`, d.message);
  } else {
    bad("This studio is not served by a study server (adviser serve), so it cannot publish: download the scenario instead.");
  }
}

function checkFormula() {
  const text = $("formula").value;
  const out = $("formula-check");
  if (!text.trim()) {
    out.textContent = "";
    return;
  }
  const r = JSON.parse(check_formula(text));
  out.className = r.ok ? "" : "error";
  out.textContent = r.ok ? `propositions: ${r.propositions.join(", ")}\nreads as: ${r.formula}` : r.rendered;
}

try {
  await init({ module_or_path: new URL("studio_wasm_bg.wasm", import.meta.url) });
} catch (e) {
  $("status").className = "status bad";
  $("status").textContent = `The synthesis cannot start in this browser: ${e}`;
  console.error(e);
  throw e;
}
$("scenario").addEventListener("input", () => {
  clearTimeout(timer);
  timer = setTimeout(run, 120);
});
$("formula").addEventListener("input", checkFormula);
$("file").addEventListener("change", async (ev) => {
  const f = ev.target.files[0];
  if (!f) return;
  file = f.name;
  $("scenario").value = await f.text();
  run();
});
$("download-tables").addEventListener("click", () => {
  if (hook.last?.ok) download(`${hook.last.scenario}.json`, hook.last.tables, "application/json");
});
$("download-scenario").addEventListener("click", () => download(file, $("scenario").value, "text/plain"));
$("publish").addEventListener("click", () => publish());
// --- the kitchen and the task ---------------------------------------------
const iconCache = new Map();
const icon = (name) => {
  if (!iconCache.has(name)) iconCache.set(name, ingredient_icon(name));
  return iconCache.get(name);
};

/** Where a synthesis mistake falls in the map: its cell, or null. */
function cellOf(r, d, k) {
  if (r.ok || r.limit) return null;
  for (let i = 0; i < d.rows_at.length; i++) {
    const x = r.start - d.rows_at[i];
    if (x >= 0 && x < k.w) return [x, k.h - 1 - i];
  }
  return null;
}

function checkTask() {
  const text = $("task").value;
  const r = JSON.parse(check_formula(text));
  $("task-check").className = r.ok ? "" : "error";
  $("task-check").textContent = r.ok ? `reads as: ${r.formula}` : r.rendered;
  return r;
}

function fromKitchen(d) {
  const r = JSON.parse(draft(JSON.stringify(d)));
  if (!r.ok) {
    $("status").textContent = r.message;
    return;
  }
  hook.draft = r;
  if (editor.k.formula === null) {
    $("task").value = r.formula;
    checkTask();
  }
  $("props").replaceChildren(...r.propositions.map((p) => {
    const b = document.createElement("button");
    b.type = "button";
    b.textContent = p;
    b.addEventListener("click", () => {
      const t = $("task");
      const [a, z] = [t.selectionStart, t.selectionEnd];
      t.value = t.value.slice(0, a) + p + t.value.slice(z);
      t.focus();
      t.setSelectionRange(a + p.length, a + p.length);
      t.dispatchEvent(new Event("input"));
    });
    return b;
  }));
  $("scenario").value = r.toml;
  file = `${d.id || "scenario"}.toml`;
  const s = run();
  editor.markBad(cellOf(s, r, editor.k));
}

const editor = new KitchenEditor($("kitchen"), { icon, onChange: fromKitchen });
hook.editor = editor;
let taskTimer = 0;
$("task").addEventListener("input", () => {
  checkTask();
  editor.k.formula = $("task").value;
  clearTimeout(taskTimer);
  taskTimer = setTimeout(() => editor.changed(), 150);
});
$("pv-step").addEventListener("input", showStep);
$("pv-bot").addEventListener("change", () => runPreview(hook.last));
$("task-pattern").addEventListener("click", () => {
  editor.k.formula = null;
  editor.changed();
});
$("new-kitchen").addEventListener("click", () => editor.load(emptyKitchen()));
$("study-kitchen").addEventListener("click", () => editor.load(studyKitchen()));

// --- the play-test ----------------------------------------------------------
const board = new PlayBoard($("play"), { Play, icon, onStep: () => ($("pt-log").disabled = false) });
/** The tables the play-test plays (those of the last synthesis when it started). */
let played = null;
function startPlay() {
  if (!hook.last?.ok) return "nothing synthesized to play";
  played = hook.last;
  const why = board.start(played.tables, $("pt-condition").value, $("pt-bot").value);
  $("pt-log").disabled = true;
  return why;
}
$("pt-start").addEventListener("click", startPlay);
$("pt-log").addEventListener("click", () => {
  if (played) download(`${played.scenario}-${$("pt-condition").value}.jsonl`, board.log(), "application/x-ndjson");
});
hook.play = {
  start: (condition, bot = "compliant") => {
    $("pt-condition").value = condition;
    $("pt-bot").value = bot;
    return startPlay();
  },
  press: (key) => board.press(key),
  view: () => board.view(),
  log: () => board.log(),
};

hook.synthesize = (src, name = "scenario.toml") => {
  $("scenario").value = src;
  file = name;
  return run();
};
hook.ready = true;
editor.changed();
