// adviser: the outbox. Log lines wait here (and in localStorage) until the
// study server holds them: sent in order in batches, retried with backoff,
// resent from what the server says it stores, never dropped. Its I/O
// (posting, storage, timers, the clock) is passed in, so a node test can
// drive it without a browser (web/outbox.test.mjs).
"use strict";

/** The outbox's timings, in milliseconds. */
export const TIMING = Object.freeze({
  /** The first retry after a failure (the backoff starts here again after a success). */
  FIRST_RETRY_MS: 500,
  /** A line waits this long for company before it is sent alone. */
  BATCH_WAIT_MS: 1000,
  /** The longest wait between retries. */
  MAX_RETRY_MS: 30000,
  /** After failing this long, the page tells the participant the connection is lost. */
  LOST_AFTER_MS: 8000,
});

/** Lines that are sent at once without waiting for more. */
export const EAGER_LINES = 5;
/** The most lines in one request. */
export const MAX_BATCH = 500;

const isEnd = (text) => text.startsWith('{"end"');

export class Outbox {
  /**
   * @param {string} session the session key
   * @param {object} io `post(path, body)` resolving to `{status, ok, data}` (throws when offline),
   *   `storage` (localStorage's getItem/setItem), `setTimer(fn, ms)`, `now()`
   */
  constructor(session, io = {}) {
    this.session = session;
    this.post = io.post;
    this.storage = io.storage || globalThis.localStorage;
    this.setTimer = io.setTimer || ((fn, ms) => setTimeout(fn, ms));
    this.now = io.now || (() => Date.now());
    this.key = `adviser-outbox:${session}`;
    let saved = null;
    try { saved = JSON.parse(this.storage.getItem(this.key) || "null"); } catch (e) { saved = null; }
    this.acked = saved ? saved.acked : 0; // lines the server acknowledged
    this.pending = saved ? saved.pending : []; // lines acked.. not yet acknowledged
    this.sending = false;
    this.failingSince = null;
    this.delay = TIMING.FIRST_RETRY_MS;
    this.timer = null;
    this.fatal = null;
    this.listeners = [];
  }
  total() { return this.acked + this.pending.length; }
  /** Whether the connection has been failing long enough to tell the participant. */
  lost() { return this.failingSince !== null && this.now() - this.failingSince > TIMING.LOST_AFTER_MS; }
  persist() {
    try {
      this.storage.setItem(this.key, JSON.stringify({ acked: this.acked, pending: this.pending }));
    } catch (e) {
      console.warn("localStorage is full or unavailable; lines are kept in memory", e);
    }
  }
  /** Line `n` of the log; lines must come in order (an earlier one again is ignored). */
  push(n, text) {
    if (n < this.total()) return; // already held (a resumed game re-announces nothing, but be safe)
    if (n > this.total()) { console.warn(`log line ${n} arrived before line ${this.total()}`); return; }
    this.pending.push(text);
    this.persist();
    if (isEnd(text) || this.pending.length >= EAGER_LINES) this.flush();
    else this.schedule(TIMING.BATCH_WAIT_MS);
  }
  schedule(ms) {
    if (this.timer) return;
    this.timer = this.setTimer(() => { this.timer = null; this.flush(); }, ms);
  }
  notify() { for (const f of this.listeners) f(this); }
  /** Send the next batch, unless one is under way. */
  async flush() {
    if (this.sending || this.fatal || this.pending.length === 0) return;
    this.sending = true;
    const batch = this.pending.slice(0, MAX_BATCH);
    try {
      const r = await this.post(`api/sessions/${this.session}/log`, { from: this.acked, lines: batch });
      if (r.ok || (r.status === 409 && r.data.code === "gap")) {
        const stored = r.data.stored;
        if (stored > this.acked) {
          this.pending = this.pending.slice(stored - this.acked);
          this.acked = stored;
          this.persist();
        }
        if (r.status === 409 && stored < this.acked) {
          this.fatal = "The server holds fewer lines of this game than it acknowledged.";
        }
        this.failingSince = null;
        this.delay = TIMING.FIRST_RETRY_MS;
      } else if (r.status >= 400 && r.status < 500) {
        // The session ended without finishing (time limit): the page shows its ending.
        if (r.data.ending) this.ending = r.data.ending;
        this.fatal = `${r.data.code || r.status}: ${r.data.message || "refused"}`;
        console.error("the server refused the log:", r.data);
      } else {
        throw new Error(`HTTP ${r.status}`);
      }
    } catch (e) {
      if (this.failingSince === null) this.failingSince = this.now();
      this.delay = Math.min(this.delay * 2, TIMING.MAX_RETRY_MS);
    }
    this.sending = false;
    this.notify();
    if (!this.fatal && this.pending.length > 0) this.schedule(this.failingSince === null ? 0 : this.delay);
  }
}
