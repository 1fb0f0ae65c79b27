#!/usr/bin/env python3
"""Online SINDy-RL on the pendulum, a Gymnasium-style loop against sindyrld.

The environment is the repository's `pendulum` benchmark (docs/environments.md) in pure
Python: theta'' = -b*theta' - g*sin(theta) + u (g = 9.81, b = 0.1), u in [-4, 4], dt 0.05,
RK4 with 4 substeps, 400 steps, observation [cos, sin, theta'] + N(0, sigma^2) noise. The
session uses the C++ client's `sindy` agent settings (client/agents.cpp): SINDy on a degree-2
library, STLSQ threshold 0.05, a refit every 10 transitions on the latest 400 once 50 are
stored, random shooting 500 x 30. One `step` round trip per control step.

    python3 examples/pendulum_loop.py                  # starts a sindyrld of its own
    python3 examples/pendulum_loop.py --url http://127.0.0.1:8080 --seed 3

Exits 0 when the pendulum swung up by the benchmark's rule (every one of the last 100 true
states within 0.3 rad of upright), 1 when it did not.
"""

import argparse
import math
import os
import random
import sys

try:
    import sindyrl
except ImportError:  # run from the source tree without installing
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    import sindyrl


def wrap(a):
    """a wrapped to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


class PendulumEnv:
    """The `pendulum` benchmark with Gymnasium's reset()/step() shape; reward = -cost."""

    g, b = 9.81, 0.1
    dt, max_steps, u_max = 0.05, 400, 4.0
    substeps = 4

    def __init__(self, noise=0.01):
        self.noise = noise
        self.rng = random.Random()
        self.theta = self.theta_dot = 0.0
        self.k = 0

    def reset(self, seed=None):
        if seed is not None:
            self.rng.seed(seed)
        self.theta = self.rng.uniform(-0.2, 0.2)
        self.theta_dot = self.rng.uniform(-0.2, 0.2)
        self.k = 0
        return self._observe(), {"theta": self.theta, "t": 0.0}

    def _observe(self):
        x = [math.cos(self.theta), math.sin(self.theta), self.theta_dot]
        if self.noise > 0.0:
            x = [v + self.rng.gauss(0.0, self.noise) for v in x]
        return x

    def _rhs(self, theta, theta_dot, u):
        return theta_dot, -self.b * theta_dot - self.g * math.sin(theta) + u

    def step(self, action):
        u = min(max(float(action[0]), -self.u_max), self.u_max)  # zero-order hold, clipped
        cost = wrap(self.theta - math.pi) ** 2 + 0.1 * self.theta_dot ** 2 + 0.001 * u * u
        h = self.dt / self.substeps
        th, om = self.theta, self.theta_dot
        for _ in range(self.substeps):  # classic RK4; the dynamics do not depend on t
            k1 = self._rhs(th, om, u)
            k2 = self._rhs(th + 0.5 * h * k1[0], om + 0.5 * h * k1[1], u)
            k3 = self._rhs(th + 0.5 * h * k2[0], om + 0.5 * h * k2[1], u)
            k4 = self._rhs(th + h * k3[0], om + h * k3[1], u)
            th += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            om += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        self.theta, self.theta_dot = th, om
        self.k += 1
        truncated = self.k >= self.max_steps
        info = {"theta": th, "t": self.k * self.dt, "u": u}
        return self._observe(), -cost, False, truncated, info


def session_config(seed):
    """The pendulum problem and the C++ client's `sindy` agent."""
    angle = {"cos": "cos_th", "sin": "sin_th"}
    return {
        "name": "pendulum-sindy-python-seed{}".format(seed),
        "state_names": ["cos_th", "sin_th", "thdot"],
        "action_names": ["u"],
        "dt": PendulumEnv.dt,
        "action_bounds": {"low": [-PendulumEnv.u_max], "high": [PendulumEnv.u_max]},
        "angles": [angle],
        "model": {"kind": "sindy", "library": {"polynomial_degree": 2},
                  "optimizer": {"threshold": 0.05, "alpha": 1e-4, "max_iter": 20,
                                "normalize_columns": False, "unbias": True}},
        "refit": {"every": 10, "window": 400, "min_samples": 50},
        "planner": {"kind": "random_shooting", "horizon": 30, "population": 500,
                    "seed": seed},
        "cost": {"terms": [{"angle": angle, "target": math.pi, "weight": 1.0},
                           {"state": "thdot", "target": 0.0, "weight": 0.1},
                           {"action": "u", "weight": 0.001}]},
    }


def run(client, seed, noise):
    env = PendulumEnv(noise)
    session = client.create_session(session_config(seed))
    try:
        obs, info = env.reset(seed=seed)
        t = info["t"]
        action = session.act(obs, t=t).u
        thetas, episode_return = [], 0.0
        while True:
            next_obs, reward, terminated, truncated, info = env.step(action)
            episode_return += reward
            thetas.append(info["theta"])  # the true states x_1..x_T the rule is about
            if terminated or truncated:
                session.push(obs, [info["u"]], next_obs, t=t)
                break
            answer = session.step(obs, [info["u"]], next_obs, t=t, t_next=info["t"])
            action = answer.u
            obs, t = next_obs, info["t"]
            if env.k % 100 == 0:
                print("step {:3d}  model v{:<3d}  |theta - pi| = {:.3f}".format(
                    env.k, answer.model_version, abs(wrap(thetas[-1] - math.pi))))
        model = session.model()
    finally:
        session.delete()

    errors = [abs(wrap(th - math.pi)) for th in thetas]
    success = all(e < 0.3 for e in errors[-100:])
    upright_from = None
    if errors[-1] < 0.3:
        k = len(errors)
        while k > 1 and errors[k - 2] < 0.3:
            k -= 1
        upright_from = k
    print("\nmodel version {} after {} transitions; the equations:".format(
        model.version, len(thetas)))
    model.print()
    print("\nreturn {:.1f}; upright from step {}; last-100 max error {:.3f} rad".format(
        episode_return, upright_from, max(errors[-100:])))
    print("success: {}".format("yes, swung up" if success else "no"))
    return success


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--url", help="a running sindyrld (default: start one)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--noise", type=float, default=0.01, help="observation sigma")
    args = parser.parse_args(argv)
    with sindyrl.Client(args.url) as client:
        return 0 if run(client, args.seed, args.noise) else 1


if __name__ == "__main__":
    sys.exit(main())
