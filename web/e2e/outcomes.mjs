// adviser browser test of the comprehension check and the ends of a
// session: a study whose questionnaire file has a check (the generated
// questions on the rule and the least-limiting legend, with the game's
// pictures, and one of the lab's own). One participant fails it twice and
// ends at the failed-check code; one declines consent and ends at the
// declined code; one answers wrong once (the explanation shows again), then
// right, and the game's start screen follows. The exports carry each
// outcome; no console errors.

import fs from "node:fs";
import path from "node:path";
import { parseCsv } from "./questionnaire.mjs";
import { answerCheck, openParticipant, startServer } from "./serve.mjs";

const CHECK = `
[comprehension]
tries = 2

[[comprehension.questions]]
id = "goal"
prompt = "What is your goal in the game?"
options = ["Make as many burgers as you can with the robot", "Make the robot wait"]
answer = "Make as many burgers as you can with the robot"
explanation = "You and the robot make burgers together."
`;

export async function outcomesFlow({ browser, root, site, check, shot }) {
  console.log("--- the comprehension check and the ends of a session");
  const dataDir = fs.mkdtempSync(path.join(root, "target/e2e/outcomes-"));
  const paper = fs.readFileSync(path.join(root, "assets/questionnaires/paper.toml"), "utf8");
  fs.writeFileSync(path.join(dataDir, "check.toml"), paper + CHECK);
  const studyFile = path.join(dataDir, "study.toml");
  fs.writeFileSync(studyFile, [
    'id = "e2e-outcomes"', 'title = "Outcomes (e2e)"', 'scenario = "burger-study"',
    'conditions = ["least-limiting"]', "duration_s = 10", 'consent = "You agree to take part in a test."',
    'questionnaire = "check.toml"', 'completion_code = "DONE"',
    "[outcomes.declined]", 'code = "NOCONSENT"', "[outcomes.failed-check]", 'code = "FAILCHK"',
  ].join("\n") + "\n");
  const { srv, base, token } = await startServer({ root, site, studyFile, dataDir });
  const errors = [];
  const participant = (pid) => openParticipant(browser, base, pid, errors);
  async function consentAndCheck(page) {
    await page.check("#consent");
    await page.click("#consent-form button[type=submit]");
    await page.waitForSelector("#page-check:not([hidden]) #check-form", { timeout: 20000 });
  }
  const answer = answerCheck;

  // 1. Fails the check twice.
  const p1 = await participant("e2e-fail");
  await consentAndCheck(p1);
  const svgs = await p1.$$eval("#check-form svg.glyphs", (s) => s.length);
  const text = await p1.textContent("#check-form");
  check(svgs >= 4 && text.includes("red cross") && text.includes("What is your goal in the game?"),
    `comprehension check: the least-limiting legend with the game's pictures (${svgs} SVG) and the file's own question`);
  await shot(p1, "comprehension-check");
  const ids = await answer(p1, false);
  await p1.waitForFunction(() => document.querySelector("#check-error").textContent.includes("not right"), null, { timeout: 10000 });
  const shown = await p1.$$eval(".check-q.wrong .check-explanation", (e) => e.filter((x) => !x.hidden).length);
  check(ids.length >= 4 && shown === ids.length && (await p1.textContent("#check-error")).includes("last try"),
    `comprehension check: a wrong try shows each explanation again (${shown} of ${ids.length}) and says one try is left`);
  await answer(p1, false);
  await p1.waitForSelector("#page-done:not([hidden])", { timeout: 10000 });
  check((await p1.textContent("#completion-code")) === "FAILCHK" && (await p1.textContent("#done-title")).includes("not right"),
    "comprehension check: failed twice, the page ends at the failed-check code");
  await shot(p1, "failed-check-code");
  await p1.close();

  // 2. Declines consent.
  const p2 = await participant("e2e-decline");
  await p2.click("#decline");
  await p2.waitForSelector("#page-done:not([hidden])", { timeout: 10000 });
  check((await p2.textContent("#completion-code")) === "NOCONSENT" && (await p2.textContent("#done-title")).includes("did not agree"),
    "declined consent: the page ends at the declined code");
  await p2.close();

  // 3. Wrong once, then right: the game follows.
  const p3 = await participant("e2e-pass");
  await consentAndCheck(p3);
  await answer(p3, false);
  await p3.waitForFunction(() => document.querySelector("#check-error").textContent.includes("not right"), null, { timeout: 10000 });
  await answer(p3, true);
  await p3.waitForFunction(() => window.adviser && window.adviser.screen() === "start", null, { timeout: 20000, polling: 50 });
  check(true, "comprehension check: passed at the second try, the game's start screen follows");
  await p3.close();

  const get = async (file) => (await fetch(`${base}/api/export/${file}`, { headers: { Authorization: `Bearer ${token}` } })).text();
  const sessions = parseCsv((await get("sessions.csv")).trim());
  const status = Object.fromEntries(sessions.slice(1).map((r) => [r[0], r[sessions[0].indexOf("status")]]));
  const tries = Object.fromEntries(sessions.slice(1).map((r) => [r[0], r[sessions[0].indexOf("check_tries")]]));
  check(status["e2e-fail"] === "failed-check" && status["e2e-pass"] === "consented" && tries["e2e-fail"] === "2" && tries["e2e-pass"] === "2",
    `outcomes: sessions.csv has each status and the tries (${JSON.stringify(status)}, ${JSON.stringify(tries)})`);
  const declines = await get("declines.csv");
  check(declines.includes("e2e-decline,,,") && declines.includes("NOCONSENT"), "outcomes: declines.csv has the declined consent");
  check(errors.length === 0, `outcomes: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
  srv.kill("SIGTERM");
  fs.rmSync(dataDir, { recursive: true, force: true });
}
