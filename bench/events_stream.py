#!/usr/bin/env python3
"""Measures GET /v1/sessions/{id}/events on a real sindyrld (loopback, standard library):

- latency: from sending a POST .../refit to its refit event arriving on an open stream (and,
  for comparison, to the POST's own answer), for refits after a quiet 0.3 s (the stream is
  waiting) and for refits amid a push every 10 ms (the stream pauses 0.1 s between rounds);
- memory: the daemon's resident set (VmRSS) with 0 and with N streams open, and its threads.

  bench/events_stream.py --sindyrld build/server/sindyrld [--streams 50] [--refits 40]
Timings on a machine that is doing other work are noise: run it on an idle one, repeat.
"""

import argparse
import json
import os
import socket
import statistics
import subprocess
import tempfile
import threading
import time
import urllib.request


def start(binary):
    d = tempfile.mkdtemp()
    port_file = os.path.join(d, "port")
    proc = subprocess.Popen([binary, "--port", "0", "--port-file", port_file, "--log-level", "warn",
                             "--max-event-streams", "1000", "--max-event-streams-per-tenant", "1000",
                             "--max-connections", "2000", "--max-connections-per-address", "2000"])
    while not (os.path.exists(port_file) and open(port_file).read().endswith("\n")):
        time.sleep(0.01)
    return proc, int(open(port_file).read())


def call(port, method, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=data, method=method)
    with urllib.request.urlopen(req) as r:
        text = r.read()
        return json.loads(text) if text else None


class Stream:
    """A raw-socket SSE reader: records (arrival time, event type, data) of every event."""

    def __init__(self, port, path):
        self.sock = socket.create_connection(("127.0.0.1", port))
        self.sock.sendall(f"GET {path} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        self.events = []
        self.cv = threading.Condition()
        threading.Thread(target=self.read, daemon=True).start()

    def read(self):
        buf = b""
        while True:
            chunk = self.sock.recv(65536)
            if not chunk:
                return
            now = time.monotonic()
            buf += chunk
            # Chunk framing is ignored: events are found by their "event:" and "data:" lines.
            while b"\n\n" in buf:
                block, buf = buf.split(b"\n\n", 1)
                kind = data = None
                for line in block.split(b"\n"):
                    if line.startswith(b"event: "):
                        kind = line[7:].decode()
                    elif line.startswith(b"data: "):
                        data = line[6:].decode()
                if kind:
                    with self.cv:
                        self.events.append((now, kind, data))
                        self.cv.notify_all()

    def wait_refit(self, version, timeout=10):
        deadline = time.monotonic() + timeout
        with self.cv:
            while True:
                for t, kind, data in self.events:
                    if kind == "refit" and json.loads(data)["model_version"] >= version:
                        return t
                if not self.cv.wait(max(0, deadline - time.monotonic())):
                    raise RuntimeError("no refit event")


def transitions(n, k0):
    out = []
    for k in range(k0, k0 + n):
        p, v, u = (k % 17) / 17 - 0.5, (k % 13) / 13 - 0.5, (k % 7) / 7 - 0.5
        out.append({"x": [p, v], "u": [u], "x_next": [p + 0.1 * v, v + 0.1 * (u - p)]})
    return {"transitions": out}


def rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        fields = dict(line.split(":", 1) for line in f)
    return int(fields["VmRSS"].split()[0]), int(fields["Threads"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sindyrld", required=True)
    ap.add_argument("--streams", type=int, default=50)
    ap.add_argument("--refits", type=int, default=40)
    args = ap.parse_args()
    proc, port = start(args.sindyrld)
    try:
        config = {"state_names": ["p", "v"], "action_names": ["u"], "dt": 0.1,
                  "action_bounds": {"low": [-1], "high": [1]},
                  "model": {"library": {"polynomial_degree": 2}},
                  "refit": {"every": 0, "window": 0, "min_samples": 0},
                  "cost": {"terms": [{"state": "p"}]}}
        sid = call(port, "POST", "/v1/sessions", config)["id"]
        call(port, "POST", f"/v1/sessions/{sid}/transitions", transitions(200, 0))
        s = Stream(port, f"/v1/sessions/{sid}/events")
        time.sleep(0.3)

        quiet, quiet_answer = [], []
        for _ in range(args.refits):
            time.sleep(0.3)
            sent = time.monotonic()
            version = call(port, "POST", f"/v1/sessions/{sid}/refit", {})["model"]["version"]
            quiet_answer.append(time.monotonic() - sent)
            quiet.append(s.wait_refit(version) - sent)

        busy, stop, k = [], threading.Event(), [200]

        def pusher():
            while not stop.is_set():
                call(port, "POST", f"/v1/sessions/{sid}/transitions", transitions(1, k[0]))
                k[0] += 1
                time.sleep(0.01)

        t = threading.Thread(target=pusher)
        t.start()
        for _ in range(args.refits):
            time.sleep(0.05)
            sent = time.monotonic()
            version = call(port, "POST", f"/v1/sessions/{sid}/refit", {})["model"]["version"]
            busy.append(s.wait_refit(version) - sent)
        stop.set()
        t.join()

        def show(name, xs):
            xs = sorted(xs)
            print(f"{name}: median {1000 * statistics.median(xs):.2f} ms, "
                  f"p90 {1000 * xs[int(0.9 * (len(xs) - 1))]:.2f} ms, max {1000 * xs[-1]:.2f} ms "
                  f"({len(xs)} refits)")

        show("POST .../refit answered", quiet_answer)
        show("refit event after a quiet stream", quiet)
        show("refit event amid pushes every 10 ms", busy)

        before, threads_before = rss_kb(proc.pid)
        streams = [Stream(port, f"/v1/sessions/{sid}/events") for _ in range(args.streams)]
        time.sleep(1.0)
        after, threads_after = rss_kb(proc.pid)
        print(f"memory: {before} kB with 1 stream, {after} kB with {args.streams + 1} "
              f"({(after - before) / args.streams:.0f} kB a stream); threads {threads_before} -> "
              f"{threads_after}")
        del streams
    finally:
        proc.terminate()
        proc.wait()


if __name__ == "__main__":
    main()
