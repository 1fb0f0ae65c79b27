#!/usr/bin/env python3
"""The deployment of docker/, on loopback: real nginx with the repo's docker/nginx.conf (upstream
addresses and listen port replaced by loopback ports) in front of three real sindyrld nodes,
each started by docker/entrypoint.sh as in the image, with its own node id (and data dir).

  deploy_test.py routing  creates 30 sessions through nginx; every follow-up reaches its session;
                          they spread over the three nodes; per-node paths and `sindyrl
                          sessions`; unknown prefixes 404; body limit; a killed node fails only
                          its own sessions (503), creation goes on elsewhere; back on its port it
                          is routed to at once
  deploy_test.py restart  a node killed (SIGKILL) and restarted on its --data-dir serves its
                          sessions again, unchanged; exits 77 (a skip) when sindyrld has no
                          --data-dir yet
  deploy_test.py auth     nodes with --tokens: nginx passes Authorization through (401 without,
                          tenants isolated on every node); exits 77 without --tokens
  deploy_test.py paper    `sindyrl paper --seeds 2` through nginx gives the numbers of
                          `sindyrl paper --seeds 2` against one daemon (about a minute)
  deploy_test.py conformance
                          the raw HTTP cases of tests/integration/http_conformance_cases.json
                          through nginx: per connection exactly the answers expected (nginx
                          refuses some itself), nothing hidden runs, and afterwards nginx's
                          kept-alive upstream connections still answer each request its own

Standard library only (run it with /usr/bin/python3). Needs nginx (nginx-light, installed by
scripts/install-deps.sh). Every process started here dies with this one (PR_SET_PDEATHSIG).
"""

import argparse
import ctypes
import http.client
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

SKIP = 77
NODE_ID = re.compile(r"^([A-Za-z0-9]+)-[0-9a-f]{16}$")


class TestFailure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise TestFailure(message)


def log(message):
    print(f"deploy: {message}", flush=True)


_libc = ctypes.CDLL(None, use_errno=True)


def _die_with_parent():
    _libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def _stop_with_parent():
    # nginx's master must stop its workers itself: SIGTERM, not SIGKILL, which would orphan them.
    _libc.prctl(1, signal.SIGTERM)


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Reply:
    def __init__(self, status, text, headers):
        self.status = status
        self.text = text
        self.headers = headers
        try:
            self.body = json.loads(text) if text else None
        except ValueError:
            self.body = None

    def code(self):
        if isinstance(self.body, dict) and isinstance(self.body.get("error"), dict):
            return self.body["error"].get("code", "")
        return ""

    def __repr__(self):
        return f"{self.status} {self.text[:300]!r}"


def request(port, method, path, body=None, headers=None, timeout=30.0):
    """One request on a fresh connection; status 0 when there is no HTTP answer."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    data = None
    hdrs = dict(headers or {})
    if body is not None:
        data = body if isinstance(body, (bytes, bytearray)) else json.dumps(body).encode()
        hdrs.setdefault("Content-Type", "application/json")
    try:
        conn.request(method, path, body=data, headers=hdrs)
        r = conn.getresponse()
        return Reply(r.status, r.read().decode("utf-8", "replace"), dict(r.getheaders()))
    except (OSError, http.client.HTTPException) as e:
        return Reply(0, str(e), {})
    finally:
        conn.close()


def linear_config(name):
    """A small session: states p, v, action u; linear library; manual refits."""
    return {
        "name": name,
        "state_names": ["p", "v"],
        "action_names": ["u"],
        "dt": 0.1,
        "action_bounds": {"low": [-1], "high": [1]},
        "model": {"kind": "sindy", "library": {"polynomial_degree": 1},
                  "optimizer": {"threshold": 0.05, "alpha": 1e-6}},
        "refit": {"every": 0, "window": 0, "min_samples": 0},
        "planner": {"kind": "random_shooting", "horizon": 10, "population": 64, "seed": 3},
        "cost": {"terms": [{"state": "p", "target": 0.5, "weight": 1.0},
                           {"action": "u", "weight": 0.01}]},
    }


def euler_transitions(n, seed, dt=0.1):
    """ṗ = v, v̇ = u by exact Euler steps (forward differences give the derivative exactly)."""
    s = (seed * 6364136223846793005 + 1442695040888963407) % 2**64

    def uniform():
        nonlocal s
        s = (s * 6364136223846793005 + 1442695040888963407) % 2**64
        return (s >> 11) * 2.0**-53 * 2.0 - 1.0

    out = []
    for i in range(n):
        p, v, u = uniform(), uniform(), uniform()
        out.append({"x": [p, v], "u": [u], "x_next": [p + dt * v, v + dt * u], "t": i * dt})
    return {"transitions": out}


class Node:
    """A sindyrld started as the image starts it (docker/entrypoint.sh)."""

    def __init__(self, cluster, name, data_dir, extra_args):
        self.cluster = cluster
        self.extra_args = list(extra_args)
        self.name = name
        self.data_dir = data_dir
        self.port = 0
        self.proc = None
        self.log_path = os.path.join(cluster.root, f"{name}.log")

    def start(self, port=0):
        port_file = os.path.join(self.cluster.root, f"{self.name}.port")
        if os.path.exists(port_file):
            os.remove(port_file)
        env = dict(os.environ,
                   SINDYRLD=self.cluster.sindyrld,
                   SINDYRL_NODE_ID=self.name,
                   SINDYRL_HOST="127.0.0.1",
                   SINDYRL_PORT=str(port),
                   SINDYRL_DATA_DIR=self.data_dir or "")
        with open(self.log_path, "ab") as logf:
            self.proc = subprocess.Popen(
                [self.cluster.entrypoint, "--port-file", port_file, "--threads", "8",
                 "--log-level", "info", *self.extra_args],
                env=env, stdin=subprocess.DEVNULL, stdout=logf, stderr=logf,
                preexec_fn=_die_with_parent)
        deadline = time.monotonic() + 15
        while True:
            try:
                with open(port_file) as f:
                    text = f.read()
                if text.endswith("\n"):
                    self.port = int(text)
                    break
            except FileNotFoundError:
                pass
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise TestFailure(f"{self.name} did not start: {self.log_tail()}")
            time.sleep(0.01)
        check(port == 0 or self.port == port, f"{self.name} bound {self.port}, not {port}")
        r = request(self.port, "GET", "/healthz")
        check(r.status == 200, f"{self.name} /healthz: {r}")

    def kill(self, sig=signal.SIGKILL):
        self.proc.send_signal(sig)
        self.proc.wait(timeout=10)

    def restart(self):
        """Back on the same port (the proxy's config names it); the port may be in TIME_WAIT
        or briefly taken: retry for a few seconds."""
        deadline = time.monotonic() + 10
        while True:
            try:
                self.start(self.port)
                return
            except TestFailure:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)

    def log_tail(self, n=2000):
        try:
            with open(self.log_path, errors="replace") as f:
                return f.read()[-n:]
        except FileNotFoundError:
            return "(no log)"


class Cluster:
    def __init__(self, args, data_dirs, daemon_args=()):
        self.args = args
        self.sindyrld = os.path.abspath(args.sindyrld)
        self.sindyrl = os.path.abspath(args.sindyrl)
        self.entrypoint = os.path.join(args.source_dir, "docker", "entrypoint.sh")
        self.conf_source = os.path.join(args.source_dir, "docker", "nginx.conf")
        self.root = tempfile.mkdtemp(prefix="sindyrl-deploy-")
        # As root (CI), nginx's workers run as nobody and must reach their temp dirs.
        os.chmod(self.root, 0o755)
        self.nginx_bin = find_nginx()
        self.nginx = None
        self.port = 0
        with open(self.conf_source) as f:
            self.conf_text = f.read()
        self.node_names = node_names_of(self.conf_text)
        self.nodes = {}
        for name in self.node_names:
            data_dir = None
            if data_dirs:
                data_dir = os.path.join(self.root, f"{name}-data")
                os.makedirs(data_dir)
            self.nodes[name] = Node(self, name, data_dir, daemon_args)
        self.nginx_log = os.path.join(self.root, "nginx.log")
        self.access_log = os.path.join(self.root, "access.log")

    def __enter__(self):
        try:
            for node in self.nodes.values():
                node.start()
            self.start_nginx()
        except BaseException:
            self.__exit__(*sys.exc_info())
            raise
        return self

    def __exit__(self, kind, value, tb):
        if kind is not None and not isinstance(value, KeyboardInterrupt):
            self.dump_logs()
        for p in [self.nginx] + [n.proc for n in self.nodes.values()]:
            if p is not None and p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        shutil.rmtree(self.root, ignore_errors=True)
        return False

    def dump_logs(self):
        for node in self.nodes.values():
            print(f"--- {node.name} log (tail) ---\n{node.log_tail()}", file=sys.stderr)
        for path in (self.nginx_log, self.access_log):
            try:
                with open(path, errors="replace") as f:
                    print(f"--- {os.path.basename(path)} (tail) ---\n{f.read()[-3000:]}",
                          file=sys.stderr)
            except FileNotFoundError:
                pass

    def render_conf(self, port):
        """docker/nginx.conf with nodeN:8080 and the listen port on loopback. Each replacement
        must apply exactly as often as the file is written to need it, so a config that drifts
        from what this test understands fails here, not silently. Comments are dropped (they
        mention the same strings)."""
        lines = [line.split("#", 1) for line in self.conf_text.splitlines()]
        code = "\n".join(parts[0] for parts in lines)
        for name, node in self.nodes.items():
            pattern = re.compile(rf"(\bserver\s+){re.escape(name)}:8080\b")
            code, n = pattern.subn(rf"\g<1>127.0.0.1:{node.port}", code)
            check(n == 2, f"nginx.conf: expected {name}:8080 in 2 upstreams, found {n}")
        code, n = re.subn(r"(\blisten\s+)8080\s*;", rf"\g<1>127.0.0.1:{port};", code)
        check(n == 1, f"nginx.conf: expected one 'listen 8080;', found {n}")
        check(":8080" not in code, "nginx.conf: an address on :8080 was left unreplaced")
        # The access log goes to this nginx's stdout in the image; here to a file of its own.
        code, n = re.subn(r"access_log\s+/dev/stdout\b", f"access_log {self.access_log}", code)
        check(n == 1, f"nginx.conf: expected one 'access_log /dev/stdout', found {n}")
        return code + "\n"

    def start_nginx(self):
        prefix = os.path.join(self.root, "nginx")
        os.makedirs(prefix, exist_ok=True)
        conf = os.path.join(prefix, "nginx.conf")
        for attempt in range(5):
            port = free_port()
            with open(conf, "w") as f:
                f.write(self.render_conf(port))
            test = subprocess.run([self.nginx_bin, "-t", "-q", "-c", conf, "-p", prefix + "/"],
                                  capture_output=True, text=True, timeout=30)
            check(test.returncode == 0, f"nginx -t refused the config: {test.stderr}")
            with open(self.nginx_log, "ab") as logf:
                self.nginx = subprocess.Popen(
                    [self.nginx_bin, "-c", conf, "-p", prefix + "/"], stdin=subprocess.DEVNULL,
                    stdout=logf, stderr=logf, preexec_fn=_stop_with_parent)
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and self.nginx.poll() is None:
                r = request(port, "GET", "/v1/nodes", timeout=2)
                if r.status == 200:
                    self.port = port
                    return
                time.sleep(0.02)
            if self.nginx.poll() is None:
                self.nginx.kill()
                self.nginx.wait()
            with open(self.nginx_log, errors="replace") as f:
                text = f.read()
            if "Address already in use" not in text:
                raise TestFailure(f"nginx did not start: {text[-2000:]}")
            log(f"port {port} was taken before nginx bound it; another (attempt {attempt + 1})")
        raise TestFailure("nginx could not bind a free port in 5 attempts")

    def node_of(self, session_id):
        m = NODE_ID.match(session_id)
        check(m is not None, f"session id {session_id!r} does not start with a node name")
        check(m.group(1) in self.nodes, f"session id {session_id!r}: no node {m.group(1)}")
        return m.group(1)

    def get(self, path, **kw):
        return request(self.port, "GET", path, **kw)

    def post(self, path, body, **kw):
        return request(self.port, "POST", path, body, **kw)

    def sessions_cli(self, port, *extra):
        r = subprocess.run([self.sindyrl, "sessions", "--server", f"http://127.0.0.1:{port}",
                            *extra], capture_output=True, text=True, timeout=60)
        return r


def find_nginx():
    found = shutil.which("nginx") or ("/usr/sbin/nginx" if os.access("/usr/sbin/nginx", os.X_OK)
                                      else None)
    if not found:
        raise TestFailure("nginx is not installed: scripts/install-deps.sh installs nginx-light")
    return found


def node_names_of(conf_text):
    """The node names, from the upstream groups and the static /v1/nodes answer, which must
    agree."""
    conf_text = "\n".join(line.split("#", 1)[0] for line in conf_text.splitlines())
    upstreams = re.findall(r"\bupstream\s+sindyrl_([A-Za-z0-9]+)\s*\{", conf_text)
    names = [u for u in upstreams if u != "any"]
    m = re.search(r"location\s*=\s*/v1/nodes\s*\{\s*return\s+200\s+'([^']*)'", conf_text)
    check(m is not None, "nginx.conf: no static 'location = /v1/nodes' answer")
    listed = json.loads(m.group(1).replace("\\n", ""))["nodes"]
    check(listed == names, f"nginx.conf: /v1/nodes lists {listed}, the upstreams are {names}")
    check(len(names) == 3, f"nginx.conf: expected three nodes, found {names}")
    return names


def daemon_help(sindyrld):
    return subprocess.run([sindyrld, "--help"], capture_output=True, text=True,
                          timeout=10).stdout


# ------------------------------------------------------------------------------------------
# routing


def create_sessions(cluster, n, label):
    ids = []
    for i in range(n):
        r = cluster.post("/v1/sessions", linear_config(f"{label}{i}"))
        check(r.status == 201, f"POST /v1/sessions #{i}: {r}")
        sid = r.body["id"]
        cluster.node_of(sid)
        ids.append(sid)
    return ids


def per_node(cluster, ids):
    counts = {name: 0 for name in cluster.node_names}
    for sid in ids:
        counts[cluster.node_of(sid)] += 1
    return counts


def follow_ups(cluster, sid, seed):
    """The requests of a session's life, through the proxy; returns the statuses seen."""
    base = f"/v1/sessions/{sid}"
    seen = []

    def expect(r, status, what):
        seen.append(r.status)
        check(r.status == status, f"{what} {sid}: {r}")
        return r

    expect(cluster.post(base + "/transitions", euler_transitions(30, seed)), 200, "transitions")
    expect(cluster.post(base + "/refit", {}), 200, "refit")
    model = expect(cluster.get(base + "/model"), 200, "model")
    check(model.body.get("equations"), f"model {sid} has no equations: {model}")
    act = expect(cluster.post(base + "/act", {"x": [0.1, 0.0], "t": 0.0}), 200, "act")
    check(len(act.body["u"]) == 1, f"act {sid}: {act}")
    step = {"transition": {"x": [0.1, 0.0], "u": [0.5], "x_next": [0.1, 0.05], "t": 3.0},
            "t": 3.1}
    expect(cluster.post(base + "/step", step), 200, "step")
    state = expect(cluster.get(base), 200, "get")
    check(state.body["id"] == sid, f"get {sid}: {state}")
    return seen


def run_routing(args):
    with Cluster(args, data_dirs=False) as cluster:
        names = cluster.node_names
        log(f"nginx on :{cluster.port} in front of " +
            ", ".join(f"{n} :{cluster.nodes[n].port}" for n in names))

        r = cluster.get("/v1/nodes")
        check(r.status == 200 and r.body == {"nodes": names}, f"/v1/nodes: {r}")
        check(r.headers.get("Content-Type", "").startswith("application/json"), f"{r.headers}")
        check(cluster.get("/healthz").status == 200, "/healthz through the proxy")
        for name in names:
            r = cluster.get(f"/nodes/{name}/healthz")
            check(r.status == 200 and r.body == {"status": "ok"}, f"/nodes/{name}/healthz: {r}")

        # 30 sessions through the proxy: each id names the node that holds it.
        ids = create_sessions(cluster, 30, "s")
        counts = per_node(cluster, ids)
        log(f"30 sessions created through nginx, per node: {counts}")
        for name, count in counts.items():
            check(count >= 5, f"creation did not spread: {counts}")
        for sid in ids:
            holder = cluster.node_of(sid)
            for name, node in cluster.nodes.items():
                r = request(node.port, "GET", f"/v1/sessions/{sid}")
                want = 200 if name == holder else 404
                check(r.status == want, f"{sid} asked directly at {name}: {r} (want {want})")

        # Every follow-up reaches its session, six sessions at a time (keep-alive pools busy).
        with ThreadPoolExecutor(max_workers=6) as pool:
            statuses = [s for seen in pool.map(follow_ups, [cluster] * len(ids), ids,
                                               range(len(ids))) for s in seen]
        check(all(s == 200 for s in statuses), f"follow-ups: {sorted(set(statuses))}")
        log(f"{len(statuses)} follow-up requests through nginx: all 200, no 404")

        # Listing: through the proxy one node's list; per-node paths; `sindyrl sessions`.
        by_node = {n: sorted(s for s in ids if cluster.node_of(s) == n) for n in names}
        r = cluster.get("/v1/sessions")
        check(r.status == 200, f"GET /v1/sessions: {r}")
        listed = sorted(s["id"] for s in r.body["sessions"])
        check(listed in by_node.values(), f"GET /v1/sessions through the proxy: {listed}")
        for n in names:
            r = cluster.get(f"/nodes/{n}/v1/sessions")
            check(r.status == 200, f"/nodes/{n}/v1/sessions: {r}")
            check(sorted(s["id"] for s in r.body["sessions"]) == by_node[n],
                  f"/nodes/{n}/v1/sessions lists other sessions: {r}")
        cli = cluster.sessions_cli(cluster.port, "--json")
        check(cli.returncode == 0, f"sindyrl sessions --json: {cli.returncode} {cli.stderr}")
        doc = json.loads(cli.stdout)
        check([n["node"] for n in doc["nodes"]] == names, f"sessions --json: {cli.stdout[:300]}")
        for n in doc["nodes"]:
            check(n["ok"] and sorted(s["id"] for s in n["sessions"]) == by_node[n["node"]],
                  f"sessions --json, node {n['node']}: {n}")
        cli = cluster.sessions_cli(cluster.port)
        check(cli.returncode == 0 and "30 sessions on 3 nodes" in cli.stdout,
              f"sindyrl sessions: {cli.returncode} {cli.stdout[-300:]} {cli.stderr}")
        one = cluster.nodes[names[0]]
        cli = cluster.sessions_cli(one.port, "--json")
        check(cli.returncode == 0, f"sindyrl sessions against one daemon: {cli.stderr}")
        doc = json.loads(cli.stdout)
        check(len(doc["nodes"]) == 1 and doc["nodes"][0]["node"] is None and
              sorted(s["id"] for s in doc["nodes"][0]["sessions"]) == by_node[names[0]],
              f"sindyrl sessions against one daemon: {cli.stdout[:300]}")
        log("listing: the proxy's GET /v1/sessions is one node's list; per-node paths and "
            "`sindyrl sessions` list every node's")

        # What the proxy answers itself, in the contract's shape.
        for path in ("/v1/sessions/node9-0123456789abcdef", "/v1/sessions/0123456789abcdef",
                     "/v1/sessions/node9-0123456789abcdef/act", "/nodes/node9/healthz"):
            r = cluster.get(path)
            check(r.status == 404 and r.code() == "not_found", f"GET {path}: {r}")
        r = cluster.get(f"/v1/sessions/{names[0]}-0123456789abcdef")
        check(r.status == 404 and r.code() == "not_found", f"unknown id on a real node: {r}")
        big = b" " * (16 * 1024 * 1024 + 1)
        r = cluster.post(f"/v1/sessions/{ids[0]}/transitions", big)
        check(r.status == 413 and r.code() == "payload_too_large", f"16 MiB + 1 body: {r}")
        r = cluster.post(f"/v1/sessions/{ids[0]}/transitions", big[:-1])
        check(r.status == 400 and r.code() in ("invalid_json", "invalid_argument"),
              f"a 16 MiB body must reach the daemon (its limit too): {r}")
        log("proxy's own answers: unknown node 404 not_found; 16 MiB + 1 413 payload_too_large; "
            "16 MiB reaches the daemon")

        # Kill one node: only its sessions fail, clearly; the others keep serving.
        victim = names[1]
        cluster.nodes[victim].kill(signal.SIGKILL)
        seen = {}
        for sid in ids:
            r = cluster.get(f"/v1/sessions/{sid}")
            mine = cluster.node_of(sid) == victim
            seen.setdefault("dead" if mine else "alive", set()).add((r.status, r.code()))
            if mine:
                check(r.status in (502, 503) and r.code() == "unavailable",
                      f"{sid} on the killed {victim}: {r}")
            else:
                check(r.status == 200, f"{sid} while {victim} is down: {r}")
                r = cluster.post(f"/v1/sessions/{sid}/act", {"x": [0.2, 0.0], "t": 1.0})
                check(r.status == 200, f"act {sid} while {victim} is down: {r}")
        log(f"{victim} killed: its sessions answered {sorted(seen['dead'])}, the others "
            f"{sorted(seen['alive'])}")
        more = create_sessions(cluster, 6, "while-down")
        check(all(cluster.node_of(s) != victim for s in more),
              f"creation went to the dead node: {more}")
        log(f"6 sessions created while {victim} was down, per node: {per_node(cluster, more)}")
        cli = cluster.sessions_cli(cluster.port, "--json")
        check(cli.returncode == 1 and victim in cli.stderr,
              f"sessions with a node down must exit 1 naming it: {cli.returncode} {cli.stderr}")
        doc = json.loads(cli.stdout)
        for n in doc["nodes"]:
            check(n["ok"] == (n["node"] != victim), f"sessions --json with {victim} down: {n}")
        r = cluster.get(f"/nodes/{victim}/healthz")
        check(r.status == 503 and r.code() == "unavailable", f"/nodes/{victim}/healthz: {r}")

        # Back on its port (no data dir here: a fresh daemon), it is routed to at once.
        cluster.nodes[victim].restart()
        r = cluster.get(f"/nodes/{victim}/healthz")
        check(r.status == 200, f"/nodes/{victim}/healthz after the restart: {r}")
        r = cluster.post(f"/nodes/{victim}/v1/sessions", linear_config("pinned"))
        check(r.status == 201 and cluster.node_of(r.body["id"]) == victim,
              f"creation pinned to {victim} by its per-node path: {r}")
        follow_ups(cluster, r.body["id"], 99)
        old = next(s for s in ids if cluster.node_of(s) == victim)
        r = cluster.get(f"/v1/sessions/{old}")
        check(r.status == 404 and r.code() == "not_found",
              f"{old} on {victim} restarted without a data dir: {r}")
        log(f"{victim} restarted on its port: routed to at once (its old sessions 404: no data "
            "dir in this test; see 'restart')")
        check_access_log(cluster, ids + more)
    return 0


def creations_per_node(cluster):
    """POST /v1/sessions answered 201, per node that answered (the last address nginx tried),
    from the proxy's access log."""
    port_to_node = {str(n.port): name for name, n in cluster.nodes.items()}
    counts = {}
    with open(cluster.access_log) as f:
        for line in f:
            if '"POST /v1/sessions HTTP/1.1" 201' not in line:
                continue
            m = re.search(r"upstream=(.*?) upstream_status=", line)  # "A, B" when retried
            last = m.group(1).split(",")[-1].strip() if m else ""
            node = port_to_node.get(last.rsplit(":", 1)[-1], "?")
            counts[node] = counts.get(node, 0) + 1
    return counts


def check_access_log(cluster, ids):
    """The node that answered each creation is the node its id names."""
    logged = creations_per_node(cluster)
    by_id = {n: c for n, c in per_node(cluster, ids).items() if c}
    check(logged == by_id, f"creations per node: access log {logged}, by id prefix {by_id}")


# ------------------------------------------------------------------------------------------
# restart


def run_restart(args):
    if "--data-dir" not in daemon_help(args.sindyrld):
        bar = "#" * 78
        print(f"{bar}\n# SKIPPED: sindyrld has no --data-dir yet, so a restarted node cannot\n"
              f"# bring its sessions back. This part of the deployment test did NOT run.\n{bar}",
              flush=True)
        return SKIP
    with Cluster(args, data_dirs=True) as cluster:
        names = cluster.node_names
        ids = create_sessions(cluster, 12, "r")
        counts = per_node(cluster, ids)
        log(f"12 sessions, per node: {counts}")
        for i, sid in enumerate(ids):
            r = cluster.post(f"/v1/sessions/{sid}/transitions", euler_transitions(40, i))
            check(r.status == 200, f"transitions {sid}: {r}")
            r = cluster.post(f"/v1/sessions/{sid}/refit", {})
            check(r.status == 200, f"refit {sid}: {r}")
        before = {}
        for sid in ids:
            s, m = cluster.get(f"/v1/sessions/{sid}"), cluster.get(f"/v1/sessions/{sid}/model")
            check(s.status == 200 and m.status == 200, f"{sid}: {s} {m}")
            before[sid] = (s.body["buffer_size"], s.body["model_version"], m.body["coefficients"])

        victim = names[2]
        check(counts[victim] > 0, f"no session on {victim}: {counts}")
        cluster.nodes[victim].kill(signal.SIGKILL)
        dead = set()
        for sid in ids:
            r = cluster.get(f"/v1/sessions/{sid}")
            if cluster.node_of(sid) == victim:
                check(r.status in (502, 503) and r.code() == "unavailable", f"{sid}: {r}")
                dead.add(r.status)
            else:
                check(r.status == 200, f"{sid} while {victim} is down: {r}")
        log(f"{victim} killed (SIGKILL): its {counts[victim]} sessions answered {sorted(dead)}")

        cluster.nodes[victim].restart()
        for sid in ids:
            s, m = cluster.get(f"/v1/sessions/{sid}"), cluster.get(f"/v1/sessions/{sid}/model")
            check(s.status == 200 and m.status == 200, f"{sid} after the restart: {s} {m}")
            after = (s.body["buffer_size"], s.body["model_version"], m.body["coefficients"])
            check(after == before[sid], f"{sid} changed across the restart: {before[sid]} "
                  f"-> {after}")
            r = cluster.post(f"/v1/sessions/{sid}/act", {"x": [0.1, 0.0], "t": 5.0})
            check(r.status == 200, f"act {sid} after the restart: {r}")
        log(f"{victim} restarted on its data dir: all {len(ids)} sessions answer 200, unchanged "
            "(buffer, model version, coefficients)")
    return 0


# ------------------------------------------------------------------------------------------
# auth


def run_auth(args):
    if "--tokens" not in daemon_help(args.sindyrld):
        print("deploy auth: SKIPPED: sindyrld has no --tokens yet", flush=True)
        return SKIP
    alice, bob = "alice-token-0123456789abcdef", "bob-token-fedcba9876543210xyz"
    tokens = tempfile.NamedTemporaryFile("w", prefix="sindyrl-tokens-", delete=False)
    tokens.write(f"{alice} alice\n{bob} bob\n")
    tokens.close()
    try:
        with Cluster(args, data_dirs=False, daemon_args=["--tokens", tokens.name]) as cluster:
            as_alice = {"Authorization": f"Bearer {alice}"}
            as_bob = {"Authorization": f"Bearer {bob}"}
            r = cluster.post("/v1/sessions", linear_config("anon"))
            check(r.status == 401 and r.code() == "unauthorized", f"no token: {r}")
            r = cluster.post("/v1/sessions", linear_config("x"),
                             headers={"Authorization": "Bearer wrong-token-0000000000"})
            check(r.status == 401, f"a wrong token: {r}")
            ids = []
            for i in range(6):
                r = cluster.post("/v1/sessions", linear_config(f"a{i}"), headers=as_alice)
                check(r.status == 201, f"alice creates: {r}")
                ids.append(r.body["id"])
            counts = per_node(cluster, ids)
            check(sum(1 for c in counts.values() if c) >= 2, f"alice's sessions: {counts}")
            for i, sid in enumerate(ids):
                r = cluster.post(f"/v1/sessions/{sid}/transitions", euler_transitions(20, i),
                                 headers=as_alice)
                check(r.status == 200, f"alice's transitions {sid}: {r}")
                r = cluster.get(f"/v1/sessions/{sid}", headers=as_bob)
                check(r.status == 404 and r.code() == "not_found", f"bob sees {sid}: {r}")
                r = cluster.get(f"/v1/sessions/{sid}")
                check(r.status == 401, f"{sid} without a token: {r}")
            for name in cluster.node_names:
                mine = sorted(s for s in ids if cluster.node_of(s) == name)
                r = cluster.get(f"/nodes/{name}/v1/sessions", headers=as_alice)
                check(r.status == 200 and sorted(x["id"] for x in r.body["sessions"]) == mine,
                      f"alice's list on {name}: {r}")
                r = cluster.get(f"/nodes/{name}/v1/sessions", headers=as_bob)
                check(r.status == 200 and r.body["sessions"] == [], f"bob's list on {name}: {r}")
            log(f"Authorization passes through nginx: 401 without a token, alice's 6 sessions "
                f"{counts} answer her and 404 for bob")
    finally:
        os.unlink(tokens.name)
    return 0


# ------------------------------------------------------------------------------------------
# paper


VOLATILE = re.compile(r"seconds|^server$|_at$")


def strip_volatile(value):
    if isinstance(value, dict):
        return {k: strip_volatile(v) for k, v in value.items() if not VOLATILE.search(k)}
    if isinstance(value, list):
        return [strip_volatile(v) for v in value]
    return value


def paper(sindyrl, out, seeds, server=None):
    # The dyna rows' trainings would double the test's time and add nothing to what it
    # checks (each session on its node, the same numbers through nginx as from one daemon).
    cmd = [sindyrl, "paper", "--seeds", str(seeds), "--out", out,
           "--skip", "gym-pendulum-dyna*", "cartpole-dyna", "oscillator-dyna"]
    if server:
        cmd += ["--server", server]
    started = time.monotonic()
    log_path = out + ".log"
    with open(log_path, "w") as logf:
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=logf, stderr=logf,
                                preexec_fn=_die_with_parent)
    return proc, started, log_path


def run_paper(args):
    with Cluster(args, data_dirs=False) as cluster:
        proxy_out = os.path.join(cluster.root, "paper-proxy")
        single_out = os.path.join(cluster.root, "paper-single")
        # Both at once: the numbers must not depend on timing or load either.
        runs = {
            "through nginx": paper(cluster.sindyrl, proxy_out, args.seeds,
                                   f"http://127.0.0.1:{cluster.port}"),
            "one daemon": paper(cluster.sindyrl, single_out, args.seeds),
        }
        for label, (proc, started, log_path) in runs.items():
            try:
                rc = proc.wait(timeout=args.paper_timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                raise TestFailure(f"sindyrl paper ({label}) took over {args.paper_timeout} s")
            with open(log_path, errors="replace") as f:
                text = f.read()
            check(rc == 0, f"sindyrl paper ({label}) exited {rc}: {text[-2000:]}")
            log(f"sindyrl paper --seeds {args.seeds} ({label}): {time.monotonic() - started:.0f} s")

        with open(os.path.join(proxy_out, "results.json")) as f:
            proxied = json.load(f)
        with open(os.path.join(single_out, "results.json")) as f:
            single = json.load(f)
        a, b = strip_volatile(proxied["experiments"]), strip_volatile(single["experiments"])
        for ea, eb in zip(a, b):
            check(ea == eb, f"experiment {ea['id']} differs through nginx:\n"
                  f"  proxy  {json.dumps(ea['aggregate'])}\n  single {json.dumps(eb['aggregate'])}")
        check(len(a) == len(b), "different experiments")
        runs_compared = 0
        for e in proxied["experiments"]:
            for run in e["runs"]:
                for name in ("trajectory.csv",):
                    pa = os.path.join(proxy_out, run["dir"], name)
                    pb = os.path.join(single_out, run["dir"], name)
                    with open(pa, "rb") as fa, open(pb, "rb") as fb:
                        check(fa.read() == fb.read(), f"{run['dir']}/{name} differs")
                runs_compared += 1
        for e in proxied["experiments"]:
            agg = e["aggregate"]
            shown = agg.get("tracking_mse") or agg.get("upright_from_step") or agg.get("return")
            extra = f", successes {agg['successes']}" if "successes" in agg else ""
            log(f"  {e['id']}: {json.dumps(shown)}{extra} (both)")
        log(f"results.json equal (timings aside) and {runs_compared} trajectories byte-identical")

        # The sessions of the proxied run spread over the nodes, and nothing failed there.
        with open(cluster.access_log) as f:
            for line in f:
                status = re.search(r'" (\d{3}) ', line)
                check(status and status.group(1)[0] in "23",
                      f"the proxied paper saw an error: {line.strip()}")
        creations = creations_per_node(cluster)
        log(f"sessions the proxied paper created, per node: {creations}")
        check(set(creations) == set(cluster.node_names),
              f"the paper's sessions did not reach every node: {creations}")
    return 0


# ------------------------------------------------------------------------------------------
# conformance

CASES_FILE = os.path.join("tests", "integration", "http_conformance_cases.json")
PART = re.compile(rb"\{(?:(len|len_hex):|repeat:(\d+):)?([a-z_]+)\}")


def load_conformance_cases(source_dir):
    """(case, bytes) for each case, its parts expanded as the file's "about" says."""
    with open(os.path.join(source_dir, CASES_FILE)) as f:
        doc = json.load(f)
    parts = {k: v.encode("latin-1") for k, v in doc["parts"].items()}

    def expand(text, depth=0):
        check(depth < 8, "conformance parts nest too deep")

        def sub(m):
            kind, n, name = m.group(1), m.group(2), m.group(3).decode()
            if name not in parts:
                return m.group(0)
            value = expand(parts[name], depth + 1)
            if kind == b"len":
                return str(len(value)).encode()
            if kind == b"len_hex":
                return b"%x" % len(value)
            return value * int(n) if n else value
        return PART.sub(sub, text)
    return [(c, expand(c["send"].encode("latin-1"))) for c in doc["cases"]]


def parse_responses(buf):
    """The whole answers at the start of buf: [(status, headers, body)], and the rest."""
    out = []
    while True:
        end = buf.find(b"\r\n\r\n")
        if end < 0:
            return out, buf
        lines = buf[:end].decode("latin-1").split("\r\n")
        status = int(lines[0].split(" ")[1])
        headers = {}
        for line in lines[1:]:
            k, _, v = line.partition(":")
            headers[k.strip().lower()] = v.strip()
        if status < 200 or status == 204:
            n = 0
        elif "content-length" in headers:
            n = int(headers["content-length"])
        else:
            return out, buf  # delimited by the close: not an answer either side sends here
        if len(buf) < end + 4 + n:
            return out, buf
        out.append((status, headers, buf[end + 4:end + 4 + n]))
        buf = buf[end + 4 + n:]


def raw_exchange(port, data, want, timeout=5.0, quiet=0.4):
    """Sends data on a new connection; reads until the peer closes, or until `want` answers
    are in and nothing more came for `quiet` s. Returns (socket, answers, rest, closed)."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=5)
    sock.sendall(data)
    sock.settimeout(0.05)
    buf, closed = b"", False
    start = last = time.monotonic()
    while time.monotonic() - start < timeout:
        try:
            got = sock.recv(65536)
        except socket.timeout:
            if len(parse_responses(buf)[0]) >= want and time.monotonic() - last > quiet:
                break
            continue
        except ConnectionResetError:
            closed = True
            break
        if not got:
            closed = True
            break
        buf += got
        last = time.monotonic()
    answers, rest = parse_responses(buf)
    return sock, answers, rest, closed


def sessions_on_nodes(cluster):
    total = 0
    for name, node in cluster.nodes.items():
        r = request(node.port, "GET", "/v1/sessions")
        check(r.status == 200, f"GET /v1/sessions at {name}: {r}")
        total += len(r.body["sessions"])
    return total


def run_conformance(args):
    cases = load_conformance_cases(args.source_dir)
    with Cluster(args, data_dirs=False) as cluster:
        failures = []
        for case, data in cases:
            proxy = case.get("proxy", {})
            want = proxy.get("expect", case["expect"])
            creates = proxy.get("creates", case.get("creates", 0))
            before = sessions_on_nodes(cluster)
            sock, answers, rest, closed = raw_exchange(cluster.port, data, len(want))
            statuses = [a[0] for a in answers]
            problems = []
            if statuses != want:
                problems.append(f"answers {statuses}, expected {want}")
            if rest:
                problems.append(f"{len(rest)} bytes after the last whole answer: {rest[:80]!r}")
            if "close" in proxy and closed != proxy["close"]:
                problems.append("the connection was " + ("closed" if closed else "kept"))
            if not closed:
                # Still in step: one more request gets exactly one answer.
                sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
                _, more, rest, _ = raw_exchange_more(sock)
                if [a[0] for a in more] != [200] or rest:
                    problems.append(f"a request after them got {[a[0] for a in more]} "
                                    f"(+{len(rest)} bytes)")
            sock.close()
            created = sessions_on_nodes(cluster) - before
            if created != creates:
                problems.append(f"{created} sessions created, expected {creates}")
            shown = f"{case['name']}: {statuses}" + (" closed" if closed else " kept")
            if problems:
                failures.append(f"{case['name']}: " + "; ".join(problems))
                log(f"FAIL {shown}: " + "; ".join(problems))
            else:
                log(f"ok   {shown}" + (f" ({proxy['why']})" if "why" in proxy else ""))
        check_upstreams_in_step(cluster)
        check(not failures, f"{len(failures)} of {len(cases)} cases through nginx:\n  " +
              "\n  ".join(failures))
        log(f"{len(cases)} raw cases through nginx: each connection got exactly its answers, "
            "nothing hidden ran")
    return 0


def raw_exchange_more(sock, timeout=5.0):
    """Reads the rest of a connection already open, until the peer closes."""
    sock.settimeout(timeout)
    buf, closed = b"", False
    try:
        while True:
            got = sock.recv(65536)
            if not got:
                closed = True
                break
            buf += got
    except (socket.timeout, ConnectionResetError):
        pass
    answers, rest = parse_responses(buf)
    return sock, answers, rest, closed


def check_upstreams_in_step(cluster):
    """After the cases, nginx's kept-alive upstream connections must still pair each request
    with its own answer: many keep-alive clients at once, each asking for its own session."""
    ids = []
    for name in cluster.node_names:
        r = cluster.post(f"/nodes/{name}/v1/sessions", linear_config(f"probe-{name}"))
        check(r.status == 201, f"probe session on {name}: {r}")
        ids.append(r.body["id"])

    def client(k):
        conn = http.client.HTTPConnection("127.0.0.1", cluster.port, timeout=10)
        wrong = 0
        for i in range(30):
            sid = ids[(k + i) % len(ids)]
            conn.request("GET", f"/v1/sessions/{sid}")
            r = conn.getresponse()
            body = json.loads(r.read() or b"null")
            if r.status != 200 or body.get("id") != sid:
                wrong += 1
        conn.close()
        return wrong

    with ThreadPoolExecutor(max_workers=6) as pool:
        wrong = sum(pool.map(client, range(6)))
    check(wrong == 0, f"{wrong} of 180 requests through nginx got another request's answer")
    log("180 keep-alive requests through nginx after the cases: each got its own answer")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("part", choices=["routing", "restart", "auth", "paper", "conformance"])
    parser.add_argument("--sindyrld", required=True)
    parser.add_argument("--sindyrl", required=True)
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--paper-timeout", type=float, default=400)
    args = parser.parse_args()
    started = time.monotonic()
    try:
        parts = {"routing": run_routing, "restart": run_restart, "auth": run_auth,
                 "paper": run_paper, "conformance": run_conformance}
        rc = parts[args.part](args)
    except TestFailure as e:
        print(f"deploy {args.part}: FAILED: {e}", file=sys.stderr, flush=True)
        return 1
    if rc == 0:
        log(f"{args.part}: passed in {time.monotonic() - started:.1f} s")
    return rc


if __name__ == "__main__":
    sys.exit(main())
