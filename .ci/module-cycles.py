#!/usr/bin/env python3
"""The workspace's module structure, checked from the source text.

Fails (exit 1) on any of:
- a module cycle within a crate: modules that import each other, directly or
  through others. A path counts wherever it stands (a `use` line or an
  expression) and in every form: `crate::a::b`, `super::b`, `self::b`, and
  a child module's name in the module that declares it (`mod b;` then
  `b::f()`), `use` groups included (`use crate::{a, b::{c, d}}`). A parent
  module and its child that import each other are a cycle too.
- a module that imports an item defined in (or re-exported by) its crate's
  root (`lib.rs` or `main.rs`): the root declares modules and re-exports,
  and is nobody's kernel. Items moved down into a module of their own keep
  the layering the code map describes.
- a workspace crate whose `[dependencies]` name a crate in its own or a
  higher layer of ARCHITECTURE.md's layer list (dev-dependencies are
  exempt: tests may drive a crate with a higher one's tools).

Test code (anything after `#[cfg(test)]`) and comments are not read.
"""
import os, re, sys

root = sys.argv[1] if len(sys.argv) > 1 else "crates"
repo = os.path.dirname(os.path.abspath(root.rstrip("/")))
problems = []

IDENT = r"[A-Za-z_][A-Za-z0-9_]*"


def strip(text):
    cut = text.find("#[cfg(test)]")
    if cut >= 0:
        text = text[:cut]
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    # string literals are not paths
    text = re.sub(r'r#+".*?"#+', '""', text, flags=re.S)
    text = re.sub(r'"(?:\\.|[^"\\])*"', '""', text, flags=re.S)
    return text


def expand_use(tree):
    """`a::{b, c::{d, e}}` -> ['a::b', 'a::c::d', 'a::c::e']."""
    tree = re.sub(r"\s+as\s+", "@", tree)
    tree = re.sub(r"\s+", "", tree)
    out = []

    def walk(prefix, s):
        depth, start, parts = 0, 0, []
        for i, ch in enumerate(s):
            if ch == "{":
                depth += 1
            elif ch == "}":
                depth -= 1
            elif ch == "," and depth == 0:
                parts.append(s[start:i])
                start = i + 1
        parts.append(s[start:])
        for p in parts:
            if not p:
                continue
            if "{" in p:
                head, rest = p.split("{", 1)
                walk(prefix + head, rest[: rest.rfind("}")])
            else:
                out.append(prefix + p)

    walk("", tree)
    return out


def check_crate(crate, src):
    mods = {}  # module path ("" for the root) -> file
    roots = []
    for dp, _, fs in os.walk(src):
        for f in fs:
            if not f.endswith(".rs"):
                continue
            p = os.path.join(dp, f)
            rel = os.path.relpath(p, src)[:-3]
            parts = rel.split(os.sep)
            if parts == ["main"] and os.path.exists(os.path.join(src, "lib.rs")):
                continue  # a binary beside a library: a crate of its own (it uses the library by name)
            if parts[0] == "bin":
                continue  # likewise
            if parts[-1] in ("mod", "lib", "main"):
                parts = parts[:-1]
            mods["::".join(parts)] = p
    if "" not in mods:
        return
    texts = {m: strip(open(p).read()) for m, p in mods.items()}
    declared = {m: set(re.findall(r"\bmod\s+(" + IDENT + r")\s*;", t)) for m, t in texts.items()}

    def parent(m):
        return m.rsplit("::", 1)[0] if "::" in m else ""

    def join(a, b):
        return f"{a}::{b}" if a and b else a or b

    def resolve(base, rest):
        """The module a path names (the longest module prefix), and whether it
        names something beyond it (an item)."""
        segs = [s for s in rest.split("::") if s]
        cur = base
        for i, s in enumerate(segs):
            nxt = join(cur, s)
            if nxt in mods:
                cur = nxt
            else:
                return cur, True
        return cur, False

    def targets(m, path):
        segs = path.split("::")
        if segs[0] == "crate":
            return resolve("", "::".join(segs[1:]))
        if segs[0] in ("super", "self"):
            base = m
            i = 0
            while i < len(segs) and segs[i] in ("super", "self"):
                if segs[i] == "super":
                    base = parent(base)
                i += 1
            return resolve(base, "::".join(segs[i:]))
        if segs[0] in declared.get(m, ()):
            return resolve(m, path)
        if segs[0] in aliases.get(m, {}):
            return resolve(aliases[m][segs[0]], "::".join(segs[1:]))
        return None

    edges = {m: set() for m in mods}
    aliases = {}
    for m, text in texts.items():
        paths = []
        reexports = set()
        for u in re.finditer(r"(\bpub(?:\([a-z]+\))?\s+)?\buse\s+([^;]*);", text, re.S):
            ps = []
            for q in expand_use(u.group(2)):
                if "@" in q:
                    q, alias = q.split("@", 1)
                    r = targets(m, q)
                    if r and not r[1]:
                        aliases.setdefault(m, {})[alias] = r[0]
                ps.append(q)
            paths.extend(ps)
            if u.group(1):
                reexports.update(ps)
        body = re.sub(r"\buse\s+[^;]*;", "", text, flags=re.S)
        paths.extend(re.findall(r"(?<![A-Za-z0-9_:])((?:crate|super|self|" + IDENT + r")(?:::" + IDENT + r")+)", body))
        seen = set()
        for path in paths:
            if path in seen:
                continue
            seen.add(path)
            r = targets(m, path.strip())
            if r is None:
                continue
            t, item = r
            if m == "":
                continue  # the root declares and re-exports
            if t == "" and item:
                problems.append(f"{crate}: {mods[m]} imports `{path}` from the crate root")
                continue
            if path in reexports and t.startswith(m + "::" if m else ""):
                continue  # a module's interface: re-exporting its own children
            if t != m and t != "":
                edges[m].add(t)
    # strongly connected components (Tarjan)
    index, low, stack, on, sccs, c = {}, {}, [], set(), [], [0]

    sys.setrecursionlimit(10000)

    def sc(v):
        index[v] = low[v] = c[0]
        c[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                sc(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            sccs.append(comp)

    for v in sorted(edges):
        if v not in index:
            sc(v)
    for comp in sccs:
        if len(comp) > 1:
            lines = [f"{crate}: cycle among {sorted(comp)}"]
            for a in sorted(comp):
                lines.append(f"   {a} -> {sorted(edges[a] & set(comp))}")
            problems.append("\n".join(lines))


def layers():
    """ARCHITECTURE.md's layer list: lines `N. `a`, `b`` under `## Layers`."""
    path = os.path.join(repo, "ARCHITECTURE.md")
    if not os.path.exists(path):
        return {}
    text = open(path).read()
    m = re.search(r"^## Layers\n(.*?)(?=^## )", text, re.S | re.M)
    if not m:
        problems.append("ARCHITECTURE.md has no `## Layers` section")
        return {}
    out = {}
    for line in m.group(1).splitlines():
        lm = re.match(r"^(\d+)\.\s+(.*)$", line)
        if lm:
            for name in re.findall(r"`([A-Za-z0-9_-]+)`", lm.group(2).split(":")[0]):
                out[name] = int(lm.group(1))
    return out


def dependencies(manifest):
    text = open(manifest).read()
    name = re.search(r'^\[package\]\s*\nname\s*=\s*"([^"]+)"', text, re.M)
    deps = []
    sec = None
    for line in text.splitlines():
        h = re.match(r"^\[(.*)\]\s*$", line)
        if h:
            sec = h.group(1)
            continue
        if sec == "dependencies" or (sec and re.match(r"target\..*\.dependencies$", sec)):
            d = re.match(r"^([A-Za-z0-9_-]+)\s*=", line)
            if d:
                deps.append(d.group(1))
    return (name.group(1) if name else None), deps


crates = sorted(c for c in os.listdir(root) if os.path.isdir(os.path.join(root, c, "src")))
for crate in crates:
    check_crate(crate, os.path.join(root, crate, "src"))

layer = layers()
if layer:
    names = {}
    for crate in crates:
        manifest = os.path.join(root, crate, "Cargo.toml")
        if os.path.exists(manifest):
            n, deps = dependencies(manifest)
            names[crate] = (n, deps)
    workspace = {n for n, _ in names.values()}
    for crate, (n, _) in names.items():
        if n not in layer and crate in layer:
            layer[n] = layer[crate]  # listed by its folder's name
    for crate, (n, deps) in sorted(names.items()):
        if n not in layer:
            problems.append(f"{crate}: crate `{n}` is in no layer of ARCHITECTURE.md's `## Layers`")
            continue
        for d in deps:
            if d in workspace and d in layer and layer[d] >= layer[n]:
                problems.append(
                    f"{crate}: `{n}` (layer {layer[n]}) depends on `{d}` (layer {layer[d]}): "
                    "a crate depends only on crates in lower layers"
                )

for p in problems:
    print(p)
print("no module cycles, no imports from a crate root, no upward crate dependencies" if not problems
      else f"{len(problems)} problem(s)")
sys.exit(1 if problems else 0)
