// adviser browser tests of the light and sound conditions (pilot mode, on
// run.mjs's static server): at 40 random steps the signalled trays are the
// advice the tables give (the log the page keeps replays with `adviser
// replay`, and each step's view is its record's), the lit trays' colours
// and the robot's lamp read from the canvas, the audio module's events at
// exactly the steps where a warning is due, silence while paused, a page
// without Web Audio that says so and plays on, and no console errors.

import fs from "node:fs";
import path from "node:path";
import { execFileSync } from "node:child_process";

// kitchen::signals' colours, as 8-bit sRGB.
const FORBIDDEN = [213, 94, 0];
const HELP = [0, 114, 178];
const TRAY_FRAME = [153, 115, 77];
const near = (a, b, tol = 40) => Math.abs(a[0] - b[0]) + Math.abs(a[1] - b[1]) + Math.abs(a[2] - b[2]) <= tol;

function pixel(png, x, y) {
  const i = (Math.round(y) * png.width + Math.round(x)) * png.bpp;
  return [png.px[i], png.px[i + 1], png.px[i + 2]];
}

// A seeded choice of keys (the same run every time), from `all`.
function keys(seed, all = ["ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight", "Space"]) {
  let x = seed >>> 0;
  return () => { x = (x * 1664525 + 1013904223) >>> 0; return all[(x >>> 16) % all.length]; };
}

function replays(root, site, shots, name, text, check) {
  const file = path.join(shots, `${name}.jsonl`);
  fs.writeFileSync(file, text);
  try {
    const out = execFileSync(path.join(root, "target/release/adviser"), ["replay", file, "--tables", path.join(site, "tables/burger-study.json"),
      "--scenario", path.join(root, "assets/scenarios/burger-study.toml")], { encoding: "utf8" });
    check(out.includes("replay identically"), `${name}: the page's log replays: ${out.trim()}`);
  } catch (e) {
    check(false, `${name}: adviser replay failed: ${e.stderr || e}`);
  }
}

export async function signalsFlow({ open, view, screen, startGame, shot, decodePng, root, site, check }) {
  const shots = path.join(root, "target/e2e");
  const logText = (page) => page.evaluate(() => window.adviser.log());
  const geometry = async (page) => JSON.parse(await page.evaluate(() => window.adviser.geometry()) || "null");
  // One key, then wait until its step (and an automatic withdrawal) is drawn.
  async function step(page, key) {
    const before = (await view(page)).step;
    await page.keyboard.press(key);
    const moved = await page.waitForFunction((n) => JSON.parse(window.adviser.view()).step > n, before, { timeout: 1000 }).then(() => true, () => false);
    if (!moved) return view(page); // a key the kitchen ignores (into a wall)
    // Until no step has come for one animation (a reach withdraws by itself).
    for (let last = -1, now = (await view(page)).step; now !== last; ) {
      await page.waitForTimeout(470);
      [last, now] = [now, (await view(page)).step];
    }
    return view(page);
  }

  // --- light ---------------------------------------------------------------
  {
    const { page, errors } = await open("?condition=light&seed=21&pid=light1&duration=300");
    const start = await shot(page, "light-start");
    check(start.ink > 0.01, "light: the start screen with its legend is drawn");
    await startGame(page);
    const next = keys(21);
    let lit = 0, checkedTrays = 0, lamps = new Set(), bad = [], steps = new Set();
    for (let i = 0; steps.size < 40 && i < 120 && (await screen(page)) === "playing"; i++) {
      const v = await step(page, next());
      if (v.fading) { await page.waitForTimeout(1100); continue; }
      if (steps.has(v.step)) continue;
      steps.add(v.step);
      const g = await geometry(page);
      const png = decodePng(await page.screenshot());
      const a = v.advice;
      if (a.kind !== "light" && a.kind !== "none") bad.push({ i, kind: a.kind });
      const forbidden = a.forbidden || [], encouraged = a.encouraged || [];
      if (forbidden.length || encouraged.length) lit += 1;
      // Trays in the kitchen's order: the geometry's rectangles are row by
      // row from the top, the layout's trays too (one row of trays).
      // Each tray's frame: its signal's colour, or the plain tray's brown.
      g.trays.forEach((r, k) => {
        checkedTrays += 1;
        const name = g.tray_names[k];
        const px = pixel(png, r[0] + r[2] * 0.04, r[1] + r[3] * 0.5);
        const want = encouraged.includes(name) ? HELP : forbidden.includes(name) ? FORBIDDEN : TRAY_FRAME;
        if (!near(px, want)) bad.push({ i, step: v.step, tray: name, px, want, advice: a });
      });
      if (g.lamp) {
        lamps.add(g.lamp.state);
        const r = g.lamp.rect;
        const px = pixel(png, r[0] + r[2] / 2, r[1] + r[3] / 2);
        const want = encouraged.length ? "asks-help" : forbidden.length ? "busy" : "calm";
        const looks = g.lamp.state === "busy" ? near(px, FORBIDDEN) : g.lamp.state === "asks-help" ? px[2] > px[0] + 40 : px[0] > 200 && px[1] > 200 && px[2] > 180;
        if (g.lamp.state !== want || !looks) bad.push({ i, lamp: g.lamp.state, want, px });
      } else {
        bad.push({ i, lamp: "none" });
      }
      if (i === 5 || (lit === 1 && forbidden.length)) await shot(page, "light-game");
    }
    check(steps.size >= 40 && lit >= 5 && bad.length === 0, `light: at ${steps.size} random steps the lit trays and the lamp are the advice (${lit} steps lit, ${checkedTrays} trays read, lamps ${[...lamps].join("/")}) ${bad.length ? JSON.stringify(bad.slice(0, 3)) : ""}`);
    const text = await logText(page);
    const records = text.trim().split("\n").slice(1).map((l) => JSON.parse(l)).filter((r) => r.advice);
    check(records.length >= steps.size && records.every((r) => r.advice.kind === "light" || r.advice.kind === "none"), `light: the log records what was lit (${records.length} steps)`);
    replays(root, site, shots, "light-session", text, check);
    check(errors.length === 0, `light: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
    await page.close();
  }

  // --- sound ---------------------------------------------------------------
  {
    const { page, errors } = await open("?condition=sound&seed=22&pid=sound1&duration=300");
    await shot(page, "sound-start");
    check(await page.evaluate(() => !!window.adviserAudio && !window.adviserAudio.failed), "sound: the audio module is loaded");
    await startGame(page);
    // Up to the row above the trays, then along it (never reaching in):
    // the forbidden tray below comes and goes with the robot.
    await step(page, "ArrowDown");
    const started = await page.evaluate(() => window.adviserAudio.state());
    check(started === "running", `sound: the first key press started the audio (${started})`);
    // Mostly follow the robot along the row (where it reaches, the tray
    // below is forbidden) and help where called, now and then a random
    // move or wait.
    const random = keys(22, ["ArrowLeft", "ArrowRight", "Space", "follow", "follow", "follow"]);
    const next = (v) => {
      const k = random();
      if (k !== "follow") return k;
      const below = v.human.pos.x === v.robot.pos.x;
      // Called to help at the tray below: reach in (as the call asks).
      if (below && (v.advice.call || []).length) return "ArrowDown";
      return v.human.pos.x < v.robot.pos.x ? "ArrowRight" : v.human.pos.x > v.robot.pos.x ? "ArrowLeft" : "Space";
    };
    const due = [], heard = [], bad = [], steps = new Set();
    let calls = 0;
    for (let i = 0; steps.size < 40 && i < 120 && (await screen(page)) === "playing"; i++) {
      const v = await step(page, next(await view(page)));
      if (steps.has(v.step)) continue;
      steps.add(v.step);
      await page.waitForTimeout(60);
      const a = v.advice;
      if (a.kind !== "sound" && a.kind !== "none") bad.push({ i, kind: a.kind });
      const warn = a.warn || [];
      const events = await page.evaluate((s) => window.adviserAudio.events.filter((e) => e.step === s), v.step);
      const warned = events.filter((e) => e.kind === "warn").map((e) => e.tray);
      if (JSON.stringify(warned) !== JSON.stringify(warn)) bad.push({ i, step: v.step, warn, warned });
      if (warn.length) due.push(v.step);
      if (warned.length) heard.push(v.step);
      const g = await geometry(page);
      for (const e of events.filter((e) => e.kind === "warn")) {
        if (!(e.pan >= -1 && e.pan <= 1)) bad.push({ i, pan: e.pan });
      }
      calls += events.filter((e) => e.kind === "call").length;
      if (g && g.bubble) bad.push({ i, bubble: g.bubble });
    }
    check(steps.size >= 40 && due.length >= 2 && calls >= 1 && bad.length === 0, `sound: at ${steps.size} steps a warning at exactly the ${due.length} where one is due, none elsewhere, no bubble (${calls} calls) ${bad.length ? JSON.stringify(bad.slice(0, 3)) : ""}`);
    // The pause (the canvas loses focus) silences it.
    await page.evaluate(() => document.activeElement && document.activeElement.blur());
    await page.waitForFunction(() => window.adviser.screen() === "paused", null, { timeout: 3000 }).catch(() => {});
    await page.waitForTimeout(200);
    const paused = await page.evaluate(() => [window.adviser.screen(), window.adviserAudio.state()]);
    check(paused[0] === "paused" && paused[1] === "suspended", `sound: the pause silences it (${paused.join(", ")})`);
    await page.click("#glcanvas", { position: { x: 683, y: 300 } });
    await page.keyboard.press("Space");
    await page.waitForTimeout(600);
    const resumed = await page.evaluate(() => [window.adviser.screen(), window.adviserAudio.state()]);
    check(resumed[0] === "playing" && resumed[1] === "running", `sound: playing again, sound again (${resumed.join(", ")})`);
    const text = await logText(page);
    const records = text.trim().split("\n").slice(1).map((l) => JSON.parse(l)).filter((r) => r.advice);
    check(records.filter((r) => r.advice.kind === "sound" && (r.advice.warn || []).length).length === due.length, "sound: the log records each warning that was played");
    // A call for help repeats while it lasts, with no key pressed (a cue
    // handed to the audio module as the game hands it over).
    const repeats = await page.evaluate(async () => {
      window.adviserSound(JSON.stringify({ on: true, step: 9999, warn: [], call: [{ tray: "ketchup", pan: 0.5 }] }));
      await new Promise((r) => setTimeout(r, 2900));
      const n = window.adviserAudio.events.filter((e) => e.kind === "call" && e.step === 9999).length;
      window.adviserSound(JSON.stringify({ on: false, step: 9999, warn: [], call: [] }));
      return n;
    });
    check(repeats === 2, `sound: the call repeats after 2.4 s without a key (${repeats} calls in 2.9 s)`);
    replays(root, site, shots, "sound-session", text, check);
    check(errors.length === 0, `sound: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
    await page.close();
  }

  // --- sound without Web Audio: said on screen, logged, the game goes on ----
  {
    const { page, errors, warnings } = await open("?condition=sound&seed=23&pid=sound2&duration=20", {
      init: () => { delete window.AudioContext; delete window.webkitAudioContext; },
    });
    const banner = await page.evaluate(() => { const b = document.getElementById("sound-banner"); return b && !b.hidden ? b.textContent : ""; });
    check(banner.includes("cannot be played"), `sound without Web Audio: the page says so (${JSON.stringify(banner)})`);
    check((warnings || []).some((w) => w.includes("sound cannot be played")), "sound without Web Audio: it is logged to the console");
    await shot(page, "sound-unavailable");
    await startGame(page);
    const v = await step(page, "ArrowDown");
    check(v.step >= 1, `sound without Web Audio: the session goes on (step ${v.step})`);
    check(errors.length === 0, `sound without Web Audio: no console errors ${errors.length ? JSON.stringify(errors) : ""}`);
    await page.close();
  }
}
