"""Every error path: the daemon's answers as ApiError, exactly as sent, and connection
failures that name the URL and the reason."""

import http.server
import socket
import threading
import time
import unittest

import support

import sindyrl


class ApiErrorTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.client = sindyrl.Client()

    @classmethod
    def tearDownClass(cls):
        cls.client.close()

    def session(self):
        s = self.client.create_session(support.pendulum_config())
        self.addCleanup(s.delete)
        return s

    def assertApiError(self, cm, status, code, message):
        e = cm.exception
        self.assertIsInstance(e, sindyrl.ApiError)
        self.assertEqual((e.status, e.code, e.message), (status, code, message))
        self.assertIn(message, str(e))
        self.assertIn("({} {})".format(status, code), str(e))

    def test_400_names_the_field(self):
        s = self.session()
        tr = support.pendulum_transitions()[:3]
        x, u, x_next, t = support.columns(tr)
        x[1] = x[1][:2]
        with self.assertRaises(sindyrl.ApiError) as cm:
            s.push_many(x, u, x_next, t)
        self.assertApiError(cm, 400, "invalid_argument",
                            "transitions[1].x has 2 values; this session's state has 3")
        self.assertEqual(cm.exception.method, "POST")
        self.assertEqual(cm.exception.path, "/v1/sessions/{}/transitions".format(s.id))
        self.assertEqual(s.info().buffer_size, 0)  # the batch was refused whole

        with self.assertRaises(sindyrl.ApiError) as cm:
            s.act([1.0, 0.0])
        self.assertApiError(cm, 400, "invalid_argument", "x has 2 values; this session's "
                            "state has 3")

    def test_400_unknown_field_on_create(self):
        config = support.pendulum_config()
        config["model"]["optimizer"]["treshold"] = 0.1
        with self.assertRaises(sindyrl.ApiError) as cm:
            self.client.create_session(config)
        self.assertApiError(cm, 400, "invalid_argument",
                            "model.optimizer.treshold is not a known field")

    def test_400_query_parameter(self):
        s = self.session()
        with self.assertRaises(sindyrl.ApiError) as cm:
            s.transitions(limit=0)
        self.assertEqual((cm.exception.status, cm.exception.code), (400, "invalid_argument"))
        self.assertIn("limit", cm.exception.message)

    def test_non_finite_numbers_never_leave_the_client(self):
        s = self.session()
        with self.assertRaises(ValueError) as cm:
            s.push([1.0, 0.0, float("nan")], [0.0], [1.0, 0.0, 0.0])
        self.assertIn("transitions[0].x[2] is not a finite number", str(cm.exception))
        with self.assertRaises(TypeError):
            s.act([1.0, 0.0, 0.0], t="soon")

    def test_404(self):
        with self.assertRaises(sindyrl.ApiError) as cm:
            self.client.session("0123456789abcdef")
        self.assertApiError(cm, 404, "not_found", "no session '0123456789abcdef'")
        s = self.client.create_session(support.pendulum_config())
        s.delete()
        for call in (s.info, s.model, s.history, s.delete, lambda: s.act([1, 0, 0])):
            with self.assertRaises(sindyrl.ApiError) as cm:
                call()
            self.assertApiError(cm, 404, "not_found", "no session '{}'".format(s.id))

    def test_409_not_ready(self):
        s = self.session()
        with self.assertRaises(sindyrl.ApiError) as cm:
            s.model()
        self.assertApiError(cm, 409, "not_ready", "this session has no fitted model yet; "
                            "push transitions and refit first")
        with self.assertRaises(sindyrl.ApiError) as cm:
            s.predict([1.0, 0.0, 0.0], [[0.0]])
        self.assertEqual((cm.exception.status, cm.exception.code), (409, "not_ready"))
        x, u, x_next, t = support.columns(support.pendulum_transitions()[:5])
        s.push_many(x, u, x_next, t)
        with self.assertRaises(sindyrl.ApiError) as cm:
            s.refit()
        self.assertApiError(cm, 409, "not_ready", "the fit window holds 5 transitions; this "
                            "session's model needs at least 14 (one per library feature)")

    def test_413_over_the_body_limit(self):
        # One transition of 40 states is over the daemon's smallest limit: push_many cannot
        # split it further.
        names = ["s{}".format(i) for i in range(40)]
        with sindyrl.Client(daemon_args=["--max-body-bytes", "1024"]) as small:
            s = small.create_session({
                "state_names": names, "action_names": ["u"], "dt": 0.1,
                "action_bounds": {"low": [-1], "high": [1]},
                "model": {"library": {"polynomial_degree": 1}},
                "cost": {"terms": [{"state": "s0"}]}})
            row = [0.123456789012345] * 40
            with self.assertRaises(sindyrl.ApiError) as cm:
                s.push_many([row], [[0.5]], [row])
            self.assertEqual((cm.exception.status, cm.exception.code),
                             (413, "payload_too_large"))
            self.assertIn("1024 (--max-body-bytes)", cm.exception.message)
            # The connection still works, and nothing was stored.
            self.assertEqual(s.info().buffer_size, 0)

    def test_413_is_read_when_the_daemon_closes_while_the_body_is_sent(self):
        # The daemon answers 413 before reading the body, drains at most max(4 MiB, 4 x the
        # limit) of it and closes: the rest of a 32 MiB body meets a reset (a broken pipe),
        # and the answer waiting in the socket is what the client reports.
        with sindyrl.Client(daemon_args=["--max-body-bytes", "65536"]) as small:
            s = small.create_session(support.pendulum_config())
            for _ in range(2):
                with self.assertRaises(sindyrl.ApiError) as cm:
                    small._request("POST", s._path + "/transitions",
                                   {"transitions": [], "pad": " " * (32 << 20)})
                self.assertEqual((cm.exception.status, cm.exception.code),
                                 (413, "payload_too_large"))
            self.assertEqual(s.info().buffer_size, 0)


class _Silent(threading.Thread):
    """A TCP peer for the transport's failures: 'silent' accepts and never answers,
    'hangup' accepts and closes at once."""

    def __init__(self, mode):
        super().__init__(daemon=True)
        self.mode = mode
        self.listener = socket.socket()
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(4)
        self.port = self.listener.getsockname()[1]
        self.held = []
        self.start()

    def run(self):
        while True:
            try:
                conn, _ = self.listener.accept()
            except OSError:
                return
            if self.mode == "hangup":
                conn.recv(65536)
                conn.close()
            else:
                self.held.append(conn)

    def close(self):
        self.listener.close()
        for c in self.held:
            c.close()


class ConnectionFailureTest(unittest.TestCase):
    def test_refused(self):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()  # nothing listens there now
        url = "http://127.0.0.1:{}".format(port)
        client = sindyrl.Client(url)
        with self.assertRaises(sindyrl.ConnectionFailed) as cm:
            client.health()
        e = cm.exception
        self.assertIsInstance(e, ConnectionError)
        self.assertEqual(e.url, url)
        self.assertIn("connection refused", e.reason)
        self.assertEqual(str(e), "GET {}/healthz: {}".format(url, e.reason))

    def test_unresolvable_host(self):
        client = sindyrl.Client("http://no-such-host.invalid:8080")
        with self.assertRaises(sindyrl.ConnectionFailed) as cm:
            client.version()
        self.assertIn("cannot resolve host 'no-such-host.invalid'", cm.exception.reason)

    def test_no_answer_within_the_timeout(self):
        peer = _Silent("silent")
        self.addCleanup(peer.close)
        client = sindyrl.Client("http://127.0.0.1:{}".format(peer.port), timeout=0.3)
        with self.assertRaises(sindyrl.ConnectionFailed) as cm:
            client.health()
        self.assertEqual(cm.exception.reason, "no answer within 0.3 s")

    def test_closed_without_an_answer(self):
        peer = _Silent("hangup")
        self.addCleanup(peer.close)
        client = sindyrl.Client("http://127.0.0.1:{}".format(peer.port))
        with self.assertRaises(sindyrl.ConnectionFailed) as cm:
            client.health()
        self.assertIn("closed the connection", cm.exception.reason)

    def test_an_error_that_is_not_the_daemons(self):
        # What a proxy in front of the daemon may answer: a status without the error body.
        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self):
                body = b"<html>502 Bad Gateway</html>"
                self.send_response(502)
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):
                pass

        server = http.server.HTTPServer(("127.0.0.1", 0), Handler)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        self.addCleanup(server.server_close)
        self.addCleanup(server.shutdown)
        client = sindyrl.Client("http://127.0.0.1:{}".format(server.server_port))
        with self.assertRaises(sindyrl.ApiError) as cm:
            client.sessions()
        self.assertEqual((cm.exception.status, cm.exception.code), (502, None))
        self.assertIn("<html>502 Bad Gateway</html>", cm.exception.message)

    def test_an_idle_connection_closed_by_the_daemon_is_replaced(self):
        with sindyrl.Client(daemon_args=["--keep-alive-timeout", "1"]) as client:
            self.assertEqual(client.health().status, "ok")
            time.sleep(1.5)  # the daemon closes the idle keep-alive connection
            self.assertEqual(client.health().status, "ok")
            s = client.create_session(support.pendulum_config())
            time.sleep(1.5)
            self.assertEqual(s.push([1, 0, 0], [0], [1, 0, 0]).buffer_size, 1)

    def test_a_daemon_killed_under_the_client(self):
        client = sindyrl.Client()
        self.addCleanup(client.close)
        client.health()
        client.daemon._process.kill()
        client.daemon._process.wait()
        with self.assertRaises(sindyrl.ConnectionFailed) as cm:
            client.sessions()
        self.assertEqual(cm.exception.url, client.url)
        self.assertIn(client.url, str(cm.exception))


if __name__ == "__main__":
    unittest.main()
