"""The offline install: a fresh venv, pip with no package index, then the installed package
runs a session and the example against an embedded daemon.

Bookworm's setuptools (66) builds wheels through the `wheel` package, which `python3 -m venv`
does not put in a venv. Two ways that need no index, both tested:
- an isolated venv, with `wheel` from Debian's wheel directory (python3-wheel-whl);
- a venv with --system-site-packages, which sees Debian's python3-wheel: there the plain
  `pip install --no-build-isolation DIR` works as it is.
"""

import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
import unittest

import support

DEBIAN_WHEELS = "/usr/share/python-wheels"

SMOKE = textwrap.dedent("""\
    import json, os, sys
    import sindyrl
    assert os.path.realpath(sindyrl.__file__).startswith(os.path.realpath(sys.prefix)), \\
        sindyrl.__file__
    try:
        import numpy
        have = True
    except ImportError:
        have = False
    print("numpy", have)
    config = json.load(open(sys.argv[1]))
    data = json.load(open(sys.argv[2]))["transitions"]
    with sindyrl.Client() as client:
        pid = client.daemon.pid
        s = client.create_session(config)
        s.push_many([t["x"] for t in data], [t["u"] for t in data],
                    [t["x_next"] for t in data], [t["t"] for t in data])
        m = s.refit()
        assert type(m.coefficients).__name__ == ("ndarray" if have else "list")
        m.print()
        print("act", s.act([1, 0, 0]).source)
        s.delete()
    print("pid", pid)
    """)


class OfflineInstallTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="sindyrl-venv-")
        # Build from a copy: setuptools writes build/ and *.egg-info beside the sources.
        cls.src = os.path.join(cls.tmp, "python")
        shutil.copytree(support.PACKAGE_ROOT, cls.src,
                        ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
        shutil.copy(os.path.join(support.PACKAGE_ROOT, "examples", "pendulum_loop.py"),
                    os.path.join(cls.tmp, "pendulum_loop.py"))  # away from the sources
        with open(os.path.join(cls.tmp, "smoke.py"), "w") as f:
            f.write(SMOKE)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def env(self):
        env = dict(os.environ)
        env.pop("PYTHONPATH", None)
        env.update(PIP_NO_INDEX="1", PIP_NO_CACHE_DIR="1", PIP_DISABLE_PIP_VERSION_CHECK="1",
                   PIP_NO_INPUT="1", SINDYRLD=support.daemon_binary())
        return env

    def run_in(self, args, **kw):
        proc = subprocess.run(args, cwd=self.tmp, env=self.env(), stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, timeout=300, **kw)
        self.assertEqual(proc.returncode, 0, "{}\n{}".format(" ".join(args), proc.stdout))
        return proc.stdout

    def make_venv(self, name, *flags):
        venv = os.path.join(self.tmp, name)
        proc = subprocess.run([sys.executable, "-m", "venv", *flags, venv], cwd=self.tmp,
                              env=self.env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, timeout=120)
        if proc.returncode != 0 and ("ensurepip" in proc.stdout or "venv" in proc.stdout):
            self.skipTest("{} -m venv is unavailable on this machine (Debian: python3-venv): "
                          "{}".format(sys.executable, proc.stdout.strip().splitlines()[-1]))
        self.assertEqual(proc.returncode, 0, proc.stdout)
        return os.path.join(venv, "bin", "python")

    def check_installed(self, python, expect_numpy):
        out = self.run_in([python, os.path.join(self.tmp, "smoke.py"),
                           os.path.join(support.EXAMPLES, "pendulum_session.json"),
                           os.path.join(support.EXAMPLES, "pendulum_transitions.json")])
        self.assertIn("numpy {}".format(expect_numpy), out)
        self.assertIn("(thdot)' = -9.794 sin_th", out)
        self.assertIn("act planner", out)
        pid = int(out.split("pid ")[1].split()[0])
        self.assertFalse(support.running(pid))

    def test_isolated_venv_with_wheel_from_debian(self):
        python = self.make_venv("isolated")
        wheels = [n for n in os.listdir(DEBIAN_WHEELS)] if os.path.isdir(DEBIAN_WHEELS) else []
        self.assertTrue(any(n.startswith("wheel-") for n in wheels),
                        "no wheel-*.whl in {}: install python3-wheel-whl "
                        "(scripts/install-deps.sh does)".format(DEBIAN_WHEELS))
        self.run_in([python, "-m", "pip", "install", "--no-index", "--find-links",
                     DEBIAN_WHEELS, "wheel"])
        self.run_in([python, "-m", "pip", "install", "--no-build-isolation", "--no-index",
                     self.src])
        self.check_installed(python, expect_numpy=False)
        # The example from outside the sources: it can only import the installed package.
        out = self.run_in([python, os.path.join(self.tmp, "pendulum_loop.py"), "--seed", "0"])
        self.assertIn("success: yes, swung up", out)

    def test_venv_with_system_site_packages(self):
        python = self.make_venv("system", "--system-site-packages")
        self.run_in([python, "-m", "pip", "install", "--no-build-isolation", self.src])
        out = self.run_in([python, "-c", "import sindyrl, sys; print(sindyrl.__file__)"])
        self.assertTrue(out.strip().startswith(os.path.join(self.tmp, "system")), out)
        have_numpy = subprocess.run([python, "-c", "import numpy"], cwd=self.tmp,
                                    env=self.env(), stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL).returncode == 0
        self.check_installed(python, expect_numpy=have_numpy)


if __name__ == "__main__":
    unittest.main()
