#!/usr/bin/env python3
"""An independent implementation of the benchmark's simulators (plain Python; docs/environments.md
restates their definition), and a check that `sindyrl simulate` matches it to 1e-9 for all five
environments, clipping included.

    benchmarks_reference.py --check PATH/TO/sindyrl

Written from the benchmark definition alone (restated in docs/environments.md, which also says
how a seed maps to the initial draw), not from the client's code, so the two can only agree by
both following the definition.
"""

import math
import os
import random
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from sindyrl_rng import Rng  # noqa: E402

DT = 0.05


def smooth(x):
    return 3 * x * x - 2 * x * x * x


def schedule(t):
    if t < 15:
        s = smooth(t / 15)
        return 1 + 3 * s, 0.5 - 0.4 * s
    if t < 30:
        s = smooth((t - 15) / 15)
        return 4 - 2 * s, 0.1 + 0.2 * s
    return 2.0, 0.3


def rk4(f, t, x, u, dt, substeps=4):
    h = dt / substeps
    for i in range(substeps):
        ts = t + i * h
        k1 = f(ts, x, u)
        k2 = f(ts + h / 2, [a + h / 2 * b for a, b in zip(x, k1)], u)
        k3 = f(ts + h / 2, [a + h / 2 * b for a, b in zip(x, k2)], u)
        k4 = f(ts + h, [a + h * b for a, b in zip(x, k3)], u)
        x = [a + h / 6 * (p + 2 * q + 2 * r + s) for a, p, q, r, s in zip(x, k1, k2, k3, k4)]
    return x


def pendulum_rhs(_t, x, u):
    th, w = x
    return [w, -0.1 * w - 9.81 * math.sin(th) + u]


def oscillator_rhs(t, x, u):
    p, v = x
    w2, g = schedule(t)
    return [v, -w2 * p - g * v + u]


# The cart-pole swing-up (PILCO's): cart M, pole m, length l, gravity g, cart friction b.
CART_M, POLE_M, POLE_L, CART_G, CART_B = 0.5, 0.5, 0.5, 9.82, 0.1


def cartpole_rhs(_t, state, u):
    _x, xd, th, thd = state
    s, c = math.sin(th), math.cos(th)
    M, m, l, g, b = CART_M, POLE_M, POLE_L, CART_G, CART_B
    xdd = (2 * m * l * thd ** 2 * s + 3 * m * g * s * c + 4 * u - 4 * b * xd) / (
        4 * (M + m) - 3 * m * c ** 2)
    thdd = (-3 * m * l * thd ** 2 * s * c - 6 * (M + m) * g * s - 6 * (u - b * xd) * c) / (
        4 * l * (M + m) - 3 * m * l * c ** 2)
    return [xd, xdd, thd, thdd]


# The cart-double-pendulum (PILCO's): the definition's derived constants, cart friction b.
CDP_MT, CDP_A1, CDP_A2, CDP_J1, CDP_J2, CDP_K, CDP_G, CDP_B = 1.5, 0.45, 0.15, 0.24, 0.06, 0.09, 9.82, 0.1


def solve3(m, r):
    """Cramer's rule: the 3 x 3 system m q = r."""
    def det(a):
        return (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
                - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))
    d = det(m)
    out = []
    for j in range(3):
        mj = [[r[i] if c == j else m[i][c] for c in range(3)] for i in range(3)]
        out.append(det(mj) / d)
    return out


def cart_double_pendulum_rhs(_t, state, u):
    _x, xd, t1, t2, w1, w2 = state
    c1, s1, c2, s2 = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2)
    c12, s12 = math.cos(t1 - t2), math.sin(t1 - t2)
    m = [[CDP_MT, CDP_A1 * c1, CDP_A2 * c2],
         [CDP_A1 * c1, CDP_J1, CDP_K * c12],
         [CDP_A2 * c2, CDP_K * c12, CDP_J2]]
    r = [u - CDP_B * xd + CDP_A1 * w1 ** 2 * s1 + CDP_A2 * w2 ** 2 * s2,
         -CDP_A1 * CDP_G * s1 - CDP_K * w2 ** 2 * s12,
         -CDP_A2 * CDP_G * s2 + CDP_K * w1 ** 2 * s12]
    xdd, t1dd, t2dd = solve3(m, r)
    return [xd, xdd, w1, w2, t1dd, t2dd]


def clip(a, lo, hi):
    return min(max(a, lo), hi)


def gym_normalize(a):
    return ((a + math.pi) % (2 * math.pi)) - math.pi


def simulate(env, actions, init=None, seed=0):
    rows = []
    if env == "pendulum":
        x = list(init) if init else None
        if x is None:
            r = Rng(seed)
            x = [r.uniform(-0.2, 0.2), r.uniform(-0.2, 0.2)]
        for k, a in enumerate(actions):
            t = k * DT
            u = clip(a, -4, 4)
            rows.append([t, x[0], x[1], u])
            x = rk4(pendulum_rhs, t, x, u, DT)
        rows.append([len(actions) * DT, x[0], x[1], None])
    elif env == "oscillator":
        x = list(init) if init else None
        if x is None:
            r = Rng(seed)
            x = [r.uniform(-0.1, 0.1), 0.0]
        for k, a in enumerate(actions):
            t = k * DT
            u = clip(a, -4, 4)
            w2, g = schedule(t)
            rows.append([t, x[0], x[1], u, math.sin(2 * math.pi * t / 10), w2, g])
            x = rk4(oscillator_rhs, t, x, u, DT)
        t = len(actions) * DT
        w2, g = schedule(t)
        rows.append([t, x[0], x[1], None, math.sin(2 * math.pi * t / 10), w2, g])
    elif env == "gym-pendulum":
        x = list(init) if init else None
        if x is None:
            r = Rng(seed)
            x = [r.uniform(-math.pi, math.pi), r.uniform(-1, 1)]
        for k, a in enumerate(actions):
            t = k * DT
            th, w = x
            u = clip(a, -2, 2)
            reward = -(gym_normalize(th) ** 2 + 0.1 * w * w + 0.001 * u * u)
            rows.append([t, th, w, u, reward])
            w2 = clip(w + (3 * 10.0 / 2 * math.sin(th) + 3.0 * u) * DT, -8, 8)
            x = [th + w2 * DT, w2]
        rows.append([len(actions) * DT, x[0], x[1], None, None])
    elif env == "cartpole":
        x = list(init) if init else None
        if x is None:
            r = Rng(seed)
            x = [r.uniform(-0.1, 0.1) for _ in range(4)]  # x, x_dot, theta, theta_dot
        for k, a in enumerate(actions):
            t = k * DT
            u = clip(a, -10, 10)
            rows.append([t] + x + [u])
            x = rk4(cartpole_rhs, t, x, u, DT)
        rows.append([len(actions) * DT] + x + [None])
    elif env == "cart-double-pendulum":
        x = list(init) if init else None
        if x is None:
            r = Rng(seed)
            # x, x_dot, theta1, theta2, theta1_dot, theta2_dot: independent normals
            x = [r.normal(0, sd) for sd in (0.1, 0.1, 0.01, 0.01, 0.1, 0.1)]
        for k, a in enumerate(actions):
            t = k * DT
            u = clip(a, -20, 20)
            rows.append([t] + x + [u])
            x = rk4(cart_double_pendulum_rhs, t, x, u, DT)
        rows.append([len(actions) * DT] + x + [None])
    else:
        raise ValueError(env)
    return rows


def parse_csv(text):
    lines = text.strip().split("\n")
    return lines[0], [[None if c == "" else float(c) for c in line.split(",")] for line in lines[1:]]


HEADERS = {
    "pendulum": "t,theta,theta_dot,u",
    "oscillator": "t,p,v,u,p_ref,omega2,gamma",
    "gym-pendulum": "t,theta,theta_dot,u,reward",
    "cartpole": "t,x,x_dot,theta,theta_dot,u",
    "cart-double-pendulum": "t,x,x_dot,theta1,theta2,theta1_dot,theta2_dot,u",
}

INITS = {
    "pendulum": (3.0, -0.5),
    "oscillator": (0.05, 0.2),
    "gym-pendulum": (3.0, -0.5),
    "cartpole": (0.3, -0.2, 3.0, -0.5),
    "cart-double-pendulum": (0.3, -0.2, 3.0, 2.5, -0.5, 1.0),
}


def check(binary):
    rng = random.Random(20261214)
    cases = []
    for env, n, bound in (("pendulum", 400, 4), ("oscillator", 1000, 4), ("gym-pendulum", 200, 2),
                          ("cartpole", 400, 10)):
        # Actions reach 1.5× the bounds, so clipping is exercised on about a third of the steps.
        actions = [rng.uniform(-1.5 * bound, 1.5 * bound) for _ in range(n)]
        cases.append((env, actions, None, 0))
        cases.append((env, actions, None, 7))
        cases.append((env, actions, INITS[env], 0))
    # The cart-double-pendulum is chaotic once the links swing over: two correct implementations
    # that round differently (a 3 x 3 solve, cos(θ₁ − θ₂) or its expansion) part by 1e-9 after
    # about 100 steps of full-force actions. So those cases run 60 steps (3 s: flips of both
    # links, clipping on a third of them); a whole 400-step episode runs with actions of ±3 N,
    # where the links stay near hanging and rounding does not grow.
    actions = [rng.uniform(-30, 30) for _ in range(60)]
    for init, seed in ((None, 0), (None, 7), (INITS["cart-double-pendulum"], 0)):
        cases.append(("cart-double-pendulum", actions, init, seed))
    cases.append(("cart-double-pendulum", [rng.uniform(-3, 3) for _ in range(400)], None, 0))
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for env, actions, init, seed in cases:
            path = os.path.join(tmp, "actions.txt")
            with open(path, "w") as f:
                f.write("\n".join(repr(a) for a in actions) + "\n")
            cmd = [binary, "simulate", env, "--actions", path, "--seed", str(seed)]
            if init:
                cmd += ["--init", ",".join(repr(v) for v in init)]
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
            header, got = parse_csv(out)
            want = simulate(env, actions, init, seed)
            label = "%s seed %d init %s" % (env, seed, init)
            if header != HEADERS[env]:
                sys.exit("%s: header %r, want %r" % (label, header, HEADERS[env]))
            if len(got) != len(want):
                sys.exit("%s: %d rows, want %d" % (label, len(got), len(want)))
            for i, (g, w) in enumerate(zip(got, want)):
                if len(g) != len(w):
                    sys.exit("%s row %d: %d columns, want %d" % (label, i, len(g), len(w)))
                for j, (a, b) in enumerate(zip(g, w)):
                    if (a is None) != (b is None):
                        sys.exit("%s row %d col %d: %r, want %r" % (label, i, j, a, b))
                    if a is not None:
                        err = abs(a - b)
                        worst = max(worst, err)
                        if err > 1e-9:
                            sys.exit("%s row %d col %d: %r, want %r" % (label, i, j, a, b))
    print("simulate matches the independent implementation in %d cases; max |diff| %.2e"
          % (len(cases), worst))


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--check":
        check(sys.argv[2])
    else:
        sys.exit(__doc__)
