#!/usr/bin/env python3
"""Compare `adviser dfa` with MONA on LTLf formula files, whole process.

For each file (one formula, ltlf2dfa syntax), ltlf2dfa translates the formula
into a MONA program, then both `adviser dfa --json --file F` and
`mona -u -s F.mona` run REPS times; the best wall time of each, both
minimal sizes (MONA's count includes its extra initial state, subtracted
here) and both peak memories are printed, then the totals.

Neither MONA nor ltlf2dfa is a dependency of the project: install them in a
throwaway place to run this (see the book, Contributing, "Benchmarks"):

    apt-get install mona
    python3 -m venv /tmp/l2d && /tmp/l2d/bin/pip install ltlf2dfa
    /tmp/l2d/bin/python crates/ltlf/scripts/compare_mona.py \\
        --adviser target/release/adviser FILE.ltlf ...
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time


def timed(cmd, reps):
    """Best wall time over `reps` runs, the last stdout, and peak RSS (KiB)."""
    best, out = float("inf"), ""
    for _ in range(reps):
        start = time.perf_counter()
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, check=False)
        best = min(best, time.perf_counter() - start)
        out = proc.stdout.decode()
    # One more run for the peak memory, measured by GNU time: a child's own
    # rusage here would count the interpreter it was forked from.
    with tempfile.NamedTemporaryFile("r") as report:
        subprocess.run(
            ["/usr/bin/time", "-o", report.name, "-f", "%M", *cmd],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            check=False,
        )
        return best, out, int(report.read().split()[-1])


def mona_states(output):
    found = re.search(r"Automaton has (\d+) states", output)
    if found:
        return int(found.group(1)) - 1
    if "Formula is valid" in output or "Formula is unsatisfiable" in output:
        return 1
    return None


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--adviser", default="target/release/adviser")
    parser.add_argument("--mona", default="mona")
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("files", nargs="+")
    args = parser.parse_args()

    from ltlf2dfa.base import MonaProgram
    from ltlf2dfa.parser.ltlf import LTLfParser

    ltlf = LTLfParser()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in args.files:
            name = os.path.basename(path)
            with open(path, encoding="utf-8") as f:
                source = f.read().strip()
            program = os.path.join(tmp, name + ".mona")
            with open(program, "w", encoding="utf-8") as f:
                f.write(MonaProgram(ltlf(source)).mona_program())
            ta, out_a, rss_a = timed([args.adviser, "dfa", "--json", "--file", path], args.reps)
            tm, out_m, rss_m = timed([args.mona, "-u", "-s", program], args.reps)
            ours, theirs = json.loads(out_a)["states"], mona_states(out_m)
            rows.append((name, ours, theirs, ta, tm, rss_a, rss_m))
            print(
                f"{name:32} states {ours:7} mona {theirs!s:>7} {'same' if ours == theirs else 'DIFFERENT'}"
                f"  adviser {ta * 1e3:9.1f} ms {rss_a / 1024:7.1f} MiB"
                f"  mona {tm * 1e3:9.1f} ms {rss_m / 1024:7.1f} MiB  {tm / ta:6.1f}x",
                flush=True,
            )
    total_a = sum(r[3] for r in rows)
    total_m = sum(r[4] for r in rows)
    slower = [r[0] for r in rows if r[3] > r[4]]
    different = [r[0] for r in rows if r[1] != r[2]]
    print(
        f"total: adviser {total_a:.3f} s, mona {total_m:.3f} s: {total_m / total_a:.1f}x; "
        f"slower on {len(slower)} {slower}; sizes differ on {len(different)} {different}; "
        f"most memory: adviser {max(r[5] for r in rows) / 1024:.1f} MiB"
    )
    return 1 if different else 0


if __name__ == "__main__":
    sys.exit(main())
