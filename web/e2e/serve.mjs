// adviser browser tests' shared steps: starting `adviser serve` for a study
// file on a free port (its page's address as the banner prints it, and the
// researcher token), and playing a short game to the questionnaire and
// answering the paper's questionnaire.

import fs from "node:fs";
import path from "node:path";
import { spawn } from "node:child_process";

/**
 * Start the release `adviser serve` for `studyFile` with its data in
 * `dataDir/data`, the built game from `site`, and `args` more; resolves to
 * `{ srv, base, banner, token }` once the banner names the researcher page
 * (`base`: its address with any base path, e.g. `http://127.0.0.1:PORT/lab`;
 * `banner`: what it printed up to there).
 */
export function startServer({ root, site, studyFile, dataDir, args = [] }) {
  const srv = spawn(path.join(root, "target/release/adviser"), ["serve", "--study", studyFile, "--data",
    path.join(dataDir, "data"), "--bind", "127.0.0.1:0", "--web", site, "--scenarios", path.join(root, "assets/scenarios"),
    ...args], { stdio: ["ignore", "pipe", "inherit"] });
  return new Promise((resolve, reject) => {
    let buf = "";
    srv.stdout.on("data", (d) => {
      buf += d;
      const m = buf.match(/researcher page: (http:\/\/[0-9.:]+[^ \n]*)\/researcher\n/);
      if (m) resolve({ srv, base: m[1], banner: buf, token: fs.readFileSync(path.join(dataDir, "data/researcher-token"), "utf8").trim() });
    });
    srv.on("exit", (code) => reject(new Error(`adviser serve exited with ${code}`)));
  });
}

/** From the game's start screen: start, move down and wait in turn until the questionnaire shows. */
export async function playToQuestionnaire(page) {
  await page.click("#glcanvas", { position: { x: 683, y: 300 } });
  await page.keyboard.press("Enter");
  await page.waitForFunction(() => window.adviser.screen() === "playing", null, { timeout: 5000 });
  for (let i = 0; i < 40 && (await page.evaluate(() => window.adviser.screen())) === "playing"; i++) {
    await page.keyboard.press(i % 2 ? "Space" : "ArrowDown");
    await page.waitForTimeout(480);
  }
  await page.waitForSelector("#page-questionnaire:not([hidden])", { timeout: 20000 });
}

/**
 * A participant's page at the study's consent page (`base` the study's
 * address), its console errors and page errors collected into `errors`;
 * `init`, if given, runs in the page before its own scripts.
 */
export async function openParticipant(browser, base, pid, errors, init) {
  const page = await browser.newPage();
  page.on("console", (m) => { if (m.type() === "error") errors.push(`${pid}: ${m.text()}`); });
  page.on("pageerror", (e) => errors.push(`${pid}: ${e}`));
  if (init) await page.addInitScript(init);
  await page.goto(`${base}/?PROLIFIC_PID=${pid}`);
  await page.waitForSelector("#page-consent:not([hidden])", { timeout: 20000 });
  return page;
}

/**
 * The comprehension check answered: every question with its right option
 * (the generated ones' and a file's are each the first, "0") or a wrong one; the question ids.
 */
export async function answerCheck(page, right) {
  const ids = await page.$$eval("[data-check]", (fs) => fs.map((f) => f.dataset.check));
  for (const id of ids) await page.check(`input[name="c-${id}"][value="${right ? 0 : 1}"]`);
  await page.click("#check-form button[type=submit]");
  return ids;
}
