"""Headless Chromium driven over the DevTools protocol on a pipe, standard library only.

Why this and not Playwright or ChromeDriver: `--remote-debugging-pipe` needs nothing but
Debian's `chromium` (no npm install at test time, no driver whose version must match the
browser's, no port to find or to leave open), and the protocol messages used here (create a
page, navigate, evaluate, screenshot, console and exception events) have been stable for
years. Chromium reads commands from fd 3 and writes answers and events to fd 4, each message
JSON ended by a NUL byte.
"""

import base64
import json
import os
import shutil
import subprocess
import tempfile
import threading
import time

# What Chromium needs on these machines: as root, no GPU, and no connection of its own to
# the outside (background networking, component updates, sync, QUIC): the tests' network is
# loopback only.
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-dev-shm-usage",
    "--hide-scrollbars",
    "--mute-audio",
]


def find_chromium():
    """The browser binary: $SINDYRL_BROWSER, else Debian's chromium; None when absent."""
    explicit = os.environ.get("SINDYRL_BROWSER")
    if explicit:
        return explicit if os.access(explicit, os.X_OK) else None
    for name in ("/usr/bin/chromium", shutil.which("chromium") or ""):
        if name and os.access(name, os.X_OK):
            return name
    return None


class CdpError(RuntimeError):
    pass


class Browser:
    """One headless Chromium with a fresh profile; `page()` opens a tab."""

    def __init__(self, binary, width=1280, height=1000):
        self.profile = tempfile.mkdtemp(prefix="sindyrl-chromium-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        args = CHROMIUM_FLAGS + [
            "--remote-debugging-pipe",
            f"--user-data-dir={self.profile}",
            f"--window-size={width},{height}",
            "about:blank",
        ]
        # The shell puts the pipe ends on fds 3 and 4, where Chromium looks for them.
        self.proc = subprocess.Popen(
            ["/bin/sh", "-c", f'exec "$0" "$@" 3<&{to_browser_r} 4>&{from_browser_w}',
             binary] + args,
            pass_fds=(to_browser_r, from_browser_w),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=open(os.path.join(self.profile, "stderr.log"), "wb"),
        )
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._next_id = 0
        self._lock = threading.Lock()
        self._cv = threading.Condition(self._lock)
        self._answers = {}
        self._events = []
        self._closed = False
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        version = self.call("Browser.getVersion", timeout=30)
        self.version = version.get("product", "?")

    def _read(self):
        buf = b""
        while True:
            try:
                chunk = os.read(self._from_browser, 1 << 16)
            except OSError:
                chunk = b""
            if not chunk:
                with self._cv:
                    self._closed = True
                    self._cv.notify_all()
                return
            buf += chunk
            while b"\0" in buf:
                raw, buf = buf.split(b"\0", 1)
                message = json.loads(raw)
                with self._cv:
                    if "id" in message:
                        self._answers[message["id"]] = message
                    else:
                        self._events.append(message)
                    self._cv.notify_all()

    def call(self, method, params=None, session=None, timeout=20):
        with self._lock:
            self._next_id += 1
            mid = self._next_id
        message = {"id": mid, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        with self._cv:
            while mid not in self._answers:
                left = deadline - time.monotonic()
                if self._closed:
                    raise CdpError(f"{method}: the browser exited; its log: {self.log()}")
                if left <= 0:
                    raise CdpError(f"{method}: no answer within {timeout} s")
                self._cv.wait(left)
            answer = self._answers.pop(mid)
        if "error" in answer:
            raise CdpError(f"{method}: {answer['error']}")
        return answer.get("result", {})

    def events(self, session=None):
        with self._lock:
            return [e for e in self._events if session is None or e.get("sessionId") == session]

    def page(self, width=1280, height=1000):
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})[
            "sessionId"]
        return Page(self, session, width, height)

    def log(self):
        try:
            with open(os.path.join(self.profile, "stderr.log"), "rb") as f:
                return f.read()[-2000:].decode(errors="replace")
        except OSError:
            return ""

    def close(self):
        try:
            self.call("Browser.close", timeout=5)
        except CdpError:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for fd in (self._to_browser, self._from_browser):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# Installed in every document before its own scripts: records what the page's Content
# Security Policy refused (the page must need no exception to it).
_RECORD_CSP = """
window.__cspViolations = [];
document.addEventListener('securitypolicyviolation', (e) => {
  window.__cspViolations.push(e.violatedDirective + ' ' + (e.blockedURI || 'inline') +
                              ' at ' + e.sourceFile + ':' + e.lineNumber);
});
"""


class Page:
    def __init__(self, browser, session, width, height):
        self.browser = browser
        self.session = session
        for domain in ("Page", "Runtime", "Log"):
            self.call(f"{domain}.enable")
        self.call("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})
        self.call("Page.addScriptToEvaluateOnNewDocument", {"source": _RECORD_CSP})

    def call(self, method, params=None, timeout=20):
        return self.browser.call(method, params, self.session, timeout)

    def goto(self, url, timeout=20):
        result = self.call("Page.navigate", {"url": url})
        if result.get("errorText"):
            raise CdpError(f"navigating to {url}: {result['errorText']}")
        self.wait_for("document.readyState === 'complete'", timeout, f"{url} to load")

    def eval(self, expression, timeout=20):
        result = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                                "awaitPromise": True}, timeout)
        if "exceptionDetails" in result:
            raise CdpError(f"evaluating {expression!r}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def wait_for(self, expression, timeout=15, what=None):
        """Polls `expression` in the page until it is truthy; returns its value."""
        deadline = time.monotonic() + timeout
        last = None
        while time.monotonic() < deadline:
            try:
                last = self.eval(expression)
            except CdpError as e:
                last = e
            if last and not isinstance(last, CdpError):
                return last
            time.sleep(0.05)
        raise CdpError(f"waited {timeout} s for {what or expression}; last value {last!r}")

    def problems(self):
        """JavaScript exceptions, console errors and CSP refusals so far, as strings (error
        statuses of requests are not among them)."""
        out = []
        for e in self.browser.events(self.session):
            method, params = e.get("method"), e.get("params", {})
            if method == "Runtime.exceptionThrown":
                d = params.get("exceptionDetails", {})
                out.append("exception: " + str(d.get("exception", {}).get("description") or d.get("text")))
            elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
                out.append("console.error: " + " ".join(str(a.get("value", a.get("description")))
                                                       for a in params.get("args", [])))
            elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
                entry = params["entry"]
                # "Failed to load resource: ... 401/404": answers a test provokes on purpose.
                if entry.get("source") == "network":
                    continue
                out.append(f"log ({entry.get('source')}): {entry.get('text')} {entry.get('url', '')}")
        try:
            out += ["csp: " + v for v in (self.eval("window.__cspViolations || []") or [])]
        except CdpError:
            pass
        return out

    def screenshot(self, path):
        data = self.call("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True},
                         timeout=30)["data"]
        with open(path, "wb") as f:
            f.write(base64.b64decode(data))
