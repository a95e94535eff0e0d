// adviser browser test of the sound condition's sound check before the
// game, through the study server: one participant presses Play, hears the
// tones (the audio module's events say how many were played), answers a
// wrong count once (other tones at the next try), then the right one, and
// the game's start screen follows; one whose browser has no Web Audio is
// told so on screen, answers "I heard nothing" at each try and ends at the
// cannot-take-part code. sessions.csv stores both checks; no console errors.

import fs from "node:fs";
import path from "node:path";
import { parseCsv } from "./questionnaire.mjs";
import { openParticipant, startServer } from "./serve.mjs";

export async function soundCheckFlow({ browser, root, site, check, shot }) {
  console.log("--- the sound check");
  const dataDir = fs.mkdtempSync(path.join(root, "target/e2e/sound-check-"));
  const studyFile = path.join(dataDir, "study.toml");
  fs.writeFileSync(studyFile, [
    'id = "e2e-sound"', 'title = "Sound check (e2e)"', 'scenario = "burger-study"',
    'conditions = ["sound"]', "duration_s = 10", 'consent = "You agree to take part in a test."',
    'completion_code = "DONE"', "sound_check_tries = 2",
    "[outcomes.cannot-take-part]", 'code = "NOSOUND"',
  ].join("\n") + "\n");
  const { srv, base, token } = await startServer({ root, site, studyFile, dataDir });
  const errors = [];
  async function consent(page) {
    await page.check("#consent");
    await page.click("#consent-form button[type=submit]");
    await page.waitForSelector("#page-sound:not([hidden])", { timeout: 20000 });
  }
  // Play, then the count of tones the audio module played at this try.
  async function play(page) {
    const before = await page.evaluate(() => window.adviserAudio.events.filter((e) => e.kind === "check").length);
    await page.click("#sound-play");
    await page.waitForFunction(() => !document.getElementById("sound-play").disabled, null, { timeout: 10000 });
    const events = await page.evaluate(() => window.adviserAudio.events.filter((e) => e.kind === "check"));
    return events.length > before ? events[events.length - 1] : null;
  }
  async function answer(page, n) {
    await page.check(`#sound-answer input[value="${n}"]`);
    await page.click("#sound-form button[type=submit]");
  }

  // 1. Hears the tones: wrong once, then right.
  const p1 = await openParticipant(browser, base, "e2e-hears", errors);
  await consent(p1);
  await shot(p1, "sound-check");
  await answer(p1, 1);
  const unplayed = await p1.textContent("#sound-error");
  check(unplayed.includes("press Play"), `sound check: an answer before Play asks for Play first (${JSON.stringify(unplayed)})`);
  const first = await play(p1);
  check(first && first.tones >= 1 && first.tones <= 3 && first.state === "running",
    `sound check: Play played the try's tones with the audio running (${JSON.stringify(first)})`);
  await answer(p1, first.tones % 3 + 1);
  await p1.waitForFunction(() => document.querySelector("#sound-error").textContent.includes("last try"), null, { timeout: 10000 });
  check(true, "sound check: a wrong count says so, with one try left");
  const second = await play(p1);
  check(second && second.tones !== first.tones, `sound check: other tones at the next try (${first.tones}, then ${second && second.tones})`);
  await answer(p1, second.tones);
  await p1.waitForFunction(() => window.adviser && window.adviser.screen() === "start", null, { timeout: 20000, polling: 50 });
  check(true, "sound check: heard at the second try, the game's start screen follows");
  await p1.close();

  // 2. A browser without Web Audio: said on screen; nothing heard twice.
  const p2 = await openParticipant(browser, base, "e2e-silent", errors,
    () => { delete window.AudioContext; delete window.webkitAudioContext; });
  await consent(p2);
  const banner = await p2.evaluate(() => { const b = document.getElementById("sound-banner"); return b ? b.textContent : ""; });
  check(banner.includes("cannot be played"), `sound check without Web Audio: the page says so (${JSON.stringify(banner)})`);
  await play(p2);
  await answer(p2, 0);
  await p2.waitForFunction(() => document.querySelector("#sound-error").textContent.includes("last try"), null, { timeout: 10000 });
  await play(p2);
  await answer(p2, 0);
  await p2.waitForSelector("#page-done:not([hidden])", { timeout: 10000 });
  check((await p2.textContent("#completion-code")) === "NOSOUND" && (await p2.textContent("#done-title")).includes("needs sound"),
    "sound check: nothing heard twice, the page ends at the cannot-take-part code");
  await shot(p2, "cannot-take-part-code");
  await p2.close();

  const res = await fetch(`${base}/api/export/sessions.csv`, { headers: { Authorization: `Bearer ${token}` } });
  const rows = parseCsv((await res.text()).trim());
  const h = rows[0];
  const of = (pid) => { const r = rows.find((x) => x[0] === pid); return r && ["status", "sound_tries", "sound_heard", "sound_audio"].map((k) => r[h.indexOf(k)]); };
  const hears = of("e2e-hears"), silent = of("e2e-silent");
  check(JSON.stringify(hears) === JSON.stringify(["consented", "2", "True", "running"]) &&
    silent && silent[0] === "cannot-take-part" && silent[1] === "2" && silent[2] === "False" && silent[3].includes("Web Audio"),
  `sound check: sessions.csv stores both (${JSON.stringify(hears)}, ${JSON.stringify(silent)})`);
  check(errors.length === 0, `sound check: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
  srv.kill("SIGTERM");
  fs.rmSync(dataDir, { recursive: true, force: true });
}
