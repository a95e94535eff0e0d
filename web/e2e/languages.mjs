// adviser browser test of a study in the second language: a German study
// (`language = "de"`) with the lab's own questionnaire in German (every item
// kind, two pages) and a comprehension check of one try, the text
// condition and a bonus per burger. One participant fails the check and ends
// at the failed-check code with the German message; one passes it, plays
// (the robot's sentences in German, the log's language `de`), is refused
// Next with a required item skipped, answers and gets the code. On no page
// is a word of the English language file left; the session's language and
// the bonuses are in the exports; no console errors.

import fs from "node:fs";
import path from "node:path";
import { parseCsv } from "./questionnaire.mjs";
import { answerCheck, openParticipant, playToQuestionnaire, startServer } from "./serve.mjs";

const QUESTIONNAIRE_FILE = "crates/server/tests/data/lab-questionnaire.de.toml";

/** The values of a language file (`key = "..."` lines; TOML basic strings read as JSON strings). */
export function languageValues(text) {
  const out = [];
  for (const line of text.split("\n")) {
    const m = line.match(/^[a-z_-]+ = (".*")$/);
    if (m) out.push(JSON.parse(m[1]));
  }
  return out;
}

export async function languagesFlow({ browser, root, site, check, shot }) {
  console.log("--- a study in German: the lab's questionnaire, the check, the game's words");
  const english = languageValues(fs.readFileSync(path.join(root, "assets/languages/en.toml"), "utf8"));
  const german = new Set(languageValues(fs.readFileSync(path.join(root, "assets/languages/de.toml"), "utf8")));
  // English words that would show: every value of en.toml that German does not share, without its placeholders.
  const phrases = english.filter((v) => !german.has(v)).flatMap((v) => v.split(/\{[a-z_]+\}/))
    .map((s) => s.trim()).filter((s) => s.length >= 12);
  // The check can fail: the English consent page's own words are among the phrases.
  check(phrases.length > 100 && phrases.includes("I have read the information above and agree to take part."),
    `German: ${phrases.length} English phrases to look for`);
  const dataDir = fs.mkdtempSync(path.join(root, "target/e2e/languages-"));
  fs.copyFileSync(path.join(root, QUESTIONNAIRE_FILE), path.join(dataDir, "fragen.toml"));
  const studyFile = path.join(dataDir, "study.toml");
  fs.writeFileSync(studyFile, [
    'id = "e2e-de"', 'title = "Kochen mit einem Roboter (e2e)"', 'scenario = "burger-study"',
    'conditions = ["text"]', "duration_s = 10", 'consent = "Du stimmst der Teilnahme an einem Test zu."',
    'language = "de"', 'questionnaire = "fragen.toml"', 'completion_code = "FERTIG"',
    "[outcomes.failed-check]", 'code = "DURCHGEFALLEN"', "[bonus]", "fixed = 0.5", "per_burger = 0.25",
  ].join("\n") + "\n");
  const { srv, base, token } = await startServer({ root, site, studyFile, dataDir });
  const errors = [];
  // No English phrase in the page's visible text.
  async function noEnglish(page, where) {
    const text = await page.evaluate(() => document.body.innerText);
    const left = phrases.filter((p) => text.includes(p));
    check(left.length === 0, `German: no English words on the ${where} page${left.length ? `: ${JSON.stringify(left.slice(0, 3))}` : ""}`);
    check(await page.evaluate(() => document.documentElement.lang) === "de", `German: the ${where} page is marked lang="de"`);
  }
  const participant = (pid) => openParticipant(browser, base, pid, errors);
  async function toCheck(page) {
    await page.click("#consent-form button[type=submit]");
    check((await page.textContent("#consent-error")).includes("Häkchen"), "German: consent without the box ticked is refused in German");
    await page.check("#consent");
    await page.click("#consent-form button[type=submit]");
    await page.waitForSelector("#page-check:not([hidden]) #check-form", { timeout: 20000 });
  }
  const answer = answerCheck;

  // 1. Fails the check: its own code, the German message.
  const a = await participant("e2e-de-a");
  check((await page_text(a, "#consent-form")).includes("Ich habe die Informationen oben gelesen"), "German: the consent page's own words are German");
  await noEnglish(a, "consent");
  await shot(a, "de-consent");
  await toCheck(a);
  check((await page_text(a, "#check-form h1")) === "Bevor du spielst", "German: the check's heading");
  check((await page_text(a, "#check-form")).includes("Bitte greif jetzt nicht"), "German: the check quotes the robot's German sentence");
  await noEnglish(a, "check");
  await shot(a, "de-check");
  await answer(a, false);
  await a.waitForSelector("#page-done:not([hidden])", { timeout: 10000 });
  check((await page_text(a, "#completion-code")) === "DURCHGEFALLEN", "German: a failed check ends at its own code");
  check((await page_text(a, "#done-title")).startsWith("Die Antworten auf die Fragen zum Spiel waren nicht richtig"), "German: the failed check's message");
  await noEnglish(a, "failed-check ending");
  await a.close();

  // 2. Passes, plays, answers the questionnaire.
  const b = await participant("e2e-de-b");
  await toCheck(b);
  await answer(b, true);
  await b.waitForFunction(() => window.adviser && window.adviser.screen() === "start", null, { timeout: 20000, polling: 50 });
  const words = await b.evaluate(() => ({ start: window.adviserStudy.text.start, language: window.adviserStudy.language }));
  check(words.start === "Los" && words.language === "de", `German: the game gets its German words and language (${JSON.stringify(words)})`);
  await b.waitForTimeout(300);
  await shot(b, "de-start-screen");
  await playToQuestionnaire(b);
  const log = await b.evaluate(() => window.adviser.log());
  const header = log.split("\n")[0];
  check(header.includes('"language":"de"'), `German: the log's header says de (${header.slice(0, 200)})`);
  const sentences = [...log.matchAll(/"sentence":"((?:[^"\\]|\\.)*)"/g)].map((m) => JSON.parse(`"${m[1]}"`)).filter(Boolean);
  check(sentences.length > 0 && sentences.every((s) => s.startsWith("Bitte")), `German: the robot speaks German in the game (${sentences[0]})`);
  await noEnglish(b, "questionnaire");
  check((await page_text(b, 'section[data-page="1"]')).includes("Ich habe gern mit dem Roboter gearbeitet."), "German: the lab's own items in German");
  await b.check('input[name="liked"][value="6"]');
  await b.check('input[name="attention"][value="5"]');
  await b.click('section[data-page="1"] button[data-q="next"]');
  check((await page_text(b, "#questionnaire-error")).startsWith("Bitte beantworte jede Frage") && await b.isVisible('section[data-page="1"]'),
    "German: Next with a required item skipped is refused, in German");
  check((await page_text(b, 'section[data-page="1"] button[data-q="next"]')) === "Nächste Seite", "German: the questionnaire's buttons");
  await b.check('input[name="calm"][value="7"]');
  await b.click('section[data-page="1"] button[data-q="next"]');
  await b.check('input[name="sides"][value="lettuce"]');
  await b.check('input[name="minutes"][value="1"]');
  await b.fill('input[name="hours"]', "500");
  await b.click("#questionnaire button[type=submit]");
  check((await page_text(b, "#questionnaire-error")) === "Bitte gib eine ganze Zahl von 0 bis 100 an.", "German: a number out of range is refused in German");
  await b.fill('input[name="hours"]', "3");
  await shot(b, "de-questionnaire");
  await b.click("#questionnaire button[type=submit]");
  await b.waitForSelector("#page-done:not([hidden])", { timeout: 15000 });
  check((await page_text(b, "#completion-code")) === "FERTIG" && (await page_text(b, "#done-title")) === "Danke für deine Teilnahme!",
    "German: the completion page");
  await noEnglish(b, "completion");
  await b.close();

  // The exports: the language per session, and the bonus per burger.
  const auth = { headers: { Authorization: `Bearer ${token}` } };
  const [cols, ...rows] = parseCsv(await (await fetch(`${base}/api/export/sessions.csv`, auth)).text());
  const byPid = Object.fromEntries(rows.filter((r) => r.length > 1).map((r) => [r[0], r]));
  const at = (pid, name) => byPid[pid][cols.indexOf(name)];
  check(cols[cols.length - 1] === "language" && at("e2e-de-a", "language") === "de" && at("e2e-de-b", "language") === "de",
    `German: sessions.csv has each session's language (${cols[cols.length - 1]})`);
  const burgers = Number(at("e2e-de-b", "human_burgers"));
  const bonuses = (await (await fetch(`${base}/api/export/bonuses.csv`, auth)).text()).trim();
  const want = `e2e-de-b,${((50 + 25 * burgers) / 100).toFixed(2)}`;
  check(bonuses === want, `German: bonuses.csv follows the burgers (${JSON.stringify(bonuses)}, ${burgers} burgers, want ${want})`);
  check(errors.length === 0, `German: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
  srv.kill("SIGTERM");
  fs.rmSync(dataDir, { recursive: true, force: true });
}

async function page_text(page, selector) {
  return ((await page.textContent(selector)) || "").trim();
}
