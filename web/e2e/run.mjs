// adviser browser end-to-end tests: serve target/web on loopback, drive
// Debian's headless chromium with playwright-core, check every condition,
// the error screen, the advice pictograms, lockstep moves, zero console
// errors, and that the downloaded log replays with `adviser replay`.
// Screenshots go to target/e2e/. Usage: node web/e2e/run.mjs (after `cargo xtask web`).

import { chromium } from "playwright-core";
import http from "node:http";
import fs from "node:fs";
import path from "node:path";
import zlib from "node:zlib";
import { execFileSync, spawn } from "node:child_process";
import { fileURLToPath } from "node:url";
import { roomsFlow } from "./rooms.mjs";
import { questionnaireFlow } from "./questionnaire.mjs";
import { outcomesFlow } from "./outcomes.mjs";
import { proxyFlow } from "./proxy.mjs";
import { languagesFlow } from "./languages.mjs";
import { studioFlow } from "./studio.mjs";
import { signalsFlow } from "./signals.mjs";
import { soundCheckFlow } from "./sound_check.mjs";
import { docsFlow } from "./docs.mjs";

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
const site = path.join(root, "target/web");
const shots = path.join(root, "target/e2e");
fs.mkdirSync(shots, { recursive: true });

let failures = 0;
function check(cond, what) {
  if (cond) {
    console.log(`ok   ${what}`);
  } else {
    console.log(`FAIL ${what}`);
    failures += 1;
  }
}

// --- a static server with byte accounting ---------------------------------
const types = { ".html": "text/html", ".js": "text/javascript", ".wasm": "application/wasm", ".json": "application/json" };
const served = new Map();
const server = http.createServer((req, res) => {
  const url = new URL(req.url, "http://x");
  let file = path.join(site, decodeURIComponent(url.pathname));
  if (!file.startsWith(site)) { res.writeHead(403); res.end(); return; }
  if (fs.existsSync(file) && fs.statSync(file).isDirectory()) file = path.join(file, "index.html");
  if (!fs.existsSync(file)) { res.writeHead(404); res.end("not found"); return; }
  const body = fs.readFileSync(file);
  served.set(path.relative(site, file), body);
  res.writeHead(200, { "Content-Type": types[path.extname(file)] || "application/octet-stream", "Cache-Control": "no-store" });
  res.end(body);
});
await new Promise((r) => server.listen(0, "127.0.0.1", r));
const base = `http://127.0.0.1:${server.address().port}`;

// --- PNG decoding for pixel checks (8-bit RGB/RGBA, non-interlaced) ---------
function decodePng(buf) {
  let pos = 8, width = 0, height = 0, ctype = 0;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos);
    const type = buf.toString("ascii", pos + 4, pos + 8);
    const data = buf.subarray(pos + 8, pos + 8 + len);
    if (type === "IHDR") { width = data.readUInt32BE(0); height = data.readUInt32BE(4); ctype = data[9]; }
    if (type === "IDAT") idat.push(data);
    pos += 12 + len;
  }
  const bpp = ctype === 6 ? 4 : 3;
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const stride = width * bpp;
  const out = Buffer.alloc(height * stride);
  for (let y = 0; y < height; y++) {
    const f = raw[y * (stride + 1)];
    for (let x = 0; x < stride; x++) {
      const v = raw[y * (stride + 1) + 1 + x];
      const a = x >= bpp ? out[y * stride + x - bpp] : 0;
      const b = y > 0 ? out[(y - 1) * stride + x] : 0;
      const c = x >= bpp && y > 0 ? out[(y - 1) * stride + x - bpp] : 0;
      let p = v;
      if (f === 1) p = v + a;
      else if (f === 2) p = v + b;
      else if (f === 3) p = v + ((a + b) >> 1);
      else if (f === 4) { const pa = Math.abs(b - c), pb = Math.abs(a - c), pc = Math.abs(a + b - 2 * c); p = v + (pa <= pb && pa <= pc ? a : pb <= pc ? b : c); }
      out[y * stride + x] = p & 255;
    }
  }
  return { width, height, bpp, px: out };
}

// Colours (16 levels per channel), strongly red samples, and "ink": the
// share of samples that differ from the most common colour (0 = blank).
function stats(png) {
  const counts = new Map();
  let red = 0, n = 0;
  for (let i = 0; i < png.px.length; i += png.bpp * 7) {
    const r = png.px[i], g = png.px[i + 1], b = png.px[i + 2];
    const key = (r >> 4) << 8 | (g >> 4) << 4 | (b >> 4);
    counts.set(key, (counts.get(key) || 0) + 1);
    if (r > 190 && g < 50 && b < 50) red += 1;
    n += 1;
  }
  const top = Math.max(...counts.values());
  return { colours: counts.size, red, ink: 1 - top / n };
}

async function shot(page, name) {
  const buf = await page.screenshot({ path: path.join(shots, `${name}.png`) });
  return stats(decodePng(buf));
}

// --- the browser -------------------------------------------------------------
const userDir = fs.mkdtempSync(path.join(root, "target/e2e/profile-"));
const browser = await chromium.launchPersistentContext(userDir, {
  executablePath: "/usr/bin/chromium",
  headless: true,
  acceptDownloads: true,
  // The proxy test's self-signed certificate (web/e2e/proxy.mjs).
  ignoreHTTPSErrors: true,
  viewport: { width: 1366, height: 768 },
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});

async function open(query, { init } = {}) {
  const page = await browser.newPage();
  if (init) await page.addInitScript(init);
  const errors = [];
  const warnings = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); if (m.type() === "warning") warnings.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  const t0 = Date.now();
  await page.goto(`${base}/${query}`);
  await page.waitForFunction(() => window.adviser && window.adviser.screen() !== "", null, { timeout: 20000, polling: 10 });
  // Time to the first drawn frame as the page sees it (from navigation start;
  // the game publishes to the hook right after drawing its first frame), and
  // as the test driver sees it (including playwright's own overhead).
  const firstFrameMs = await page.evaluate(() => window.adviser.firstFrame());
  const wallMs = Date.now() - t0;
  // The start screen is drawn before the tables are there; then its Start button works.
  await page.waitForFunction(() => window.adviser.screen() !== "loading", null, { timeout: 20000, polling: 10 });
  const readyMs = await page.evaluate(() => performance.now());
  return { page, errors, warnings, firstFrameMs, wallMs, readyMs };
}

const view = (page) => page.evaluate(() => JSON.parse(window.adviser.view() || "null"));
const screen = (page) => page.evaluate(() => window.adviser.screen());
const logText = (page) => page.evaluate(() => window.adviser.log());

async function press(page, key) {
  await page.keyboard.press(key);
  await page.waitForTimeout(480); // one 400 ms step animation
}

async function startGame(page) {
  await page.click("#glcanvas", { position: { x: 683, y: 300 } });
  await page.keyboard.press("Enter");
  await page.waitForFunction(() => window.adviser.screen() === "playing", null, { timeout: 5000 });
}

const perf = {};
const studyPerf = {};
for (const condition of ["least-limiting", "next-move", "no-advice", "text", "light", "sound"]) {
  const { page, errors, firstFrameMs, wallMs, readyMs } = await open(`?condition=${condition}&seed=3&pid=e2e${condition.length}`);
  perf[condition] = { first_frame_ms: Math.round(firstFrameMs), tables_ready_ms: Math.round(readyMs), driver_wall_ms: wallMs };
  check((await screen(page)) === "start", `${condition}: the start screen comes up`);
  const start = await shot(page, `${condition}-start`);
  check(start.ink > 0.01 && start.colours > 3, `${condition}: the start screen is drawn (${(start.ink * 100).toFixed(1)}% ink, ${start.colours} colours)`);
  await startGame(page);
  await page.waitForTimeout(100);
  const g = await shot(page, `${condition}-game`);
  check(g.ink > 0.3 && g.colours > 20, `${condition}: the game is drawn (${(g.ink * 100).toFixed(1)}% ink, ${g.colours} colours)`);
  const v0 = await view(page);
  // Under next-move any other key is a violation (and a reset), so press the advised one.
  const arrowKeys = { up: "ArrowUp", down: "ArrowDown", left: "ArrowLeft", right: "ArrowRight", idle: "Space" };
  const key = condition === "next-move" ? arrowKeys[v0.arrow] : "ArrowDown";
  await press(page, key);
  const first = JSON.parse((await logText(page)).trim().split("\n")[1]);
  // A reach is followed by the automatic withdrawal step, hence 1 or 2 steps;
  // wait for it rather than for a fixed time (frames are slow under load).
  const auto = first.human.reach !== null ? 2 : 1;
  await page.waitForFunction((n) => window.adviser.log().trim().split("\n").length >= n + 1, auto, { timeout: 5000 }).catch(() => {});
  await page.waitForTimeout(450); // let the last step's animation finish
  const v1 = await view(page);
  const log1 = (await logText(page)).trim().split("\n");
  const r0 = JSON.parse(log1[1]);
  check(v1.step === auto && log1.length === auto + 1, `${condition}: one key, ${auto} step(s) (${v1.step} steps, ${log1.length - 1} records)`);
  check(JSON.stringify(r0.human) !== JSON.stringify(v0.human), `${condition}: the human moved (${key})`);
  check(v1.violations === 0, `${condition}: no violation`);
  check(JSON.stringify(r0.robot_pose) !== JSON.stringify(v0.robot), `${condition}: the robot moved in lockstep (${r0.robot_move})`);
  if (condition === "least-limiting") {
    // Wait (space) until the robot is about to reach into a tray: safety advice.
    let v = v1;
    for (let i = 0; i < 12 && !(v.advice.kind === "least-limiting" && (v.advice.forbidden || []).length > 0); i++) {
      await press(page, "Space");
      v = await view(page);
    }
    check(v.advice.kind === "least-limiting" && v.advice.forbidden.length === 1, `least-limiting: safety advice for ${JSON.stringify(v.advice.forbidden)}`);
    const s = await shot(page, "least-limiting-safety-advice");
    check(s.red > g.red + 20, `least-limiting: the red cross is visible (${g.red} -> ${s.red} red samples)`);
  }
  if (condition === "text") {
    // The same moments as least-limiting, in words.
    let v = v1;
    for (let i = 0; i < 12 && !(v.advice.kind === "text" && (v.advice.forbidden || []).length > 0); i++) {
      await press(page, "Space");
      v = await view(page);
    }
    const said = v.advice.sentence || "";
    check(v.advice.kind === "text" && said === `Please don't reach into the ${v.advice.forbidden[0]} tray now.`, `text: the robot says ${JSON.stringify(said)}`);
    const geo = JSON.parse(await page.evaluate(() => window.adviser.geometry()) || "null");
    check(geo && geo.bubble && geo.bubble[2] > 100, `text: the sentence's bubble is drawn (${JSON.stringify(geo && geo.bubble)})`);
    const s = await shot(page, "text-safety-advice");
    check(s.red <= g.red + 20, `text: words, not a red cross (${g.red} -> ${s.red} red samples)`);
  }
  if (condition === "next-move") {
    check(v1.arrow !== null && v1.advice.kind === "next-move", `next-move: the arrow is shown (${v1.arrow})`);
  }
  if (condition === "no-advice") {
    check(v1.advice.kind === "none", "no-advice: no bubble");
  }
  check(errors.length === 0, `${condition}: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
  await page.close();
}

// Light and sound: the signals are the tables' advice, on the canvas and in the audio graph.
await signalsFlow({ open, view, screen, startGame, shot, decodePng, root, site, check });

// The speech bubble never covers a tray, a plate or an actor, in every shipped kitchen.
{
  const overlap = (a, b) => a[0] < b[0] + b[2] && b[0] < a[0] + a[2] && a[1] < b[1] + b[3] && b[1] < a[1] + a[3];
  for (const scenario of ["burger-study", "burger-slippery", "sandwich-3"]) {
    for (const condition of ["least-limiting", "next-move", "text"]) {
      const { page } = await open(`?condition=${condition}&seed=11&pid=bubble&scenario=${scenario}`);
      await startGame(page);
      let seen = 0, bad = [];
      for (let i = 0; i < 24 && (await screen(page)) === "playing"; i++) {
        await page.waitForTimeout(60);
        const g = JSON.parse(await page.evaluate(() => window.adviser.geometry()) || "null");
        if (g && g.bubble) {
          seen += 1;
          const b = g.bubble;
          const inside = b[0] >= 0 && b[1] >= 0 && b[0] + b[2] <= g.screen[0] + 0.5 && b[1] + b[3] <= g.screen[1] + 0.5;
          const hits = [...g.trays.map((r) => ["tray", r]), ...g.plates.map((r) => ["plate", r]), ["robot", g.robot], ["human", g.human]]
            .filter(([, r]) => overlap(b, r)).map(([n]) => n);
          if (!inside || hits.length) bad.push({ step: i, bubble: b, hits, inside });
        }
        const v = await view(page);
        const key = condition === "next-move" && v.arrow ? { up: "ArrowUp", down: "ArrowDown", left: "ArrowLeft", right: "ArrowRight", idle: "Space" }[v.arrow] : "Space";
        await press(page, key);
      }
      check(seen > 0 && bad.length === 0, `${scenario} ${condition}: the bubble (shown in ${seen} frames) covers no tray, plate or actor ${bad.length ? JSON.stringify(bad[0]) : ""}`);
      if (scenario === "burger-study" && condition === "least-limiting") await shot(page, "bubble-least-limiting");
      await page.close();
    }
  }
}

// An invalid condition shows the error screen.
{
  const { page, errors } = await open("?condition=LeastLimiting");
  check((await screen(page)) === "error", "an invalid condition shows the error screen");
  const e = await shot(page, "invalid-condition");
  check(e.ink > 0.005, `the error screen is drawn (${(e.ink * 100).toFixed(1)}% ink)`);
  check(errors.length === 0, "no console errors on the error screen");
  await page.close();
}

// A whole (short) session: play, reach the end screen, download the log, replay it.
{
  const { page, errors } = await open("?condition=least-limiting&seed=5&pid=424242&duration=10");
  await startGame(page);
  const keys = ["ArrowDown", "ArrowDown", "ArrowLeft", "ArrowLeft", "ArrowDown", "Space", "ArrowRight", "ArrowDown"];
  for (let i = 0; (await screen(page)) === "playing" && i < 60; i++) await press(page, keys[i % keys.length]);
  check((await screen(page)) === "end", "the session ends after its duration");
  await shot(page, "end");
  const [download] = await Promise.all([
    page.waitForEvent("download", { timeout: 5000 }),
    page.mouse.click(683, 768 * 0.62 + 30),
  ]);
  const file = path.join(shots, "session.jsonl");
  await download.saveAs(file);
  const text = fs.readFileSync(file, "utf8");
  check(text.split("\n").filter(Boolean).length > 5 && text.includes("\"end\""), "the downloaded log has steps and an end line");
  check(text === (await logText(page)), "the download equals the hook's log");
  const adviser = path.join(root, "target/release/adviser");
  try {
    const out = execFileSync(adviser, ["replay", file, "--tables", path.join(site, "tables/burger-study.json"),
      "--scenario", path.join(root, "assets/scenarios/burger-study.toml")], { encoding: "utf8" });
    check(out.includes("replay identically"), `adviser replay: ${out.trim()}`);
  } catch (e) {
    check(false, `adviser replay failed: ${e.stderr || e}`);
  }
  // Frame time over one second.
  const frame = await page.evaluate(() => new Promise((resolve) => {
    const ts = [];
    const tick = (t) => { ts.push(t); if (ts.length < 61) requestAnimationFrame(tick); else resolve((ts[60] - ts[0]) / 60); };
    requestAnimationFrame(tick);
  }));
  perf.frame_ms = frame;
  check(errors.length === 0, `whole session: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
  await page.close();
}

// One-human pages load the one-human build only (it holds no code of several humans).
check(served.has("game_bg.wasm") && !["seat_bg.wasm", "seat.js", "crowd_bg.wasm", "crowd.js"].some((f) => served.has(f)),
  "one human: the page loads the game build, not the seat or crowd build");

// Two players on one screen (?humans=2): lockstep, a marker while one waits,
// each player's own bubble covering no tray, plate or actor, the log replays.
{
  const overlap = (a, b) => a[0] < b[0] + b[2] && b[0] < a[0] + a[2] && a[1] < b[1] + b[3] && b[1] < a[1] + a[3];
  for (const condition of ["least-limiting", "text", "next-move"]) {
    const { page, errors } = await open(`?humans=2&condition=${condition}&seed=7&pid=duo${condition.length}&duration=12`);
    check((await screen(page)) === "start", `two players ${condition}: the start screen comes up`);
    check(served.has("crowd_bg.wasm") && served.has("crowd.js"), `two players ${condition}: the page plays the crowd build`);
    await startGame(page);
    const v0 = await view(page);
    check(v0 && v0.humans.length === 2 && v0.advice.length === 2, `two players ${condition}: two humans, advice for each`);
    if (condition === "next-move") {
      check(v0.advice.every((a) => a.kind === "next-move"), `two players next-move: each player is shown its own next move ${JSON.stringify(v0.advice)}`);
    }
    // Only player 1 chooses: no step, a pending marker.
    await press(page, "ArrowDown");
    const v1 = await view(page);
    check(v1.step === 0 && v1.pending[0] === true && v1.pending[1] === false, `two players ${condition}: a step waits for the partner (${JSON.stringify(v1.pending)})`);
    await press(page, "s");
    const v2 = await view(page);
    check(v2.step === 1 && !v2.pending[0] && !v2.pending[1], `two players ${condition}: both chose, one step (step ${v2.step})`);
    if (condition === "least-limiting") await shot(page, "two-players");
    if (condition === "next-move") await shot(page, "two-players-next-move");
    let seen = 0, differ = 0, bad = [], nextMoveOnly = true;
    const p1 = ["ArrowLeft", "ArrowDown", "ArrowRight", "ArrowDown", "Space", "ArrowRight", "ArrowDown"];
    const p2 = ["d", "s", "a", "s", "e", "a", "s"];
    for (let i = 0; (await screen(page)) === "playing" && i < 40; i++) {
      const g = JSON.parse(await page.evaluate(() => window.adviser.geometry()) || "null");
      if (g && g.bubbles) {
        for (const b of g.bubbles.filter(Boolean)) {
          seen += 1;
          const inside = b[0] >= 0 && b[1] >= 0 && b[0] + b[2] <= g.screen[0] + 0.5 && b[1] + b[3] <= g.screen[1] + 0.5;
          const hits = [...g.trays.map((r) => ["tray", r]), ...g.plates.map((r) => ["plate", r]), ["robot", g.robot], ...g.humans.map((r) => ["human", r])]
            .filter(([, r]) => overlap(b, r)).map(([n]) => n);
          if (!inside || hits.length) bad.push({ step: i, bubble: b, hits, inside });
        }
        const bs = g.bubbles.filter(Boolean);
        for (let a = 0; a < bs.length; a++) for (let c = a + 1; c < bs.length; c++) if (overlap(bs[a], bs[c])) bad.push({ step: i, bubbles: bs });
      }
      const v = await view(page);
      if (JSON.stringify(v.advice[0]) !== JSON.stringify(v.advice[1])) differ += 1;
      if (!v.advice.every((a) => a.kind === "next-move")) nextMoveOnly = false;
      await page.keyboard.press(p1[i % p1.length]);
      await press(page, p2[i % p2.length]);
    }
    check(seen > 0 && bad.length === 0, `two players ${condition}: the bubbles (${seen} shown) cover no tray, plate, actor or each other ${bad.length ? JSON.stringify(bad[0]) : ""}`);
    // Under next-move these fixed keys break the advice at once, and each
    // reset puts both players at their starts, where both are told the same
    // first move: there the check is that every bubble is a next move.
    if (condition === "next-move") {
      check(nextMoveOnly, `two players next-move: every player's advice was its next move`);
    } else {
      check(differ > 0, `two players ${condition}: the players were told different things (${differ} steps)`);
    }
    for (let i = 0; (await screen(page)) === "playing" && i < 40; i++) await page.waitForTimeout(250);
    check((await screen(page)) === "end", `two players ${condition}: the session ends after its duration`);
    const [download] = await Promise.all([
      page.waitForEvent("download", { timeout: 5000 }),
      page.mouse.click(683, 768 * 0.62 + 30),
    ]);
    const file = path.join(shots, `duo-${condition}.jsonl`);
    await download.saveAs(file);
    const text = fs.readFileSync(file, "utf8");
    check(text === (await logText(page)) && text.startsWith('{"format":"adviser-crowd-log"'), `two players ${condition}: the download is the crowd log`);
    try {
      const out = execFileSync(path.join(root, "target/release/adviser"), ["replay", file, "--tables", path.join(site, "tables/burger-duo.json"),
        "--scenario", path.join(root, "assets/scenarios/burger-duo.toml")], { encoding: "utf8" });
      check(out.includes("replay identically"), `two players ${condition}: adviser replay: ${out.trim()}`);
    } catch (e) {
      check(false, `two players ${condition}: adviser replay failed: ${e.stderr || e}`);
    }
    check(errors.length === 0, `two players ${condition}: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
    await page.close();
  }
  // A one-human kitchen asked for two players is explained, not played.
  const { page, errors } = await open("?humans=2&condition=least-limiting&scenario=burger-study");
  check((await screen(page)) === "error", "humans=2 with a one-human kitchen shows the error screen");
  check(errors.length === 0, "no console errors on that error screen");
  await page.close();
}

// RFC 4180 CSV (quoted fields with commas, quotes and newlines).
function parseCsv(text) {
  const rows = [];
  let row = [], field = "", quoted = false;
  for (let i = 0; i < text.length; i++) {
    const c = text[i];
    if (quoted) {
      if (c === '"' && text[i + 1] === '"') { field += '"'; i++; }
      else if (c === '"') quoted = false;
      else field += c;
    } else if (c === '"') quoted = true;
    else if (c === ",") { row.push(field); field = ""; }
    else if (c === "\n") { row.push(field); rows.push(row); row = []; field = ""; }
    else if (c !== "\r") field += c;
  }
  if (field !== "" || row.length) { row.push(field); rows.push(row); }
  return rows;
}

// --- the whole study flow against `adviser serve` (SQLite; and PostgreSQL, when
// ADVISER_TEST_POSTGRES names a server: a fresh database of its own) -----------
async function studyFlow(database) {
  console.log(`--- the study flow, database ${database.length ? "PostgreSQL" : "SQLite"}`);
  const dataDir = fs.mkdtempSync(path.join(root, "target/e2e/study-"));
  const studyFile = path.join(dataDir, "study.toml");
  fs.writeFileSync(studyFile, [
    'id = "e2e-study"', 'title = "Cooking with a robot (e2e)"', 'scenario = "burger-study"',
    'conditions = ["least-limiting", "next-move", "no-advice"]', "duration_s = 10",
    'consent = "Please read this. You agree to **take part** in a test. <script>window.pwned = 1</script>"',
  ].join("\n") + "\n");
  const adviserBin = path.join(root, "target/release/adviser");
  const srv = spawn(adviserBin, ["serve", "--study", studyFile, "--data", path.join(dataDir, "data"), "--bind", "127.0.0.1:0",
    "--web", site, "--scenarios", path.join(root, "assets/scenarios"), ...database], { stdio: ["ignore", "pipe", "inherit"] });
  const pilotLinks = {};
  let wasmEncoding = null;
  const studyBase = await new Promise((resolve, reject) => {
    let buf = "";
    srv.stdout.on("data", (d) => {
      buf += d;
      const m = buf.match(/researcher page: (http:\/\/[0-9.:]+)\/researcher/);
      if (m) {
        for (const [, token, c] of buf.matchAll(/\/\?pilot=([0-9a-f]+)&condition=([a-z-]+)/g)) pilotLinks[c] = token;
        resolve(m[1]);
      }
    });
    srv.on("exit", (code) => reject(new Error(`adviser serve exited with ${code}`)));
  });
  check(Object.keys(pilotLinks).length === 3, `adviser serve prints a pilot link per condition (${Object.keys(pilotLinks)})`);
  // Security headers on the page, the researcher page and the API.
  {
    const page = await fetch(`${studyBase}/`);
    const csp = page.headers.get("content-security-policy") || "";
    check(csp.includes("script-src 'self' 'wasm-unsafe-eval';") && !/script-src[^;]*unsafe-inline/.test(csp),
      `the page has a Content-Security-Policy without inline script (${csp})`);
    check(page.headers.get("x-content-type-options") === "nosniff" && page.headers.get("referrer-policy") === "no-referrer",
      "the page is sent with nosniff and no-referrer");
    check(page.headers.get("cache-control") === "no-store", "the page is never cached");
    const rp = await fetch(`${studyBase}/researcher`);
    check((rp.headers.get("content-security-policy") || "").includes("frame-ancestors 'none'"), "the researcher page cannot be framed");
    const wasm = await fetch(`${studyBase}/game_bg.wasm`, { headers: { "Accept-Encoding": "br, gzip" } });
    check(wasm.headers.get("cache-control") === "no-cache" && wasm.headers.get("last-modified"),
      `the wasm is cached and revalidated (${wasm.headers.get("cache-control")}, ${wasm.headers.get("last-modified")})`);
    const again = await fetch(`${studyBase}/game_bg.wasm`, { headers: { "If-Modified-Since": wasm.headers.get("last-modified") } });
    check(again.status === 304, `a revalidated wasm is 304 Not Modified (${again.status})`);
    // An unsigned ?condition= is ignored (the server assigns), a forged pilot link refused.
    const forged = await fetch(`${studyBase}/api/sessions`, { method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ participant_id: "forger", condition: "next-move", pilot: "0".repeat(32) }) });
    check(forged.status === 403 && (await forged.json()).code === "pilot_link_invalid", `a forged pilot link is refused (${forged.status})`);
  }
  const token = fs.readFileSync(path.join(dataDir, "data/researcher-token"), "utf8").trim();
  const researcher = async (p) => {
    const r = await fetch(`${studyBase}${p}`, { headers: { Authorization: `Bearer ${token}` } });
    return r;
  };
  const arrowKeys = { up: "ArrowUp", down: "ArrowDown", left: "ArrowLeft", right: "ArrowRight", idle: "Space" };
  // A key that keeps the participant compliant: the advised move under next-move, else down/space.
  async function goodKey(page, condition, i) {
    const v = await view(page);
    if (condition === "next-move" && v && v.arrow) return arrowKeys[v.arrow];
    return i % 3 === 0 ? "Space" : "ArrowDown";
  }
  const serverStored = (page) => page.evaluate(async () => {
    const r = await fetch(`api/sessions/${window.adviserFlow.session}`);
    return (await r.json()).stored;
  });
  for (const condition of ["least-limiting", "next-move", "no-advice"]) {
    const pid = `e2e-${condition}`;
    const page = await browser.newPage();
    page.on("response", (r) => { if (r.url().endsWith("/game_bg.wasm") && !wasmEncoding) wasmEncoding = r.headers()["content-encoding"] || "identity"; });
    let errors = [];
    let offline = 0;
    page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    page.on("pageerror", (e) => errors.push(String(e)));
    // The researcher pilots each condition through its pilot link.
    await page.goto(`${studyBase}/?PROLIFIC_PID=${pid}&STUDY_ID=st-1&SESSION_ID=se-${condition.length}&pilot=${pilotLinks[condition]}&condition=${condition}`);
    await page.waitForSelector("#page-consent:not([hidden])", { timeout: 20000 });
    const consent = await page.textContent("#consent-text");
    check(consent.includes("take part") && consent.includes("<script>") && !(await page.evaluate(() => window.pwned)),
      `${condition}: the consent text is shown, its HTML as text`);
    check(await page.isHidden("#pid-field"), `${condition}: no id is asked when the URL has PROLIFIC_PID`);
    await page.click("#consent-form button[type=submit]");
    check((await page.textContent("#consent-error")).includes("tick the box"), `${condition}: consent is required`);
    await page.check("#consent");
    // The participant reads for a moment, while the page fetches and compiles the game.
    await page.waitForTimeout(1500);
    await page.evaluate(() => { window.continueAt = performance.now(); });
    await page.keyboard.press("Enter"); // the form is keyboard-usable
    await page.waitForFunction(() => window.adviser && window.adviser.screen() === "start", null, { timeout: 20000, polling: 20 });
    if (condition === "least-limiting") {
      studyPerf.consent_to_first_frame_ms = Math.round(await page.evaluate(() => window.adviser.firstFrame() - window.continueAt));
      // What one participant's page load transferred (bodies as sent, headers included).
      studyPerf.transfer_bytes = await page.evaluate(() => performance.getEntriesByType("navigation").concat(performance.getEntriesByType("resource"))
        .reduce((n, e) => n + (e.transferSize || 0), 0));
      studyPerf.wasm_encoding = wasmEncoding;
    }
    const session = await page.evaluate(() => window.adviserFlow.session);
    check(/^[0-9a-f]{32}$/.test(session), `${condition}: the server assigned session ${session}`);
    const assigned = await page.evaluate(() => window.adviserStudy.condition);
    check(assigned === condition, `${condition}: the pilot link's condition is the session's (${assigned})`);
    await startGame(page);
    const v0 = await view(page);
    check(v0 && v0.step === 0, `${condition}: the game starts at step 0`);
    for (let i = 0; i < 6; i++) await press(page, await goodKey(page, condition, i));
    // The game may still be applying the last key when the view is first
    // read, so both the step and the stored count are read afresh until
    // they agree.
    let before = await view(page);
    let held = 0;
    for (let t = 0; t < 100 && (held = await serverStored(page)) !== before.step + 1; t++) {
      await page.waitForTimeout(100);
      before = await view(page);
    }
    check(held === before.step + 1, `${condition}: the server holds the header and all ${before.step} steps during play (${held} lines)`);
    if (condition === "least-limiting") {
      // Offline for a while: lines wait in localStorage and go out when the connection is back.
      await browser.setOffline(true);
      // (A key during a step's animation is ignored, so press until three steps are waiting.)
      for (let i = 0; i < 8 && (await page.evaluate(() => window.adviserFlow.outbox.pending.length)) < 3; i++) {
        await press(page, "Space");
      }
      await page.waitForTimeout(300);
      const pending = await page.evaluate(() => window.adviserFlow.outbox.pending.length);
      const stash = await page.evaluate((s) => JSON.parse(localStorage.getItem(`adviser-outbox:${s}`)).pending.length, session);
      check(pending >= 3 && stash === pending, `offline: ${pending} lines wait in localStorage`);
      await browser.setOffline(false);
      offline = errors.length; // requests that failed while offline are expected
      await page.waitForFunction(() => window.adviserFlow.outbox.pending.length === 0, null, { timeout: 15000, polling: 100 }).catch(() => {});
      const v = await view(page);
      check((await serverStored(page)) === v.step + 1, `online again: the server holds all ${v.step + 1} lines`);
    }
    // A reload in the middle of the game resumes the same session where it was.
    const mid = await view(page);
    await page.reload();
    await page.waitForFunction(() => window.adviser && window.adviser.screen() === "start", null, { timeout: 20000, polling: 20 });
    if (condition === "least-limiting") {
      studyPerf.reload_first_frame_ms = Math.round(await page.evaluate(() => window.adviser.firstFrame()));
      studyPerf.reload_transfer_bytes = await page.evaluate(() => performance.getEntriesByType("navigation").concat(performance.getEntriesByType("resource"))
        .reduce((n, e) => n + (e.transferSize || 0), 0));
    }
    check((await page.evaluate(() => window.adviserFlow.session)) === session, `${condition}: the reload resumes session ${session}`);
    await startGame(page);
    const resumed = await view(page);
    check(resumed.step === mid.step && JSON.stringify(resumed.human) === JSON.stringify(mid.human),
      `${condition}: the resumed game continues at step ${resumed.step} (was ${mid.step})`);
    if (condition === "no-advice") {
      // Losing focus pauses: the clock stops, keys do nothing, a click resumes.
      const stepsBefore = (await view(page)).step;
      await page.evaluate(() => document.getElementById("glcanvas").blur());
      await page.waitForFunction(() => window.adviser.screen() === "paused", null, { timeout: 5000 }).catch(() => {});
      check((await screen(page)) === "paused", "focus lost: the game pauses");
      await shot(page, "paused");
      await page.keyboard.press("ArrowDown");
      await page.waitForTimeout(700);
      check((await view(page)).step === stepsBefore, "paused: keys are ignored");
      await page.click("#glcanvas", { position: { x: 683, y: 300 } });
      await page.waitForFunction(() => window.adviser.screen() === "playing", null, { timeout: 5000 }).catch(() => {});
      check((await screen(page)) === "playing", "a click resumes the game");
      // A hidden page pauses too; a key press resumes it (and is not a move).
      await page.evaluate(() => Object.defineProperty(document, "hidden", { configurable: true, get: () => true }));
      await page.waitForFunction(() => window.adviser.screen() === "paused", null, { timeout: 5000 }).catch(() => {});
      check((await screen(page)) === "paused", "hidden page: the game pauses");
      await page.waitForTimeout(500);
      await page.evaluate(() => delete document.hidden);
      await page.keyboard.press("Space");
      await page.waitForFunction(() => window.adviser.screen() === "playing", null, { timeout: 5000 }).catch(() => {});
      check((await screen(page)) === "playing" && (await view(page)).step === stepsBefore, "a key resumes it, and is not a move");
      const events = (await logText(page)).trim().split("\n").filter((l) => l.startsWith('{"pause"') || l.startsWith('{"resume"')).map((l) => JSON.parse(l));
      const kinds = events.map((e) => e.pause ? `pause:${e.pause.reason}` : "resume").join(",");
      check(kinds === "pause:blur,resume,pause:hidden,resume", `the log has the pauses and resumes (${kinds})`);
      const long = events.filter((e) => e.resume).map((e) => e.resume.paused_ms);
      check(long.length === 2 && long[0] >= 600 && long[1] >= 400, `the logged pause lengths (${long.join(", ")} ms)`);
      check(events[0].pause.time_ms === events[1].resume.time_ms, "the clock stands still while paused");
    }
    // Play until the time is up.
    for (let i = 0; (await screen(page)) === "playing" && i < 60; i++) await press(page, await goodKey(page, condition, i));
    await page.waitForSelector("#page-questionnaire:not([hidden])", { timeout: 20000 });
    check(true, `${condition}: the game ends, the log is saved, the questionnaire comes up`);
    const holds = await researcher(`/api/sessions/${session}`);
    const hv = await holds.json();
    check(hv.ended === true, `${condition}: the server holds the whole log (${hv.stored} lines) before the questionnaire`);
    await shot(page, `study-${condition}-questionnaire`);
    await page.click("#questionnaire button[type=submit]");
    check((await page.textContent("#questionnaire-error")).includes("answer every question"), `${condition}: answers are required`);
    const items = await page.$$eval("fieldset.scale input[type=radio][value='4']", (els) => els.map((e) => e.name));
    for (const name of items) await page.check(`input[name="${name}"][value="4"]`);
    await page.check('input[name="attention_check"][value="1"]'); // a 10 s game is nearest to 1 minute
    await page.fill('input[name="Age"]', "34");
    await page.check('input[name="Gender"][value="NonBinary"]');
    await page.check('input[name="Fluency"][value="Fluent"]');
    await page.check('input[name="VideoGameHabit"][value="Weekly"]');
    await page.fill('textarea[name="comments"]', `<b>bold</b> comment from ${condition}`);
    await page.click("#questionnaire button[type=submit]");
    await page.waitForSelector("#page-done:not([hidden])", { timeout: 15000 });
    const code = (await page.textContent("#completion-code")).trim();
    check(/^[0-9A-F]{10}$/.test(code), `${condition}: completion code ${code}`);
    await shot(page, `study-${condition}-done`);
    errors = errors.filter((e, i) => i >= offline || !e.includes("ERR_INTERNET_DISCONNECTED"));
    check(errors.length === 0, `${condition} study flow: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
    await page.close();
  }
  // The stored rows and logs.
  const csvText = await (await researcher("/api/export/sessions.csv")).text();
  const [cols, ...rows] = parseCsv(csvText);
  const at = (row, name) => row[cols.indexOf(name)];
  check(rows.length === 3, `sessions.csv has the 3 participants (${rows.length})`);
  for (const row of rows) {
    check(at(row, "status") === "finished" && Number(at(row, "steps_taken")) > 5 && at(row, "attention_check") === "True"
      && at(row, "study_id") === "st-1" && at(row, "pilot") === "True",
      `sessions.csv: ${at(row, "participant_id")} finished ${at(row, "steps_taken")} steps as ${at(row, "adviser_mode")}`);
  }
  const pausedRow = rows.find((r) => at(r, "participant_id") === "e2e-no-advice");
  check(pausedRow && at(pausedRow, "pauses") === "2" && Number(at(pausedRow, "paused_ms")) >= 1000,
    `sessions.csv: the paused participant has pauses=${pausedRow && at(pausedRow, "pauses")}, paused_ms=${pausedRow && at(pausedRow, "paused_ms")}`);
  const modes = rows.map((r) => at(r, "adviser_mode")).sort().join(",");
  check(modes === "LeastLimiting,NextMove,None", `one participant per condition (${modes})`);
  const all = await (await researcher("/api/export/sessions.json?log=true")).json();
  for (const s of all) {
    const file = path.join(dataDir, `${s.session}.jsonl`);
    fs.writeFileSync(file, s.log.join("\n") + "\n");
    try {
      const out = execFileSync(adviserBin, ["replay", file, "--scenario", path.join(root, "assets/scenarios/burger-study.toml")], { encoding: "utf8" });
      check(out.includes("replay identically"), `the stored log of ${s.participant_id} replays: ${out.trim()}`);
    } catch (e) {
      check(false, `adviser replay of ${s.participant_id} failed: ${e.stderr || e}`);
    }
    check(s.answers.comments === `<b>bold</b> comment from ${s.condition}`, `${s.participant_id}: the comment is stored verbatim`);
  }
  // The researcher page asks for the token, then shows the counts, escaped.
  {
    const page = await browser.newPage();
    await page.goto(`${studyBase}/researcher`);
    await page.fill("#token", token);
    await page.click("#token-form button[type=submit]");
    await page.waitForSelector("#counts", { timeout: 10000 });
    await page.waitForSelector("#sessions tbody tr", { timeout: 10000 });
    const counts = await page.$$eval("#counts tbody tr", (trs) => trs.map((tr) => [...tr.children].map((td) => td.textContent)));
    check(counts.length === 3 && counts.every((c) => c[1] === "0" && c[4] === "1"),
      `the researcher page counts the pilot sessions apart, one per condition ${JSON.stringify(counts)}`);
    const badges = await page.$$eval("#sessions .badge", (b) => b.map((x) => x.textContent));
    check(badges.length === 3 && badges.every((b) => b === "pilot"), `the latest sessions carry a pilot badge (${badges})`);
    await shot(page, "researcher");
    await page.close();
  }
  // Without an id in the URL the page asks for one; a participant who has finished cannot start again.
  {
    const page = await browser.newPage();
    await page.goto(`${studyBase}/healthz`);
    await page.evaluate(() => localStorage.clear()); // a browser that has not been here
    await page.goto(`${studyBase}/`);
    await page.waitForSelector("#page-consent:not([hidden])", { timeout: 20000 });
    check(await page.isVisible("#participant_id"), "no id in the URL: the consent page asks for one");
    await page.check("#consent");
    await page.click("#consent-form button[type=submit]");
    check((await page.textContent("#consent-error")).includes("participant id"), "the id is required");
    await page.fill("#participant_id", "e2e-no-advice");
    await page.click("#consent-form button[type=submit]");
    await page.waitForSelector("#page-error:not([hidden])", { timeout: 10000 });
    check((await page.textContent("#flow-error-text")).includes("already taken part"), "a finished participant is told so");
    await page.close();
  }
  // Real participants (the load generator's), then the live view: the funnel and the paper's analysis with its plots.
  {
    const out = execFileSync(adviserBin, ["loadtest", "--url", studyBase, "--participants", "6", "--concurrency", "3", "--json"], { encoding: "utf8" });
    const lt = JSON.parse(out);
    check(lt.errors === 0 && lt.lines_lost === 0, `6 participants play through the server (${lt.errors} errors, ${lt.lines_lost} lines lost)`);
    const page = await browser.newPage();
    const errors = [];
    page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    page.on("pageerror", (e) => errors.push(String(e)));
    await page.goto(`${studyBase}/researcher`);
    await page.fill("#token", token);
    await page.click("#token-form button[type=submit]");
    await page.waitForSelector('#funnel tr[data-condition="all"]', { timeout: 10000 });
    const all = await page.$eval('#funnel tr[data-condition="all"] td[data-stage="consented"]', (td) => td.textContent);
    const done = await page.$eval('#funnel tr[data-condition="all"] td[data-stage="completed"]', (td) => td.textContent);
    check(all.startsWith("6 ") && done.startsWith("6 "), `the funnel counts the 6 participants, pilots apart (${all}; ${done})`);
    await page.selectOption("#filter-pilot", "true");
    await page.waitForFunction(() => document.getElementById("page-info").textContent.endsWith("of 3"), null, { timeout: 10000 });
    check(true, "the sessions filter shows the 3 pilot sessions");
    await page.click("#run-analysis");
    await page.waitForSelector("#analysis figure.plot svg", { timeout: 30000 });
    const figs = await page.$$eval("#analysis figure.plot", (fs) => fs.map((f) => {
      const r = f.querySelector("svg").getBoundingClientRect();
      return [f.dataset.plot, Math.round(r.width), Math.round(r.height)];
    }));
    check(figs.length === 4 && figs.every(([, w, h]) => w > 300 && h > 200), `the analysis view draws its plots ${JSON.stringify(figs)}`);
    const report = await page.textContent("#analysis .report");
    check(report.includes("Table I") && report.includes("Poisson"), "the analysis view shows the paper's statistics");
    await page.$eval('#analysis figure[data-plot="likert"]', (f) => f.scrollIntoView());
    await shot(page, "researcher-analysis");
    check(errors.length === 0, `the researcher's live view: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
    await page.close();
  }
  // Pilot sessions go in one action.
  {
    const page = await browser.newPage();
    const errors = [];
    page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    page.on("dialog", (d) => d.accept());
    await page.goto(`${studyBase}/researcher`);
    await page.fill("#token", token);
    await page.click("#token-form button[type=submit]");
    await page.waitForSelector("#counts", { timeout: 10000 });
    await page.click("button[data-remove-pilot]");
    await page.waitForFunction(() => document.getElementById("overview").dataset.removed !== undefined, null, { timeout: 10000 });
    await page.waitForFunction(() => document.getElementById("pilot-count") && document.getElementById("pilot-count").textContent === "0", null, { timeout: 10000 });
    const left = parseCsv(await (await researcher("/api/export/sessions.csv")).text()).length - 1;
    check(left === 6, `after "Remove pilot sessions" the 6 real sessions are left (${left})`);
    check(errors.length === 0, `the researcher page: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
    await page.close();
  }
  srv.kill("SIGTERM");
  fs.rmSync(dataDir, { recursive: true, force: true });
}

await studyFlow([]);
const roomsPerf = await roomsFlow({ browser, root, site, check, shot });
await questionnaireFlow({ browser, root, site, check, shot });
await outcomesFlow({ browser, root, site, check, shot });
await soundCheckFlow({ browser, root, site, check, shot });
await languagesFlow({ browser, root, site, check, shot });
await proxyFlow({ browser, root, site, check, shot });
const studioPerf = await studioFlow({ browser, root, site, check, shot });
await docsFlow({ browser, root, site, check, shot });
// The book's screenshots are these (docs/src/images/: copy them from target/e2e/book/ to refresh).
fs.mkdirSync(path.join(shots, "book"), { recursive: true });
for (const [from, to] of [["least-limiting-safety-advice", "game"], ["researcher", "researcher"],
  ["study-least-limiting-questionnaire", "questionnaire"], ["study-least-limiting-done", "done"],
  ["studio-advice-preview", "studio"], ["comprehension-check", "check"], ["rooms-playing", "rooms"]]) {
  const shotFile = path.join(shots, `${from}.png`);
  check(fs.existsSync(shotFile), `the book's screenshot ${to}.png is taken (${from}.png)`);
  if (fs.existsSync(shotFile)) fs.copyFileSync(shotFile, path.join(shots, "book", `${to}.png`));
}
if (process.env.ADVISER_TEST_POSTGRES) {
  const base = process.env.ADVISER_TEST_POSTGRES;
  const name = `adviser_e2e_${process.pid}`;
  execFileSync("psql", [base, "-q", "-c", `DROP DATABASE IF EXISTS ${name}`, "-c", `CREATE DATABASE ${name}`]);
  await studyFlow(["--database", `${base.slice(0, base.lastIndexOf("/"))}/${name}`]);
} else {
  console.log("--- the study flow on PostgreSQL: skipped (set ADVISER_TEST_POSTGRES=postgres://... to run it)");
}

await browser.close();
server.close();
fs.rmSync(userDir, { recursive: true, force: true });

// Transfer size: every file the page fetched, gzipped.
let raw = 0, gz = 0;
for (const [name, body] of served) {
  // One participant's page: its tables, and the one-human build (the seat build is a room's, the crowd build two players' on one screen).
  if (name.startsWith("tables/") && name !== "tables/burger-study.json") continue;
  if (name.startsWith("crowd") || name.startsWith("seat")) continue;
  raw += body.length;
  gz += zlib.gzipSync(body, { level: 9 }).length;
}
const frameMs = perf.frame_ms;
delete perf.frame_ms;
const report = { transfer_bytes: raw, transfer_gzip_bytes: gz, pages: perf, frame_ms: frameMs, study: studyPerf, rooms: roomsPerf, studio: studioPerf };
fs.writeFileSync(path.join(shots, "perf.json"), JSON.stringify(report, null, 2));
console.log(JSON.stringify(report));
check(gz < 400 * 1024, `the page transfers ${gz} bytes gzipped (goal: under 400 KB)`);
// Goals, reported (never asserted: timings depend on the machine).
console.log(`study page: ${studyPerf.transfer_bytes} bytes transferred (wasm ${studyPerf.wasm_encoding}; goal 220 KB with Brotli), ` +
  `consent -> first frame ${studyPerf.consent_to_first_frame_ms} ms (goal 150), reload -> first frame ${studyPerf.reload_first_frame_ms} ms ` +
  `with ${studyPerf.reload_transfer_bytes} bytes (goal 400), cold first page ${perf["least-limiting"].first_frame_ms} ms (goal 700)`);
console.log(`rooms: a move shows on the partner's screen in ${roomsPerf.partner_sees_move_p95_ms} ms at p95 ` +
  `(median ${roomsPerf.partner_sees_move_median_ms} ms; goal: p95 under 100 ms); the partner's page has it after ` +
  `${roomsPerf.partner_page_has_move_p95_ms} ms at p95 (median ${roomsPerf.partner_page_has_move_median_ms} ms); ` +
  `the bot took a closed seat after ${roomsPerf.bot_takes_seat_ms} ms; a seat's page loads ${roomsPerf.seat_page_body_bytes} bytes ` +
  `of compressed bodies (goal 220 KB)`);
if (failures > 0) {
  console.log(`${failures} browser check(s) failed`);
  process.exit(1);
}
console.log("all browser checks passed");
