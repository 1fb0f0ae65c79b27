#!/usr/bin/env python3
"""Writes pendulum_transitions.json, the body of the walkthrough's
POST /v1/sessions/{id}/transitions: noise-free transitions of the true pendulum of
the benchmark (docs/environments.md; θ̈ = −0.1·θ̇ − 9.81·sin θ + u; classic RK4, 4 substeps per control
step of dt = 0.05; observation [cos θ, sin θ, θ̇]) under i.i.d. uniform actions in [−4, 4].

Six episodes of 50 steps, each from θ ~ U(−π, π), θ̇ ~ U(−1, 1): starting all round the circle
(rather than near θ = 0 as a benchmark episode does) keeps cos θ from being almost constant,
which would make it indistinguishable from the bias column. t restarts at 0 each episode.

Plain Python (no NumPy), seeded with random.Random(SEED), so every run writes the same bytes:
    python3 make_pendulum_transitions.py > pendulum_transitions.json
"""
import json
import math
import random
import sys

SEED = 7
EPISODES = 6
STEPS = 50
DT = 0.05
SUBSTEPS = 4
G, B = 9.81, 0.1
U_LOW, U_HIGH = -4.0, 4.0


def deriv(th, thdot, u):
    return thdot, -B * thdot - G * math.sin(th) + u


def step(th, thdot, u):
    """One control step: RK4 with SUBSTEPS equal substeps, u held (zero-order hold)."""
    h = DT / SUBSTEPS
    for _ in range(SUBSTEPS):
        k1 = deriv(th, thdot, u)
        k2 = deriv(th + h / 2 * k1[0], thdot + h / 2 * k1[1], u)
        k3 = deriv(th + h / 2 * k2[0], thdot + h / 2 * k2[1], u)
        k4 = deriv(th + h * k3[0], thdot + h * k3[1], u)
        th += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        thdot += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return th, thdot


def observe(th, thdot):
    return [math.cos(th), math.sin(th), thdot]


def main():
    rng = random.Random(SEED)
    lines = []
    for _ in range(EPISODES):
        th, thdot = rng.uniform(-math.pi, math.pi), rng.uniform(-1.0, 1.0)
        for k in range(STEPS):
            u = rng.uniform(U_LOW, U_HIGH)
            x = observe(th, thdot)
            th, thdot = step(th, thdot, u)
            tr = {"x": x, "u": [u], "x_next": observe(th, thdot), "t": round(k * DT, 10)}
            lines.append("  " + json.dumps(tr))
    sys.stdout.write('{"transitions": [\n' + ",\n".join(lines) + "\n]}\n")


if __name__ == "__main__":
    main()
