#!/usr/bin/python3
"""NumPy peers of sindyrl's fit and planner, run on the data `sindyrl_bench --export DIR` wrote.

  /usr/bin/python3 numpy_peers.py DIR [--out peers.json] [--min-time 1.0]

- STLSQ: PySINDy's procedure as tests/reference/pysindy_reference.py transcribes it (initial
  np.linalg.lstsq, ridge passes by Cholesky on the normal equations, PySINDy's stop rule,
  unbias by lstsq on the support), without the fixture tracing. Checked against that
  reference on the smallest case, then timed on every case; its Ξ is compared with ours.
- Random shooting on the pendulum: the same planner, vectorised over the population (one
  NumPy operation per library term and per cost term per step, the library feature-major so
  every operation runs on a contiguous row). Checked by evaluating our exported sequences and
  comparing its costs with ours, then timed with NumPy's own uniform draws.

Single-threaded like ours: BLAS thread counts are pinned to 1 before NumPy loads.
"""

import argparse
import itertools
import json
import os
import sys
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "tests", "reference"))
import pysindy_reference  # noqa: E402

# ---- STLSQ ---------------------------------------------------------------------------------


def ridge(x, y, alpha):
    """sklearn's ridge_regression (solver "cholesky") for one target, n_samples >= n_features."""
    a = x.T @ x
    a.flat[:: a.shape[0] + 1] += alpha
    return np.linalg.solve(a, x.T @ y)


def stlsq(theta, y, threshold, alpha, max_iter, normalize_columns, unbias):
    """PySINDy's STLSQ + unbias (targets x features), as pysindy_reference.stlsq."""
    n_features = theta.shape[1]
    n_targets = y.shape[1]
    x = theta
    if normalize_columns:
        reg = 1 / np.linalg.norm(theta, 2, axis=0)
        x = theta * reg
    coef = np.linalg.lstsq(x, y, rcond=None)[0].T
    ind = np.ones((n_targets, n_features), dtype=bool)
    history = [coef]
    n_selected = np.sum(ind)
    for _ in range(max_iter):
        if np.count_nonzero(ind) == 0:
            coef = np.zeros((n_targets, n_features))
            break
        coef = np.zeros((n_targets, n_features))
        for i in range(n_targets):
            if np.count_nonzero(ind[i]) == 0:
                continue
            c = np.zeros(n_features)
            c[ind[i]] = ridge(x[:, ind[i]], y[:, i], alpha)
            big = np.abs(c) >= threshold
            c[~big] = 0
            coef[i] = c
            ind[i] = big
        history.append(coef)
        if np.sum(ind) == n_selected or np.array_equal(history[-1] != 0, history[-2] != 0):
            break
    ind = np.abs(coef) > 1e-14
    if normalize_columns:
        coef = reg * coef
    if unbias:
        out = np.zeros((n_targets, n_features))
        for i in range(n_targets):
            if np.any(ind[i]):
                out[i, ind[i]] = np.linalg.lstsq(theta[:, ind[i]], y[:, i], rcond=None)[0]
        coef = out
    return coef


# ---- random shooting on the pendulum --------------------------------------------------------


class PendulumPlanner:
    """sindyrl's random shooting with a SINDy model over the degree-2 library of
    (cos_th, sin_th, thdot, u): Euler steps, the angle pair projected back on the unit
    circle, cost wrap(atan2(s, c) − target)²·w + w_thdot·thdot² + w_u·u², summed over the
    H scored states."""

    def __init__(self, spec, xi):
        self.xi = np.ascontiguousarray(xi)  # 3 x 15
        self.combos = pysindy_reference.polynomial_combinations(4, spec["degree"])
        self.x0 = np.array(spec["x0"], dtype=float)
        self.dt = spec["dt"]
        self.lo, self.hi = spec["u_low"], spec["u_high"]
        c = spec["cost"]
        self.target, self.w_angle = c["angle_target"], c["angle_weight"]
        self.w_thdot, self.w_u = c["thdot_weight"], c["u_weight"]

    def costs(self, u):
        """u: H x n actions (nu = 1) → the n sequence costs."""
        h, n = u.shape
        z = np.empty((4, n))  # cos, sin, thdot, u: one contiguous row each
        z[:3] = self.x0[:, None]
        theta = np.empty((len(self.combos), n))
        total = np.zeros(n)
        two_pi = 2 * np.pi
        for k in range(h):
            z[3] = u[k]
            e = np.arctan2(z[1], z[0]) - self.target
            e = np.remainder(e + np.pi, two_pi) - np.pi  # (−π, π] up to the −π endpoint
            total += self.w_angle * e * e + self.w_thdot * z[2] * z[2] + self.w_u * z[3] * z[3]
            if k == h - 1:
                break
            for j, combo in enumerate(self.combos):
                if len(combo) == 0:
                    theta[j] = 1.0
                elif len(combo) == 1:
                    theta[j] = z[combo[0]]
                else:
                    np.multiply(z[combo[0]], z[combo[1]], out=theta[j])
            xdot = self.xi @ theta  # 3 x n
            z[:3] += self.dt * xdot
            r = np.hypot(z[0], z[1])
            r[r == 0] = 1.0
            z[0] /= r
            z[1] /= r
        total[~np.isfinite(total)] = np.inf
        return total

    def plan(self, n, h, rng):
        u = rng.uniform(self.lo, self.hi, size=(h, n))
        costs = self.costs(u)
        best = int(np.argmin(costs))
        return u[:, best], costs[best]


# ---- timing --------------------------------------------------------------------------------


def timed(fn, min_time, min_reps=3):
    """Median CPU time of repeated calls (process time: single-threaded, so the figure that a
    shared machine disturbs least, as for ours), for at least min_time seconds and min_reps
    calls."""
    times = []
    start = time.perf_counter()
    while len(times) < min_reps or time.perf_counter() - start < min_time:
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
        if len(times) >= 1000:
            break
    return float(np.median(times)), len(times)


def load(path):
    with open(path + ".shape") as f:
        rows, cols = (int(v) for v in f.read().split())
    return np.fromfile(path, dtype="<f8").reshape(rows, cols)


def scaled_diff(a, b):
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir")
    parser.add_argument("--out", default=None)
    parser.add_argument("--min-time", type=float, default=1.0)
    args = parser.parse_args()
    with open(os.path.join(args.dir, "manifest.json")) as f:
        manifest = json.load(f)
    out = {"numpy": np.__version__, "python": sys.version.split()[0], "fits": [], "plans": []}
    try:
        out["blas"] = [lib for lib in np.__config__.get_info("blas_opt_info").get("libraries", [])]
    except Exception:  # noqa: BLE001 - only informative
        out["blas"] = []

    for case in manifest["fits"]:
        theta, y = load(case["theta"]), load(case["y"])
        opts = {k: case[k] for k in ("threshold", "alpha", "max_iter", "normalize_columns", "unbias")}
        if case["rows"] <= 2000:  # the lean copy against the fixtures' reference
            reference = pysindy_reference.stlsq(theta, y, **opts)
            assert scaled_diff(stlsq(theta, y, **opts), reference) == 0.0, "peer != reference"
        # How close any ridge weight came to the threshold: a small margin means the support
        # could differ between implementations through rounding alone.
        trace = pysindy_reference.StlsqTrace()
        pysindy_reference.stlsq(theta, y, trace=trace, **opts)
        seconds, reps = timed(lambda: stlsq(theta, y, **opts), args.min_time)
        xi = stlsq(theta, y, **opts)
        entry = {
            "name": case["name"],
            "seconds": seconds,
            "reps": reps,
            "diff_exact": scaled_diff(load(case["xi_exact"]), xi),
            "diff_gram": scaled_diff(load(case["xi_gram"]), xi) if case["xi_gram"] else None,
            "threshold_margin": trace.threshold_margin,
        }
        out["fits"].append(entry)
        print(f"peer fit {case['name']:>10}: {seconds * 1e3:9.3f} ms ({reps} runs), "
              f"|Ξ_ours − Ξ_numpy| exact {entry['diff_exact']:.2e}"
              + (f", gram {entry['diff_gram']:.2e}" if entry["diff_gram"] is not None else ""))

    spec = manifest["plan"]
    planner = PendulumPlanner(spec, load(spec["xi"]))
    check = spec["check"]
    ours = load(check["costs"]).ravel()
    theirs = planner.costs(load(check["actions"]))
    finite = np.isfinite(ours)
    out["plan_check"] = {
        "population": check["population"],
        "horizon": check["horizon"],
        "max_rel_cost_diff": float(np.max(np.abs(theirs[finite] - ours[finite]) /
                                          np.maximum(1.0, np.abs(ours[finite])))),
        "same_argmin": bool(np.argmin(theirs) == np.argmin(ours)),
    }
    print(f"peer plan check: costs of our sequences differ by {out['plan_check']['max_rel_cost_diff']:.2e}"
          f" (relative), same best sequence: {out['plan_check']['same_argmin']}")
    rng = np.random.default_rng(1)
    for n, h in spec["sizes"]:
        seconds, reps = timed(lambda: planner.plan(n, h, rng), args.min_time)
        out["plans"].append({"population": n, "horizon": h, "seconds": seconds, "reps": reps})
        print(f"peer plan rs {n}x{h}: {seconds * 1e3:9.3f} ms ({reps} runs)")

    # NumPy's own per-call costs on 1,000 elements (it dispatches arctan2 to SIMD kernels).
    rng = np.random.default_rng(6)
    a, b = rng.uniform(-1, 1, 1000), rng.uniform(-1, 1, 1000)
    out["ops_1000"] = {}
    for name, fn in (("arctan2", np.arctan2), ("hypot", np.hypot), ("multiply", np.multiply)):
        seconds, _ = timed(lambda: [fn(a, b) for _ in range(100)], args.min_time / 4)
        out["ops_1000"][name] = seconds / 100
    print("peer 1,000-element calls: " + ", ".join(f"{k} {v * 1e6:.2f} µs" for k, v in out["ops_1000"].items()))

    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
