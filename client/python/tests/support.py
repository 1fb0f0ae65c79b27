"""Shared pieces of the client's tests: the repository's pendulum example data, and process
checks. The tests talk to the real sindyrld ($SINDYRLD, else wherever the package finds it)."""

import contextlib
import copy
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE_ROOT = os.path.dirname(HERE)  # client/python
REPO = os.path.dirname(os.path.dirname(PACKAGE_ROOT))
EXAMPLES = os.path.join(REPO, "api", "examples")

if PACKAGE_ROOT not in sys.path:
    sys.path.insert(0, PACKAGE_ROOT)

import sindyrl  # noqa: E402


def daemon_binary():
    return os.environ.get("SINDYRLD") or sindyrl.find_binary()


def pendulum_config(**overrides):
    """The contract's pendulum session (api/examples/pendulum_session.json)."""
    with open(os.path.join(EXAMPLES, "pendulum_session.json")) as f:
        config = json.load(f)
    config = copy.deepcopy(config)
    config.update(overrides)
    return config


def pendulum_transitions():
    """300 noise-free pendulum transitions (api/examples/pendulum_transitions.json)."""
    with open(os.path.join(EXAMPLES, "pendulum_transitions.json")) as f:
        return json.load(f)["transitions"]


def columns(transitions):
    """(x rows, u rows, x_next rows, t list) of a list of transition objects."""
    return ([t["x"] for t in transitions], [t["u"] for t in transitions],
            [t["x_next"] for t in transitions], [t["t"] for t in transitions])


def running(pid):
    """Whether pid is a live process (a zombie is not: it has exited)."""
    try:
        with open("/proc/{}/stat".format(pid)) as f:
            stat = f.read()
    except OSError:
        return False
    state = stat[stat.rindex(")") + 2:].split(" ", 1)[0]
    return state not in ("Z", "X")


def wait_gone(pid, timeout=10.0):
    """True once pid is no longer running (within timeout seconds)."""
    deadline = time.monotonic() + timeout
    while running(pid):
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.02)
    return True


def expect_numpy():
    """What the runner promised: "present", "absent", or None (not run by run.py)."""
    return os.environ.get("SINDYRL_TEST_NUMPY")


@contextlib.contextmanager
def environ(**changes):
    """os.environ with changes (None: unset) for the block, restored after."""
    saved = {k: os.environ.get(k) for k in changes}
    try:
        for k, v in changes.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
