"""examples/pendulum_loop.py: its simulator is the benchmark's pendulum, and it swings up."""

import importlib.util
import math
import os
import random
import subprocess
import sys
import unittest

import support

EXAMPLE = os.path.join(support.PACKAGE_ROOT, "examples", "pendulum_loop.py")
REFERENCE = os.path.join(support.REPO, "tests", "reference")


def load(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class PendulumEnvTest(unittest.TestCase):
    def setUp(self):
        self.example = load("pendulum_loop", EXAMPLE)

    def test_matches_the_repositorys_independent_implementation(self):
        # tests/reference/benchmarks_reference.py, written from the benchmark's definition
        # alone, is what `sindyrl simulate` is checked against.
        sys.path.insert(0, REFERENCE)
        try:
            reference = load("benchmarks_reference",
                             os.path.join(REFERENCE, "benchmarks_reference.py"))
        finally:
            sys.path.remove(REFERENCE)
        rng = random.Random(5)
        actions = [rng.uniform(-6.0, 6.0) for _ in range(200)]  # past the bounds: clipped
        rows = reference.simulate("pendulum", actions, init=[0.1, -0.2])
        env = self.example.PendulumEnv(noise=0.0)
        env.reset(seed=0)
        env.theta, env.theta_dot = 0.1, -0.2
        for k, a in enumerate(actions):
            t, theta, theta_dot, u = rows[k][:4]
            self.assertAlmostEqual(env.theta, theta, delta=1e-12)
            self.assertAlmostEqual(env.theta_dot, theta_dot, delta=1e-12)
            obs, reward, terminated, truncated, info = env.step([a])
            self.assertEqual(info["u"], u)
            self.assertAlmostEqual(info["t"], t + 0.05)
            cost = self.example.wrap(theta - math.pi) ** 2 + 0.1 * theta_dot ** 2 \
                + 0.001 * u * u
            self.assertAlmostEqual(-reward, cost, delta=1e-12)
            self.assertEqual(obs, [math.cos(env.theta), math.sin(env.theta), env.theta_dot])
        self.assertAlmostEqual(env.theta, rows[-1][1], delta=1e-12)

    def test_wrap_is_to_minus_pi_exclusive_pi_inclusive(self):
        wrap, pi = self.example.wrap, math.pi
        self.assertEqual(wrap(pi), pi)
        self.assertEqual(wrap(-pi), pi)
        self.assertAlmostEqual(wrap(3 * pi + 0.1), -pi + 0.1)
        self.assertAlmostEqual(wrap(-0.1), -0.1)

    def test_episode_shape_and_noise(self):
        env = self.example.PendulumEnv(noise=0.01)
        obs, info = env.reset(seed=3)
        self.assertEqual(len(obs), 3)
        self.assertTrue(-0.2 <= info["theta"] <= 0.2)
        truncated = False
        steps = 0
        while not truncated:
            obs, _, terminated, truncated, _ = env.step([0.0])
            self.assertFalse(terminated)
            steps += 1
        self.assertEqual(steps, 400)
        again = self.example.PendulumEnv(noise=0.01)
        self.assertEqual(again.reset(seed=3)[0], env.reset(seed=3)[0])


class ExampleRunTest(unittest.TestCase):
    def test_the_readme_example_runs(self):
        with open(os.path.join(support.PACKAGE_ROOT, "README.md")) as f:
            text = f.read()
        code = text.split("```python\n", 1)[1].split("```\n", 1)[0]
        env = dict(os.environ, PYTHONPATH=support.PACKAGE_ROOT)
        proc = subprocess.run([sys.executable, "-c", code], cwd=support.REPO, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              timeout=120)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        lines = proc.stdout.splitlines()
        self.assertEqual(lines[2][:len("(thdot)' = -9.794 sin_th")], "(thdot)' = -9.794 sin_th")
        self.assertEqual(len(lines), 4)

    def test_swings_up_against_an_embedded_daemon(self):
        env = dict(os.environ)
        env.pop("PYTHONPATH", None)  # the example finds the package beside it
        proc = subprocess.run([sys.executable, EXAMPLE, "--seed", "0"], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              timeout=240)
        self.assertEqual(proc.returncode, 0, proc.stdout + proc.stderr)
        lines = proc.stdout.splitlines()
        self.assertIn("success: yes, swung up", lines)
        for name in ("cos_th", "sin_th", "thdot"):
            self.assertEqual(len([x for x in lines if x.startswith("({})' = ".format(name))]),
                             1, proc.stdout)
        thdot = [x for x in lines if x.startswith("(thdot)' = ")][0]
        self.assertIn(" sin_th", thdot)
        self.assertIn(" u", thdot)


if __name__ == "__main__":
    unittest.main()
