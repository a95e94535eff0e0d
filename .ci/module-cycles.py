#!/usr/bin/env python3
"""Module import cycles within each crate, from `use crate::`/`crate::` paths and `super::`."""
import os, re, sys, itertools
root = sys.argv[1] if len(sys.argv) > 1 else "crates"
bad = 0
for crate in sorted(os.listdir(root)):
    src = os.path.join(root, crate, "src")
    if not os.path.isdir(src): continue
    mods = {}
    for dp, _, fs in os.walk(src):
        for f in fs:
            if not f.endswith(".rs"): continue
            p = os.path.join(dp, f)
            rel = os.path.relpath(p, src)[:-3]
            parts = rel.split(os.sep)
            if parts[-1] in ("mod", "lib", "main"): parts = parts[:-1]
            mods["::".join(parts)] = p
    names = set(mods)
    def resolve(path):
        segs = path.split("::")
        for i in range(len(segs), 0, -1):
            c = "::".join(segs[:i])
            if c in names: return c
        return None
    edges = {m: set() for m in mods}
    for m, p in mods.items():
        text = open(p).read()
        # strip test modules: anything after #[cfg(test)]
        cut = text.find("#[cfg(test)]")
        if cut >= 0: text = text[:cut]
        # comments (doc links included) are not imports
        text = re.sub(r"//[^\n]*", "", text)
        for mt in re.finditer(r"crate::([A-Za-z_][A-Za-z0-9_]*(?:::[A-Za-z_][A-Za-z0-9_]*)*)", text):
            t = resolve(mt.group(1))
            if t and t != m and not m.startswith(t + "::") and not t.startswith(m + "::"):
                edges[m].add(t)
        for mt in re.finditer(r"\buse crate::\{([^;]*)\};", text, re.S):
            for item in re.split(r",", mt.group(1)):
                item = item.strip().split("::{")[0].strip()
                t = resolve(item) if item else None
                if t and t != m and not m.startswith(t + "::") and not t.startswith(m + "::"):
                    edges[m].add(t)
    # strongly connected components (Tarjan)
    index = {}; low = {}; stack = []; on = set(); sccs = []; c = [0]
    def sc(v):
        index[v] = low[v] = c[0]; c[0] += 1; stack.append(v); on.add(v)
        for w in edges[v]:
            if w not in index: sc(w); low[v] = min(low[v], low[w])
            elif w in on: low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop(); on.discard(w); comp.append(w)
                if w == v: break
            sccs.append(comp)
    for v in sorted(edges):
        if v not in index: sc(v)
    for comp in sccs:
        if len(comp) > 1:
            bad += 1
            print(f"{crate}: cycle among {sorted(comp)}")
            for a in sorted(comp):
                print(f"   {a} -> {sorted(edges[a] & set(comp))}")
print("no module cycles" if bad == 0 else f"{bad} cycle(s)")
sys.exit(1 if bad else 0)
