"""One keep-alive HTTP/1.1 connection to sindyrld, JSON in and out (http.client only)."""

import http.client
import json
import math
import select
import socket
import threading
import urllib.parse

from ._errors import ApiError, ConnectionFailed, SindyrlError

# A refit or a large plan may take a while; a stuck daemon should still surface.
DEFAULT_TIMEOUT = 120.0
CONNECT_TIMEOUT = 5.0


def parse_url(url):
    """(host, port, base path) of an http:// URL; ValueError naming what is wrong."""
    if not isinstance(url, str):
        raise TypeError("url must be a string such as 'http://127.0.0.1:8080', not {}".format(
            type(url).__name__))
    parts = urllib.parse.urlsplit(url)
    if parts.scheme != "http":
        raise ValueError(
            "url must start with http:// (the daemon speaks plain HTTP; put TLS in a proxy "
            "in front of it), got {!r}".format(url))
    if not parts.hostname:
        raise ValueError("url {!r} has no host".format(url))
    if parts.query or parts.fragment:
        raise ValueError("url {!r} must not carry a query or a fragment".format(url))
    try:
        port = parts.port or 80
    except ValueError:
        raise ValueError("url {!r} has an invalid port".format(url)) from None
    return parts.hostname, port, parts.path.rstrip("/")


def _first_non_finite(value, path):
    """The JSON path of the first NaN or infinity in value, or None."""
    if isinstance(value, float):
        return None if math.isfinite(value) else path
    if isinstance(value, dict):
        for k, v in value.items():
            found = _first_non_finite(v, "{}.{}".format(path, k) if path else str(k))
            if found:
                return found
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            found = _first_non_finite(v, "{}[{}]".format(path, i))
            if found:
                return found
    return None


def encode(body, path=""):
    """JSON bytes of body; ValueError naming the field (under ``path``) when a number is not
    finite."""
    try:
        return json.dumps(body, allow_nan=False, separators=(",", ":")).encode("utf-8")
    except ValueError:
        where = _first_non_finite(body, path) or path or "the body"
        raise ValueError(
            "{} is not a finite number; the daemon accepts finite numbers only".format(
                where)) from None


class _Connection(http.client.HTTPConnection):
    """HTTPConnection with TCP_NODELAY: without it each small request waits ~40 ms on
    Nagle's algorithm and the daemon's delayed ACK."""

    def connect(self):
        super().connect()
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)


def _dropped(conn):
    """Whether the peer closed an idle keep-alive connection (readable while idle: EOF)."""
    sock = conn.sock
    if sock is None:
        return False
    try:
        readable, _, _ = select.select([sock], [], [], 0)
    except (OSError, ValueError):
        return True
    return bool(readable)


class Transport:
    """Requests to one daemon over one keep-alive connection, serialised by a lock."""

    def __init__(self, url, token=None, timeout=DEFAULT_TIMEOUT):
        self.host, self.port, self.base = parse_url(url)
        self.url = url.rstrip("/")
        self.timeout = timeout
        self._token = token or None
        self._conn = None
        self._lock = threading.Lock()

    def close(self):
        with self._lock:
            if self._conn is not None:
                self._conn.close()
                self._conn = None

    def request(self, method, path, body=None, query=None, text=False):
        """The decoded JSON answer (None for an empty body; ``body`` may be JSON bytes
        already), or with ``text`` the answer's body as a str (a text/plain route). Raises
        ApiError for a status >= 400 and ConnectionFailed when the daemon cannot be
        reached."""
        target = self.base + path
        if query:
            target += "?" + urllib.parse.urlencode(query)
        if body is None or isinstance(body, bytes):
            data = body
        else:
            data = encode(body)
        # Errors are JSON on every route, so a text route accepts both.
        headers = {"Accept": "text/plain, application/json" if text else "application/json"}
        if data is not None:
            headers["Content-Type"] = "application/json"
        if self._token:
            headers["Authorization"] = "Bearer " + self._token
        with self._lock:
            status, raw = self._exchange(method, target, data, headers, path)
        if text and status < 400:
            try:
                return raw.decode("utf-8")
            except UnicodeDecodeError:
                raise SindyrlError("{} {}: status {} with a body that is not UTF-8".format(
                    method, path, status)) from None
        return self._decode(method, path, status, raw)

    def _exchange(self, method, target, data, headers, path):
        # The daemon closes idle keep-alive connections (after --keep-alive-timeout, sooner
        # under load). A closed one is seen before reuse; one closed in the instant between
        # that check and the send fails before the daemon read anything, so it is retried
        # once on a new connection. A new connection's failure is never retried.
        for attempt in (0, 1):
            reused = self._conn is not None
            if reused and _dropped(self._conn):
                self._conn.close()
                self._conn = None
                reused = False
            if self._conn is None:
                self._conn = _Connection(self.host, self.port, timeout=CONNECT_TIMEOUT)
            conn = self._conn
            try:
                if conn.sock is None:
                    conn.connect()
                conn.sock.settimeout(self.timeout)
                response = self._send(conn, method, target, data, headers)
                raw = response.read()
                if response.will_close:
                    conn.close()
                    self._conn = None
                return response.status, raw
            except (http.client.RemoteDisconnected, BrokenPipeError, ConnectionResetError) as e:
                conn.close()
                self._conn = None
                if reused and attempt == 0:
                    continue
                raise self._failed(e, method, path) from None
            except (OSError, http.client.HTTPException) as e:
                conn.close()
                self._conn = None
                raise self._failed(e, method, path) from None
        raise AssertionError("unreachable")

    @staticmethod
    def _send(conn, method, target, data, headers):
        # The daemon answers a body it refuses (413 over --max-body-bytes, 401) before reading
        # it, and closes once it has drained what it will: a send still going then fails with
        # EPIPE or ECONNRESET while the answer waits in the socket. Read it; only without one
        # is the failed send what happened.
        try:
            conn.request(method, target, body=data, headers=headers)
        except (BrokenPipeError, ConnectionResetError) as sent:
            try:
                return conn.getresponse()
            except (OSError, http.client.HTTPException):
                raise sent from None
        return conn.getresponse()

    def _failed(self, error, method, path):
        if isinstance(error, ConnectionRefusedError):
            reason = "connection refused (is sindyrld running and listening on this port?)"
        elif isinstance(error, socket.timeout):
            reason = "no answer within {:g} s".format(self.timeout)
        elif isinstance(error, socket.gaierror):
            reason = "cannot resolve host {!r}: {}".format(self.host, error.strerror or error)
        elif isinstance(error, http.client.RemoteDisconnected):
            reason = "the daemon closed the connection without answering"
        elif isinstance(error, (BrokenPipeError, ConnectionResetError)):
            reason = "the connection was reset ({})".format(error.strerror or error)
        elif isinstance(error, OSError):
            reason = error.strerror or str(error) or type(error).__name__
        else:
            reason = "invalid HTTP answer ({}: {})".format(type(error).__name__, error)
        return ConnectionFailed(self.url, reason, method, path)

    @staticmethod
    def _decode(method, path, status, raw):
        doc = None
        if raw:
            try:
                doc = json.loads(raw.decode("utf-8"))
            except (UnicodeDecodeError, ValueError):
                doc = _NOT_JSON
        if status >= 400:
            err = doc.get("error") if isinstance(doc, dict) else None
            if (isinstance(err, dict) and isinstance(err.get("code"), str) and
                    isinstance(err.get("message"), str)):
                raise ApiError(status, err["code"], err["message"], method, path)
            # Not the daemon's error shape: a proxy in front of it, most likely.
            snippet = raw[:200].decode("utf-8", "replace").strip()
            raise ApiError(status, None,
                           "status {} without the daemon's error body{}".format(
                               status, ": " + snippet if snippet else ""), method, path)
        if doc is _NOT_JSON:
            raise SindyrlError("{} {}: status {} with a body that is not JSON".format(
                method, path, status))
        return doc


_NOT_JSON = object()
