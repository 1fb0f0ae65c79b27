"""The embedded daemon's lifecycle (started, stopped on close, on context exit, on an
exception, when the client is dropped, when the program fails or is killed) and tokens."""

import gc
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
import unittest

import support

import sindyrl


class LifecycleTest(unittest.TestCase):
    def test_started_and_stopped_on_close(self):
        client = sindyrl.Client()
        pid = client.daemon.pid
        self.assertTrue(support.running(pid))
        self.assertTrue(client.url.startswith("http://127.0.0.1:"))
        self.assertEqual(client.url, client.daemon.url)
        self.assertEqual(client.health().status, "ok")
        client.close()
        self.assertFalse(support.running(pid))
        self.assertEqual(client.daemon.returncode, 0)  # SIGTERM: a clean exit
        client.close()  # idempotent
        with self.assertRaises(ValueError):
            client.health()

    def test_stopped_on_context_exit(self):
        with sindyrl.Client() as client:
            pid = client.daemon.pid
            self.assertTrue(support.running(pid))
        self.assertFalse(support.running(pid))

    def test_stopped_when_the_block_raises(self):
        with self.assertRaises(RuntimeError):
            with sindyrl.Client() as client:
                pid = client.daemon.pid
                raise RuntimeError("a failing controller")
        self.assertFalse(support.running(pid))

    def test_stopped_when_the_client_is_dropped(self):
        client = sindyrl.Client()
        pid = client.daemon.pid
        del client
        gc.collect()
        self.assertTrue(support.wait_gone(pid, 10))

    def test_outlives_the_thread_that_started_it(self):
        clients = []
        t = threading.Thread(target=lambda: clients.append(sindyrl.Client()))
        t.start()
        t.join()
        with clients[0] as client:
            time.sleep(0.2)
            self.assertEqual(client.health().status, "ok")
            pid = client.daemon.pid
        self.assertFalse(support.running(pid))

    def test_a_url_starts_nothing(self):
        with sindyrl.Client() as embedded:
            with sindyrl.Client(embedded.url) as remote:
                self.assertIsNone(remote.daemon)
                self.assertEqual(remote.health().status, "ok")
            self.assertTrue(support.running(embedded.daemon.pid))  # not remote's to stop
        with self.assertRaises(ValueError):
            sindyrl.Client("http://127.0.0.1:1", daemon_args=["--threads", "2"])

    def test_two_clients_two_daemons(self):
        with sindyrl.Client() as a, sindyrl.Client() as b:
            self.assertNotEqual(a.daemon.pid, b.daemon.pid)
            a.create_session(support.pendulum_config())
            self.assertEqual(len(a.sessions()), 1)
            self.assertEqual(b.sessions(), [])


class ProgramEndTest(unittest.TestCase):
    """A program that uses the client and ends badly leaves no sindyrld behind."""

    def run_program(self, body, expect_code=None, kill=False):
        # ready(pid) reports the daemon and waits until the test has seen it running.
        script = textwrap.dedent("""\
            import os, sys, time
            sys.path.insert(0, {root!r})
            import sindyrl
            def ready(pid):
                print("pid", pid, flush=True)
                sys.stdin.readline()
            """).format(root=support.PACKAGE_ROOT) + textwrap.dedent(body)
        proc = subprocess.Popen([sys.executable, "-c", script], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        pid_line = proc.stdout.readline()
        if not pid_line.startswith("pid "):
            proc.kill()
            self.fail("the program printed {!r}; stderr: {}".format(
                pid_line, proc.communicate(timeout=30)[1]))
        daemon_pid = int(pid_line.split()[1])
        self.addCleanup(self.kill_stray, daemon_pid)
        self.assertTrue(support.running(daemon_pid))
        if kill:
            proc.kill()
        else:
            proc.stdin.write("go\n")
            proc.stdin.flush()
        proc.wait(timeout=30)
        # A daemon that outlived the program would hold its pipes open: check it first.
        self.assertTrue(support.wait_gone(daemon_pid, 10),
                        "sindyrld {} outlived the program".format(daemon_pid))
        out, err = proc.communicate(timeout=30)
        if expect_code is not None:
            self.assertEqual(proc.returncode, expect_code, err)
        return out, err

    @staticmethod
    def kill_stray(pid):
        # Only if the test failed: the daemon the program started and left behind.
        if support.running(pid):
            os.kill(pid, signal.SIGKILL)

    def test_uncaught_exception_without_close(self):
        _, err = self.run_program("""
            client = sindyrl.Client()
            ready(client.daemon.pid)
            raise RuntimeError("boom")
            """, expect_code=1)
        self.assertIn("RuntimeError: boom", err)

    def test_a_failing_unittest(self):
        _, err = self.run_program("""
            import unittest
            class T(unittest.TestCase):
                def setUp(self):
                    self.client = sindyrl.Client()
                    ready(self.client.daemon.pid)
                def test_fails(self):
                    self.assertEqual(self.client.health().status, "not ok")
            unittest.main(argv=["t"])
            """, expect_code=1)
        self.assertIn("FAILED (failures=1)", err)

    def test_sys_exit_from_a_with_block(self):
        self.run_program("""
            with sindyrl.Client() as client:
                ready(client.daemon.pid)
                sys.exit(3)
            """, expect_code=3)

    def test_started_from_a_thread_and_left_unclosed(self):
        # No parent-death signal here (it would follow the thread): the exit hooks stop it.
        self.run_program("""
            import threading
            clients = []
            t = threading.Thread(target=lambda: clients.append(sindyrl.Client()))
            t.start()
            t.join()
            ready(clients[0].daemon.pid)
            raise RuntimeError("boom")
            """, expect_code=1)

    def test_killed_program(self):
        # No Python code runs on SIGKILL: the kernel's parent-death signal stops the daemon.
        self.run_program("""
            client = sindyrl.Client()
            ready(client.daemon.pid)
            time.sleep(60)
            """, kill=True)


class StartFailureTest(unittest.TestCase):
    def test_sindyrld_that_is_not_executable(self):
        with tempfile.NamedTemporaryFile() as f, support.environ(SINDYRLD=f.name):
            with self.assertRaises(sindyrl.DaemonError) as cm:
                sindyrl.Client()
        self.assertIn("$SINDYRLD is {!r}, which is not an executable file".format(f.name),
                      str(cm.exception))

    def test_binary_that_exits_at_once(self):
        false = shutil.which("false")
        with self.assertRaises(sindyrl.DaemonError) as cm:
            sindyrl.EmbeddedDaemon(binary=false)
        self.assertIn("({}) exited with status 1 before it wrote its port file".format(false),
                      str(cm.exception))

    def test_daemon_refusing_its_arguments(self):
        with self.assertRaises(sindyrl.DaemonError) as cm:
            sindyrl.Client(daemon_args=["--threads", "0"])
        self.assertIn("exited with status", str(cm.exception))

    def test_where_it_looks(self):
        binary = support.daemon_binary()
        with support.environ(SINDYRLD=None):
            labels = [label for label, _ in sindyrl._daemon.candidates()]
            self.assertEqual(labels, ["$SINDYRLD", "next to the package",
                                      "the source tree's build", "PATH"])
            build = sindyrl._daemon.candidates()[2][1]
            with support.environ(PATH=os.path.dirname(binary)):
                # This tree's build when it exists, else PATH (here: where $SINDYRLD was).
                expected = build if os.access(build, os.X_OK) else binary
                self.assertEqual(sindyrl.find_binary(), expected)
            if not os.access(build, os.X_OK):
                with support.environ(PATH=tempfile.gettempdir()):
                    with self.assertRaises(sindyrl.DaemonError) as cm:
                        sindyrl.find_binary()
                    self.assertIn("$SINDYRLD (unset)", str(cm.exception))
                    self.assertIn("set SINDYRLD to its path", str(cm.exception))


class TokenTest(unittest.TestCase):
    ALICE = "alice-token-0123456789abcdef"
    BOB = "bob-token-0123456789abcdef01"

    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="sindyrl-tokens-")
        cls.tokens = os.path.join(cls.dir, "tokens")
        with open(cls.tokens, "w") as f:
            f.write("{} alice\n{} bob\n".format(cls.ALICE, cls.BOB))
        os.chmod(cls.tokens, 0o600)
        cls.alice = sindyrl.Client(token=cls.ALICE, daemon_args=["--tokens", cls.tokens])

    @classmethod
    def tearDownClass(cls):
        cls.alice.close()
        shutil.rmtree(cls.dir, ignore_errors=True)

    def test_the_token_opens_the_daemon(self):
        s = self.alice.create_session(support.pendulum_config())
        self.addCleanup(s.delete)
        self.assertIn(s.id, [x.id for x in self.alice.sessions()])

    def test_401_without_a_token(self):
        with support.environ(SINDYRL_TOKEN=None):
            anonymous = sindyrl.Client(self.alice.url)
        self.assertEqual(anonymous.health().status, "ok")  # /healthz needs none
        with self.assertRaises(sindyrl.ApiError) as cm:
            anonymous.sessions()
        e = cm.exception
        self.assertEqual((e.status, e.code), (401, "unauthorized"))
        self.assertEqual(e.message,
                         "this daemon requires a bearer token: send Authorization: Bearer TOKEN")

    def test_401_with_a_wrong_token(self):
        wrong = sindyrl.Client(self.alice.url, token="not-a-configured-token-at-all")
        with self.assertRaises(sindyrl.ApiError) as cm:
            wrong.create_session(support.pendulum_config())
        self.assertEqual((cm.exception.status, cm.exception.code), (401, "unauthorized"))

    def test_token_from_the_environment(self):
        with support.environ(SINDYRL_TOKEN=self.BOB):
            bob = sindyrl.Client(self.alice.url)
        s = bob.create_session(support.pendulum_config(name="bob's"))
        self.addCleanup(s.delete)
        self.assertEqual([x.name for x in bob.sessions()], ["bob's"])

    def test_another_tenants_session_is_a_404(self):
        s = self.alice.create_session(support.pendulum_config())
        self.addCleanup(s.delete)
        bob = sindyrl.Client(self.alice.url, token=self.BOB)
        self.assertNotIn(s.id, [x.id for x in bob.sessions()])
        with self.assertRaises(sindyrl.ApiError) as cm:
            bob.session(s.id)
        self.assertEqual((cm.exception.status, cm.exception.code), (404, "not_found"))

    def test_embedded_daemon_with_tokens_starts_healthy_without_one(self):
        with support.environ(SINDYRL_TOKEN=None), \
                sindyrl.Client(daemon_args=["--tokens", self.tokens]) as c:
            self.assertEqual(c.health().status, "ok")
            with self.assertRaises(sindyrl.ApiError) as cm:
                c.version()
            self.assertEqual(cm.exception.status, 401)


if __name__ == "__main__":
    unittest.main()
