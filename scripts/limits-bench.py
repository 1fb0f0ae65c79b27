#!/usr/bin/env python3
"""Measures what the limits are for (docs/operations.md, "Limits"), on a daemon of its own:

    scripts/limits-bench.py [--daemon build/server/sindyrld] memory|fairness|worst-act|kernel
                            [-- extra daemon flags]

- memory: 16 keep-alive connections each post one ~10.7 MB batch (150,000 transitions) into a
  session with buffer.capacity 1,000; RSS (VmRSS, VmHWM of /proc/PID/status) before, at the
  peak, and 5 s and 12 s after every connection closed.
- fairness: tenant a keeps 16 heavy acts queued on one session (42 states, degree 2, threshold
  0, horizon 30) while tenant b makes 200 acts on a small session of its own; b's latency
  (p50, p99, max) and how long one heavy act takes.
- worst-act: the longest act the default limits allow, for a small and a large library (the
  plan cost at --max-plan-cost), and its time.
- kernel: the time of one act per row-step over features × states, for calibrating
  kPlanStepOverhead and --max-plan-cost (server/limits/budget.hpp).

Everything is timed on the machine it runs on: run it on an idle one for the documented figures.
Environment variables (LD_PRELOAD, MALLOC_ARENA_MAX, ...) reach the daemon, for comparing
allocators.
"""

import argparse
import http.client
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import threading
import time

TOKENS = {"a": "token-of-tenant-a-000000000", "b": "token-of-tenant-b-000000000"}


class Daemon:
    def __init__(self, path, extra, tokens=False):
        self.dir = tempfile.mkdtemp(prefix="limits-bench-")
        port_file = os.path.join(self.dir, "port")
        args = [path, "--port", "0", "--port-file", port_file, "--log-level", "warn"]
        if tokens:
            token_file = os.path.join(self.dir, "tokens")
            with open(token_file, "w") as f:
                for tenant, token in TOKENS.items():
                    f.write(f"{token} {tenant}\n")
            os.chmod(token_file, 0o600)
            args += ["--tokens", token_file]
        self.proc = subprocess.Popen(args + extra, stdout=subprocess.DEVNULL,
                                     stderr=open(os.path.join(self.dir, "log"), "w"))
        for _ in range(200):
            if os.path.exists(port_file):
                break
            time.sleep(0.05)
        with open(port_file) as f:
            self.port = int(f.read())

    def status(self, key):
        with open(f"/proc/{self.proc.pid}/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) / 1024.0  # MB
        return -1.0

    def connect(self):
        c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=600)
        c.connect()
        import socket

        c.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return c

    def stop(self):
        self.proc.terminate()
        self.proc.wait(timeout=30)


def call(conn, method, path, body=None, tenant=None):
    headers = {"Content-Type": "application/json"}
    if tenant:
        headers["Authorization"] = "Bearer " + TOKENS[tenant]
    text = body if isinstance(body, (str, bytes)) or body is None else json.dumps(body)
    conn.request(method, path, body=text, headers=headers)
    r = conn.getresponse()
    data = r.read()
    return r.status, json.loads(data) if data else None


def small_config(states=2, capacity=1000):
    names = [f"s{i}" for i in range(states)]
    return {
        "state_names": names,
        "action_names": ["u"],
        "dt": 0.1,
        "action_bounds": {"low": [-1], "high": [1]},
        "model": {"kind": "sindy", "library": {"polynomial_degree": 1}},
        "buffer": {"capacity": capacity},
        "refit": {"every": 0, "window": 0},
        "planner": {"kind": "random_shooting", "horizon": 10, "population": 32},
        "cost": {"terms": [{"state": names[0], "target": 0.0, "weight": 1.0}]},
    }


def heavy_config(states, degree, population, horizon):
    c = small_config(states, capacity=5000)
    c["model"] = {"kind": "sindy", "library": {"polynomial_degree": degree},
                  "optimizer": {"threshold": 0.0}}
    c["planner"] = {"kind": "random_shooting", "horizon": horizon, "population": population}
    return c


def random_transitions(n, states, seed, digits=17):
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        x = [round(rng.uniform(-1, 1), digits) for _ in range(states)]
        out.append({"x": x, "u": [round(rng.uniform(-1, 1), digits)],
                    "x_next": [round(v + 0.01 * rng.uniform(-1, 1), digits) for v in x]})
    return {"transitions": out}


def fitted_session(d, conn, config, tenant=None, rows=1200):
    status, body = call(conn, "POST", "/v1/sessions", config, tenant)
    if status != 201:
        sys.exit(f"creating the session: {status} {body}")
    sid = body["id"]
    states = len(config["state_names"])
    status, body = call(conn, "POST", f"/v1/sessions/{sid}/transitions",
                        random_transitions(rows, states, 1), tenant)
    assert status == 200, body
    status, body = call(conn, "POST", f"/v1/sessions/{sid}/refit", {}, tenant)
    assert status == 200, body
    return sid


def act_seconds(conn, sid, states, tenant=None):
    t0 = time.perf_counter()
    status, body = call(conn, "POST", f"/v1/sessions/{sid}/act", {"x": [0.1] * states}, tenant)
    dt = time.perf_counter() - t0
    assert status == 200, body
    return dt, body


def memory(args):
    d = Daemon(args.daemon, args.extra)
    conn = d.connect()
    status, body = call(conn, "POST", "/v1/sessions", small_config(2, capacity=1000))
    sid = body["id"]
    batch = json.dumps(random_transitions(150000, 2, 7, digits=5)).encode()
    before = d.status("VmRSS")
    conns = [d.connect() for _ in range(16)]
    barrier = threading.Barrier(17)

    def push(c):
        s, _ = call(c, "POST", f"/v1/sessions/{sid}/transitions", batch)
        assert s == 200, s
        barrier.wait()

    threads = [threading.Thread(target=push, args=(c,)) for c in conns]
    for t in threads:
        t.start()
    barrier.wait()
    for t in threads:
        t.join()
    held = d.status("VmRSS")
    peak = d.status("VmHWM")
    for c in conns:
        c.close()
    time.sleep(5)
    after5 = d.status("VmRSS")
    time.sleep(7)
    after12 = d.status("VmRSS")
    print(f"memory: body {len(batch) / 1e6:.1f} MB x 16 connections; RSS before {before:.0f} MB, "
          f"open {held:.0f} MB, peak {peak:.0f} MB, 5 s after close {after5:.0f} MB, "
          f"12 s after {after12:.0f} MB")
    d.stop()


def percentile(values, p):
    s = sorted(values)
    return s[min(len(s) - 1, int(round(p / 100.0 * (len(s) - 1))))]


def fairness(args):
    d = Daemon(args.daemon, args.extra, tokens=True)
    setup = d.connect()
    heavy = heavy_config(42, 2, args.population, 30)
    hid = fitted_session(d, setup, heavy, "a")
    lid = fitted_session(d, setup, small_config(2), "b", rows=50)
    one, _ = act_seconds(setup, hid, 42, "a")
    stop = threading.Event()
    heavy_acts = [0]

    def hog():
        c = d.connect()
        while not stop.is_set():
            act_seconds(c, hid, 42, "a")
            heavy_acts[0] += 1

    hogs = [threading.Thread(target=hog) for _ in range(16)]
    for t in hogs:
        t.start()
    time.sleep(max(1.0, 2 * one))  # every hog has an act queued
    c = d.connect()
    times = []
    start = time.perf_counter()
    while len(times) < 200 and time.perf_counter() - start < 60:  # starved: fewer, and say so
        times.append(act_seconds(c, lid, 2, "b")[0] * 1e3)
    stop.set()
    for t in hogs:
        t.join()
    print(f"fairness: one heavy act {one * 1e3:.0f} ms (population {args.population} x horizon 30, "
          f"990 features x 42 states); 16 queued: tenant b's {len(times)} acts p50 "
          f"{statistics.median(times):.2f} ms, p99 {percentile(times, 99):.2f} ms, "
          f"max {max(times):.2f} ms; heavy acts done meanwhile {heavy_acts[0]}")
    d.stop()


def worst_act(args):
    d = Daemon(args.daemon, args.extra)
    conn = d.connect()
    cost = args.max_plan_cost
    budget = args.max_plan_budget
    for states, degree in ((3, 2), (10, 2), (42, 2)):
        features = {3: 15, 10: 66, 42: 990}[states]  # with the one action
        steps = min(budget, cost // (features * states + 50))
        horizon = 100
        population = max(1, steps // horizon)
        config = heavy_config(states, degree, population, horizon)
        sid = fitted_session(d, conn, config)
        times = [act_seconds(conn, sid, states)[0] for _ in range(3)]
        print(f"worst-act: {states} states, {features} features, population {population} x "
              f"horizon {horizon}: act {min(times):.3f} s (max of 3: {max(times):.3f} s)")
    d.stop()


def kernel(args):
    d = Daemon(args.daemon, args.extra + ["--max-plan-cost", str(1 << 50)])
    conn = d.connect()
    for states, features in ((2, 3), (3, 15), (10, 66), (20, 231), (42, 990)):
        config = heavy_config(states, 2 if states > 2 else 1, 2000, 50)
        sid = fitted_session(d, conn, config)
        act_seconds(conn, sid, states)
        t = min(act_seconds(conn, sid, states)[0] for _ in range(3))
        row_steps = 2000 * 50
        print(f"kernel: {states} states, {features} features: {t * 1e9 / row_steps:.1f} ns per "
              f"row-step, {t * 1e9 / row_steps / (features * states):.4f} ns per row-step x "
              f"feature x state")
    d.stop()


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--daemon", default="build/server/sindyrld")
    p.add_argument("--population", type=int, default=5000)
    p.add_argument("--max-plan-cost", type=int, default=15000000000)
    p.add_argument("--max-plan-budget", type=int, default=10000000)
    p.add_argument("what", choices=["memory", "fairness", "worst-act", "kernel"])
    p.add_argument("extra", nargs="*", help="daemon flags (after --)")
    args = p.parse_args()
    {"memory": memory, "fairness": fairness, "worst-act": worst_act, "kernel": kernel}[args.what](
        args)


if __name__ == "__main__":
    main()
