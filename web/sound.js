// adviser: the sound condition's earcons, generated with Web Audio (no
// sound files). The game hands over a cue whenever it changes
// (window.adviserSound(json): {on, step, warn: [{tray, pan}], call: [...]});
// this module plays a low buzz panned towards each warned tray at each step
// that has one, and a rising two-note call towards the tray that needs help
// when the call begins and again every CALL_REPEAT_MS while it lasts
// (also while the participant presses no key). Browsers
// start audio only after a gesture: the context resumes on the first key
// press or click. A hidden tab or the game's pause silences it. If audio
// cannot start, the page says so and the session goes on without it.
// window.adviserAudio is the test hook: its events, its state, and the
// sound check's tones. The notes are kitchen::signals' (a test keeps them equal).

const WARN_HZ = 220;
const WARN_MS = 160;
const CALL_HZ = [660, 880];
const CALL_NOTE_MS = 120;
const CALL_REPEAT_MS = 2400;
const CHECK_TONE = [440, 250];
const CHECK_GAP_MS = 350;

const audio = { failed: false, reason: "", events: [], state: () => (ctx ? ctx.state : "none"), checkTone };
window.adviserAudio = audio;

let ctx = null;
let playing = [];
let last = { step: -1, on: false, call: "" };
let lastCallAt = -Infinity;
let lastCue = null;

function fail(reason) {
  if (audio.failed) return;
  audio.failed = true;
  audio.reason = String(reason);
  console.warn("adviser: sound cannot be played:", audio.reason);
  const words = (window.adviserStudy && window.adviserStudy.text) || {};
  const b = document.createElement("div");
  b.id = "sound-banner";
  b.setAttribute("role", "alert");
  b.textContent = words.no_sound || "Sound cannot be played in this browser: you will not hear the robot's advice.";
  b.style.cssText = "position:fixed;left:0;right:0;top:0;padding:0.5rem 1rem;background:#fbe3a6;text-align:center;z-index:10";
  document.body.appendChild(b);
}

try {
  const Ctx = window.AudioContext || window.webkitAudioContext;
  if (!Ctx) throw new Error("this browser has no Web Audio");
  ctx = new Ctx();
} catch (e) {
  fail(e && e.message ? e.message : e);
}

function unlock() {
  if (!ctx || ctx.state === "running" || document.hidden) return Promise.resolve(!!ctx && ctx.state === "running");
  return ctx.resume().then(() => ctx.state === "running", (e) => { fail(e && e.message ? e.message : e); return false; });
}
for (const type of ["keydown", "pointerdown"]) window.addEventListener(type, () => { if (last.on || type === "pointerdown") unlock(); }, true);

function silence() {
  for (const n of playing) { try { n.stop(); } catch (e) { /* already stopped */ } }
  playing = [];
  if (ctx && ctx.state === "running") ctx.suspend();
}
document.addEventListener("visibilitychange", () => { if (document.hidden) silence(); else if (last.on) unlock(); });

// One note: `hz` for `ms` from `at` (context seconds), panned, with a short
// attack and release so it does not click.
function note(hz, ms, at, pan, type) {
  const osc = ctx.createOscillator();
  const gain = ctx.createGain();
  osc.type = type;
  osc.frequency.value = hz;
  const end = at + ms / 1000;
  gain.gain.setValueAtTime(0, at);
  gain.gain.linearRampToValueAtTime(0.25, at + 0.01);
  gain.gain.setValueAtTime(0.25, end - 0.03);
  gain.gain.linearRampToValueAtTime(0, end);
  let node = osc.connect(gain);
  if (ctx.createStereoPanner) {
    const p = ctx.createStereoPanner();
    p.pan.value = Math.max(-1, Math.min(1, pan));
    node = node.connect(p);
  }
  node.connect(ctx.destination);
  osc.start(at);
  osc.stop(end);
  playing.push(osc);
  osc.onended = () => { playing = playing.filter((n) => n !== osc); };
}

function record(kind, step, tray, pan) {
  audio.events.push({ kind, step, tray, pan, state: ctx ? ctx.state : "none", t: Math.round(performance.now()) });
  if (audio.events.length > 2000) audio.events.shift();
}

function play(cue) {
  const now = ctx ? ctx.currentTime + 0.01 : 0;
  for (const w of cue.warn) {
    record("warn", cue.step, w.tray, w.pan);
    if (ctx) note(WARN_HZ, WARN_MS, now, w.pan, "sawtooth");
  }
  callIfDue(cue, now);
}

// The call towards the tray that needs help: when it begins, and again
// once CALL_REPEAT_MS have passed.
function callIfDue(cue, now) {
  const call = cue.call.map((c) => c.tray).join(",");
  const due = call && (call !== last.call || performance.now() - lastCallAt >= CALL_REPEAT_MS);
  if (due) {
    const c = cue.call[0];
    record("call", cue.step, c.tray, c.pan);
    if (ctx) CALL_HZ.forEach((hz, i) => note(hz, CALL_NOTE_MS, now + (i * CALL_NOTE_MS) / 1000, c.pan, "sine"));
    lastCallAt = performance.now();
  }
  last.call = call;
}

// While help is asked for and the game plays, the call repeats without keys.
setInterval(() => {
  if (!last.on || !lastCue || document.hidden || !ctx || ctx.state !== "running") return;
  callIfDue(lastCue, ctx.currentTime + 0.01);
}, 250);

window.adviserSound = (json) => {
  let cue;
  try { cue = JSON.parse(json); } catch (e) { return; }
  lastCue = cue.on ? cue : null;
  if (!cue.on) {
    if (last.on) silence();
    last = { step: cue.step, on: false, call: last.call };
    return;
  }
  if (!last.on) unlock();
  const fresh = cue.step !== last.step || !last.on;
  last.on = true;
  last.step = cue.step;
  if (fresh) play(cue);
};

// The sound check's `n` tones (a click's gesture starts the context):
// resolves with the audio state ("running", or why it could not start)
// once they have been played.
function checkTone(n) {
  const count = Math.max(1, Math.min(3, Number(n) || 1));
  return unlock().then((ok) => {
    audio.events.push({ kind: "check", tones: count, state: ctx ? ctx.state : "none", t: Math.round(performance.now()) });
    if (!ok) return audio.reason || (ctx ? ctx.state : "none");
    const at = ctx.currentTime + 0.05;
    const each = (CHECK_TONE[1] + CHECK_GAP_MS) / 1000;
    for (let i = 0; i < count; i++) note(CHECK_TONE[0], CHECK_TONE[1], at + i * each, 0, "sine");
    return new Promise((done) => setTimeout(() => done(ctx.state), count * each * 1000 + 50));
  });
}
