"""Client (one daemon) and Session (one controller's buffer, model and planner)."""

import os
import urllib.parse
import weakref

from . import _arrays
from ._daemon import EmbeddedDaemon
from ._errors import ApiError
from ._http import DEFAULT_TIMEOUT, Transport, encode
from ._model import Model, ModelHistory


class Reply(dict):
    """A JSON object as the daemon answered it, its fields also readable as attributes
    (``r.u`` is ``r["u"]``)."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError("the daemon's answer has no field {!r} (it has: {})".format(
                name, ", ".join(self))) from None

    def __dir__(self):
        return list(super().__dir__()) + list(self)


def _reply(doc):
    return Reply(doc) if isinstance(doc, dict) else doc


def _flags(body, **flags):
    # Optional booleans are sent only when set, so the body stays what the contract shows.
    for name, value in flags.items():
        if value:
            body[name] = True
    return body


def _time(value, name):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(_arrays.plain(value), (int, float)):
        raise TypeError("{} must be a number (seconds), not {}".format(
            name, type(value).__name__))
    return _arrays.plain(value)


# {"transitions":[ ... ]}: the bytes around the transitions.
_FRAME_BYTES = len(b'{"transitions":[]}')


def _piece(parts, start, limit):
    """(end, bytes) of the longest run parts[start:end] whose body fits in limit (at least
    one part)."""
    size = _FRAME_BYTES + len(parts[start])
    end = start + 1
    while end < len(parts) and size + 1 + len(parts[end]) <= limit:
        size += 1 + len(parts[end])
        end += 1
    return end, size


def _transition(x, u, x_next, t, name):
    tr = {"x": _arrays.vector(x, name + ".x"), "u": _arrays.vector(u, name + ".u"),
          "x_next": _arrays.vector(x_next, name + ".x_next")}
    t = _time(t, name + ".t")
    if t is not None:
        tr["t"] = t
    return tr


def _point(x, u, t):
    # The body of linearize and lqr: a state, an action, and t when given.
    body = {"x": _arrays.vector(x, "x"), "u": _arrays.vector(u, "u")}
    t = _time(t, "t")
    if t is not None:
        body["t"] = t
    return body


def _matrices(doc, names):
    """doc as a Reply, the fields ``names`` as matrices (float ndarrays with NumPy)."""
    r = Reply(doc)
    for name in names:
        if name in r:
            r[name] = _arrays.matrix(r[name])
    return r


_LINEARIZATION = ("A", "B", "A_d", "B_d")


class Client:
    """A connection to one sindyrld.

    ``Client(url)`` talks to a running daemon (``http://HOST:PORT``). ``Client()`` starts a
    daemon of its own on a free loopback port (the binary: ``$SINDYRLD``, a ``sindyrld``
    next to this package, the source tree's ``build/server/sindyrld``, or ``PATH``), with
    ``daemon_args`` added to its command line, and stops it on ``close()`` or at the end of
    a ``with`` block. ``token`` (default ``$SINDYRL_TOKEN``) is sent as the bearer token.
    ``timeout`` bounds each request, in seconds. Requests go over one keep-alive connection,
    one at a time: a client may be shared between threads. ``max_body_bytes`` (default 16
    MiB, the daemon's default ``--max-body-bytes``) is the largest body ``push_many`` sends
    in one request; a 413 lowers it.
    """

    max_body_bytes = 16 << 20

    def __init__(self, url=None, token=None, timeout=DEFAULT_TIMEOUT, daemon_args=()):
        if token is None:
            token = os.environ.get("SINDYRL_TOKEN") or None
        self.daemon = None
        self._closed = False
        if url is None:
            self.daemon = EmbeddedDaemon(args=daemon_args)
            url = self.daemon.url
            # Stops the daemon if the client is dropped without close(); harmless after it.
            self._finalizer = weakref.finalize(self, self.daemon.stop)
        elif daemon_args:
            raise ValueError("daemon_args apply to the embedded daemon only (url=None)")
        try:
            self._http = Transport(url, token, timeout)
        except BaseException:
            if self.daemon is not None:
                self.daemon.stop()
            raise
        self.url = self._http.url

    # ---- lifecycle ----

    def close(self):
        """Close the connection and stop the embedded daemon, if any. Idempotent."""
        self._closed = True
        self._http.close()
        if self.daemon is not None:
            self.daemon.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __repr__(self):
        return "<sindyrl.Client {}{}>".format(self.url, " (embedded)" if self.daemon else "")

    def _request(self, method, path, body=None, query=None, text=False):
        if self._closed:
            raise ValueError("this client is closed")
        return self._http.request(method, path, body, query, text)

    # ---- daemon ----

    def health(self):
        """GET /healthz: ``{"status": "ok"}``."""
        return _reply(self._request("GET", "/healthz"))

    def version(self):
        """GET /v1/version: ``{"name", "version", "api"}``."""
        return _reply(self._request("GET", "/v1/version"))

    # ---- sessions ----

    def create_session(self, config):
        """POST /v1/sessions with ``config`` (a dict: state_names, action_names, dt,
        action_bounds, cost, ...); the new Session."""
        if not isinstance(config, dict):
            raise TypeError("config must be a dict (the session's JSON object), not {}".format(
                type(config).__name__))
        doc = self._request("POST", "/v1/sessions", _arrays.plain(config))
        return Session(self, doc)

    def sessions(self):
        """GET /v1/sessions: this tenant's session summaries (id, name, kind, agent,
        buffer_size, model_version, created_at), in creation order."""
        doc = self._request("GET", "/v1/sessions")
        return [Reply(s) for s in doc["sessions"]]

    def session(self, session_id):
        """Attach to an existing session by id (ApiError 404 when there is none)."""
        return Session(self, self._request("GET", Session.path_of(session_id)))


class Session:
    """One session of the daemon. ``config`` is the session object as the daemon answered
    on creation or attach (every default filled in); ``id``, ``name``, ``state_names``,
    ``action_names`` and ``dt`` come from it; ``info()`` fetches it anew."""

    def __init__(self, client, doc):
        self.client = client
        self.id = doc["id"]
        self.name = doc.get("name", "")
        self.state_names = doc.get("state_names")
        self.action_names = doc.get("action_names")
        self.dt = doc.get("dt")
        self.config = Reply(doc)
        self._path = Session.path_of(self.id)

    @staticmethod
    def path_of(session_id):
        if not isinstance(session_id, str) or not session_id:
            raise TypeError("a session id is a non-empty string, not {!r}".format(session_id))
        return "/v1/sessions/" + urllib.parse.quote(session_id, safe="")

    def _request(self, method, suffix="", body=None, query=None, text=False):
        return self.client._request(method, self._path + suffix, body, query, text)

    def __repr__(self):
        return "<sindyrl.Session {} {!r}>".format(self.id, self.name)

    def info(self):
        """GET /v1/sessions/{id}: the configuration with defaults filled in, buffer_size,
        model_version, created_at."""
        return Reply(self._request("GET"))

    def delete(self):
        """DELETE /v1/sessions/{id}."""
        self._request("DELETE")

    def push(self, x, u, x_next, t=None):
        """Store one transition (t: the time of x; default the previous t + dt). Returns
        ``{"accepted", "buffer_size", "model_version", "refit"}``."""
        return Reply(self._request(
            "POST", "/transitions",
            {"transitions": [_transition(x, u, x_next, t, "transition")]}))

    def push_many(self, x, u, x_next, t=None):
        """Store a batch: ``x``, ``u``, ``x_next`` are sequences of rows (or 2-D arrays) of
        equal length, ``t`` a sequence of times or None. A batch whose JSON is over
        ``client.max_body_bytes`` is sent as several requests in order, each under it, and
        each stored whole or not at all: when one fails, the ones before it stay stored. A
        413 from the daemon (its ``--max-body-bytes`` is lower) halves the limit, and the
        refused part is sent again in halves; one transition over it is an ApiError 413.
        Returns ``{"accepted", "buffer_size", "model_version", "refit"}`` for the whole
        batch (``refit``: any request refit)."""
        xs = _arrays.rows(x, "x")
        us = _arrays.rows(u, "u")
        nexts = _arrays.rows(x_next, "x_next")
        ts = None if t is None else _arrays.vector(t, "t")
        lengths = {"x": len(xs), "u": len(us), "x_next": len(nexts)}
        if ts is not None:
            lengths["t"] = len(ts)
        if len(set(lengths.values())) != 1:
            raise ValueError("push_many needs as many rows in each of {}: got {}".format(
                ", ".join(lengths), ", ".join("{} {}".format(k, v) for k, v in lengths.items())))
        parts = []
        for i in range(len(xs)):
            tr = {"x": xs[i], "u": us[i], "x_next": nexts[i]}
            if ts is not None:
                tr["t"] = ts[i]
            parts.append(encode(tr, "transitions[{}]".format(i)))
        if not parts:  # the daemon names what is wrong with an empty batch
            return Reply(self._request("POST", "/transitions", {"transitions": []}))
        total = None
        start = 0
        while start < len(parts):
            end, size = _piece(parts, start, self.client.max_body_bytes)
            body = b'{"transitions":[' + b",".join(parts[start:end]) + b"]}"
            try:
                r = self._request("POST", "/transitions", body)
            except ApiError as e:
                # Refused before it was read, so nothing of it was stored: send it in halves.
                if e.status != 413 or end - start == 1:
                    raise
                self.client.max_body_bytes = max(1, size // 2)
                continue
            if total is None:
                total = Reply(r)
            else:
                total["accepted"] += r["accepted"]
                total["refit"] = total["refit"] or r["refit"]
                total["buffer_size"] = r["buffer_size"]
                total["model_version"] = r["model_version"]
            start = end
        return total

    def transitions(self, start=None, limit=None):
        """GET .../transitions: the stored transitions from position ``start`` (0: the oldest
        still held), at most ``limit`` (daemon default 1000); ``{"transitions", "start",
        "buffer_size", "total_pushed"}``."""
        query = {}
        if start is not None:
            query["start"] = start
        if limit is not None:
            query["limit"] = limit
        return Reply(self._request("GET", "/transitions", query=query))

    def refit(self, window=None):
        """Fit now, on the most recent ``window`` transitions (None: the session's
        refit.window; 0: the whole buffer). The new Model."""
        body = {} if window is None else {"window": window}
        return Model(self._request("POST", "/refit", body)["model"])

    def model(self, members=False):
        """The current Model (ApiError 409 not_ready before the first fit). ``members``
        asks an ensemble for every member's coefficients."""
        query = {"members": "true"} if members else None
        return Model(self._request("GET", "/model", query=query))

    def policy(self, weights=False):
        """GET .../policy of an agent.kind dyna session: its newest trained policy as the daemon
        answers it (``policy_version``, ``model_version``, ``trainer``, ``architecture``,
        ``training`` with its ``history``, ``sparse``: the distilled policy or None), a Reply.
        ``weights`` adds ``weights``: the network's layers (``w`` inputs x outputs, ``b``),
        ``log_std``, the observation filter and PPO's value network. ApiError 409 not_ready
        before the first trained policy, 400 for a session of another agent.kind."""
        query = {"weights": "true"} if weights else None
        return _reply(self._request("GET", "/policy", query=query))

    def history(self):
        """The earlier models, oldest first, the last being the current one (a list of
        Model with ``limit``, the session's history_limit)."""
        doc = self._request("GET", "/model/history")
        return ModelHistory([Model(m) for m in doc["models"]], doc.get("limit"))

    def model_code(self, lang):
        """GET .../model/code: the current model as source text (a str), ``lang`` "c" (C99
        ``f`` and ``jacobian``), "python" (NumPy ``f(x, u, t=0.0)`` and ``jacobian``,
        vectorised over rows) or "latex" (an aligned block); the model version is in its
        leading comment. ApiError 400 for another lang or a model without equations (nn, dqn),
        409 before the first fit."""
        if not isinstance(lang, str):
            raise TypeError("lang must be a str (c, python or latex), not {}".format(
                type(lang).__name__))
        return self._request("GET", "/model/code", query={"lang": lang}, text=True)

    def linearize(self, x, u, t=None, members=False):
        """The current model's exact derivatives at state ``x``, action ``u``, time ``t``:
        ``{"model_version", "A", "B", "A_d", "B_d"}``, A = df/dx and B = df/du of the model,
        A_d and B_d of one planner step (the session's integrator and dt, angle pairs put back
        on the unit circle). Rows are outputs, columns inputs; float ndarrays with NumPy,
        nested lists without. ``members`` adds ``"members"``, each ensemble member's four
        matrices (ApiError 400 without model.ensemble). ApiError 409 before the first fit,
        422 no_solution where the model's derivatives overflow."""
        body = _flags(_point(x, u, t), members=members)
        r = _matrices(self._request("POST", "/linearize", body), _LINEARIZATION)
        if r.get("members") is not None:
            r["members"] = [_matrices(m, _LINEARIZATION) for m in r["members"]]
        return r

    def lqr(self, x, u, t=None, Q=None, R=None):
        """The infinite-horizon discrete LQR of the planner step linearized at (x, u, t):
        ``{"model_version", "K", "P", "Q", "R", "closed_loop_eigenvalues",
        "spectral_radius"}``, the control law u_k = u - K (x_k - x). ``Q`` (nx x nx) and
        ``R`` (nu x nu) default to the Gauss-Newton Hessian of the session's stage cost at
        (x, u). Matrices are float ndarrays with NumPy, nested lists without; the
        eigenvalues are rows [re, im]. ApiError 422 no_solution when there is no
        stabilizing solution (the message says why), 400 for a Q or R of the wrong shape,
        not symmetric, not positive (semi)definite, or a default R that is not positive
        definite."""
        body = _point(x, u, t)
        if Q is not None:
            body["Q"] = _arrays.rows(Q, "Q")
        if R is not None:
            body["R"] = _arrays.rows(R, "R")
        return _matrices(self._request("POST", "/lqr", body),
                         ("K", "P", "Q", "R", "closed_loop_eigenvalues"))

    def act(self, x, t=None, return_plan=False, explore=False, greedy=False):
        """The next action for state ``x`` at time ``t``: ``{"u", "source", "model_version",
        "expected_cost"}``; with return_plan also ``"plan"`` (horizon actions), and for
        planner.kind ilqr ``"states"`` (the nominal states, horizon + 1) and ``"gains"``
        (one nu x nx matrix K_t per step: u_t = plan[t] + K_t (x - states[t])), as the
        daemon sent them (lists)."""
        body = {"x": _arrays.vector(x, "x")}
        t = _time(t, "t")
        if t is not None:
            body["t"] = t
        _flags(body, return_plan=return_plan, explore=explore, greedy=greedy)
        return Reply(self._request("POST", "/act", body))

    def predict(self, x, u, t=None):
        """Roll the current model forward from ``x`` under the actions ``u`` (a sequence of
        action rows): len(u) + 1 states, the first being x. A float ndarray with NumPy (a
        null, non-finite state is nan), nested lists without."""
        body = {"x": _arrays.vector(x, "x"), "u": _arrays.rows(u, "u")}
        t = _time(t, "t")
        if t is not None:
            body["t"] = t
        return _arrays.matrix(self._request("POST", "/predict", body)["states"])

    def step(self, x, u, x_next, t=None, t_next=None, return_plan=False, explore=False,
             greedy=False):
        """Store the transition (x, u, x_next) of time ``t`` and get the next action at
        x_next, time ``t_next`` (default t + dt), in one round trip: the push's fields and
        the action's (``u``, ``source``, ``expected_cost``, with return_plan ``plan`` and
        for ilqr ``states`` and ``gains``, as ``act``)."""
        body = {"transition": _transition(x, u, x_next, t, "transition")}
        t_next = _time(t_next, "t_next")
        if t_next is not None:
            body["t"] = t_next
        _flags(body, return_plan=return_plan, explore=explore, greedy=greedy)
        return Reply(self._request("POST", "/step", body))
