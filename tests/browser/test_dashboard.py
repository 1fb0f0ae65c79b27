#!/usr/bin/env python3
"""The dashboard in a real browser: headless Chromium (Debian's) loads /ui against a real
sindyrld with tokens, and the checks read the DOM.

  test_dashboard.py test --sindyrld PATH
      The page asks for the token, shows the equations GET /model gives, plots the history,
      updates the equations and the plot after a refit without reloading (the event stream),
      shows a dyna session's surrogate return per training and its sparse policy's equations,
      lists only the tenant's sessions, shows another tenant's session as missing, notices a
      delete, and needs no exception to its Content-Security-Policy. About 10 s.

  test_dashboard.py screenshot --sindyrld PATH --sindyrl PATH --out docs/dashboard.png
      Opens /ui with "open new sessions" ticked, starts `sindyrl run oscillator --agent sindy`
      against the daemon (with a heavier planner, so that the run lasts long enough to watch),
      follows it to its page and takes a screenshot halfway through the drift.

A missing browser is a failure, not a skip: CI must run this test (scripts/install-deps.sh
installs chromium).
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cdp import Browser, CdpError, find_chromium  # noqa: E402

TOKEN_ALICE = "alice-token-0123456789abcdef"
TOKEN_BOB = "bob-token-0123456789abcdef00"


class Daemon:
    def __init__(self, binary, args=()):
        self.dir = tempfile.mkdtemp(prefix="sindyrl-browser-")
        port_file = os.path.join(self.dir, "port")
        self.log_path = os.path.join(self.dir, "sindyrld.log")
        self.proc = subprocess.Popen(
            [binary, "--port", "0", "--port-file", port_file, "--log-level", "warn", *args],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=open(self.log_path, "wb"))
        deadline = time.monotonic() + 20
        while not os.path.exists(port_file):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("sindyrld did not start: " + self.log())
            time.sleep(0.02)
        with open(port_file) as f:
            self.port = int(f.read())
        self.url = f"http://127.0.0.1:{self.port}"

    def log(self):
        with open(self.log_path, errors="replace") as f:
            return f.read()[-3000:]

    def call(self, method, path, body=None, token=None):
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method=method)
        if data is not None:
            req.add_header("Content-Type", "application/json")
        if token:
            req.add_header("Authorization", "Bearer " + token)
        try:
            with urllib.request.urlopen(req, timeout=30) as r:
                text = r.read()
                return r.status, (json.loads(text) if text else None)
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read() or b"null")

    def ok(self, method, path, body=None, token=None, status=200):
        got, answer = self.call(method, path, body, token)
        if got != status:
            raise AssertionError(f"{method} {path}: {got} {answer}, expected {status}")
        return answer

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        shutil.rmtree(self.dir, ignore_errors=True)


def oscillator_config(name):
    return {
        "name": name,
        "state_names": ["p", "v"], "action_names": ["u"], "dt": 0.05,
        "action_bounds": {"low": [-2], "high": [2]},
        "model": {"kind": "sindy", "library": {"polynomial_degree": 1},
                  "optimizer": {"threshold": 0.05, "alpha": 1e-6}},
        "refit": {"every": 0, "window": 200, "min_samples": 0},
        "planner": {"kind": "random_shooting", "horizon": 10, "population": 64, "seed": 1},
        "cost": {"terms": [{"state": "p", "target": 0.5}, {"action": "u", "weight": 0.01}]},
    }


def oscillator_transitions(n, omega2, gamma, start, dt=0.05):
    """Exact Euler steps of p'' = -omega2 p - gamma p' + u, so a fit recovers them."""
    out = []
    for k in range(start, start + n):
        p, v = math.sin(0.37 * k), math.cos(0.23 * k)
        u = 1.5 * math.sin(0.11 * k + 0.5)
        out.append({"x": [p, v], "u": [u], "t": k * dt,
                    "x_next": [p + dt * v, v + dt * (-omega2 * p - gamma * v + u)]})
    return {"transitions": out}


class Checks:
    def __init__(self):
        self.passed = 0

    def check(self, condition, what, detail=""):
        if not condition:
            raise AssertionError(f"FAILED: {what}" + (f"\n  {detail}" if detail else ""))
        self.passed += 1
        print(f"ok - {what}", flush=True)


def equations_shown(page):
    return page.eval("[...document.querySelectorAll('#equations .equation')]"
                     ".map((e) => e.textContent)")


def canvas_signature(page, plot):
    return page.eval(f"(() => {{ const c = document.querySelector('#{plot} canvas');"
                     " return c ? c.toDataURL() : ''; })()")


def run_test(args):
    browser_binary = find_chromium()
    if not browser_binary:
        print("FAILED: no browser: /usr/bin/chromium is missing (scripts/install-deps.sh "
              "installs Debian's chromium; SINDYRL_BROWSER=PATH names another)", file=sys.stderr)
        return 1
    c = Checks()
    tmp = tempfile.mkdtemp(prefix="sindyrl-browser-tokens-")
    tokens = os.path.join(tmp, "tokens")
    with open(tokens, "w") as f:
        f.write(f"{TOKEN_ALICE} alice\n{TOKEN_BOB} bob\n")
    os.chmod(tokens, 0o600)
    daemon = Daemon(args.sindyrld, ["--tokens", tokens, "--event-keep-alive", "1"])
    try:
        sid = daemon.ok("POST", "/v1/sessions", oscillator_config("oscillator-drift"),
                        TOKEN_ALICE, 201)["id"]
        bob = daemon.ok("POST", "/v1/sessions", oscillator_config("bobs-session"), TOKEN_BOB,
                        201)["id"]
        daemon.ok("POST", f"/v1/sessions/{sid}/transitions",
                  oscillator_transitions(200, 1.0, 0.5, 0), TOKEN_ALICE)
        daemon.ok("POST", f"/v1/sessions/{sid}/refit", {}, TOKEN_ALICE)
        daemon.ok("POST", f"/v1/sessions/{sid}/act", {"x": [0.1, 0.0], "t": 10.0}, TOKEN_ALICE)
        model1 = daemon.ok("GET", f"/v1/sessions/{sid}/model", token=TOKEN_ALICE)

        with Browser(browser_binary) as browser:
            print(f"# {browser.version} ({browser_binary})", flush=True)
            page = browser.page()

            # No token yet: the page asks for one and shows nothing else.
            page.goto(f"{daemon.url}/ui/sessions/{sid}")
            page.wait_for("!document.getElementById('token-view').hidden", what="the token form")
            c.check(page.eval("document.getElementById('session-view').hidden"),
                    "without a token the page asks for one and shows no session")
            page.eval(f"document.getElementById('token').value = {json.dumps(TOKEN_ALICE)};"
                      "document.getElementById('token-form').requestSubmit(); true")

            # The equations of GET /model, character for character.
            page.wait_for("document.getElementById('equations').dataset.version === '1'",
                          what="model version 1 on the page")
            shown = equations_shown(page)
            c.check(shown == model1["equations"], "the equations shown are GET /model's",
                    f"shown {shown}, model {model1['equations']}")
            nonzero = sum(1 for row in model1["coefficients"] for x in row if x != 0)
            plot = page.wait_for("document.getElementById('coef-plot').dataset.points === '1'"
                                 " && {...document.getElementById('coef-plot').dataset}",
                                 what="the coefficient plot")
            c.check(plot["series"] == str(nonzero),
                    f"the coefficient plot has a series per nonzero coefficient ({nonzero})",
                    str(plot))
            c.check(page.eval("document.querySelectorAll('#coefficients tbody tr').length")
                    == nonzero, "the coefficient table lists the nonzero coefficients")
            page.wait_for("document.getElementById('connection').dataset.state === 'live'",
                          what="the event stream to open")
            before = canvas_signature(page, "coef-plot")
            page.eval("window.__sameDocument = true")
            c.check(before.startswith("data:image/png"), "the plot is drawn on a canvas")

            # Drift: stiffer, less damped; a refit reaches the page through the event stream.
            daemon.ok("POST", f"/v1/sessions/{sid}/transitions",
                      oscillator_transitions(200, 2.0, 0.2, 200), TOKEN_ALICE)
            daemon.ok("POST", f"/v1/sessions/{sid}/refit", {}, TOKEN_ALICE)
            model2 = daemon.ok("GET", f"/v1/sessions/{sid}/model", token=TOKEN_ALICE)
            c.check(model2["equations"] != model1["equations"], "the refit changed the model")
            page.wait_for("document.getElementById('equations').dataset.version === '2'",
                          what="model version 2 on the page, without a reload")
            shown = equations_shown(page)
            c.check(shown == model2["equations"], "after the refit the equations are the new ones",
                    f"shown {shown}, model {model2['equations']}")
            page.wait_for("document.getElementById('coef-plot').dataset.points === '2'",
                          what="a second point in the coefficient plot")
            c.check(page.eval("document.getElementById('coef-plot').dataset.version") == "2",
                    "the coefficient plot's last point is model 2")
            c.check(page.eval("document.getElementById('rmse-plot').dataset.points") == "2",
                    "the rmse plot has both fits")
            c.check(canvas_signature(page, "coef-plot") != before, "the plot was redrawn")
            c.check(page.eval("window.__sameDocument === true"), "the page was not reloaded")

            # The last actions: the newest transition first.
            last = oscillator_transitions(1, 2.0, 0.2, 399)["transitions"][0]
            first = page.wait_for(
                "(() => { const r = document.querySelector('#actions tbody tr');"
                f" return r && r.cells[0].textContent === '{last['t']:.4f}' &&"
                " [...r.cells].map((td) => td.textContent); })()",
                what="the newest transition at the top of the actions")
            c.check(first[1] == f"{last['u'][0]:.4f}", "the newest action is shown first",
                    f"{first} vs {last['u'][0]:.4f}")
            c.check(page.eval("document.querySelectorAll('#actions tbody tr').length") == 10,
                    "the last ten actions are shown")

            # A dyna session: its surrogate return per training and its sparse policy, each
            # training reaching the page through its policy event.
            dyna_config = oscillator_config("oscillator-dyna")
            dyna_config["agent"] = {"kind": "dyna", "policy": {
                "trainer": "gradient", "hidden": [8], "train": "sync", "steps_per_fit": 2000,
                "sparse": {"library": {"polynomial_degree": 1}}}}
            dyna = daemon.ok("POST", "/v1/sessions", dyna_config, TOKEN_ALICE, 201)["id"]
            daemon.ok("POST", f"/v1/sessions/{dyna}/transitions",
                      oscillator_transitions(200, 1.0, 0.5, 0), TOKEN_ALICE)
            daemon.ok("POST", f"/v1/sessions/{dyna}/refit", {}, TOKEN_ALICE)
            page.goto(f"{daemon.url}/ui/sessions/{dyna}")
            page.wait_for("document.getElementById('policy-equations').dataset.version === '1'",
                          what="policy version 1 on the page")
            page.wait_for("document.getElementById('connection').dataset.state === 'live'",
                          what="the dyna session's event stream to open")
            daemon.ok("POST", f"/v1/sessions/{dyna}/refit", {}, TOKEN_ALICE)
            policy = daemon.ok("GET", f"/v1/sessions/{dyna}/policy", token=TOKEN_ALICE)
            page.wait_for("document.getElementById('policy-equations').dataset.version === '2'",
                          what="policy version 2 on the page, without a reload")
            c.check(page.eval("document.getElementById('policy-plot').dataset.points") == "2",
                    "the surrogate return is plotted per training")
            shown = page.eval("[...document.querySelectorAll('#policy-equations .equation')]"
                              ".map((e) => e.textContent)")
            expected = policy["sparse"]["equations"] if policy["sparse"] else []
            c.check(shown == expected, "the sparse policy's equations are GET .../policy's",
                    f"shown {shown}, policy {expected}")
            c.check(not page.eval("document.getElementById('plots').hidden"),
                    "a dyna session's model is plotted too")

            # Another tenant's session is a missing one, here as in the API.
            page.goto(f"{daemon.url}/ui/sessions/{bob}")
            message = page.wait_for("!document.getElementById('error').hidden && "
                                    "document.getElementById('error').textContent",
                                    what="an error for another tenant's session")
            c.check(f"no session '{bob}'" in message and "404" in message,
                    "another tenant's session is 404 on the page", message)

            # The list: alice's session with its counts, not bob's.
            page.goto(f"{daemon.url}/ui")
            page.wait_for("document.querySelectorAll('#sessions tbody tr').length > 0",
                          what="the session list")
            rows = page.eval("[...document.querySelectorAll('#sessions tbody tr')]"
                             ".map((r) => [...r.cells].map((td) => td.textContent))")
            c.check(sorted(r[0] for r in rows) == ["oscillator-drift", "oscillator-dyna"],
                    "the list shows the tenant's sessions only", str(rows))
            rows = [r for r in rows if r[1] == sid]
            c.check(len(rows) == 1 and rows[0][0] == "oscillator-drift",
                    "the list shows the session's name and id", str(rows))
            c.check(rows[0][3] == "400" and rows[0][4] == "2", "the list shows buffer and model",
                    str(rows))
            c.check(rows[0][5].endswith("ago") and rows[0][6].endswith("ms"),
                    "the list shows the last refit and the act latency", str(rows))

            # A delete while the session's page is open.
            page.goto(f"{daemon.url}/ui/sessions/{sid}")
            page.wait_for("document.getElementById('connection').dataset.state === 'live'",
                          what="the stream open again")
            daemon.ok("DELETE", f"/v1/sessions/{sid}", token=TOKEN_ALICE, status=204)
            page.wait_for("!document.getElementById('session-ended').hidden",
                          what="the deleted notice")
            c.check(equations_shown(page) == model2["equations"],
                    "a deleted session's page keeps what it showed")

            problems = page.problems()
            c.check(not problems, "no script error, console error or CSP refusal",
                    "\n  ".join(problems))
    finally:
        daemon.stop()
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"{c.passed} passed, 0 failed")
    return 0


def run_screenshot(args):
    browser_binary = find_chromium()
    if not browser_binary:
        print("no browser: install Debian's chromium", file=sys.stderr)
        return 1
    daemon = Daemon(args.sindyrld)
    run = None
    try:
        with Browser(browser_binary, width=1200, height=1400) as browser:
            page = browser.page(width=1200, height=1400)
            page.goto(f"{daemon.url}/ui")
            page.eval("document.getElementById('follow').click(); true")
            run = subprocess.Popen(
                [args.sindyrl, "run", "oscillator", "--agent", "sindy", "--server", daemon.url,
                 "--set", f"planner.population={args.population}"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            page.wait_for("location.pathname.startsWith('/ui/sessions/')", 20,
                          "the page to follow the new session")
            page.wait_for("document.readyState === 'complete'")
            page.wait_for(f"Number(document.getElementById('equations').dataset.version) >= "
                          f"{args.version}", 120, f"model version {args.version}")
            time.sleep(0.5)
            page.screenshot(args.out)
            version = page.eval("document.getElementById('equations').dataset.version")
            print(f"wrote {args.out} at model version {version}")
            problems = page.problems()
            if problems:
                print("problems: " + "; ".join(problems), file=sys.stderr)
                return 1
    finally:
        if run:
            run.terminate()
            run.wait()
        daemon.stop()
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="mode", required=True)
    t = sub.add_parser("test")
    t.add_argument("--sindyrld", required=True)
    s = sub.add_parser("screenshot")
    s.add_argument("--sindyrld", required=True)
    s.add_argument("--sindyrl", required=True)
    s.add_argument("--out", required=True)
    s.add_argument("--population", type=int, default=20000)
    s.add_argument("--version", type=int, default=75, help="wait for this model version")
    args = parser.parse_args()
    try:
        return run_test(args) if args.mode == "test" else run_screenshot(args)
    except (AssertionError, CdpError, RuntimeError) as e:
        print(str(e), file=sys.stderr)
        print("0 passed, 1 failed")
        return 1


if __name__ == "__main__":
    sys.exit(main())
