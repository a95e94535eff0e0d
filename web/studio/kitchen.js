// The studio's kitchen editor: a grid of the scenario map's characters,
// painted with the mouse (click or drag) or the keyboard (arrows move the
// cursor, a legend key paints), the trays named from an ingredient list
// with the game's pictures, who needs help, the humans, the plates' access
// cells and the robot's outcome probabilities; undo and redo (Ctrl+Z,
// Ctrl+Y). Every change calls `onChange(draft)` with the kitchen as the
// studio wasm's `draft` takes it (crates/studio/src/draft.rs).

/** Ingredients the game draws with pictures of their own first, then others. */
export const INGREDIENTS = ["patty", "buns", "tomato", "ketchup", "lettuce", "cheese", "onion", "pickles", "bacon", "egg"];
const HUMANS = [["H", "h"], ["I", "i"], ["J", "j"]];
const KEYS = new Set([".", "#", "R", "r", "H", "h", "I", "i", "J", "j"]);
const NAME = /^[a-z][a-z0-9_]*$/;

/** A fresh kitchen: `w` x `h` cells of nothing, one human. */
export function emptyKitchen(w = 7, h = 5) {
  return {
    id: "my-kitchen", title: "My kitchen", w, h, humans: 1,
    rows: Array.from({ length: h }, () => "#".repeat(w)),
    trays: [], robotFrom: [], humanFrom: [[], [], []], robot: null, formula: null,
  };
}

/** The study's kitchen (assets/scenarios/burger-study.toml), as the editor holds it. */
export function studyKitchen() {
  return {
    id: "burger-study", title: "Burger kitchen of the RSS 2023 user study", w: 5, h: 5, humans: 1,
    rows: ["#hH##", ".....", "PBTKL", ".....", "#rR##"],
    trays: [["P", "patty"], ["B", "buns"], ["T", "tomato"], ["K", "ketchup", true], ["L", "lettuce"]]
      .map(([symbol, ingredient, help]) => ({ symbol, ingredient, needs_help: !!help, one_at_a_time: false })),
    robotFrom: [[2, 0]], humanFrom: [[[2, 4]], [], []], robot: null, formula: null,
  };
}

/** The kitchen as the wasm's `draft` reads it. */
export function toDraft(k) {
  const draft = {
    id: k.id, title: k.title, map: k.rows, humans: k.humans,
    trays: k.trays.map((t) => ({ symbol: t.symbol, ingredient: t.ingredient, needs_help: t.needs_help, one_at_a_time: t.one_at_a_time })),
    robot_plate_from: k.robotFrom, human_plate_from: k.humanFrom.slice(0, k.humans),
  };
  if (k.robot) draft.robot = { move_succeeds: k.robot.move, interact_succeeds: k.robot.interact };
  if (k.formula !== null) draft.formula = k.formula;
  return draft;
}

export class KitchenEditor {
  constructor(root, { icon, onChange }) {
    this.root = root;
    this.icon = icon;
    this.onChange = onChange;
    this.k = emptyKitchen();
    this.tool = ".";
    this.ingredient = "patty";
    this.cursor = [0, 0];
    this.undo = [];
    this.redo = [];
    this.stroke = false;
    this.bad = null;
    this.here = null;
    this.build();
    this.render();
  }

  /** Replace the whole kitchen (one undo step). */
  load(k) {
    this.remember();
    this.k = structuredClone(k);
    this.changed();
  }

  remember() {
    this.undo.push(JSON.stringify(this.k));
    if (this.undo.length > 200) this.undo.shift();
    this.redo = [];
  }

  step(from, to) {
    if (!from.length) return;
    to.push(JSON.stringify(this.k));
    this.k = JSON.parse(from.pop());
    this.changed();
  }

  changed() {
    this.render();
    this.onChange(toDraft(this.k));
  }

  /** Mark the cell a mistake is about (or none). */
  markBad(cell) {
    this.bad = cell;
    this.renderGrid();
  }

  /** Mark the simulated participant's cell (the advice preview's step), or none. */
  markHere(cell) {
    this.here = cell;
    this.renderGrid();
  }

  cell(x, y) {
    return this.k.rows[this.k.h - 1 - y][x];
  }

  setCell(x, y, c) {
    const i = this.k.h - 1 - y;
    const row = this.k.rows[i];
    this.k.rows[i] = row.slice(0, x) + c + row.slice(x + 1);
  }

  /** A tray symbol for `name`: its tray's, or a fresh letter. */
  traySymbol(name) {
    const t = this.k.trays.find((t) => t.ingredient === name);
    if (t) return t.symbol;
    const used = new Set(this.k.trays.map((t) => t.symbol));
    for (const c of "ABCDEFGKLMNOPQSTUVWXYZ") {
      if (!used.has(c)) {
        this.k.trays.push({ symbol: c, ingredient: name, needs_help: false, one_at_a_time: false });
        return c;
      }
    }
    return null;
  }

  /** Paint cell (x, y) with the tool `c` (a legend character, "tray", or "from:N"). */
  paint(x, y, c) {
    if (c.startsWith("from:")) {
      const who = Number(c.slice(5));
      const list = who === 0 ? this.k.robotFrom : this.k.humanFrom[who - 1];
      const at = list.findIndex(([a, b]) => a === x && b === y);
      if (at >= 0) list.splice(at, 1);
      else list.push([x, y]);
      return;
    }
    let ch = c;
    if (c === "tray") {
      ch = this.traySymbol(this.ingredient);
      if (!ch) return;
    }
    // Starts and plates are one each: the old one becomes floor.
    if ("RrHhIiJj".includes(ch)) {
      for (let yy = 0; yy < this.k.h; yy++) {
        for (let xx = 0; xx < this.k.w; xx++) if (this.cell(xx, yy) === ch) this.setCell(xx, yy, ".");
      }
    }
    this.setCell(x, y, ch);
    this.dropUnusedTrays();
  }

  dropUnusedTrays() {
    const all = this.k.rows.join("");
    this.k.trays = this.k.trays.filter((t) => all.includes(t.symbol));
  }

  resize(w, h) {
    w = Math.max(3, Math.min(16, w | 0));
    h = Math.max(3, Math.min(12, h | 0));
    if (w === this.k.w && h === this.k.h) return;
    this.remember();
    // Keep the bottom-left (y = 0 is the bottom row).
    const rows = [];
    for (let i = 0; i < h; i++) {
      const y = h - 1 - i;
      const old = y < this.k.h ? this.k.rows[this.k.h - 1 - y] : "";
      rows.push((old + "#".repeat(w)).slice(0, w));
    }
    this.k.w = w;
    this.k.h = h;
    this.k.rows = rows;
    const inside = ([x, y]) => x < w && y < h;
    this.k.robotFrom = this.k.robotFrom.filter(inside);
    this.k.humanFrom = this.k.humanFrom.map((l) => l.filter(inside));
    this.dropUnusedTrays();
    this.cursor = [Math.min(this.cursor[0], w - 1), Math.min(this.cursor[1], h - 1)];
    this.changed();
  }

  build() {
    const r = this.root;
    r.innerHTML = `
      <div class="row">
        <label>id <input id="k-id" type="text" size="14"></label>
        <label>title <input id="k-title" type="text" size="24"></label>
      </div>
      <div class="row">
        <label>width <input id="k-w" type="number" min="3" max="16"></label>
        <label>height <input id="k-h" type="number" min="3" max="12"></label>
        <label>humans <select id="k-humans"><option>1</option><option>2</option><option>3</option></select></label>
        <button id="k-undo" type="button" title="Ctrl+Z">Undo</button>
        <button id="k-redo" type="button" title="Ctrl+Y">Redo</button>
      </div>
      <div class="row" id="k-tools" role="toolbar" aria-label="Paint with"></div>
      <div class="row">
        <label>ingredient <select id="k-ingredient"></select></label>
        <label>or another <input id="k-other" type="text" size="10" placeholder="e.g. mushroom"></label>
      </div>
      <table id="k-grid" class="grid" tabindex="0" role="grid" aria-label="The kitchen: arrows move, keys paint"></table>
      <p class="hint">Click or drag to paint; on the grid, arrows move the cursor and
        <kbd>.</kbd> floor, <kbd>#</kbd> nothing, <kbd>R</kbd>/<kbd>r</kbd> robot start/plate,
        <kbd>H</kbd>/<kbd>h</kbd>, <kbd>I</kbd>/<kbd>i</kbd>, <kbd>J</kbd>/<kbd>j</kbd> humans' start/plate,
        <kbd>t</kbd> a tray of the ingredient, <kbd>Delete</kbd> nothing.</p>
      <table id="k-trays" class="trays"></table>
      <div class="row">
        <label><input id="k-fails" type="checkbox"> the robot's actions can fail:</label>
        <label>move succeeds <input id="k-move" type="number" min="0" max="1" step="0.05" value="0.9"></label>
        <label>reach succeeds <input id="k-interact" type="number" min="0" max="1" step="0.05" value="1"></label>
      </div>`;
    const $ = (id) => r.querySelector(`#${id}`);
    const sel = $("k-ingredient");
    for (const n of INGREDIENTS) sel.append(new Option(n, n));
    sel.addEventListener("change", () => { this.ingredient = sel.value; this.tool = "tray"; this.renderTools(); });
    $("k-other").addEventListener("change", (e) => {
      const v = e.target.value.trim().toLowerCase();
      if (NAME.test(v)) { this.ingredient = v; this.tool = "tray"; this.renderTools(); }
    });
    $("k-id").addEventListener("change", (e) => { this.remember(); this.k.id = e.target.value; this.changed(); });
    $("k-title").addEventListener("change", (e) => { this.remember(); this.k.title = e.target.value; this.changed(); });
    $("k-w").addEventListener("change", (e) => this.resize(Number(e.target.value), this.k.h));
    $("k-h").addEventListener("change", (e) => this.resize(this.k.w, Number(e.target.value)));
    $("k-humans").addEventListener("change", (e) => { this.remember(); this.k.humans = Number(e.target.value); this.changed(); });
    $("k-undo").addEventListener("click", () => this.step(this.undo, this.redo));
    $("k-redo").addEventListener("click", () => this.step(this.redo, this.undo));
    const robot = () => {
      this.remember();
      this.k.robot = $("k-fails").checked ? { move: Number($("k-move").value), interact: Number($("k-interact").value) } : null;
      this.changed();
    };
    for (const id of ["k-fails", "k-move", "k-interact"]) $(id).addEventListener("change", robot);
    const grid = $("k-grid");
    grid.addEventListener("mousedown", (e) => {
      const td = e.target.closest("td");
      if (!td) return;
      e.preventDefault();
      grid.focus();
      this.remember();
      this.stroke = true;
      this.cursor = [Number(td.dataset.x), Number(td.dataset.y)];
      this.paint(this.cursor[0], this.cursor[1], this.tool);
      this.changedSoft();
    });
    grid.addEventListener("mouseover", (e) => {
      const td = e.target.closest("td");
      if (!td || !this.stroke || this.tool.startsWith("from:")) return;
      this.paint(Number(td.dataset.x), Number(td.dataset.y), this.tool);
      this.changedSoft();
    });
    window.addEventListener("mouseup", () => {
      if (this.stroke) { this.stroke = false; this.changed(); }
    });
    grid.addEventListener("keydown", (e) => this.key(e));
    r.addEventListener("keydown", (e) => {
      if ((e.ctrlKey || e.metaKey) && e.key.toLowerCase() === "z") {
        e.preventDefault();
        if (e.shiftKey) this.step(this.redo, this.undo); else this.step(this.undo, this.redo);
      } else if ((e.ctrlKey || e.metaKey) && e.key.toLowerCase() === "y") {
        e.preventDefault();
        this.step(this.redo, this.undo);
      }
    });
  }

  /** During a stroke: redraw only (the synthesis runs when the stroke ends). */
  changedSoft() {
    this.renderGrid();
  }

  key(e) {
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    const [x, y] = this.cursor;
    const moves = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };
    if (moves[e.key]) {
      e.preventDefault();
      const [dx, dy] = moves[e.key];
      this.cursor = [Math.max(0, Math.min(this.k.w - 1, x + dx)), Math.max(0, Math.min(this.k.h - 1, y + dy))];
      this.renderGrid();
      return;
    }
    let c = null;
    if (KEYS.has(e.key)) c = e.key;
    else if (e.key === "t" || e.key === "Enter") c = "tray";
    else if (e.key === "Delete" || e.key === "Backspace") c = "#";
    if (c === null) return;
    e.preventDefault();
    this.remember();
    this.paint(x, y, c);
    this.changed();
  }

  render() {
    const $ = (id) => this.root.querySelector(`#${id}`);
    $("k-id").value = this.k.id;
    $("k-title").value = this.k.title;
    $("k-w").value = this.k.w;
    $("k-h").value = this.k.h;
    $("k-humans").value = String(this.k.humans);
    $("k-fails").checked = !!this.k.robot;
    if (this.k.robot) { $("k-move").value = this.k.robot.move; $("k-interact").value = this.k.robot.interact; }
    this.renderTools();
    this.renderGrid();
    this.renderTrays();
  }

  renderTools() {
    const tools = [[".", "floor"], ["#", "nothing"], ["tray", `tray: ${this.ingredient}`], ["R", "robot start"], ["r", "robot plate"]];
    for (let j = 0; j < this.k.humans; j++) {
      tools.push([HUMANS[j][0], `human ${j + 1} start`], [HUMANS[j][1], `human ${j + 1} plate`]);
    }
    tools.push(["from:0", "robot's plate from here"]);
    for (let j = 0; j < this.k.humans; j++) tools.push([`from:${j + 1}`, `human ${j + 1}'s plate from here`]);
    const bar = this.root.querySelector("#k-tools");
    bar.replaceChildren(...tools.map(([t, label]) => {
      const b = document.createElement("button");
      b.type = "button";
      b.textContent = label;
      b.dataset.tool = t;
      b.setAttribute("aria-pressed", String(t === this.tool));
      b.addEventListener("click", () => { this.tool = t; this.renderTools(); });
      return b;
    }));
  }

  renderGrid() {
    const grid = this.root.querySelector("#k-grid");
    const trays = new Map(this.k.trays.map((t) => [t.symbol, t]));
    const from = (x, y) => {
      const marks = [];
      if (this.k.robotFrom.some(([a, b]) => a === x && b === y)) marks.push("r");
      this.k.humanFrom.slice(0, this.k.humans).forEach((l, j) => {
        if (l.some(([a, b]) => a === x && b === y)) marks.push(`h${j + 1}`);
      });
      return marks;
    };
    const rows = [];
    for (let i = 0; i < this.k.h; i++) {
      const y = this.k.h - 1 - i;
      const tr = document.createElement("tr");
      for (let x = 0; x < this.k.w; x++) {
        const c = this.cell(x, y);
        const td = document.createElement("td");
        td.dataset.x = x;
        td.dataset.y = y;
        td.dataset.c = c;
        const t = trays.get(c);
        td.className = c === "." ? "floor" : c === "#" ? "nothing" : t ? "tray" : "RrHhIiJj".includes(c) ? "who" : "unknown";
        if (t) {
          td.innerHTML = this.icon(t.ingredient);
          td.title = `${t.ingredient} (${c})${t.needs_help ? ", needs help" : ""}`;
          if (t.needs_help) td.classList.add("help");
        } else if (c !== "." && c !== "#") {
          td.textContent = c;
        }
        const m = from(x, y);
        if (m.length) {
          const s = document.createElement("small");
          s.textContent = `→${m.join(",")}`;
          td.append(s);
        }
        if (x === this.cursor[0] && y === this.cursor[1]) td.classList.add("cursor");
        if (this.bad && this.bad[0] === x && this.bad[1] === y) td.classList.add("bad");
        if (this.here && this.here[0] === x && this.here[1] === y) td.classList.add("human-here");
        tr.append(td);
      }
      rows.push(tr);
    }
    grid.replaceChildren(...rows);
  }

  renderTrays() {
    const table = this.root.querySelector("#k-trays");
    const head = document.createElement("tr");
    head.innerHTML = `<th></th><th>tray</th><th>ingredient</th><th>needs help</th>${this.k.humans > 1 ? "<th>one human at a time</th>" : ""}`;
    const rows = [head];
    for (const t of this.k.trays) {
      const tr = document.createElement("tr");
      tr.dataset.symbol = t.symbol;
      const icon = document.createElement("td");
      icon.innerHTML = this.icon(t.ingredient);
      const sym = document.createElement("td");
      sym.textContent = t.symbol;
      const name = document.createElement("td");
      const input = document.createElement("input");
      input.type = "text";
      input.size = 10;
      input.value = t.ingredient;
      input.addEventListener("change", () => {
        const v = input.value.trim().toLowerCase();
        if (!NAME.test(v) || this.k.trays.some((o) => o !== t && o.ingredient === v)) { input.value = t.ingredient; return; }
        this.remember();
        t.ingredient = v;
        this.changed();
      });
      name.append(input);
      const box = (field, label) => {
        const td = document.createElement("td");
        const cb = document.createElement("input");
        cb.type = "checkbox";
        cb.checked = t[field];
        cb.setAttribute("aria-label", `${t.ingredient}: ${label}`);
        cb.dataset.field = field;
        cb.addEventListener("change", () => { this.remember(); t[field] = cb.checked; this.changed(); });
        td.append(cb);
        return td;
      };
      tr.append(icon, sym, name, box("needs_help", "needs help"));
      if (this.k.humans > 1) tr.append(box("one_at_a_time", "one human at a time"));
      rows.push(tr);
    }
    table.replaceChildren(...rows);
  }
}
