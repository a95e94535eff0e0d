// The studio's play-test: the kitchen just synthesized, played in the page
// in any condition (the studio wasm's `Play`: the kitchen crate's session,
// with simulated participants for humans 2, 3, ...). Arrow keys move and
// reach, the space bar waits, a reach is withdrawn by itself; the board
// shows what the condition shows (red crosses, green arrows, the black
// arrow, the robot's sentence), and the log downloads for `adviser replay`.

const GLYPH = { up: "↑", down: "↓", left: "←", right: "→" };
const KEYS = { ArrowUp: "up", ArrowDown: "down", ArrowLeft: "left", ArrowRight: "right", " ": "wait" };
/** How long a reach shows before the automatic withdrawal (ms). */
const WITHDRAW_MS = 220;

function cellKind(c) {
  if (c === "wall") return ["nothing", null];
  if (c.floor) return ["floor", null];
  if (c.tray !== undefined) return ["tray", c.tray];
  if (c.plate) return ["plate", c.plate];
  return ["nothing", null];
}

/** The human move of a NextMove advice as a word: "up", "reach down", "wait". */
export function moveWord(m) {
  if (!m) return "";
  if (typeof m === "string") return m;
  if (m.move) return m.move;
  if (m.reach) return `reach ${m.reach}`;
  return JSON.stringify(m);
}

export class PlayBoard {
  /**
   * `root`: where the board goes; `Play`: the wasm class; `icon(name)`:
   * an ingredient's SVG; `onStep(view)`: after every step.
   */
  constructor(root, { Play, icon, onStep }) {
    this.root = root;
    this.Play = Play;
    this.icon = icon;
    this.onStep = onStep;
    this.play = null;
    this.layout = null;
    this.t0 = 0;
    this.timer = 0;
    this.table = document.createElement("table");
    this.table.className = "grid play";
    this.table.tabIndex = 0;
    this.table.setAttribute("aria-label", "The play-test: arrow keys move and reach, the space bar waits");
    this.table.addEventListener("keydown", (ev) => {
      const key = KEYS[ev.key];
      if (!key || !this.play) return;
      ev.preventDefault();
      this.press(key);
    });
    this.line = document.createElement("p");
    this.line.className = "status";
    this.line.setAttribute("aria-live", "polite");
    this.said = document.createElement("p");
    this.said.className = "bubble";
    root.replaceChildren(this.table, this.line, this.said);
  }

  /** Start a play-test of `tables` (JSON) in `condition`; the message if it cannot start. */
  start(tables, condition, bot, seed = 11) {
    clearTimeout(this.timer);
    if (this.play) this.play.free();
    this.play = null;
    try {
      this.play = new this.Play(tables, condition, bot, seed);
    } catch (e) {
      this.table.replaceChildren();
      this.line.textContent = String(e);
      this.said.textContent = "";
      return String(e);
    }
    this.layout = JSON.parse(this.play.board()).layout;
    this.t0 = performance.now();
    this.render();
    this.table.focus();
    return null;
  }

  view() {
    return this.play ? JSON.parse(this.play.view()) : null;
  }

  /** Human 1 presses `key`; whether a step happened. */
  press(key) {
    if (!this.play) return false;
    clearTimeout(this.timer);
    let stepped = false;
    try {
      stepped = this.play.press(key, Math.round(performance.now() - this.t0));
    } catch (e) {
      this.line.textContent = String(e);
      return false;
    }
    const v = this.render();
    if (v.withdrawing) this.timer = setTimeout(() => this.press("none"), WITHDRAW_MS);
    this.onStep?.(v);
    return stepped;
  }

  log() {
    return this.play ? this.play.log() : "";
  }

  render() {
    const v = this.view();
    const L = this.layout;
    const a = v.advice ?? { kind: "none" };
    // Pictograms in least-limiting only: text says the same in words.
    const pictures = a.kind === "least-limiting";
    const forbidden = new Set(pictures ? a.forbidden ?? [] : []);
    const encouraged = new Set(pictures ? a.encouraged ?? [] : []);
    const rows = [];
    for (let y = L.height - 1; y >= 0; y--) {
      const tr = document.createElement("tr");
      for (let x = 0; x < L.width; x++) {
        const td = document.createElement("td");
        const [kind, what] = cellKind(L.cells[y * L.width + x]);
        td.className = kind;
        td.dataset.x = x;
        td.dataset.y = y;
        if (kind === "tray") {
          const t = L.trays[what];
          td.innerHTML = this.icon(t.ingredient);
          td.title = t.ingredient + (t.needs_help ? " (needs help)" : "");
          if (t.needs_help) td.classList.add("help");
          if (forbidden.has(t.ingredient)) td.append(mark("cross", "✕", `do not reach into ${t.ingredient}`));
          if (encouraged.has(t.ingredient)) td.append(mark("ask", "↓", `help at ${t.ingredient}`));
        } else if (kind === "plate") {
          td.textContent = "◯";
          td.title = `the ${what}'s plate`;
        }
        if (v.robot.pos.x === x && v.robot.pos.y === y) td.append(mark("robot", "R", `the robot (${v.robot_next})`));
        v.humans.forEach((h, i) => {
          if (h.pos.x === x && h.pos.y === y) {
            const who = mark(i === 0 ? "you" : "other", String(i + 1), i === 0 ? "you (human 1)" : `human ${i + 1} (simulated)`);
            td.append(who);
            if (i === 0 && a.kind === "next-move") td.append(mark("arrow", GLYPH[v.arrow] ?? GLYPH[a.human_move?.move ?? a.human_move?.reach] ?? "•", `advised: ${moveWord(a.human_move)}`));
          }
        });
        tr.append(td);
      }
      rows.push(tr);
    }
    this.table.replaceChildren(...rows);
    const holding = v.inventories[0].length ? v.inventories[0].join(", ") : "nothing";
    this.line.textContent =
      `step ${v.step}: holding ${holding}; burgers ${v.burgers.join(" / ")}, robot ${v.robot_burgers}; violations ${v.violations.join(" / ")}` +
      (v.withdrawing ? "; reaching in" : "") + (v.fading ? "; the kitchen was reset" : "");
    this.said.textContent = a.kind === "text" ? `The robot: "${a.sentence}"` : a.kind === "next-move" ? `next move: ${moveWord(a.human_move)}` : "";
    return v;
  }
}

function mark(cls, text, title) {
  const s = document.createElement("span");
  s.className = `mark ${cls}`;
  s.textContent = text;
  s.title = title;
  return s;
}
