#!/usr/bin/env python3
"""The longest functions of the workspace's non-test Rust, longest first.

`python3 .ci/long-functions.py [crates] [--over N] [--most K]` prints one
line per function over N lines (default 120): its length, file:line and
name. A function runs from its `fn` line to the brace that closes its body
(braces in strings, chars and comments are skipped). Test code (anything
after `#[cfg(test)]`) and `tests/`, `benches/`, `examples/` are not read.
Exit code 0 always: it reports, it does not judge.
"""
import os, re, sys

args = sys.argv[1:]
root = "crates"
over, most = 120, 40
i = 0
while i < len(args):
    if args[i] == "--over":
        over = int(args[i + 1]); i += 2
    elif args[i] == "--most":
        most = int(args[i + 1]); i += 2
    else:
        root = args[i]; i += 1


def blank(text):
    """Comments, strings and char literals replaced by spaces (newlines kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i)); i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j])); i = j
        elif c == "r" and re.match(r'r#*"', text[i:i + 10]) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            m = re.match(r'r(#*)"', text[i:])
            end = '"' + m.group(1)
            j = text.find(end, i + len(m.group(0)))
            j = n if j < 0 else j + len(end)
            out.append(re.sub(r"[^\n]", " ", text[i:j])); i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append(re.sub(r"[^\n]", " ", text[i:j + 1])); i = j + 1
        elif c == "'" and re.match(r"'(\\.|[^\\'])'", text[i:i + 4]):
            m = re.match(r"'(\\.|[^\\'])'", text[i:])
            out.append(" " * len(m.group(0))); i += len(m.group(0))
        else:
            out.append(c); i += 1
    return "".join(out)


found = []
for dp, dirs, fs in os.walk(root):
    dirs[:] = [d for d in dirs if d not in ("tests", "benches", "examples", "target")]
    for f in fs:
        if not f.endswith(".rs"):
            continue
        p = os.path.join(dp, f)
        text = open(p).read()
        cut = text.find("#[cfg(test)]")
        if cut >= 0:
            text = text[:cut]
        code = blank(text)
        for m in re.finditer(r"\bfn\s+([A-Za-z_][A-Za-z0-9_]*)", code):
            # the body's opening brace: the first `{` at depth 0 of () [] <>
            j, depth = m.end(), 0
            while j < len(code):
                ch = code[j]
                if ch in "([":
                    depth += 1
                elif ch in ")]":
                    depth -= 1
                elif ch == ";" and depth == 0:
                    j = -1
                    break
                elif ch == "{" and depth == 0:
                    break
                j += 1
            if j < 0 or j >= len(code):
                continue
            k, d = j, 0
            while k < len(code):
                if code[k] == "{":
                    d += 1
                elif code[k] == "}":
                    d -= 1
                    if d == 0:
                        break
                k += 1
            start = code.count("\n", 0, m.start()) + 1
            end = code.count("\n", 0, k) + 1
            length = end - start + 1
            if length > over:
                found.append((length, f"{p}:{start}", m.group(1)))
found.sort(key=lambda t: (-t[0], t[1]))
for length, at, name in found[:most]:
    print(f"{length:5} {at} {name}")
print(f"{len(found)} function(s) over {over} lines")
