// The outbox against a fake study server: order, retry with backoff, resend
// from what the server stores, nothing dropped, and the lines kept across a
// reload. Run: node --test web/
import { test } from "node:test";
import assert from "node:assert/strict";
import { Outbox, TIMING, EAGER_LINES } from "./outbox.js";

/** A study server's log endpoint with the real rules (gap, conflict, append). */
class FakeServer {
  constructor() { this.lines = []; this.failures = 0; this.offline = 0; this.acceptAtMost = Infinity; this.requests = []; }
  async post(path, body) {
    this.requests.push({ path, from: body.from, n: body.lines.length });
    if (this.offline > 0) { this.offline--; throw new TypeError("fetch failed"); }
    if (this.failures > 0) { this.failures--; return { status: 503, ok: false, data: {} }; }
    const stored = this.lines.length;
    if (body.from > stored) return { status: 409, ok: false, data: { code: "gap", stored } };
    const overlap = Math.min(stored - body.from, body.lines.length);
    for (let i = 0; i < overlap; i++) {
      if (this.lines[body.from + i] !== body.lines[i]) return { status: 409, ok: false, data: { code: "conflict", stored } };
    }
    const fresh = body.lines.slice(overlap, overlap + this.acceptAtMost);
    this.lines.push(...fresh);
    return { status: 200, ok: true, data: { stored: this.lines.length } };
  }
}

/** Timers run by hand, a clock moved by hand, storage in a Map. */
function harness(server, storage = new Map()) {
  const timers = [];
  let clock = 0;
  const io = {
    post: (path, body) => server.post(path, body),
    storage: { getItem: (k) => (storage.has(k) ? storage.get(k) : null), setItem: (k, v) => storage.set(k, v) },
    setTimer: (fn, ms) => { timers.push({ fn, ms }); return timers.length; },
    now: () => clock,
  };
  const settle = () => new Promise((r) => setImmediate(r));
  return {
    io, storage, timers,
    /** Run due timers (advancing the clock) until none are left, at most `limit`. */
    async drain(limit = 100) {
      await settle();
      for (let i = 0; i < limit && timers.length > 0; i++) {
        const t = timers.shift();
        clock += t.ms;
        t.fn();
        await settle();
      }
      return timers.length === 0;
    },
  };
}

const line = (n) => JSON.stringify({ index: n });

test("lines reach the server in order and exactly once", async () => {
  const server = new FakeServer();
  const h = harness(server);
  const box = new Outbox("s1", h.io);
  for (let n = 0; n < 23; n++) box.push(n, line(n));
  assert.ok(await h.drain());
  assert.deepEqual(server.lines, Array.from({ length: 23 }, (_, n) => line(n)));
  assert.equal(box.acked, 23);
  assert.equal(box.pending.length, 0);
  // Every request started where the server was.
  let expected = 0;
  for (const r of server.requests) { assert.ok(r.from <= expected); expected = Math.max(expected, r.from + r.n); }
});

test("an out-of-order or repeated line is not taken", async () => {
  const server = new FakeServer();
  const h = harness(server);
  const box = new Outbox("s2", h.io);
  box.push(0, line(0));
  box.push(2, line(2)); // early: ignored
  box.push(0, "other"); // already held: ignored
  box.push(1, line(1));
  assert.ok(await h.drain());
  assert.deepEqual(server.lines, [line(0), line(1)]);
});

test("a failing server is retried with doubling waits, capped, and nothing is dropped", async () => {
  const server = new FakeServer();
  server.failures = 4;
  server.offline = 3;
  const h = harness(server);
  const box = new Outbox("s3", h.io);
  for (let n = 0; n < EAGER_LINES; n++) box.push(n, line(n));
  await new Promise((r) => setImmediate(r));
  const waits = [];
  for (let i = 0; i < 20 && h.timers.length > 0; i++) {
    waits.push(h.timers[0].ms);
    await h.drain(1);
  }
  assert.deepEqual(server.lines, Array.from({ length: EAGER_LINES }, (_, n) => line(n)));
  assert.equal(box.fatal, null);
  assert.equal(box.failingSince, null, "a success clears the failure");
  // 7 failures: waits 1000, 2000, ... capped at MAX_RETRY_MS.
  const want = [];
  for (let d = TIMING.FIRST_RETRY_MS, i = 0; i < 7; i++) { d = Math.min(d * 2, TIMING.MAX_RETRY_MS); want.push(d); }
  assert.deepEqual(waits, want);
});

test("the connection counts as lost only after LOST_AFTER_MS of failures", async () => {
  const server = new FakeServer();
  server.offline = 100;
  const h = harness(server);
  const box = new Outbox("s4", h.io);
  box.push(0, '{"end":{}}');
  await new Promise((r) => setImmediate(r));
  assert.equal(box.lost(), false);
  await h.drain(3); // 1000 + 2000 + 4000 = 7000 ms
  assert.equal(box.lost(), false);
  await h.drain(1); // + 8000
  assert.equal(box.lost(), true);
  assert.equal(box.pending.length, 1, "the line is still held");
});

test("a partial acknowledgement is resent from what the server stores", async () => {
  const server = new FakeServer();
  server.acceptAtMost = 2;
  const h = harness(server);
  const box = new Outbox("s5", h.io);
  for (let n = 0; n < 9; n++) box.push(n, line(n));
  assert.ok(await h.drain());
  assert.deepEqual(server.lines, Array.from({ length: 9 }, (_, n) => line(n)));
  assert.ok(server.requests.some((r) => r.from === 2), "the second batch starts at the server's count");
});

test("lines survive a reload and are sent by the next page", async () => {
  const server = new FakeServer();
  server.offline = 1000;
  const storage = new Map();
  const h1 = harness(server, storage);
  const first = new Outbox("s6", h1.io);
  for (let n = 0; n < 3; n++) first.push(n, line(n));
  await h1.drain(5);
  assert.equal(server.lines.length, 0);
  // The tab is reloaded: a new outbox reads what the old one kept.
  server.offline = 0;
  const h2 = harness(server, storage);
  const second = new Outbox("s6", h2.io);
  assert.equal(second.total(), 3);
  second.flush();
  assert.ok(await h2.drain());
  assert.deepEqual(server.lines, [line(0), line(1), line(2)]);
});

test("a server that holds more than acknowledged (gap) is caught up, fewer is fatal", async () => {
  const server = new FakeServer();
  server.lines = [line(0), line(1), line(2)];
  const storage = new Map([["adviser-outbox:s7", JSON.stringify({ acked: 1, pending: [line(1), line(2), line(3)] })]]);
  const h = harness(server, storage);
  const box = new Outbox("s7", h.io);
  box.flush();
  assert.ok(await h.drain());
  assert.deepEqual(server.lines, [line(0), line(1), line(2), line(3)]);

  const behind = new FakeServer();
  behind.lines = [line(0)];
  const storage2 = new Map([["adviser-outbox:s8", JSON.stringify({ acked: 3, pending: [line(3)] })]]);
  const h2 = harness(behind, storage2);
  const lost = new Outbox("s8", h2.io);
  lost.flush();
  await h2.drain();
  assert.match(lost.fatal, /fewer lines/);
  assert.equal(lost.pending.length, 1, "nothing is dropped, even then");
});

test("a refusal stops sending and keeps the lines", async () => {
  const server = new FakeServer();
  server.lines = ["different"];
  const storage = new Map([["adviser-outbox:s9", JSON.stringify({ acked: 0, pending: [line(0)] })]]);
  const h = harness(server, storage);
  const box = new Outbox("s9", h.io);
  const quiet = console.error;
  console.error = () => {};
  box.flush();
  await h.drain();
  console.error = quiet;
  assert.match(box.fatal, /^conflict/);
  assert.deepEqual(box.pending, [line(0)]);
});
