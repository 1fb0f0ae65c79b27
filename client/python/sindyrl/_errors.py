"""The client's exceptions: what the daemon answered, and why it could not be reached."""


class SindyrlError(Exception):
    """Base of every error this package raises on purpose."""


class ApiError(SindyrlError):
    """The daemon answered with a status >= 400.

    ``status``, ``code`` and ``message`` are exactly what the daemon sent
    (``{"error": {"code", "message"}}``); ``method`` and ``path`` name the request.
    """

    def __init__(self, status, code, message, method="", path=""):
        self.status = status
        self.code = code
        self.message = message
        self.method = method
        self.path = path
        where = "{} {}: ".format(method, path) if method else ""
        super().__init__("{}{} ({} {})".format(where, message, status, code))


class ConnectionFailed(SindyrlError, ConnectionError):
    """The daemon at ``url`` could not be reached, or broke off; ``reason`` says why."""

    def __init__(self, url, reason, method="", path=""):
        self.url = url
        self.reason = reason
        self.method = method
        self.path = path
        what = "{} {}{}".format(method, url, path) if method else url
        super().__init__("{}: {}".format(what, reason))


class DaemonError(SindyrlError):
    """The embedded sindyrld could not be found, or did not start."""
