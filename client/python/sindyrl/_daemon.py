"""The embedded default: a sindyrld of the client's own on a free loopback port.

Started as ``sindyrld --port 0 --port-file TMP --log-level warn`` (the C++ client's way),
ready once it wrote its port and answers /healthz, stopped with SIGTERM (SIGKILL after 5 s).
It is stopped by ``close()``, by the client's finaliser, at interpreter exit, and, on Linux
when started from the main thread, by the kernel should this process die (PR_SET_PDEATHSIG).
"""

import atexit
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

from ._errors import DaemonError, SindyrlError

_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))
_STOP_GRACE = 5.0
_START_TIMEOUT = 15.0


def _executable(path):
    return os.path.isfile(path) and os.access(path, os.X_OK)


def candidates():
    """Where find_binary looks, in order, as (label, path or None)."""
    env = os.environ.get("SINDYRLD")
    found = [("$SINDYRLD", env if env else None),
             ("next to the package", os.path.join(_PACKAGE_DIR, "sindyrld"))]
    # Run from the repository (client/python/sindyrl): its build/server/sindyrld.
    python_dir = os.path.dirname(_PACKAGE_DIR)
    if (os.path.basename(python_dir) == "python" and
            os.path.basename(os.path.dirname(python_dir)) == "client"):
        repo = os.path.dirname(os.path.dirname(python_dir))
        found.append(("the source tree's build", os.path.join(repo, "build", "server",
                                                             "sindyrld")))
    found.append(("PATH", shutil.which("sindyrld")))
    return found


def find_binary():
    """$SINDYRLD when set (it must then be executable), else a sindyrld next to the package,
    else the source tree's build/server/sindyrld, else sindyrld on PATH."""
    looked = []
    for label, path in candidates():
        if label == "$SINDYRLD":
            if path is None:
                looked.append("$SINDYRLD (unset)")
                continue
            if _executable(path):
                return path
            raise DaemonError(
                "$SINDYRLD is {!r}, which is not an executable file".format(path))
        if path is not None and _executable(path):
            return path
        looked.append(path if label != "PATH" else "PATH")
    raise DaemonError("cannot find the sindyrld binary (looked at {}); pass url= or set "
                      "SINDYRLD to its path".format(", ".join(looked)))


def _pdeathsig():
    """A preexec_fn asking the kernel to SIGTERM the child when this thread exits, or None.
    The signal follows the thread that forked, not the process: only the main thread, whose
    end is the process's, may set it."""
    if not sys.platform.startswith("linux"):
        return None
    if threading.current_thread() is not threading.main_thread():
        return None
    try:
        import ctypes
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (ImportError, OSError, AttributeError):
        return None
    parent = os.getpid()

    def preexec():
        prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        if os.getppid() != parent:  # the parent died before prctl took effect
            os._exit(127)

    return preexec


def _describe(returncode):
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = str(-returncode)
        return "was killed by signal {}".format(name)
    return "exited with status {}".format(returncode)


# Strong references: a daemon whose client was dropped unclosed must still be stopped at exit.
_running = set()
_running_lock = threading.Lock()


@atexit.register
def _stop_all():
    with _running_lock:
        daemons = list(_running)
    for d in daemons:
        d.stop()


class EmbeddedDaemon:
    """A started sindyrld: ``url``, ``port``, ``pid``, ``binary``; ``stop()`` is idempotent."""

    def __init__(self, binary=None, args=()):
        self.binary = binary or find_binary()
        self._stopped = False
        self._lock = threading.Lock()
        directory = tempfile.mkdtemp(prefix="sindyrl-")
        port_file = os.path.join(directory, "port")
        argv = [self.binary, "--port", "0", "--port-file", port_file, "--log-level", "warn"]
        argv += [str(a) for a in args]
        try:
            try:
                # Its logs go to our stderr (fd 2), never to stdout, which is the program's.
                self._process = subprocess.Popen(
                    argv, stdin=subprocess.DEVNULL,
                    stdout=2 if _fd_open(2) else subprocess.DEVNULL,
                    preexec_fn=_pdeathsig(), close_fds=True)
            except OSError as e:
                raise DaemonError("cannot start {}: {}".format(
                    self.binary, e.strerror or e)) from None
            with _running_lock:
                _running.add(self)
            try:
                self.port = self._wait_for_port(port_file)
                self.url = "http://127.0.0.1:{}".format(self.port)
                self._wait_healthy()
            except BaseException:
                self.stop()
                raise
        finally:
            shutil.rmtree(directory, ignore_errors=True)

    @property
    def pid(self):
        return self._process.pid

    @property
    def returncode(self):
        """None while it runs; its exit status (negative: killed by that signal) after."""
        return self._process.poll()

    def _wait_for_port(self, port_file):
        deadline = time.monotonic() + _START_TIMEOUT
        while True:
            code = self._process.poll()
            if code is not None:
                raise DaemonError("sindyrld ({}) {} before it wrote its port file".format(
                    self.binary, _describe(code)))
            try:
                with open(port_file) as f:
                    text = f.read()
                if text.endswith("\n"):
                    port = int(text)
                    if 0 < port < 65536:
                        return port
            except (OSError, ValueError):
                pass
            if time.monotonic() >= deadline:
                raise DaemonError("sindyrld ({}) wrote no port file within {:g} s".format(
                    self.binary, _START_TIMEOUT))
            time.sleep(0.005)

    def _wait_healthy(self):
        from ._http import Transport  # here: _http has no need of this module

        transport = Transport(self.url)  # /healthz needs no token, even with --tokens
        deadline = time.monotonic() + 2.0
        try:
            while True:
                try:
                    doc = transport.request("GET", "/healthz")
                    if isinstance(doc, dict) and doc.get("status") == "ok":
                        return
                    raise DaemonError("sindyrld /healthz answered {!r}".format(doc))
                except SindyrlError as e:
                    if isinstance(e, DaemonError) or time.monotonic() >= deadline:
                        raise DaemonError("sindyrld at {} is not healthy: {}".format(
                            self.url, e)) from None
                    time.sleep(0.01)
        finally:
            transport.close()

    def stop(self):
        """SIGTERM, then wait (SIGKILL after 5 s). Returns the exit status."""
        with self._lock:
            if not self._stopped:
                self._stopped = True
                if self._process.poll() is None:
                    self._process.send_signal(signal.SIGTERM)
                    try:
                        self._process.wait(_STOP_GRACE)
                    except subprocess.TimeoutExpired:
                        self._process.kill()
                        self._process.wait()
                with _running_lock:
                    _running.discard(self)
        return self._process.returncode

    def __repr__(self):
        state = "running" if self.returncode is None else _describe(self.returncode)
        return "<EmbeddedDaemon pid {} {} ({})>".format(self.pid, getattr(self, "url", "?"),
                                                        state)


def _fd_open(fd):
    try:
        os.fstat(fd)
        return True
    except OSError:
        return False
