#!/usr/bin/env python3
"""Checks that a `sindyrl paper` output reproduces an earlier one.

    scripts/compare-paper.py BASELINE_DIR NEW_DIR [--strict]

Passes when, for every experiment of the baseline:
- results.json holds the same values as the baseline's, timings aside (every key named
  `wall_seconds`, anywhere), and
- every runs/*/trajectory*.csv of the baseline (trajectory_ep<E>.csv for runs of several
  episodes) exists in NEW_DIR byte for byte.

What the new output adds (experiments, keys, run files) is listed but passes, so a later
version with more experiments can still be checked against an old baseline; `--strict` fails
on additions too. The key `enabled` of an experiment was a constant (always true) and was
removed from the client; it is ignored when only the baseline has it.

Exit status 0 when equal, 1 with the differences listed, 2 on a usage error.
"""

import json
import os
import sys

TIMING_KEYS = {"wall_seconds"}
REMOVED_KEYS = {"enabled"}  # in the baseline only: a constant that is gone


def compare(a, b, path, diffs, additions):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in a:
            if k in TIMING_KEYS:
                continue
            if k not in b:
                if k in REMOVED_KEYS and a[k] is True:
                    continue
                diffs.append("%s.%s: missing" % (path, k))
                continue
            compare(a[k], b[k], "%s.%s" % (path, k), diffs, additions)
        for k in b:
            if k not in a and k not in TIMING_KEYS:
                additions.append("%s.%s" % (path, k))
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            diffs.append("%s: %d items, baseline %d" % (path, len(b), len(a)))
        for i, (x, y) in enumerate(zip(a, b)):
            compare(x, y, "%s[%d]" % (path, i), diffs, additions)
    elif type(a) != type(b) or a != b:  # noqa: E721 (1 and 1.0 differ in JSON too)
        diffs.append("%s: %r, baseline %r" % (path, b, a))


def main(argv):
    args = [a for a in argv[1:] if a != "--strict"]
    strict = "--strict" in argv[1:]
    if len(args) != 2:
        sys.stderr.write(__doc__)
        return 2
    base_dir, new_dir = args
    with open(os.path.join(base_dir, "results.json")) as f:
        base = json.load(f)
    with open(os.path.join(new_dir, "results.json")) as f:
        new = json.load(f)

    diffs, additions = [], []
    # Experiments are matched by id, so added experiments do not shift the comparison.
    base_ex = {e["id"]: e for e in base.get("experiments", [])}
    new_ex = {e["id"]: e for e in new.get("experiments", [])}
    top_base = {k: v for k, v in base.items() if k != "experiments"}
    top_new = {k: v for k, v in new.items() if k != "experiments"}
    compare(top_base, top_new, "results", diffs, additions)
    for eid, e in base_ex.items():
        if eid not in new_ex:
            diffs.append("experiment %s: missing" % eid)
            continue
        compare(e, new_ex[eid], "experiments[%s]" % eid, diffs, additions)
    for eid in new_ex:
        if eid not in base_ex:
            additions.append("experiment %s" % eid)
    if [e for e in base.get("experiments", [])] and \
            [e["id"] for e in base["experiments"]] != \
            [e["id"] for e in new.get("experiments", []) if e["id"] in base_ex]:
        diffs.append("experiments: the baseline's are in another order")

    csvs = 0
    runs = os.path.join(base_dir, "runs")
    for run in sorted(os.listdir(runs)) if os.path.isdir(runs) else []:
        # trajectory.csv, or trajectory_ep<E>.csv per episode for runs of several episodes
        names = sorted(n for n in os.listdir(os.path.join(runs, run))
                       if n.startswith("trajectory") and n.endswith(".csv"))
        for name in names:
            want = os.path.join(runs, run, name)
            got = os.path.join(new_dir, "runs", run, name)
            csvs += 1
            if not os.path.isfile(got):
                diffs.append("runs/%s/%s: missing" % (run, name))
                continue
            with open(want, "rb") as f, open(got, "rb") as g:
                if f.read() != g.read():
                    diffs.append("runs/%s/%s: differs" % (run, name))
    new_runs = os.path.join(new_dir, "runs")
    for run in sorted(os.listdir(new_runs)) if os.path.isdir(new_runs) else []:
        if not os.path.isdir(os.path.join(runs, run)):
            additions.append("runs/%s" % run)

    for d in diffs:
        print("DIFF  " + d)
    for a in additions:
        print("ADDED " + a)
    ok = not diffs and not (strict and additions)
    print("%s: %d experiments and %d trajectory CSVs of the baseline compared; %d differences, "
          "%d additions" % ("EQUAL" if ok else "DIFFERENT", len(base_ex), csvs, len(diffs),
                            len(additions)))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
