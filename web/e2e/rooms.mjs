// adviser browser tests of rooms (a study with two humans per game): two
// pages are matched and play to the end; one closes mid-game and the bot
// takes its seat within grace + 1 s while the other plays on; a reload
// resumes the same seat at the current round; a lone participant gets a
// simulated partner after the lobby timeout; no console errors; every room
// log replays with `adviser replay`; and how long a move takes to show on
// the partner's screen (p95, reported).

import fs from "node:fs";
import path from "node:path";
import { execFileSync } from "node:child_process";
import { startServer } from "./serve.mjs";

const GRACE_S = 2;
const LOBBY_S = 4;

export async function roomsFlow({ browser, root, site, check, shot }) {
  console.log("--- rooms: two participants per game");
  const dataDir = fs.mkdtempSync(path.join(root, "target/e2e/rooms-"));
  const studyFile = path.join(dataDir, "study.toml");
  fs.writeFileSync(studyFile, [
    'id = "e2e-rooms"', 'title = "Cooking together (e2e)"', 'scenario = "burger-duo"',
    'conditions = ["least-limiting", "no-advice"]', "duration_s = 45", "humans = 2",
    `lobby_timeout_s = ${LOBBY_S}`, "round_deadline_ms = 600", `reconnect_grace_s = ${GRACE_S}`, "start_timeout_s = 15",
    'consent = "You agree to take part in a test."',
  ].join("\n") + "\n");
  const adviserBin = path.join(root, "target/release/adviser");
  const { srv, base, token } = await startServer({ root, site, studyFile, dataDir });
  const errors = {};
  const view = (page) => page.evaluate(() => JSON.parse(window.adviser.view() || "null"));
  const screen = (page) => page.evaluate(() => window.adviser.screen());

  // Which of the game's builds the room pages fetched (a seat's, never the pilots' crowd build).
  const fetched = new Set();
  async function arrive(pid) {
    const page = await browser.newPage();
    page.on("request", (r) => fetched.add(new URL(r.url()).pathname.replace(/^\//, "")));
    errors[pid] = errors[pid] || [];
    page.on("console", (m) => { if (m.type() === "error") errors[pid].push(m.text()); });
    page.on("pageerror", (e) => errors[pid].push(String(e)));
    await page.goto(`${base}/?PROLIFIC_PID=${pid}`);
    // A new participant consents; one this browser remembers comes straight back to its seat.
    await page.waitForFunction(() => !document.getElementById("page-consent").hidden || !document.getElementById("page-lobby").hidden
      || document.body.className === "game", null, { timeout: 20000 });
    if (await page.isVisible("#page-consent")) {
      await page.check("#consent");
      await page.click("#consent-form button[type=submit]");
    }
    return page;
  }

  async function ready(page) {
    await page.waitForFunction(() => window.adviser && ["start", "playing"].includes(window.adviser.screen()), null, { timeout: 20000 });
    if ((await screen(page)) === "start") {
      await page.click("#glcanvas", { position: { x: 683, y: 300 } });
      await page.keyboard.press("Enter");
    }
  }

  // Press a key this seat may press now (its view says it has no move yet); a key into a wall is refused and the next one tried.
  const keys = ["ArrowLeft", "ArrowUp", "ArrowRight", "ArrowDown", "Space"];
  async function move(page, i) {
    const v = await view(page);
    if (!v || !v.started || v.pending[v.seat] || v.withdrawing[v.seat]) return false;
    await page.keyboard.press(keys[i % keys.length]);
    return true;
  }

  // Two participants, matched by arrival.
  const a = await arrive("room-a");
  await a.waitForSelector("#page-lobby:not([hidden])", { timeout: 10000 });
  const lobbyText = await a.textContent("#lobby-status");
  check(/Waiting for your partner|Connecting/.test(lobbyText), `rooms: the first participant waits in the lobby ("${lobbyText.trim()}")`);
  const b = await arrive("room-b");
  await Promise.all([ready(a), ready(b)]);
  await Promise.all([a, b].map((p) => p.waitForFunction(() => window.adviser.screen() === "playing", null, { timeout: 20000 })));
  const [va, vb] = [await view(a), await view(b)];
  check(va.seat !== vb.seat, `rooms: the two are seated apart (seats ${va.seat}, ${vb.seat})`);
  check(fetched.has("seat_bg.wasm") && fetched.has("seat.js") && ![...fetched].some((f) => f.startsWith("crowd") || f.startsWith("game")),
    `rooms: the pages play the seat build, not the crowd or one-human build (${[...fetched].filter((f) => /wasm|\.js$/.test(f)).join(" ")})`);
  await shot(a, "rooms-playing");
  // What a seat's page load weighs: every body as sent (compressed), from
  // the page's resource timing (bodies, since the browser may hold some of
  // the files from the tests before and only revalidate them).
  const seatPageBytes = await a.evaluate(() => performance.getEntriesByType("navigation").concat(performance.getEntriesByType("resource"))
    .reduce((n, e) => n + (e.encodedBodySize || 0), 0));
  // Play a while, measuring how long a's move takes to show on b's screen (b's marker for a's seat, or the round).
  const seen = [];
  for (let i = 0; i < 16; i++) {
    // a waits (Space: always a move), b's screen must show it; b then moves (a key into a wall is refused: no step).
    const before = await view(b);
    const va1 = await view(a);
    if (va1 && va1.started && !va1.pending[va1.seat] && !va1.withdrawing[va1.seat]) {
      const t0 = Date.now();
      await a.keyboard.press("Space");
      try {
        await b.waitForFunction(([s, r]) => {
          const v = JSON.parse(window.adviser.view() || "null");
          return v && (v.pending[s] || v.round > r);
        }, [va.seat, before.round], { timeout: 1500, polling: 2 });
        seen.push(Date.now() - t0);
      } catch (e) { /* the key came during the step animation: no move */ }
    }
    await move(b, i);
    await a.waitForTimeout(450);
  }
  // The socket's part: a's move sent -> b's page has it (the rest is b's next frame, software-rendered here).
  const [sentA, seenB] = [await a.evaluate(() => window.adviserRoom.times.sent), await b.evaluate(() => window.adviserRoom.times.seen)];
  const wire = [];
  for (const t of sentA) {
    const got = seenB.find((x) => x.seat === va.seat && x.at >= t);
    if (got && got.at - t < 1500) wire.push(got.at - t);
  }
  wire.sort((x, y) => x - y);
  seen.sort((x, y) => x - y);
  const p95 = seen.length ? seen[Math.min(seen.length - 1, Math.floor(seen.length * 0.95))] : null;
  check(seen.length >= 10, `rooms: a's moves showed on b's screen (${seen.length} measured)`);
  const round1 = (await view(a)).round;
  check(round1 >= 5, `rooms: rounds are played (${round1})`);
  // b closes: the bot takes b's seat within grace + 1 s; a plays on.
  const bSeat = vb.seat;
  await b.close();
  const tClose = Date.now();
  await a.waitForFunction((s) => JSON.parse(window.adviser.view()).bot[s], bSeat, { timeout: (GRACE_S + 5) * 1000, polling: 20 });
  const took = Date.now() - tClose;
  check(took <= (GRACE_S + 1) * 1000, `rooms: the bot takes the closed seat after ${took} ms (grace ${GRACE_S} s)`);
  for (let i = 0; i < 6; i++) { await move(a, i); await a.waitForTimeout(450); }
  const round2 = (await view(a)).round;
  check(round2 > round1, `rooms: the other participant plays on with the bot (${round1} -> ${round2})`);
  // b comes back (a new page, the same id): the same seat at the current round, the seat given back.
  const b2 = await arrive("room-b");
  await b2.waitForFunction(() => window.adviser && window.adviser.screen() === "playing", null, { timeout: 20000 });
  const vb2 = await view(b2);
  check(vb2.seat === bSeat && vb2.round >= round2, `rooms: the reload resumes seat ${vb2.seat} at round ${vb2.round}`);
  await a.waitForFunction((s) => !JSON.parse(window.adviser.view()).bot[s], bSeat, { timeout: 5000, polling: 20 });
  check(true, "rooms: the seat is given back to the participant");
  // A lone participant meanwhile: a simulated partner after the lobby timeout.
  const c = await arrive("room-c");
  const tc = Date.now();
  await ready(c);
  const waited = Date.now() - tc;
  check(waited >= (LOBBY_S - 1) * 1000, `rooms: the lone participant waited ${waited} ms in the lobby (timeout ${LOBBY_S} s)`);
  await c.waitForFunction(() => window.adviser.screen() === "playing", null, { timeout: 20000 });
  const vc = await view(c);
  check(vc.bot[1 - vc.seat], "rooms: the lone participant's partner is the bot");
  // Everyone plays to the end, then the questionnaire.
  const playOn = async (page) => {
    for (let i = 0; ; i++) {
      if (await page.isVisible("#page-questionnaire")) return;
      try { await move(page, i); } catch (e) { return; }
      await page.waitForTimeout(400);
    }
  };
  await Promise.all([playOn(a), playOn(b2), playOn(c)]);
  for (const [name, page] of [["a", a], ["b", b2], ["c", c]]) {
    await page.waitForSelector("#page-questionnaire:not([hidden])", { timeout: 40000 });
    check(true, `rooms: ${name} reaches the questionnaire`);
  }
  // Every room's log replays.
  const rooms = await (await fetch(`${base}/api/export/rooms.csv`, { headers: { Authorization: `Bearer ${token}` } })).text();
  const rows = rooms.trim().split("\n").slice(1);
  check(rows.length === 2, `rooms: two rooms in rooms.csv (${rows.length})`);
  for (const row of rows) {
    const key = row.split(",")[0];
    const log = await (await fetch(`${base}/api/export/rooms/${key}/log`, { headers: { Authorization: `Bearer ${token}` } })).text();
    const file = path.join(dataDir, `room-${key}.jsonl`);
    fs.writeFileSync(file, log);
    let ok = true;
    try {
      execFileSync(adviserBin, ["replay", "--scenario", path.join(root, "assets/scenarios/burger-duo.toml"), file], { stdio: "pipe" });
    } catch (e) { ok = false; }
    check(ok && row.includes(",finished,"), `rooms: room ${key.slice(0, 8)} finished and its log replays`);
  }
  for (const [pid, errs] of Object.entries(errors)) {
    check(errs.length === 0, `rooms: no console errors for ${pid} ${errs.length ? JSON.stringify(errs) : ""}`);
  }
  for (const p of [a, b2, c]) await p.close();
  srv.kill("SIGTERM");
  fs.rmSync(dataDir, { recursive: true, force: true });
  const q = (xs, p) => (xs.length ? xs[Math.min(xs.length - 1, Math.floor(xs.length * p))] : null);
  return {
    partner_sees_move_p95_ms: p95,
    partner_sees_move_median_ms: q(seen, 0.5),
    partner_page_has_move_p95_ms: q(wire, 0.95),
    partner_page_has_move_median_ms: q(wire, 0.5),
    bot_takes_seat_ms: took,
    seat_page_body_bytes: seatPageBytes,
  };
}
