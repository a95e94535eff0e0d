// adviser browser test of a lab's own questionnaire: a study file that names
// a questionnaire file of every item kind on two pages. The participant
// plays a short game; the questionnaire comes one page at a time; Next with a
// required item skipped is refused on the page, as is Submit on the second;
// Back keeps the answers; the answers go through and sessions.csv has the
// file's columns and cells; no console errors. The server runs under a base
// path (`--base-path /lab`, as behind a proxy that passes a path on): the
// page, the game, its tables and the API all load from under it.

import fs from "node:fs";
import path from "node:path";
import { playToQuestionnaire, startServer } from "./serve.mjs";

// The questionnaire file the server's own test reads too.
const QUESTIONNAIRE_FILE = "crates/server/tests/data/lab-questionnaire.toml";

export function parseCsv(text) {
  const rows = [];
  let row = [], cell = "", quoted = false;
  for (let i = 0; i < text.length; i++) {
    const ch = text[i];
    if (quoted) {
      if (ch === '"' && text[i + 1] === '"') { cell += '"'; i++; } else if (ch === '"') quoted = false; else cell += ch;
    } else if (ch === '"') quoted = true;
    else if (ch === ",") { row.push(cell); cell = ""; } else if (ch === "\n") { row.push(cell); rows.push(row); row = []; cell = ""; } else cell += ch;
  }
  if (cell !== "" || row.length) { row.push(cell); rows.push(row); }
  return rows;
}

export async function questionnaireFlow({ browser, root, site, check, shot }) {
  console.log("--- a lab's own questionnaire: every item kind, two pages");
  const dataDir = fs.mkdtempSync(path.join(root, "target/e2e/questionnaire-"));
  fs.copyFileSync(path.join(root, QUESTIONNAIRE_FILE), path.join(dataDir, "lab-questions.toml"));
  const studyFile = path.join(dataDir, "study.toml");
  fs.writeFileSync(studyFile, [
    'id = "e2e-lab"', 'title = "A lab\'s study (e2e)"', 'scenario = "burger-study"',
    'conditions = ["least-limiting"]', "duration_s = 10", 'consent = "You agree to take part in a test."',
    'questionnaire = "lab-questions.toml"',
  ].join("\n") + "\n");
  const { srv, base, token } = await startServer({ root, site, studyFile, dataDir, args: ["--base-path", "/lab"] });
  const page = await browser.newPage();
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  const outside = await fetch(`${base.replace(/\/lab$/, "")}/api/study`);
  check(outside.status === 404, `under a base path: nothing answers outside it (${outside.status})`);
  const requested = [];
  page.on("request", (r) => requested.push(new URL(r.url()).pathname));
  await page.goto(`${base}/?PROLIFIC_PID=e2e-lab-1`);
  await page.waitForSelector("#page-consent:not([hidden])", { timeout: 20000 });
  await page.check("#consent");
  await page.click("#consent-form button[type=submit]");
  await page.waitForFunction(() => window.adviser && window.adviser.screen() === "start", null, { timeout: 20000, polling: 50 });
  await playToQuestionnaire(page);
  const strays = requested.filter((p) => !p.startsWith("/lab/"));
  check(requested.length > 5 && strays.length === 0,
    `under a base path: the page, game, tables and API load from /lab/ (${requested.length} requests; outside: ${strays.join(", ") || "none"})`);
  const visible = (sel) => page.isVisible(sel);
  check(await visible('section[data-page="1"]') && !(await visible('section[data-page="2"]')) && !(await visible("#questionnaire button[type=submit]")),
    "lab questionnaire: the first page alone, no submit button yet");
  check((await page.textContent('section[data-page="1"]')).includes("I liked working with the robot."), "lab questionnaire: the file's own items");
  check(!(await page.content()).includes("Incompetent"), "lab questionnaire: none of the paper's items");
  await shot(page, "lab-questionnaire-page-1");
  // Next with a required item skipped is refused on the page.
  await page.check('input[name="liked"][value="6"]');
  await page.check('input[name="attention"][value="5"]');
  await page.click('section[data-page="1"] button[data-q="next"]');
  check((await page.textContent("#questionnaire-error")).includes("answer every question") && await visible('section[data-page="1"]'),
    "lab questionnaire: Next with a required item skipped stays on the page");
  await page.check('input[name="calm"][value="7"]');
  await page.click('section[data-page="1"] button[data-q="next"]');
  check(await visible('section[data-page="2"]') && !(await visible('section[data-page="1"]')) && await visible("#questionnaire button[type=submit]"),
    "lab questionnaire: Next shows the second page and the submit button");
  // Back keeps the answers.
  await page.click('section[data-page="2"] button[data-q="back"]');
  check(await page.isChecked('input[name="calm"][value="7"]'), "lab questionnaire: Back keeps the first page's answers");
  await page.click('section[data-page="1"] button[data-q="next"]');
  // Submit with a required item skipped is refused; a number out of range too.
  await page.check('input[name="sides"][value="lettuce"]');
  await page.check('input[name="sides"][value="bun"]');
  await page.check('input[name="minutes"][value="1"]');
  await page.click("#questionnaire button[type=submit]");
  check((await page.textContent("#questionnaire-error")).includes("answer every question"), "lab questionnaire: the required number is asked for");
  await page.fill('input[name="hours"]', "500");
  await page.click("#questionnaire button[type=submit]");
  check((await page.textContent("#questionnaire-error")).includes("from 0 to 100"), "lab questionnaire: a number out of its range is refused");
  await page.fill('input[name="hours"]', "4");
  await shot(page, "lab-questionnaire-page-2");
  await page.click("#questionnaire button[type=submit]");
  await page.waitForSelector("#page-done:not([hidden])", { timeout: 15000 });
  check(true, "lab questionnaire: the answers go through");
  const csv = await (await fetch(`${base}/api/export/sessions.csv`, { headers: { Authorization: `Bearer ${token}` } })).text();
  const [cols, row] = parseCsv(csv);
  const at = (name) => row[cols.indexOf(name)];
  check(cols.slice(6, 13).join(",") === "minutes,liked,attention,calm,sides,hours,why",
    `lab questionnaire: sessions.csv has the file's columns in its order (${cols.slice(6, 13)})`);
  check(at("liked") === "6" && at("attention") === "True" && at("calm") === "7" && at("sides") === "bun;lettuce"
    && at("minutes") === "True" && at("attention_minutes") === "1" && at("hours") === "4" && at("why") === "",
    `lab questionnaire: the cells (${["liked", "attention", "calm", "sides", "minutes", "attention_minutes", "hours", "why"].map(at)})`);
  check(errors.length === 0, `lab questionnaire: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
  await page.close();
  // The researcher page works under the base path too.
  const rp = await browser.newPage();
  const rErrors = [];
  rp.on("console", (m) => { if (m.type() === "error") rErrors.push(m.text()); });
  await rp.goto(`${base}/researcher`);
  await rp.fill("#token", token);
  await rp.click("#token-form button[type=submit]");
  await rp.waitForSelector("#counts", { timeout: 10000 });
  const exports = await rp.$$eval("button[data-export]", (bs) => bs.map((b) => b.dataset.export));
  check(exports.includes("questionnaire.toml"), `under a base path: the researcher page loads its overview (${exports.join(", ")})`);
  check(rErrors.length === 0, `under a base path: the researcher page has no console errors ${rErrors.length ? JSON.stringify(rErrors) : ""}`);
  await rp.close();
  srv.kill("SIGTERM");
  fs.rmSync(dataDir, { recursive: true, force: true });
}
