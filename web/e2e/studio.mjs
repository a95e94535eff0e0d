// adviser browser test of the studio's synthesis in the page: the studio
// (`/studio/`, its own wasm) synthesizes the study kitchen and the
// two-human kitchen from their TOML, and the tables it gives are
// byte-identical to `adviser synth --output` on the same files; a broken
// formula gets the command line's FILE:LINE:COL message and caret, with the
// place selected in the text; an over-limit kitchen gets the limit's
// message; a formula alone is checked while typed. The participant's page
// loads nothing of the studio. In-page synthesis times are reported.

import fs from "node:fs";
import path from "node:path";
import { execFileSync } from "node:child_process";
import { startServer } from "./serve.mjs";

/** The centre of the editor's cell (x, y). */
async function cellAt(page, x, y) {
  const b = await page.locator(`#k-grid td[data-x="${x}"][data-y="${y}"]`).boundingBox();
  return [b.x + b.width / 2, b.y + b.height / 2];
}

async function clickCell(page, x, y) {
  const [cx, cy] = await cellAt(page, x, y);
  await page.mouse.click(cx, cy);
}

async function drag(page, from, to) {
  const [ax, ay] = await cellAt(page, ...from);
  const [bx, by] = await cellAt(page, ...to);
  await page.mouse.move(ax, ay);
  await page.mouse.down();
  await page.mouse.move(bx, by, { steps: 8 });
  await page.mouse.up();
}

async function waitRun(page, before) {
  await page.waitForFunction((n) => window.__studio.runs > n, before, { timeout: 20000 });
  return page.evaluate(() => window.__studio.last);
}

/**
 * Play the synthesized kitchen in `condition` with real key presses on the
 * board; at every step the board's red crosses are the advice's; the log
 * downloads and `adviser replay` (with `scenarioFile`) replays it.
 */
async function playTest({ page, dataDir, adviser, check, shot }, condition, scenarioFile, label) {
  const why = await page.evaluate((c) => window.__studio.play.start(c), condition);
  check(why === null, `studio play-test (${label}, ${condition}): starts (${why})`);
  const keys = ["ArrowLeft", "ArrowDown", "ArrowDown", "ArrowRight", " ", "ArrowDown", "ArrowLeft", "ArrowUp", "ArrowRight",
    "ArrowRight", "ArrowDown", "ArrowUp", "ArrowLeft", "ArrowDown", " ", "ArrowRight", "ArrowDown", "ArrowUp"];
  const start = await page.evaluate(() => window.__studio.play.view());
  let crossesMatch = 0, crossed = 0, sentences = 0, arrows = 0, steps = 0;
  await page.focus("#play table.grid");
  for (let round = 0; round < 3; round++) {
    for (const k of keys) {
      await page.keyboard.press(k);
      await page.waitForTimeout(k === "ArrowDown" ? 260 : 30);
      const [v, crosses, bubble, arrowMarks] = await page.evaluate(() => [
        window.__studio.play.view(),
        [...document.querySelectorAll("#play td")].filter((td) => td.querySelector(".mark.cross")).map((td) => td.title.split(" ")[0]).sort(),
        document.querySelector("#play .bubble").textContent,
        document.querySelectorAll("#play .mark.arrow").length,
      ]);
      steps = v.step;
      // Red crosses in least-limiting only (text says it in words).
      const want = v.advice.kind === "least-limiting" ? [...(v.advice.forbidden ?? [])].sort() : [];
      if (JSON.stringify(want) === JSON.stringify(crosses)) crossesMatch++;
      if (crosses.length) crossed++;
      if (v.advice.kind === "text" && v.advice.sentence && bubble.includes(v.advice.sentence)) sentences++;
      if (v.advice.kind === "next-move" && arrowMarks === 1) arrows++;
    }
  }
  const n = keys.length * 3;
  check(steps > 20, `studio play-test (${label}): the keys step the kitchen (${steps} steps)`);
  check(crossesMatch === n, `studio play-test (${label}): the board's red crosses are the advice's at every step (${crossesMatch}/${n}, ${crossed} with crosses)`);
  if (condition === "text") check(sentences > 0, `studio play-test (${label}): the robot's sentence shows (${sentences} steps)`);
  if (condition === "next-move") check(arrows > 0, `studio play-test (${label}): the black arrow shows (${arrows} steps)`);
  const end = await page.evaluate(() => window.__studio.play.view());
  if (end.humans.length > 1) {
    check(JSON.stringify(end.humans[1]) !== JSON.stringify(start.humans[1]), `studio play-test (${label}): a simulated participant plays human 2`);
  }
  await shot(page, `studio-play-test-${label}`);
  const [download] = await Promise.all([page.waitForEvent("download"), page.click("#pt-log")]);
  const saved = path.join(dataDir, `play-${label}.jsonl`);
  await download.saveAs(saved);
  const out = execFileSync(adviser, ["replay", saved, "--scenario", scenarioFile], { encoding: "utf8" });
  check(/replay identically/.test(out) && fs.readFileSync(saved, "utf8").split("\n").filter(Boolean).length >= steps + 2,
    `studio play-test (${label}): the downloaded log replays with adviser replay (${out.trim().split("\n")[0]})`);
}

/**
 * From an empty grid, by clicks and keys: two humans, four trays (one
 * needs help), the starts and plates; synthesized; a broken formula fixed
 * from its caret message; undo and redo; the scenario downloaded, and
 * `adviser synth` on it gives the page's tables byte for byte.
 */
async function buildKitchen({ page, root, dataDir, adviser, check, shot }) {
  const cellText = (x, y) => page.getAttribute(`#k-grid td[data-x="${x}"][data-y="${y}"]`, "data-c");
  await page.click("#new-kitchen");
  await page.fill("#k-w", "6");
  await page.dispatchEvent("#k-w", "change");
  await page.selectOption("#k-humans", "2");
  check((await page.locator("#k-grid tr").count()) === 5 && (await page.locator("#k-grid tr:first-child td").count()) === 6,
    "studio editor: an empty 6 x 5 grid");
  await page.click('#k-tools button[data-tool="."]');
  await drag(page, [0, 3], [5, 3]);
  await drag(page, [0, 1], [5, 1]);
  check((await cellText(5, 3)) === "." && (await cellText(0, 1)) === ".", "studio editor: floor painted by dragging");
  for (const [x, name] of [[1, "patty"], [2, "buns"], [3, "tomato"], [4, "ketchup"]]) {
    await page.selectOption("#k-ingredient", name);
    await clickCell(page, x, 2);
  }
  await page.check('#k-trays tr[data-symbol] input[aria-label="ketchup: needs help"]');
  check((await page.locator("#k-trays tr[data-symbol]").count()) === 4, "studio editor: four trays, named from the ingredient list");
  check((await page.locator("#k-grid td.tray svg").count()) === 4, "studio editor: the trays show the game's pictures");
  // The keyboard: the cursor is at the last clicked cell, (4, 2).
  await page.focus("#k-grid");
  const keys = ["ArrowUp", "ArrowUp", "i", "ArrowLeft", "I", "ArrowLeft", "H", "ArrowLeft", "h",
    "ArrowDown", "ArrowDown", "ArrowDown", "ArrowDown", "r", "ArrowRight", "R"];
  let before = await page.evaluate(() => window.__studio.runs);
  for (const k of keys) await page.keyboard.press(k);
  let r = await waitRun(page, before);
  const rows = await page.evaluate(() => window.__studio.editor.k.rows);
  check(JSON.stringify(rows) === JSON.stringify(["#hHIi#", "......", "#ABCD#", "......", "#rR###"]), `studio editor: the kitchen by clicks and keys (${rows.join("/")})`);
  // Each plate beside a tray's reach: the library says so (each robot cell at most one target) ...
  check(r.ok === false && /at most one target/.test(r.rendered), `studio: the library's own check of the kitchen (${r.ok ? "ok" : r.rendered.split("\n")[0]})`);
  // ... so each plate is reached from its owner's start cell only.
  for (const [tool, x, y] of [["from:0", 2, 0], ["from:1", 2, 4], ["from:2", 3, 4]]) {
    await page.click(`#k-tools button[data-tool="${tool}"]`);
    before = await page.evaluate(() => window.__studio.runs);
    await clickCell(page, x, y);
    r = await waitRun(page, before);
  }
  check(r.ok === true && r.humans, `studio: the new kitchen synthesizes, with its per-human split (${r.ok ? r.summary.dfa_states + " DFA states" : r.rendered})`);
  await shot(page, "studio-new-kitchen");
  // Undo and redo.
  const from2 = () => page.evaluate(() => JSON.stringify(window.__studio.editor.k.humanFrom[1]));
  await page.keyboard.press("Control+z");
  check((await from2()) === "[]", "studio editor: Ctrl+Z takes the last change back (human 2's plate cell)");
  await page.keyboard.press("Control+z");
  await page.keyboard.press("Control+y");
  await page.keyboard.press("Control+y");
  check((await from2()) === "[[3,4]]" && (await cellText(2, 0)) === "R", "studio editor: Ctrl+Y puts both again");
  // A broken formula, fixed from its caret message.
  const broken = "F patty_r && F buns_r && F tomato_r && F (ketchup_r && (ketchup_h1 || ketchup_h2) && G !(patty_r && patty_h1)";
  before = await page.evaluate(() => window.__studio.runs);
  await page.fill("#task", broken);
  const caret = await page.textContent("#task-check");
  check(caret.includes("^") && /expected/.test(caret), `studio task: the broken formula's caret message (${caret.split("\n")[0]})`);
  r = await waitRun(page, before);
  check(r.ok === false && /in the formula/.test(r.rendered) && /^my-kitchen\.toml:\d+:\d+: error/.test(r.rendered),
    `studio task: the synthesis says where (${r.rendered.split("\n")[0]})`);
  await shot(page, "studio-broken-task");
  before = await page.evaluate(() => window.__studio.runs);
  await page.fill("#task", broken.replace("ketchup_h2)", "ketchup_h2))"));
  r = await waitRun(page, before);
  check(r.ok === true, "studio task: fixed, it synthesizes");
  // The scenario downloaded, synthesized by the command line: the same tables.
  const [download] = await Promise.all([page.waitForEvent("download"), page.click("#download-scenario")]);
  const saved = path.join(dataDir, "my-kitchen.toml");
  await download.saveAs(saved);
  const cli = path.join(dataDir, "my-kitchen.cli.json");
  execFileSync(adviser, ["synth", saved, "--output", cli], { stdio: "ignore" });
  check(fs.readFileSync(cli, "utf8") === r.tables, "studio: adviser synth on the downloaded scenario gives the page's tables byte for byte");
  const [tables] = await Promise.all([page.waitForEvent("download"), page.click("#download-tables")]);
  const savedTables = path.join(dataDir, "my-kitchen.page.json");
  await tables.saveAs(savedTables);
  check(fs.readFileSync(savedTables, "utf8") === r.tables, "studio: the downloaded tables are the page's");
  await shot(page, "studio-exported");
  await playTest({ page, dataDir, adviser, check, shot }, "least-limiting", saved, "new-kitchen");
  return saved;
}

/** What the page's last publish got (the hook), once it came. */
async function publishNow(page) {
  await page.evaluate(() => { window.__studio.published = null; });
  await page.click("#publish");
  await page.waitForFunction(() => window.__studio.published, null, { timeout: 30000 });
  return page.evaluate(() => window.__studio.published);
}

/**
 * Publish: to this server's study (one human) the two-human kitchen is
 * refused with why, and nothing changes; to a study with rooms of two it
 * becomes version 2, a participant then plays it (a simulated partner
 * after the lobby's wait) to the questionnaire, the page loads that
 * version's tables, the researcher page shows the session's version, and
 * the room's log replays with `adviser replay --scenario` on the file.
 */
async function publishFlow({ browser, root, site, page, base, token, dataDir, adviser, check, shot }, scenarioFile) {
  const auth = (t) => ({ headers: { Authorization: `Bearer ${t}` } });
  const hashBefore = (await (await fetch(`${base}/api/study`)).json()).tables_hash;
  const refused = await publishNow(page);
  const shownRefusal = await page.textContent("#publish-error");
  check(refused.status === 422 && refused.code === "scenario_invalid" && /humans = 1/.test(refused.message) && shownRefusal.includes("humans"),
    `studio publish: a two-human kitchen for a one-human study is refused, with why (${(refused.message || "").split("\n")[0]})`);
  const hashAfter = (await (await fetch(`${base}/api/study`)).json()).tables_hash;
  check(hashAfter === hashBefore, "studio publish: a refusal changes nothing on the server");
  await shot(page, "studio-publish-refused");
  // A study of two humans per room.
  const roomsDir = fs.mkdtempSync(path.join(root, "target/e2e/studio-publish-"));
  const studyFile = path.join(roomsDir, "study.toml");
  fs.writeFileSync(studyFile, [
    'id = "e2e-publish"', 'title = "A lab kitchen (e2e)"', 'scenario = "burger-duo"',
    'conditions = ["least-limiting"]', "duration_s = 12", "humans = 2",
    "lobby_timeout_s = 2", "round_deadline_ms = 600", "reconnect_grace_s = 2", "start_timeout_s = 15",
    'consent = "You agree to take part in a test."',
  ].join("\n") + "\n");
  const two = await startServer({ root, site, studyFile, dataDir: roomsDir });
  try {
    const studio = await browser.newPage();
    await studio.goto(`${two.base}/studio/`);
    await studio.fill('input[name="token"]', two.token);
    await Promise.all([studio.waitForNavigation(), studio.click('button[type="submit"]')]);
    await studio.waitForFunction(() => window.__studio && window.__studio.ready, null, { timeout: 30000 });
    const runs = await studio.evaluate(() => window.__studio.runs);
    await studio.setInputFiles("#file", scenarioFile);
    await studio.waitForFunction((n) => window.__studio.runs > n && window.__studio.last.ok, runs, { timeout: 30000 });
    const wrong = await studio.evaluate(async () => (await fetch("publish", {
      method: "POST", headers: { "Content-Type": "application/json", Authorization: "Bearer not-the-token" }, credentials: "omit",
      body: JSON.stringify({ scenario_toml: "id = \"x\"" }),
    })).status);
    check(wrong === 401, `studio publish: a wrong token is refused (${wrong})`);
    const pub = await publishNow(studio);
    const said = await studio.textContent("#publish-status");
    check(pub.status === 201 && pub.number === 2 && pub.new === true && said.includes("version 2"),
      `studio publish: the new kitchen is the study's scenario version ${pub.number} (${said})`);
    const study = await (await fetch(`${two.base}/api/study`)).json();
    check(study.tables_hash === pub.tables_hash, "studio publish: the server gives new sessions the published tables");
    await shot(studio, "studio-published");
    await studio.close();
    // A participant plays the published version.
    const errors = [];
    const p = await browser.newPage();
    const urls = [];
    p.on("request", (r) => urls.push(new URL(r.url()).pathname));
    p.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    p.on("pageerror", (e) => errors.push(String(e)));
    await p.goto(`${two.base}/?PROLIFIC_PID=published-1`);
    await p.waitForSelector("#page-consent:not([hidden])", { timeout: 20000 });
    await p.check("#consent");
    await p.click("#consent-form button[type=submit]");
    await p.waitForFunction(() => window.adviser && ["start", "playing"].includes(window.adviser.screen()), null, { timeout: 30000 });
    if ((await p.evaluate(() => window.adviser.screen())) === "start") {
      await p.click("#glcanvas", { position: { x: 683, y: 300 } });
      await p.keyboard.press("Enter");
    }
    await p.waitForFunction(() => window.adviser.screen() === "playing", null, { timeout: 20000 });
    check(urls.includes(`/${pub.tables}`), `studio publish: the participant's game loads the published tables (${pub.tables})`);
    const v = await p.evaluate(() => JSON.parse(window.adviser.view() || "null"));
    check(v && v.humans && v.humans.length === 2, "studio publish: the participant plays the published two-human kitchen");
    await shot(p, "studio-published-played");
    const keys = ["ArrowDown", "ArrowLeft", "ArrowUp", "ArrowRight", "Space"];
    for (let i = 0; i < 60 && !(await p.isVisible("#page-questionnaire")); i++) {
      const w = await p.evaluate(() => JSON.parse(window.adviser.view() || "null"));
      if (w && w.started && !w.pending[w.seat] && !w.withdrawing[w.seat]) await p.keyboard.press(keys[i % keys.length]);
      await p.waitForTimeout(400);
    }
    await p.waitForSelector("#page-questionnaire:not([hidden])", { timeout: 40000 });
    const list = await (await fetch(`${two.base}/api/researcher/sessions?limit=10`, auth(two.token))).json();
    const row = list.sessions.find((r) => r.participant_id === "published-1");
    check(row && row.version === 2, `studio publish: the researcher page shows the session's version (${row && row.version})`);
    const overview = await (await fetch(`${two.base}/api/researcher/overview`, auth(two.token))).text();
    check(overview.includes('data-version="2"') && overview.includes("(version 2)"), "studio publish: the researcher page lists the versions");
    const rooms = (await (await fetch(`${two.base}/api/export/rooms.csv`, auth(two.token))).text()).trim().split("\n").slice(1);
    const key = rooms[0].split(",")[0];
    const log = await (await fetch(`${two.base}/api/export/rooms/${key}/log`, auth(two.token))).text();
    const logFile = path.join(roomsDir, "published-room.jsonl");
    fs.writeFileSync(logFile, log);
    let out = "";
    try { out = execFileSync(adviser, ["replay", logFile, "--scenario", scenarioFile], { encoding: "utf8" }); } catch (e) { out = String(e.stderr || e); }
    check(/replay identically/.test(out), `studio publish: the room's log replays with the published scenario (${out.trim().split("\n")[0]})`);
    check(errors.length === 0, `studio publish: no console errors (${errors.join("; ")})`);
    await p.close();
  } finally {
    two.srv.kill("SIGTERM");
  }
}

export async function studioFlow({ browser, root, site, check, shot }) {
  console.log("--- the studio: synthesis in the page");
  const dataDir = fs.mkdtempSync(path.join(root, "target/e2e/studio-"));
  const { srv, base, token } = await startServer({ root, site, studyFile: path.join(root, "assets/studies/burger-study.toml"), dataDir });
  const perf = {};
  try {
    const page = await browser.newPage();
    const errors = [];
    // 401: the wrong token typed into the form; 422: the refused publish (both checked above).
    page.on("console", (m) => { if (m.type() === "error" && !/status of (401|422)/.test(m.text())) errors.push(m.text()); });
    page.on("pageerror", (e) => errors.push(String(e)));
    // Behind the researcher token: the form, a wrong token refused, the right one opens the studio.
    await page.goto(`${base}/studio/`);
    check((await page.textContent("body")).includes("Researcher token"), "studio: without the token, a form for it");
    await page.fill('input[name="token"]', "not-the-token");
    await page.click('button[type="submit"]');
    check((await page.textContent("body")).includes("not the researcher token"), "studio: a wrong token is refused");
    await page.fill('input[name="token"]', token);
    await Promise.all([page.waitForNavigation(), page.click('button[type="submit"]')]);
    await page.waitForFunction(() => window.__studio && window.__studio.ready, null, { timeout: 30000 });
    const adviser = path.join(root, "target/release/adviser");
    for (const name of ["burger-study", "burger-duo"]) {
      const file = path.join(root, `assets/scenarios/${name}.toml`);
      const src = fs.readFileSync(file, "utf8");
      // Typed in (pasted): the page synthesizes on the change by itself.
      const runs = await page.evaluate(() => window.__studio.runs);
      await page.fill("#scenario", src);
      await page.waitForFunction((n) => window.__studio.runs > n, runs, { timeout: 30000 });
      // Then timed: the fastest of five runs in the page.
      const times = [];
      let r;
      for (let i = 0; i < 5; i++) {
        r = await page.evaluate(([s, f]) => window.__studio.synthesize(s, f), [src, `${name}.toml`]);
        times.push(r.page_ms);
      }
      check(r.ok === true, `studio: ${name} synthesizes in the page`);
      const cli = path.join(dataDir, `${name}.cli.json`);
      execFileSync(adviser, ["synth", file, "--output", cli], { stdio: "ignore" });
      check(r.tables === fs.readFileSync(cli, "utf8"), `studio: ${name}'s tables are byte-identical to adviser synth --output`);
      perf[`${name}_ms`] = Math.min(...times);
      const shown = await page.textContent("#status");
      check(shown.includes(`Synthesized ${r.scenario}`), `studio: ${name}: the page says it synthesized (${shown})`);
      await page.screenshot({ path: path.join(root, `target/e2e/studio-${name}.png`) });
    }
    const duo = await page.evaluate(() => window.__studio.last);
    check(duo.humans !== null && duo.humans !== undefined, "studio: the two-human kitchen shows its per-human split");
    await page.waitForFunction(() => window.__studio.preview && window.__studio.preview.humans === 2, null, { timeout: 20000 });
    const duoPv = await page.evaluate(() => window.__studio.preview);
    const duoCross = duoPv.steps.findIndex((s) => s.shown["least-limiting"].advice.some((a) => a.forbidden?.length));
    check(duoPv.ok && duoCross >= 0, `studio preview: the two-human kitchen shows each human's advice (first red cross at step ${duoCross})`);
    await page.fill("#pv-step", String(Math.max(duoCross, 0)));
    await page.dispatchEvent("#pv-step", "input");
    const duoRows = await page.textContent("#preview");
    check(duoRows.includes("human 1") && duoRows.includes("human 2") && duoRows.includes("red cross on"),
      "studio preview: the step lists both humans and the red crosses");
    const duoWhy = duoPv.steps[Math.max(duoCross, 0)].why;
    check(duoWhy && duoWhy.humans.length === 2 && duoRows.includes("why, human 1") && duoRows.includes("why, human 2")
      && duoWhy.humans.some((p) => p.forbidden.length && p.forbidden.every((c) => duoRows.includes(c))),
      `studio preview: each human's part of the split says why (${duoWhy ? duoWhy.humans.map((p) => p.forbidden.join("; ")).join(" | ") : "none"})`);
    // The advice, step by step, in the study's kitchen.
    await page.click("#study-kitchen");
    await page.waitForFunction(() => window.__studio.preview && window.__studio.preview.ok, null, { timeout: 20000 });
    const pv = await page.evaluate(() => window.__studio.preview);
    const crossAt = pv.steps.findIndex((s) => s.shown["least-limiting"].advice.forbidden?.length);
    check(crossAt >= 0 && pv.steps.some((s) => s.shown["next-move"].arrow), `studio preview: red crosses (first at step ${crossAt}) and black arrows`);
    await page.fill("#pv-step", String(crossAt));
    await page.dispatchEvent("#pv-step", "input");
    const rowsText = await page.textContent("#preview");
    const sentence = pv.steps[crossAt].shown.text.advice.sentence;
    check(rowsText.includes("red cross on") && rowsText.includes(sentence), `studio preview: the step shows the crosses and the sentence ("${sentence}")`);
    const why = pv.steps[crossAt].why;
    check(why && why.forbidden.length > 0 && rowsText.includes("never now") && why.forbidden.every((c) => rowsText.includes(c)),
      `studio preview: the step says why: the assumption's cubes (${why ? why.forbidden.join("; ") : "none"})`);
    const here = await page.locator("#k-grid td.human-here").count();
    const hv = pv.steps[crossAt].view.human.pos;
    const marked = await page.getAttribute("#k-grid td.human-here", "data-x");
    check(here === 1 && Number(marked) === hv.x, "studio preview: the participant's cell is marked in the grid");
    await shot(page, "studio-advice-preview");
    // The study's kitchen as the studio drew it: the scenario the page synthesized.
    const studyFile = path.join(dataDir, "studio-study-kitchen.toml");
    fs.writeFileSync(studyFile, await page.inputValue("#scenario"));
    await playTest({ page, dataDir, adviser, check, shot }, "text", studyFile, "study-text");
    await playTest({ page, dataDir, adviser, check, shot }, "next-move", studyFile, "study-next-move");
    // A broken formula: the command line's message, and the place selected.
    const src = fs.readFileSync(path.join(root, "assets/scenarios/burger-study.toml"), "utf8");
    const at = src.indexOf('\nformula = """') + '\nformula = """'.length;
    const broken = src.slice(0, at) + "(( " + src.slice(at);
    const brokenFile = path.join(dataDir, "broken.toml");
    fs.writeFileSync(brokenFile, broken);
    let cliMessage = "";
    try {
      execFileSync(adviser, ["synth", brokenFile], { stdio: ["ignore", "ignore", "pipe"] });
    } catch (e) {
      cliMessage = e.stderr.toString().trim();
    }
    const bad = await page.evaluate(([s, f]) => window.__studio.synthesize(s, f), [broken, brokenFile]);
    check(bad.ok === false && cliMessage.length > 0 && bad.rendered === cliMessage,
      `studio: a broken formula gets adviser synth's message (${bad.rendered.split("\n")[0]})`);
    const shownError = await page.textContent("#error");
    check(shownError === cliMessage && shownError.includes("^"), "studio: the page shows it with its caret");
    const sel = await page.evaluate(() => [document.getElementById("scenario").selectionStart, document.getElementById("scenario").selectionEnd]);
    check(sel[0] === bad.start && sel[0] >= at, `studio: the text selects the formula's fault (${sel})`);
    await shot(page, "studio-broken-formula");
    // Fixed again: synthesizes.
    const fixed = await page.evaluate((s) => window.__studio.synthesize(s, "burger-study.toml"), src);
    check(fixed.ok === true, "studio: the fixed scenario synthesizes again");
    // A formula alone, while typed.
    await page.fill("#formula", "G (a -> ");
    const fc = await page.textContent("#formula-check");
    check(fc.includes("^"), "studio: a formula alone gets its caret while typed");
    await page.fill("#formula", "G (a -> F b)");
    check((await page.textContent("#formula-check")).includes("propositions: a, b"), "studio: a good formula lists its propositions");
    const newKitchen = await buildKitchen({ page, root, dataDir, adviser, check, shot });
    await publishFlow({ browser, root, site, page, base, token, dataDir, adviser, check, shot }, newKitchen);
    check(errors.length === 0, `studio: no console errors (${errors.join("; ")})`);
    await page.close();
    // The participant's page loads nothing of the studio.
    const p = await browser.newPage();
    const urls = [];
    p.on("request", (req) => urls.push(req.url()));
    await p.goto(`${base}/?PROLIFIC_PID=studio-check`);
    await p.waitForSelector("#page-consent:not([hidden])", { timeout: 20000 });
    await p.waitForTimeout(1000);
    check(urls.length > 0 && !urls.some((u) => u.includes("/studio/")), `studio: the participant's page requests nothing of the studio (${urls.length} requests)`);
    await p.close();
    const wasm = fs.statSync(path.join(site, "studio/studio_wasm_bg.wasm")).size;
    const wasmBr = fs.statSync(path.join(site, "studio/studio_wasm_bg.wasm.br")).size;
    perf.studio_wasm_bytes = wasm;
    perf.studio_wasm_brotli_bytes = wasmBr;
    console.log(`studio: in-page synthesis (fastest of 5, software GL) burger-study ${perf["burger-study_ms"].toFixed(1)} ms (goal 30), ` +
      `burger-duo ${perf["burger-duo_ms"].toFixed(1)} ms (goal 50); its wasm ${wasm} bytes, ${wasmBr} with Brotli, none of it on the participant's page`);
  } finally {
    srv.kill();
  }
  return perf;
}
