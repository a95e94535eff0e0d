// adviser: the participant flow around the game. With a study server it
// runs consent -> game -> questionnaire -> completion code, and keeps every
// log line in localStorage until the server has acknowledged it (batches
// during play, retried with backoff, also after a reload or a crash of the
// tab). Without a server (a static build) the game plays in pilot mode.
"use strict";

import { Outbox } from "./outbox.js";

/** The flow's timings, in milliseconds (the outbox's are in outbox.js). */
const TIMING = Object.freeze({
  /** How often the connection banner is refreshed and the outbox nudged. */
  BANNER_MS: 2000,
  /** "Saved." stays this long before the questionnaire. */
  SAVED_MS: 400,
  /** The completion page waits this long before the platform's redirect. */
  REDIRECT_MS: 3000,
  /** Retries of the questionnaire and the finish start here and double up to this. */
  RETRY_FIRST_MS: 500,
  RETRY_MAX_MS: 15000,
  /** Retries of the study's description at start double up to this. */
  STUDY_RETRY_MAX_MS: 10000,
  /** A room's socket reconnects after this, doubling up to the next. */
  ROOM_RETRY_MAX_MS: 4000,
  /** A room's socket pings this often (the server drops one silent for 10 s). */
  ROOM_PING_MS: 3000,
  /** The game's end screen stays this long before the questionnaire. */
  END_MS: 1500,
});

const params = new URLSearchParams(location.search);
const $ = (id) => document.getElementById(id);

// The page's words, in the participant's language (the study server's
// language file, `api/study`'s `text.page`): t("key", { name: value }).
let words = {};
function t(key, values) {
  let s = words[key];
  if (s === undefined) return key;
  for (const [k, v] of Object.entries(values || {})) s = s.split(`{${k}}`).join(String(v));
  return s;
}

// The languages this browser asks for, best first (`?lang=` before them).
function wantedLanguages() {
  const list = [params.get("lang"), ...(navigator.languages || [navigator.language])].filter(Boolean);
  return list.map((l) => l.toLowerCase().split("-")[0]).join(",");
}

// Put the study's words on the page: every element marked data-t, the
// language of the document, the redirect note with its link.
function applyWords(study) {
  words = study.text.page;
  document.documentElement.lang = study.language;
  for (const el of document.querySelectorAll("[data-t]")) el.textContent = t(el.dataset.t);
  const note = $("redirect-note");
  const [before, after] = t("redirect_note").split("{link}");
  const link = $("redirect-link");
  link.textContent = t("redirect_link");
  note.replaceChildren(document.createTextNode(before), link, document.createTextNode(after === undefined ? "" : after));
}
const pages = ["page-consent", "page-sound", "page-check", "page-lobby", "page-saving", "page-questionnaire", "page-done", "page-error"];

function show(page) {
  document.body.className = page === "game" ? "game" : "flow";
  for (const p of pages) $(p).hidden = p !== page;
  if (page === "game") $("glcanvas").focus();
}

function fail(message) {
  $("flow-error-text").textContent = message;
  show("page-error");
}

// The game comes in three builds: `game` for one human, `seat` for a seat
// in a room of several (the server runs the session), `crowd` for several
// humans on one screen (pilots); a page loads the one its session needs, so
// a participant never loads code that session does not run.
const buildFor = (humans, room) => ((humans || 1) > 1 ? (room ? "seat" : "crowd") : "game");

// The game is fetched and compiled while the participant reads the consent
// text (prepareGame), so that its start screen appears at once afterwards.
const prepared = {};
function prepareGame(build) {
  if (prepared[build]) return prepared[build];
  const wasm = `${build}_bg.wasm`;
  const glue = import(`./${build}.js`);
  const module = typeof WebAssembly.compileStreaming === "function"
    ? WebAssembly.compileStreaming(fetch(wasm)).catch(() => null)
    : Promise.resolve(null);
  prepared[build] = { glue, module, wasm };
  return prepared[build];
}

let gameLoaded = false;
async function loadGame(build) {
  if (gameLoaded) return;
  gameLoaded = true;
  const canvas = $("glcanvas");
  canvas.addEventListener("click", () => canvas.focus());
  const { glue, module, wasm } = prepareGame(build);
  await glue;
  const compiled = await module;
  if (compiled) {
    // gl.js's loader fetches the wasm and compiles it; hand it the module
    // compiled during consent instead, without a second request (both
    // overrides undo themselves on their first call, which is gl.js's).
    const fetch0 = window.fetch;
    window.fetch = (url, init) => {
      if (url !== wasm) return fetch0(url, init);
      window.fetch = fetch0;
      return Promise.resolve(new Response(null));
    };
    const compileStreaming = WebAssembly.compileStreaming;
    WebAssembly.compileStreaming = () => {
      WebAssembly.compileStreaming = compileStreaming;
      return Promise.resolve(compiled);
    };
  }
  // gl.js's loader; the glue above registered itself as its plugin.
  window.load(wasm);
  canvas.focus();
}

// `tables/<name>.json` (a session's or room's own scenario version) -> its name.
const tablesName = (path) => (path || "").replace(/^tables\/(.+)\.json$/, "$1");

async function api(method, path, body) {
  const init = { method, headers: {}, cache: "no-store" };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  const r = await fetch(path, init);
  let data = null;
  try { data = await r.json(); } catch (e) { data = null; }
  return { status: r.status, ok: r.ok, data: data || {} };
}

function banner(outbox) {
  const b = $("net-banner");
  const long = outbox.lost();
  b.hidden = !long;
  if (long) b.textContent = t("net_lost");
}

// --- pilot mode ----------------------------------------------------------------
async function pilot() {
  show("game");
  await withSound(new URLSearchParams(location.search).get("condition"));
  await loadGame(buildFor(Number(params.get("humans")) || 1, false));
}

// The sound condition's audio module, loaded only for it.
async function withSound(condition) {
  if (condition === "sound") await import("./sound.js");
}

// An ending other than the code of a finished session (declined consent,
// failed check, timed out) or with its own message (partner lost): the
// outcome's message, its code if the study gives one, and its redirect.
let endingShown = false;
function showEnding(ending) {
  if (endingShown) return;
  endingShown = true;
  $("done-title").textContent = ending.message;
  $("code-lines").hidden = !ending.completion_code;
  $("completion-code").textContent = ending.completion_code || "";
  $("no-code-note").hidden = !!ending.completion_code;
  document.body.dataset.outcome = ending.outcome;
  show("page-done");
  if (ending.redirect) {
    $("redirect-link").href = ending.redirect;
    $("redirect-note").hidden = false;
    setTimeout(() => location.assign(ending.redirect), TIMING.REDIRECT_MS);
  }
}

// --- study mode ------------------------------------------------------------------
async function studyFlow(study) {
  applyWords(study);
  document.title = study.title;
  $("study-title").textContent = study.title;
  prepareGame(buildFor(study.humans, true));
  const stateKey = `adviser-flow:${study.id}`;
  const urlPid = params.get("PROLIFIC_PID") || params.get("pid");
  const remembered = JSON.parse(localStorage.getItem(stateKey) || "null");
  const ids = { study_id: params.get("STUDY_ID") || undefined, session_id: params.get("SESSION_ID") || undefined };

  async function enter(info) {
    localStorage.setItem(stateKey, JSON.stringify({ pid: info.participant_id, session: info.session }));
    if (info.language && info.language !== study.language) {
      // A session keeps the language it began in (its log's): the page follows it.
      const other = await loadStudy(info.language);
      if (other) {
        study = other;
        applyWords(study);
        document.title = study.title;
        $("page-questionnaire").replaceChildren();
      }
    }
    if (info.finished) return finish(info);
    if (info.ending) return showEnding(info.ending);
    if (info.time_left_ms !== null && info.time_left_ms !== undefined) {
      // At the study's time limit the server ends the session: ask it, and show the ending.
      setTimeout(async () => {
        try {
          const r = await api("GET", `api/sessions/${info.session}`);
          if (r.ok && r.data.ending) showEnding(r.data.ending);
        } catch (e) { /* offline: the next request shows it */ }
      }, info.time_left_ms + 500);
    }
    if (info.sound_check && !info.sound_check.heard) return soundCheck(info, info.sound_check);
    return checkThenBegin(info);
  }

  // The comprehension check if it is still to pass, then the game.
  function checkThenBegin(info) {
    if (info.check && !info.check.passed) return check(info);
    return begin(info);
  }

  // The sound condition's sound check: Play plays the tones the server
  // chose for this try; the participant says how many they heard (or
  // none). Wrong: another try with other tones, until the tries run out
  // (then the server ends the session: the participant cannot take part).
  async function soundCheck(info, sc) {
    await withSound("sound");
    show("page-sound");
    const form = $("sound-form");
    const error = $("sound-error");
    let audio = window.adviserAudio && window.adviserAudio.failed ? window.adviserAudio.reason : "";
    let played = false;
    $("sound-play").onclick = async () => {
      $("sound-play").disabled = true;
      try { audio = await window.adviserAudio.checkTone(sc.tones); } catch (e) { audio = String(e && e.message ? e.message : e); }
      $("sound-play").disabled = false;
      played = true;
      error.textContent = "";
    };
    form.onsubmit = async (e) => {
      e.preventDefault();
      const on = form.querySelector("input[name=tones]:checked");
      if (!on || !played) { error.textContent = t("sound_choose"); (played ? form.querySelector("input[name=tones]") : $("sound-play")).focus(); return; }
      const button = form.querySelector("button[type=submit]");
      button.disabled = true;
      let res;
      try { res = await api("POST", `api/sessions/${info.session}/sound-check`, { answer: Number(on.value), audio: String(audio || "none").slice(0, 200) }); } catch (err) { res = null; }
      button.disabled = false;
      if (!res) { error.textContent = t("unreachable"); return; }
      if (res.data.ending) return showEnding(res.data.ending);
      if (!res.ok) { error.textContent = res.data.message || t("refused", { status: res.status }); return; }
      if (res.data.heard) return checkThenBegin(info);
      sc = res.data;
      played = false;
      on.checked = false;
      const left = sc.tries_left;
      error.textContent = t("sound_wrong", { tries: left === 1 ? t("check_last_try") : t("check_tries_left", { n: left }) });
      $("sound-play").focus();
    };
  }

  // The comprehension check: the legend and questions of this session's
  // condition; a wrong answer shows the explanation again, until the tries run out.
  async function check(info) {
    let r;
    try { r = await api("GET", `api/sessions/${info.session}/check`); } catch (e) { r = null; }
    if (!r || !r.ok) {
      if (r && r.data.ending) return showEnding(r.data.ending);
      return fail(t("check_load_failed"));
    }
    const page = $("page-check");
    page.innerHTML = r.data.html;
    show("page-check");
    const form = $("check-form");
    const error = $("check-error");
    form.onsubmit = async (e) => {
      e.preventDefault();
      const answers = {};
      const boxes = Array.from(form.querySelectorAll("[data-check]"));
      for (const box of boxes) {
        const on = box.querySelector("input:checked");
        if (!on) { error.textContent = t("check_answer_every"); box.querySelector("input").focus(); return; }
        answers[box.dataset.check] = Number(on.value);
      }
      const button = form.querySelector("button[type=submit]");
      button.disabled = true;
      let res;
      try { res = await api("POST", `api/sessions/${info.session}/check`, { answers }); } catch (err) { res = null; }
      button.disabled = false;
      if (!res) { error.textContent = t("unreachable"); return; }
      if (res.data.ending) return showEnding(res.data.ending);
      if (!res.ok) { error.textContent = res.data.message || t("refused", { status: res.status }); return; }
      if (res.data.passed) return begin(info);
      for (const box of boxes) {
        const wrong = res.data.wrong.includes(box.dataset.check);
        box.classList.toggle("wrong", wrong);
        const why = box.querySelector(".check-explanation");
        if (why) why.hidden = !wrong;
      }
      const n = res.data.wrong.length;
      const left = res.data.tries_left;
      const tries = left === 1 ? t("check_last_try") : t("check_tries_left", { n: left });
      error.textContent = `${n === 1 ? t("check_wrong_one") : t("check_wrong_many", { n })} ${t("check_try_again", { tries })}`;
      form.querySelector(".check-legend").classList.add("again");
      form.querySelector(".wrong input").focus();
    };
  }

  async function begin(info) {
    if ((study.humans || 1) > 1) return info.ended ? questionnaire(info) : room(info);
    const outbox = new Outbox(info.session, { post: (path, body) => api("POST", path, body) });
    outbox.listeners.push(banner, (ob) => { if (ob.ending) showEnding(ob.ending); });
    setInterval(() => { banner(outbox); outbox.flush(); }, TIMING.BANNER_MS);
    window.addEventListener("online", () => outbox.flush());
    if (info.ended && outbox.pending.length === 0) return questionnaire(info, outbox);
    // Resume: the server's lines, then any this browser still holds.
    let lines = [];
    if (info.stored > 0) {
      const r = await api("GET", `api/sessions/${info.session}/log`);
      if (!r.ok) return fail(t("log_load_failed"));
      lines = r.data.lines;
    }
    if (outbox.acked > lines.length) outbox.acked = lines.length; // never skip what the server lacks
    if (outbox.acked < lines.length) {
      outbox.pending = outbox.pending.slice(lines.length - outbox.acked);
      outbox.acked = lines.length;
    }
    outbox.persist();
    const all = lines.concat(outbox.pending);
    outbox.flush();
    if (all.length > 0 && all[all.length - 1].startsWith('{"end"')) return saving(info, outbox);
    window.adviserLine = (n, text) => {
      outbox.push(n, text);
      if (text.startsWith('{"end"')) saving(info, outbox);
    };
    window.adviserStudy = {
      condition: info.condition,
      seed: info.seed,
      participant_id: info.participant_id,
      study_id: info.study_id || undefined,
      session_id: info.session_id || undefined,
      duration_s: info.duration_s,
      // The game loads tables/<scenario>.json: the session's own version's.
      scenario: tablesName(info.tables) || info.scenario,
      resume: all,
      language: info.language,
      text: study.text.game,
    };
    window.adviserFlow = { session: info.session, outbox };
    show("game");
    await withSound(info.condition);
    await loadGame("game");
  }

  // A room (several participants per game): the lobby, then the game of
  // this participant's seat. The server runs the room; this page carries its
  // messages between the socket and the game (window.adviserRoom) and
  // reconnects the socket with backoff; the server gives a reconnected seat
  // its whole state back.
  function room(info) {
    show("page-lobby");
    const inbox = [];
    let ws = null;
    let delay = TIMING.RETRY_FIRST_MS;
    let opened = false;
    let failures = 0;
    let playing = false;
    let ended = false;
    // `sent` and `seen` keep the times (ms since the epoch) of the last
    // moves sent and of partners' moves received, for the browser test.
    const times = { sent: [], seen: [] };
    const keep = (list, item) => { list.push(item); if (list.length > 200) list.shift(); };
    window.adviserRoom = {
      take() { return inbox.splice(0); },
      // A move while the socket is down is dropped: the seat waits, as the server says.
      send(text) {
        if (!ws || ws.readyState !== WebSocket.OPEN) return;
        ws.send(text);
        if (text.includes('"move"')) keep(times.sent, Date.now());
      },
      times,
    };
    const base = location.pathname.replace(/[^/]*$/, "");
    const url = `${location.protocol === "https:" ? "wss:" : "ws:"}//${location.host}${base}api/room/socket?session=${info.session}`;
    const netBanner = (down) => {
      const b = $("net-banner");
      b.hidden = !down;
      if (down) b.textContent = t("net_room");
    };
    function play(m) {
      playing = true;
      window.adviserStudy = {
        condition: m.condition,
        seed: 0,
        participant_id: info.participant_id,
        study_id: info.study_id || undefined,
        session_id: info.session_id || undefined,
        duration_s: info.duration_s,
        scenario: tablesName(m.tables) || info.scenario,
        resume: [],
        room: { seat: m.seat, humans: m.humans },
        language: info.language,
        text: study.text.game,
      };
      show("game");
      withSound(m.condition).then(() => loadGame("seat"));
    }
    function connect() {
      ws = new WebSocket(url);
      ws.onopen = () => { opened = true; failures = 0; delay = TIMING.RETRY_FIRST_MS; netBanner(false); };
      // A ping now and then: the server takes a silent socket for a dropped one.
      const beat = setInterval(() => { if (ws.readyState === WebSocket.OPEN) ws.send('{"type":"ping"}'); }, TIMING.ROOM_PING_MS);
      ws.addEventListener("close", () => clearInterval(beat));
      ws.onmessage = (e) => {
        let m;
        try { m = JSON.parse(e.data); } catch (err) { return; }
        if (m.type === "lobby") {
          const clock = (ms) => { const s = Math.max(0, Math.floor(ms / 1000)); return `${Math.floor(s / 60)}:${String(s % 60).padStart(2, "0")}`; };
          const left = m.timeout_ms ? ` ${t("lobby_partner_in", { left: clock(m.timeout_ms - m.waited_ms) })}` : "";
          $("lobby-status").textContent = t("lobby_status", { waiting: m.waiting, waited: clock(m.waited_ms) }) + left;
          return;
        }
        if (m.type === "matched" && !playing) play(m);
        if (m.type === "pending") keep(times.seen, { seat: m.seat, round: m.round, at: Date.now() });
        inbox.push(e.data);
        if (m.type === "end") {
          ended = true;
          ws.close();
          // A room that could not go on ends the session (room-failed): its ending, not the questionnaire.
          setTimeout(async () => {
            try {
              const r = await api("GET", `api/sessions/${info.session}`);
              if (r.ok && r.data.ending) return showEnding(r.data.ending);
            } catch (err) { /* the questionnaire asks again */ }
            questionnaire(info);
          }, TIMING.END_MS);
        }
      };
      ws.onclose = async () => {
        if (ended) return;
        netBanner(opened);
        failures += 1;
        if (failures >= 4 && failures % 4 === 0) {
          // Refused again and again: is the session still there?
          try {
            const r = await api("GET", `api/sessions/${info.session}`);
            if (r.status === 404) return fail(t("session_unknown"));
            if (r.ok && r.data.ended) { ended = true; return questionnaire(info); }
          } catch (err) { /* the server is away: keep trying */ }
        }
        setTimeout(connect, delay);
        delay = Math.min(delay * 2, TIMING.ROOM_RETRY_MAX_MS);
      };
    }
    connect();
  }

  function saving(info, outbox) {
    show("page-saving");
    const status = $("save-status");
    const update = () => {
      if (outbox.fatal) { status.textContent = t("save_failed", { reason: outbox.fatal }); return; }
      if (outbox.pending.length === 0) {
        status.textContent = t("saved");
        outbox.listeners = [banner];
        setTimeout(() => questionnaire(info, outbox), TIMING.SAVED_MS);
      } else if (outbox.ending) {
        showEnding(outbox.ending);
      } else {
        status.textContent = outbox.failingSince === null ? t("saving") : t("saving_waiting");
      }
    };
    outbox.listeners = [banner, update];
    update();
    outbox.flush();
  }

  function questionnaire(info) {
    const page = $("page-questionnaire");
    if (!page.firstChild) page.innerHTML = study.questionnaire_html;
    show("page-questionnaire");
    const form = $("questionnaire");
    const error = $("questionnaire-error");
    const pages = Array.from(form.querySelectorAll("section.q-page"));
    const submit = form.querySelector("button[type=submit]");
    // One item's answer: undefined when unanswered.
    const answerOf = (box) => {
      const kind = box.dataset.kind;
      const int = "int" in box.dataset;
      const inputs = Array.from(box.querySelectorAll("input, textarea"));
      if (kind === "scale" || kind === "single") {
        const on = inputs.find((i) => i.checked);
        return on ? (int ? Number(on.value) : on.value) : undefined;
      }
      if (kind === "multiple") {
        const on = inputs.filter((i) => i.checked).map((i) => (int ? Number(i.value) : i.value));
        return on.length ? on : undefined;
      }
      const v = inputs[0].value.trim();
      if (v === "") return undefined;
      return kind === "number" ? Number(v) : inputs[0].value;
    };
    // The first item in `boxes` that is not answered as it must be, with a message.
    const problem = (boxes) => {
      for (const box of boxes) {
        const v = answerOf(box);
        const first = box.querySelector("input, textarea");
        if (v === undefined) {
          if ("required" in box.dataset) return [first, t("questionnaire_required")];
          continue;
        }
        if (box.dataset.kind === "number") {
          const lo = Number(first.min), hi = Number(first.max);
          if (!Number.isInteger(v) || v < lo || v > hi) return [first, t("questionnaire_number", { min: lo, max: hi })];
        }
        if (box.dataset.kind === "multiple") {
          const hint = box.querySelector(".hint");
          const lo = Number(hint.dataset.min), hi = Number(hint.dataset.max);
          if (v.length < lo || v.length > hi) return [first, lo === hi ? t("questionnaire_choose", { n: lo }) : t("questionnaire_choose_range", { min: lo, max: hi })];
        }
      }
      return null;
    };
    let current = 0;
    const showPage = (i) => {
      current = i;
      pages.forEach((p, k) => { p.hidden = k !== i; });
      submit.hidden = i !== pages.length - 1;
      error.textContent = "";
      const first = pages[i].querySelector("input, textarea");
      if (first) first.focus();
    };
    if (pages.length) {
      showPage(0);
      form.addEventListener("click", (e) => {
        const nav = e.target.closest("button[data-q]");
        if (!nav) return;
        if (nav.dataset.q === "back") return showPage(current - 1);
        const bad = problem(pages[current].querySelectorAll("[data-item]"));
        if (bad) {
          error.textContent = bad[1];
          bad[0].focus();
          return;
        }
        showPage(current + 1);
      });
    }
    form.onsubmit = async (e) => {
      e.preventDefault();
      const answers = {};
      const boxes = Array.from(form.querySelectorAll("[data-item]"));
      for (const box of boxes) {
        const v = answerOf(box);
        if (v !== undefined) answers[box.dataset.item] = v;
      }
      const bad = problem(boxes);
      if (bad) {
        const page = pages.findIndex((p) => p.contains(bad[0]));
        if (page >= 0 && page !== current) showPage(page);
        error.textContent = bad[1];
        bad[0].focus();
        return;
      }
      const button = submit;
      button.disabled = true;
      error.textContent = t("sending");
      for (let delay = TIMING.RETRY_FIRST_MS; ; delay = Math.min(delay * 2, TIMING.RETRY_MAX_MS)) {
        try {
          const r = await api("POST", `api/sessions/${info.session}/questionnaire`, { answers });
          if (r.ok) break;
          if (r.data.ending) return showEnding(r.data.ending);
          if (r.status >= 400 && r.status < 500) {
            error.textContent = r.data.message || t("questionnaire_check");
            button.disabled = false;
            return;
          }
        } catch (err) { /* retry */ }
        error.textContent = t("sending_waiting");
        await new Promise((res) => setTimeout(res, delay));
      }
      finish(info);
    };
  }

  async function finish(info) {
    for (let delay = TIMING.RETRY_FIRST_MS; ; delay = Math.min(delay * 2, TIMING.RETRY_MAX_MS)) {
      try {
        const r = await api("POST", `api/sessions/${info.session}/finish`, {});
        if (r.ok) {
          if (r.data.ending && r.data.ending.outcome !== "finished") return showEnding(r.data.ending);
          $("completion-code").textContent = r.data.completion_code;
          show("page-done");
          if (r.data.redirect) {
            $("redirect-link").href = r.data.redirect;
            $("redirect-note").hidden = false;
            setTimeout(() => location.assign(r.data.redirect), TIMING.REDIRECT_MS);
          }
          return;
        }
        if (r.data.ending) return showEnding(r.data.ending);
        if (r.status === 409 && (r.data.missing || []).includes("questionnaire")) return questionnaire(info);
        if (r.status >= 400 && r.status < 500) return fail(r.data.message || t("not_completed"));
      } catch (e) { /* retry */ }
      await new Promise((res) => setTimeout(res, delay));
    }
  }

  // A reload (or a crash of the tab) comes back to the same session.
  if (remembered && (!urlPid || urlPid === remembered.pid)) {
    try {
      const r = await api("GET", `api/sessions/${remembered.session}`);
      if (r.ok) return enter(r.data);
    } catch (e) { /* fall through to the consent page */ }
  }

  $("consent-text").innerHTML = study.consent_html;
  $("pid-field").hidden = !!urlPid;
  show("page-consent");
  prepareGame(buildFor(study.humans, true));
  const form = $("consent-form");
  $("decline").onclick = async () => {
    const error = $("consent-error");
    const body = { participant_id: urlPid || $("participant_id").value.trim() || "(not given)", ...ids, language: study.language };
    if (params.get("pilot")) { body.pilot = params.get("pilot"); body.condition = params.get("condition") || undefined; }
    for (let delay = TIMING.RETRY_FIRST_MS; ; delay = Math.min(delay * 2, TIMING.RETRY_MAX_MS)) {
      try {
        const r = await api("POST", "api/declines", body);
        if (r.ok) return showEnding(r.data.ending);
        if (r.status >= 400 && r.status < 500) { error.textContent = r.data.message || t("refused", { status: r.status }); return; }
      } catch (err) { /* retry */ }
      error.textContent = t("sending_waiting");
      await new Promise((res) => setTimeout(res, delay));
    }
  };
  form.onsubmit = async (e) => {
    e.preventDefault();
    const error = $("consent-error");
    const pid = urlPid || $("participant_id").value.trim();
    if (!pid) { error.textContent = t("pid_missing"); $("participant_id").focus(); return; }
    if (!$("consent").checked) { error.textContent = t("consent_missing"); $("consent").focus(); return; }
    error.textContent = "";
    const body = { participant_id: pid, ...ids, language: study.language };
    if (params.get("condition")) body.condition = params.get("condition");
    if (params.get("pilot")) body.pilot = params.get("pilot"); // a pilot link signs its condition
    let r;
    try {
      r = await api("POST", "api/sessions", body);
    } catch (err) {
      error.textContent = t("unreachable");
      return;
    }
    if (r.ok) return enter(r.data);
    if (r.data.code === "already_participated") return fail(t("already_participated"));
    if (r.data.code === "study_full") return fail(t("study_full"));
    error.textContent = r.data.message || t("refused", { status: r.status });
  };
}

// The study's description in the first of `languages` it runs in (its default otherwise); null when unreachable.
async function loadStudy(languages) {
  try {
    const r = await fetch(`api/study?lang=${encodeURIComponent(languages)}`, { cache: "no-store" });
    if (r.ok) return await r.json();
  } catch (e) { /* retry: the server is there, the connection is not */ }
  return null;
}

async function main() {
  // The study server marks the page it serves; a static copy has no mark (pilot mode).
  const mark = document.querySelector('meta[name="adviser-server"]');
  if (!mark) return pilot();
  let study = null;
  const wanted = wantedLanguages();
  for (let delay = TIMING.RETRY_FIRST_MS; !study; delay = Math.min(delay * 2, TIMING.STUDY_RETRY_MAX_MS)) {
    study = await loadStudy(wanted);
    if (!study) await new Promise((res) => setTimeout(res, delay));
  }
  studyFlow(study);
}

main();
