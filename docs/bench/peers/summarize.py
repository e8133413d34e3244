#!/usr/bin/env python3
"""Markdown table (best and median per variant, code, ranks) from run_peers.sh's JSON lines.

usage: summarize.py results.jsonl [more.jsonl ...]
"quiet" runs: other_cpu_busy <= 0.2 (other processes used under a fifth of a core).
Lines that are not JSON objects with "case" are skipped.
"""
import json
import statistics
import sys


def rows(paths):
    for p in paths:
        for line in open(p):
            line = line.strip()
            if not line.startswith("{"):
                continue
            r = json.loads(line)
            if r.get("case") == "paper-bed":
                yield r


def main(argv):
    rs = list(rows(argv[1:]))
    keys = sorted({(r.get("variant", "?"), r["code"], r["threads"]) for r in rs})
    print("| variant | code | MPI ranks | runs | best wall_s | median wall_s | best particle-steps/s | median particle-steps/s | quiet runs | quiet median wall_s | load1 (min–max) | other_cpu_busy (min–max) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for var, code, th in keys:
        g = [r for r in rs if r.get("variant", "?") == var and r["code"] == code and r["threads"] == th]
        w = [r["wall_s"] for r in g]
        p = [r["particle_steps_per_s"] for r in g]
        ld = [r["load1_before"] for r in g] + [r["load1_after"] for r in g]
        ob = [r["other_cpu_busy"] for r in g if "other_cpu_busy" in r]
        obs = "%.2f–%.2f" % (min(ob), max(ob)) if ob else "—"
        q = [r["wall_s"] for r in g if r.get("other_cpu_busy", 9.0) <= 0.2]
        qs = "%.3f" % statistics.median(q) if q else "—"
        print("| %s | %s | %d | %d | %.3f | %.3f | %.3g | %.3g | %d | %s | %.2f–%.2f | %s |" % (
            var, code, th, len(g), min(w), statistics.median(w), max(p),
            statistics.median(p), len(q), qs, min(ld), max(ld), obs))


if __name__ == "__main__":
    main(sys.argv)
