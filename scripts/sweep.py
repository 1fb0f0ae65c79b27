#!/usr/bin/env python3
"""Runs `sindyrl run` over a range of seeds and summarises the episodes: the tool behind the
settings in docs/experiments.md (tune on seeds other than the reported 0-4).

    scripts/sweep.py [--seeds 100-109] [--jobs 2] [--client build/client/sindyrl]
                     [--label TEXT] -- ENV --agent A [--episodes N] [--set PATH=JSON]...

Everything after `--` goes to `sindyrl run` as it is (with --seed and --json added). Starts one
sindyrld of its own (next to the client in the build tree) for all runs unless --server URL is
among the run arguments. Prints one line per seed (per episode: return or tracking MSE,
success, the step it stays upright from) and the aggregates:
- return: mean over seeds per episode, and the mean over episodes 2-5;
- success: seeds with a successful episode, and the environment steps until the pole or
  pendulum first stays upright (steps before that episode + its upright_from_step), median.
"""

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor


def parse_seeds(text):
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def start_daemon(client):
    daemon = os.path.join(os.path.dirname(os.path.abspath(client)), "..", "server", "sindyrld")
    tmp = tempfile.mkdtemp()
    port_file = os.path.join(tmp, "port")
    proc = subprocess.Popen([daemon, "--port", "0", "--port-file", port_file, "--log-level",
                             "warn", "--threads", "4"])
    for _ in range(500):
        if os.path.exists(port_file) and open(port_file).read().strip():
            return proc, "http://127.0.0.1:%s" % open(port_file).read().strip()
        time.sleep(0.01)
    proc.kill()
    sys.exit("sweep: the daemon wrote no port file")


def episodes_of(summary):
    if "episodes" in summary:
        return summary["episodes"]
    keys = ("return", "tracking_mse", "success", "upright_from_step", "model_version")
    e = {k: summary[k] for k in keys if k in summary}
    e["episode"] = 1
    e["env_steps"] = summary["steps"]
    return [e]


def first_upright(episodes, steps):
    """Environment steps until it first stays upright to the end of a successful episode."""
    for e in episodes:
        if e.get("success"):
            return e["env_steps"] - steps + e["upright_from_step"]
    return None


def main(argv):
    if "--" not in argv:
        sys.exit(__doc__)
    mine, run_args = argv[1:argv.index("--")], argv[argv.index("--") + 1:]
    opts = {"--seeds": "100-109", "--jobs": "2", "--client": "build/client/sindyrl",
            "--label": ""}
    for i in range(0, len(mine), 2):
        if mine[i] not in opts or i + 1 >= len(mine):
            sys.exit(__doc__)
        opts[mine[i]] = mine[i + 1]
    seeds = parse_seeds(opts["--seeds"])
    daemon = None
    if "--server" not in run_args:
        daemon, url = start_daemon(opts["--client"])
        run_args = run_args + ["--server", url]

    def one(seed):
        cmd = [opts["--client"], "run"] + run_args + ["--seed", str(seed), "--json"]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            return seed, None, p.stderr.strip()
        return seed, json.loads(p.stdout.strip().split("\n")[-1]), ""

    started = time.time()
    try:
        with ThreadPoolExecutor(int(opts["--jobs"])) as pool:
            results = list(pool.map(one, seeds))
    finally:
        if daemon:
            daemon.terminate()
            daemon.wait()
    wall = time.time() - started

    print("# %s%s" % (opts["--label"] + ": " if opts["--label"] else "", " ".join(run_args[:-2]
                                                                               if daemon else run_args)))
    per_episode, firsts, successes, cpu = {}, [], 0, 0.0
    for seed, s, err in results:
        if s is None:
            print("seed %d: FAILED %s" % (seed, err))
            continue
        eps = episodes_of(s)
        cells = []
        for e in eps:
            metric = e.get("return", e.get("tracking_mse"))
            per_episode.setdefault(e["episode"], []).append(metric)
            cell = "%.1f" % metric if "return" in e else "%.4f" % metric
            if "success" in e:
                cell += " %s@%s" % ("ok" if e["success"] else "no", e["upright_from_step"])
            cells.append(cell)
        f = first_upright(eps, s["steps"]) if "success" in eps[0] else None
        if f is not None:
            firsts.append(f)
            successes += 1
        cpu += s["wall_seconds"]
        print("seed %d: %s%s" % (seed, " | ".join(cells),
                                 "  first stays upright at env step %d" % f if f is not None else ""))
    if per_episode:
        means = ["%d: %.1f" % (k, statistics.mean(v)) for k, v in sorted(per_episode.items())]
        print("mean per episode: " + ", ".join(means))
        later = [x for k, v in per_episode.items() if 2 <= k <= 5 for x in v]
        if later:
            print("mean over episodes 2-5: %.2f" % statistics.mean(later))
    if firsts or "success" in str(results):
        print("successful seeds: %d/%d; first stays upright at env step: median %s, max %s" % (
            successes, len(seeds), statistics.median(firsts) if firsts else "-",
            max(firsts) if firsts else "-"))
    print("wall %.0f s for %d runs (sum of run wall times %.0f s)" % (wall, len(seeds), cpu))


if __name__ == "__main__":
    main(sys.argv)
