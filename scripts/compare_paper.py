#!/usr/bin/env python3
"""Compares two `sindyrl paper` output directories, timings aside.

    scripts/compare_paper.py BEFORE AFTER

Every experiment in AFTER (a run with --only may hold a subset) must have the same results.json
entry as in BEFORE, and every trajectory CSV under AFTER/runs the same bytes. The top-level
sections (lqr_balance, mechanics_fits, study) are compared when AFTER has them. Keys naming a
time or the daemon are left out: they differ from run to run by design. Exit 1 on a difference.
"""
import filecmp
import json
import os
import sys

VOLATILE = ("seconds", "wall", "time_ms", "act_ms", "elapsed", "server", "daemon", "generated")


def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if not any(s in k for s in VOLATILE)}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x


def diff(x, y, path, out):
    if type(x) is not type(y):
        out.append((path, x, y))
    elif isinstance(x, dict):
        for k in sorted(set(x) | set(y)):
            if k not in x or k not in y:
                out.append((f"{path}.{k}", x.get(k), y.get(k)))
            else:
                diff(x[k], y[k], f"{path}.{k}", out)
    elif isinstance(x, list):
        if len(x) != len(y):
            out.append((path, f"{len(x)} items", f"{len(y)} items"))
        for i, (p, q) in enumerate(zip(x, y)):
            diff(p, q, f"{path}[{i}]", out)
    elif x != y:
        out.append((path, x, y))


def main():
    before, after = sys.argv[1], sys.argv[2]
    a = strip(json.load(open(os.path.join(before, "results.json"))))
    b = strip(json.load(open(os.path.join(after, "results.json"))))
    out = []
    by_id = {e["id"]: e for e in a["experiments"]}
    for e in b["experiments"]:
        if e["id"] not in by_id:
            out.append((e["id"], "missing before", ""))
        else:
            diff(by_id[e["id"]], e, e["id"], out)
    for key in sorted(set(b) - {"experiments"}):
        if key in a:
            diff(a[key], b[key], key, out)
    print(f"{len(b['experiments'])} experiments compared, {len(out)} differences in results.json")
    for d in out[:40]:
        print("  ", d)
    n = bad = 0
    for root, _, files in os.walk(os.path.join(after, "runs")):
        for f in files:
            if not f.endswith(".csv"):
                continue
            q = os.path.join(root, f)
            p = os.path.join(before, os.path.relpath(q, after))
            n += 1
            if not os.path.exists(p) or not filecmp.cmp(p, q, shallow=False):
                bad += 1
                print("  csv differs:", os.path.relpath(q, after))
    print(f"{n} csvs, {bad} differ")
    return 1 if out or bad else 0


if __name__ == "__main__":
    sys.exit(main())
