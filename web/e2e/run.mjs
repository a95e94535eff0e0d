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
import { execFileSync } from "node:child_process";
import { fileURLToPath } from "node:url";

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
  viewport: { width: 1366, height: 768 },
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});

async function open(query) {
  const page = await browser.newPage();
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  const t0 = Date.now();
  await page.goto(`${base}/${query}`);
  await page.waitForFunction(() => window.adviser && window.adviser.screen() !== "", null, { timeout: 20000, polling: 10 });
  // Time to the first drawn frame as the page sees it (from navigation start;
  // the game publishes to the hook right after drawing its first frame), and
  // as the test driver sees it (including playwright's own overhead).
  const firstFrameMs = await page.evaluate(() => performance.now());
  const wallMs = Date.now() - t0;
  return { page, errors, firstFrameMs, wallMs };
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
for (const condition of ["least-limiting", "next-move", "no-advice"]) {
  const { page, errors, firstFrameMs, wallMs } = await open(`?condition=${condition}&seed=3&pid=e2e${condition.length}`);
  perf[condition] = { first_frame_ms: Math.round(firstFrameMs), driver_wall_ms: wallMs };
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
  if (condition === "next-move") {
    check(v1.arrow !== null && v1.advice.kind === "next-move", `next-move: the arrow is shown (${v1.arrow})`);
  }
  if (condition === "no-advice") {
    check(v1.advice.kind === "none", "no-advice: no bubble");
  }
  check(errors.length === 0, `${condition}: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
  await page.close();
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

await browser.close();
server.close();
fs.rmSync(userDir, { recursive: true, force: true });

// Transfer size: every file the page fetched, gzipped.
let raw = 0, gz = 0;
for (const [name, body] of served) {
  if (name.startsWith("tables/") && name !== "tables/burger-study.json") continue;
  raw += body.length;
  gz += zlib.gzipSync(body, { level: 9 }).length;
}
const frameMs = perf.frame_ms;
delete perf.frame_ms;
const report = { transfer_bytes: raw, transfer_gzip_bytes: gz, pages: perf, frame_ms: frameMs };
fs.writeFileSync(path.join(shots, "perf.json"), JSON.stringify(report, null, 2));
console.log(JSON.stringify(report));
check(gz < 400 * 1024, `the page transfers ${gz} bytes gzipped (goal: under 400 KB)`);
if (failures > 0) {
  console.log(`${failures} browser check(s) failed`);
  process.exit(1);
}
console.log("all browser checks passed");
