#!/usr/bin/env python3
"""What a library misses on the cart-pole: fits the daemon's sparse model on one set of
transitions and measures its one-step error on held-out ones (docs/experiments.md).

    scripts/library-fit.py [--client build/client/sindyrl] [--server URL]

Data, all noise-free, from the true simulator through the client:
- swing-ups: `sindyrl run cartpole --agent oracle` (the true model in CEM: swing-up and
  balancing, the states the planner needs), seeds 100-102 for the fit, 103-105 held out;
- random forces: `sindyrl simulate cartpole` under uniform random actions from the seeded
  initial draw, seed 100 for the fit, 101 held out.

Each library is fitted once (refit on all fitting transitions, STLSQ as the cart-pole's
sindy agent configures it); then POST .../predict rolls one step from every held-out x under
its u, by the planner's own rollout (an Euler step, the angle pair put back on the circle).
The error of that step, divided by dt, is in the units of the derivative SINDy fits. The
first row is the true right-hand side under the same Euler step (the oracle's model): the
part of the error no continuous-time library can remove with forward-difference targets.
"""

import json
import math
import os
import random
import subprocess
import sys
import tempfile
import time
import urllib.request

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests",
                                "reference"))
from benchmarks_reference import cartpole_rhs  # noqa: E402  (the spec's RHS, transcribed)

DT = 0.05
NAMES = ["x", "xdot", "cos_th", "sin_th", "thdot"]

LIBRARIES = [
    ("physics terms (the cart-pole default)", {"terms": [
        "xdot", "sin_th*thdot", "cos_th*thdot", "sin_th", "sin_th*cos_th", "u", "u*cos_th",
        "xdot*cos_th", "sin_th*thdot^2", "cos_th*sin_th*thdot^2"]}),
    ("physics terms + cos² corrections", {"terms": [
        "xdot", "sin_th*thdot", "cos_th*thdot", "sin_th", "sin_th*cos_th", "u", "u*cos_th",
        "xdot*cos_th", "sin_th*thdot^2", "cos_th*sin_th*thdot^2", "sin_th*cos_th^2",
        "u*cos_th^2", "xdot*cos_th^2", "sin_th*cos_th^3", "u*cos_th^3", "xdot*cos_th^3",
        "sin_th*cos_th^2*thdot^2", "sin_th*cos_th^3*thdot^2"]}),
    ("polynomial degree 2", {"polynomial_degree": 2}),
    ("polynomial degree 2 + the two θ̇² terms", {"polynomial_degree": 2, "terms": [
        "sin_th*thdot^2", "cos_th*sin_th*thdot^2"]}),
    ("polynomial degree 3", {"polynomial_degree": 3}),
]


def http(url, method="GET", body=None):
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(url, data=data, method=method,
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req) as r:
        text = r.read()
        return json.loads(text) if text else None


def observe(s):
    return [s[0], s[1], math.cos(s[2]), math.sin(s[2]), s[3]]


def oracle_transitions(client, seed, tmp):
    out = os.path.join(tmp, "oracle%d" % seed)
    subprocess.run([client, "run", "cartpole", "--agent", "oracle", "--seed", str(seed), "--out",
                    out], check=True, capture_output=True)
    rows = [line.split(",") for line in open(os.path.join(out, "trajectory.csv")).read()
            .strip().split("\n")[1:]]
    states = [[float(v) for v in r[1:5]] for r in rows]
    us = [float(r[10]) for r in rows[:-1]]
    return [(observe(a), u, observe(b), a) for a, u, b in zip(states, us, states[1:])]


def random_transitions(client, seed, tmp, n=400):
    rng = random.Random(seed)
    path = os.path.join(tmp, "actions%d.txt" % seed)
    with open(path, "w") as f:
        f.write("\n".join(repr(rng.uniform(-10, 10)) for _ in range(n)) + "\n")
    csv = subprocess.run([client, "simulate", "cartpole", "--actions", path, "--seed", str(seed)],
                         check=True, capture_output=True, text=True).stdout
    rows = [[float(v) if v else None for v in line.split(",")]
            for line in csv.strip().split("\n")[1:]]
    states = [r[1:5] for r in rows]
    us = [r[5] for r in rows[:-1]]
    return [(observe(a), u, observe(b), a) for a, u, b in zip(states, us, states[1:])]


def euler_truth(x, u, state):
    """The true RHS in observation coordinates, one Euler step, the angle pair projected."""
    d = cartpole_rhs(0.0, state, u)
    c, s, w = x[2], x[3], x[4]
    f = [x[1], d[1], -s * w, c * w, d[3]]
    y = [a + DT * b for a, b in zip(x, f)]
    r = math.hypot(y[2], y[3])
    y[2] /= r
    y[3] /= r
    return y


def rmse_row(pairs):
    n = len(pairs)
    return [math.sqrt(sum((p[i] - t[i]) ** 2 for p, t in pairs) / n) / DT for i in range(5)]


def main(argv):
    opts = {"--client": "build/client/sindyrl", "--server": ""}
    for i in range(1, len(argv), 2):
        if argv[i] not in opts or i + 1 >= len(argv):
            sys.exit(__doc__)
        opts[argv[i]] = argv[i + 1]
    client = opts["--client"]
    daemon = None
    url = opts["--server"]
    tmp = tempfile.mkdtemp()
    if not url:
        binary = os.path.join(os.path.dirname(os.path.abspath(client)), "..", "server", "sindyrld")
        port_file = os.path.join(tmp, "port")
        daemon = subprocess.Popen([binary, "--port", "0", "--port-file", port_file,
                                   "--log-level", "warn"])
        for _ in range(500):
            if os.path.exists(port_file) and open(port_file).read().strip():
                break
            time.sleep(0.01)
        url = "http://127.0.0.1:%s" % open(port_file).read().strip()
    try:
        fit, held = [], []
        for s in (100, 101, 102):
            fit += oracle_transitions(client, s, tmp)
        for s in (103, 104, 105):
            held += oracle_transitions(client, s, tmp)
        fit += random_transitions(client, 100, tmp)
        held += random_transitions(client, 101, tmp)
        print("fit on %d transitions, held out %d (swing-ups and random forces)\n"
              % (len(fit), len(held)))
        print("| model | features | nonzero | held-out one-step rmse / dt: x, xdot, cos_th, "
              "sin_th, thdot |")
        print("|---|---|---|---|")
        truth = rmse_row([(euler_truth(x, u, st), y) for x, u, y, st in held])
        print("| true RHS, Euler step (the oracle's model) | — | — | %s |"
              % ", ".join("%.3f" % v for v in truth))
        equations = {}
        for name, library in LIBRARIES:
            body = {
                "name": "library-fit", "state_names": NAMES, "action_names": ["u"], "dt": DT,
                "action_bounds": {"low": [-10], "high": [10]},
                "angles": [{"cos": "cos_th", "sin": "sin_th"}],
                "model": {"kind": "sindy", "library": library,
                          "optimizer": {"threshold": 0.05, "alpha": 1e-4, "max_iter": 20,
                                        "normalize_columns": False, "unbias": True}},
                "buffer": {"capacity": 100000},
                "refit": {"every": 0, "window": 0, "min_samples": 1},
                "cost": {"terms": [{"action": "u", "weight": 0.001}]},
            }
            sid = http(url + "/v1/sessions", "POST", body)["id"]
            base = url + "/v1/sessions/" + sid
            try:
                http(base + "/transitions", "POST", {"transitions": [
                    {"x": x, "u": [u], "x_next": y, "t": 0.0} for x, u, y, _ in fit]})
                model = http(base + "/refit", "POST", {})["model"]
                pairs = []
                for x, u, y, _ in held:
                    states = http(base + "/predict", "POST", {"x": x, "u": [[u]], "t": 0.0})
                    pairs.append((states["states"][1], y))
                row = rmse_row(pairs)
                print("| %s | %d | %d | %s |" % (name, len(model["features"]),
                                                 model["fit"]["nonzero"],
                                                 ", ".join("%.3f" % v for v in row)))
                equations[name] = model["equations"]
            finally:
                http(base, "DELETE")
        name = LIBRARIES[0][0]
        print("\nEquations of the %s fit:\n" % name)
        for line in equations[name]:
            print("    " + line)
    finally:
        if daemon:
            daemon.terminate()
            daemon.wait()


if __name__ == "__main__":
    main(sys.argv)
