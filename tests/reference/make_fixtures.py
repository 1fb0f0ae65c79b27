#!/usr/bin/python3
"""Writes the known-answer fixtures of the core's unit tests:

  stlsq_cases.json    STLSQ cases: transitions in, PySINDy's features, coefficients and
                      printed equations out (see pysindy_reference.py);
  ensemble_cases.json EnsembleOptimizer cases: transitions and each member's rows and kept
                      features in, every member's coefficients and the aggregate out;
  library_names.json  PolynomialLibrary feature names.

  /usr/bin/python3 make_fixtures.py                 rewrite the fixtures beside this script
  /usr/bin/python3 make_fixtures.py --out DIR       write them into DIR instead
  /usr/bin/python3 make_fixtures.py --check         regenerate into a temporary folder and
                                                    compare with the committed ones

Data are deterministic: every draw comes from sindyrl_rng (the C++ Rng's algorithm), not from
NumPy's generators. Each case is checked to be far from a thresholding or rounding tie, so an
independent implementation cannot legitimately pick another support or print other text.
"""

import argparse
import json
import math
import os
import sys
import tempfile

SKIP = 77  # ctest's SKIP_RETURN_CODE for the drift check
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
try:
    import numpy as np
except ImportError:
    print("make_fixtures.py: this interpreter has no NumPy (use /usr/bin/python3): skipped")
    sys.exit(SKIP)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pysindy_reference as ref  # noqa: E402
from sindyrl_rng import Rng  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
CASES_FILE = "stlsq_cases.json"
NAMES_FILE = "library_names.json"
ENSEMBLE_FILE = "ensemble_cases.json"

# Robustness: an STLSQ weight this close to the threshold, or a printed coefficient this close
# to a rounding boundary (in units of the last printed digit), makes the case fragile.
MIN_THRESHOLD_MARGIN = 1e-6
MIN_ROUNDING_MARGIN = 1e-4

# ---- simulators (docs/environments.md: RK4, 4 substeps per control step, zero-order hold) ----


def rk4_step(f, state, u, dt, substeps=4):
    h = dt / substeps
    s = list(state)
    for _ in range(substeps):
        k1 = f(s, u)
        k2 = f([a + 0.5 * h * b for a, b in zip(s, k1)], u)
        k3 = f([a + 0.5 * h * b for a, b in zip(s, k2)], u)
        k4 = f([a + h * b for a, b in zip(s, k3)], u)
        s = [a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)]
    return s


def pendulum_f(s, u, g=9.81, b=0.1):
    th, thdot = s
    return [thdot, -b * thdot - g * math.sin(th) + u]


def oscillator_f(s, u, omega2=2.0, gamma=0.3):
    # The benchmark's steady phase (t ≥ 30): constant parameters.
    p, v = s
    return [v, -omega2 * p - gamma * v + u]


def pendulum_transitions(seed, episodes, steps, sigma, dt=0.05):
    """Observations [cos th, sin th, thdot] + N(0, sigma²) of the true pendulum under i.i.d.
    uniform actions in [-4, 4]; x_next of one transition is x of the next (one observation
    per time step)."""
    rng = Rng(seed)
    out = []
    for _ in range(episodes):
        state = [rng.uniform(-math.pi, math.pi), rng.uniform(-2.0, 2.0)]

        def observe(s):
            return [math.cos(s[0]) + rng.normal(0, sigma), math.sin(s[0]) + rng.normal(0, sigma),
                    s[1] + rng.normal(0, sigma)]

        obs = observe(state)
        for _ in range(steps):
            u = rng.uniform(-4.0, 4.0)
            state = rk4_step(pendulum_f, state, u, dt)
            obs_next = observe(state)
            out.append({"x": obs, "u": [u], "x_next": obs_next})
            obs = obs_next
    return out


def oscillator_transitions(seed, episodes, steps, dt=0.05):
    rng = Rng(seed)
    out = []
    for _ in range(episodes):
        state = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)]
        for _ in range(steps):
            u = rng.uniform(-4.0, 4.0)
            nxt = rk4_step(oscillator_f, state, u, dt)
            out.append({"x": list(state), "u": [u], "x_next": nxt})
            state = nxt
    return out


# ---- cases ------------------------------------------------------------------------------------

PENDULUM = {"state_names": ["cos_th", "sin_th", "thdot"], "action_names": ["u"], "dt": 0.05}
OSCILLATOR = {"state_names": ["p", "v"], "action_names": ["u"], "dt": 0.05}


def optimizer(threshold=0.1, alpha=0.05, max_iter=20, normalize_columns=False, unbias=True):
    return {"threshold": threshold, "alpha": alpha, "max_iter": max_iter,
            "normalize_columns": normalize_columns, "unbias": unbias}


def case_specs():
    pend = pendulum_transitions(seed=11, episodes=4, steps=50, sigma=0.01)
    pend_small = pendulum_transitions(seed=12, episodes=1, steps=10, sigma=0.01)
    osc = oscillator_transitions(seed=21, episodes=4, steps=50)
    deg2 = {"polynomial_degree": 2, "include_bias": True}
    return [
        ("pendulum_defaults", "PySINDy's STLSQ defaults", PENDULUM, deg2, optimizer(), pend),
        ("pendulum_api_defaults", "the API example's threshold 0.05, alpha 1e-4", PENDULUM, deg2,
         optimizer(threshold=0.05, alpha=1e-4), pend),
        ("pendulum_normalize_columns", "threshold in column-normalised units", PENDULUM, deg2,
         optimizer(threshold=0.5, normalize_columns=True), pend),
        ("pendulum_no_unbias", "ridge coefficients kept (no final least squares)", PENDULUM,
         deg2, optimizer(threshold=0.05, alpha=0.5, unbias=False), pend),
        ("pendulum_max_iter_1", "one thresholding pass only", PENDULUM, deg2,
         optimizer(threshold=0.2, max_iter=1), pend),
        ("pendulum_all_pruned", "every term of every target pruned: zero rows", PENDULUM, deg2,
         optimizer(threshold=1e6), pend),
        ("pendulum_row_pruned", "the two trigonometric rows pruned whole, thdot's kept",
         PENDULUM, deg2, optimizer(threshold=2.0), pend),
        ("pendulum_no_bias", "include_bias false", PENDULUM,
         {"polynomial_degree": 2, "include_bias": False}, optimizer(threshold=0.05, alpha=1e-4),
         pend),
        ("pendulum_underdetermined", "10 samples, 15 features: kernel-form ridge, minimum-norm "
         "least squares", PENDULUM, deg2, optimizer(threshold=0.05, alpha=1e-3), pend_small),
        ("oscillator_degree2", "p, v, u; degree 2", OSCILLATOR, deg2, optimizer(), osc),
        ("oscillator_degree3", "degree 3 over the 3 inputs p, v, u", OSCILLATOR,
         {"polynomial_degree": 3, "include_bias": True}, optimizer(threshold=0.05, alpha=1e-4),
         osc),
    ]


def build_case(name, description, system, library, opt, transitions):
    x = np.array([t["x"] for t in transitions])
    u = np.array([t["u"] for t in transitions])
    x_next = np.array([t["x_next"] for t in transitions])
    inputs = system["state_names"] + system["action_names"]
    names = ref.feature_names(inputs, library["polynomial_degree"], library["include_bias"])
    theta = ref.evaluate_library(np.hstack([x, u]), library["polynomial_degree"],
                                 library["include_bias"])
    ydot = ref.forward_difference(x, x_next, system["dt"])
    trace = ref.StlsqTrace()
    coef = ref.stlsq(theta, ydot, trace=trace, **opt)
    equations = ref.format_equations(coef, names, system["state_names"])

    if trace.threshold_margin < MIN_THRESHOLD_MARGIN:
        raise SystemExit(f"{name}: a weight is {trace.threshold_margin:.2e} from the threshold")
    nonzero = coef[coef != 0]
    if nonzero.size and ref.rounding_margin(nonzero) < MIN_ROUNDING_MARGIN:
        raise SystemExit(f"{name}: a printed coefficient is at a rounding tie")

    return {
        "name": name,
        "description": description,
        "state_names": system["state_names"],
        "action_names": system["action_names"],
        "dt": system["dt"],
        "library": library,
        "optimizer": opt,
        "transitions": transitions,
        "expected": {
            "features": names,
            "coefficients": coef.tolist(),
            "equations": equations,
            "iterations": trace.iterations,
            "nonzero": int(np.count_nonzero(coef)),
            "samples": len(transitions),
            "rmse": ref.rmse(theta, ydot, coef).tolist(),
        },
    }


# ---- ensembles ---------------------------------------------------------------------------------


def draw_rows(rng, n, subset, replace):
    if replace:
        return [min(n - 1, int(rng.uniform() * n)) for _ in range(subset)]
    pool = list(range(n))
    for i in range(subset):
        j = i + min(n - i - 1, int(rng.uniform() * (n - i)))
        pool[i], pool[j] = pool[j], pool[i]
    return pool[:subset]


def ensemble_specs():
    pend = pendulum_transitions(seed=11, episodes=4, steps=50, sigma=0.01)
    osc = oscillator_transitions(seed=21, episodes=4, steps=50)
    deg2 = {"polynomial_degree": 2, "include_bias": True, "angle_identities": "keep"}
    return [
        # name, description, system, derivative, kind, optimizer, members, replace, subset
        # fraction (None: n), features dropped, aggregate, seed, transitions
        ("pendulum_bagging_median", "bagging with replacement, 7 members, the median", PENDULUM,
         "forward", "sindy", optimizer(threshold=0.05, alpha=1e-4), 7, True, None, 0, "median",
         101, pend),
        ("pendulum_library_mean", "bagging without replacement (0.6 n) and two features dropped "
         "per member, the mean", PENDULUM, "forward", "sindy",
         optimizer(threshold=0.05, alpha=1e-4), 6, False, 0.6, 2, "mean", 102, pend),
        ("pendulum_midpoint_median_even", "midpoint rows on the circle, 6 members: the median of "
         "an even count", PENDULUM, "midpoint", "sindy", optimizer(threshold=0.05, alpha=1e-4), 6,
         True, None, 0, "median", 103, pend),
        ("oscillator_ls_median", "ridge members (ls), 5 members", OSCILLATOR, "forward", "ls",
         {"alpha": 1e-4}, 5, True, None, 1, "median", 104, osc),
    ]


def build_ensemble_case(name, description, system, derivative, kind, opt, n_models, replace,
                        fraction, drop, aggregate, seed, transitions):
    x = np.array([t["x"] for t in transitions])
    u = np.array([t["u"] for t in transitions])
    x_next = np.array([t["x_next"] for t in transitions])
    angles = [[0, 1]] if system is PENDULUM else []
    point = ref.midpoint_states(x, x_next, angles) if derivative == "midpoint" else x
    theta = ref.evaluate_library(np.hstack([point, u]), 2, True)
    ydot = ref.forward_difference(x, x_next, system["dt"])
    n, p = theta.shape
    rng = Rng(seed)
    subset = n if fraction is None else int(fraction * n)
    rows = [draw_rows(rng, n, subset, replace) for _ in range(n_models)]
    features = [sorted(draw_rows(rng, p, p - drop, False)) for _ in range(n_models)]
    if kind == "sindy":
        def base(t, y, **o):
            trace = ref.StlsqTrace()
            c = ref.stlsq(t, y, trace=trace, **o)
            if trace.threshold_margin < MIN_THRESHOLD_MARGIN:
                raise SystemExit(f"{name}: a member's weight is at the threshold")
            return c
    else:
        def base(t, y, **o):
            return ref.ridge_fit(t, y, o["alpha"])
    members, center = ref.ensemble(theta, ydot, rows, features, aggregate, base, **opt)
    stacked = np.array(members)
    return {
        "name": name,
        "description": description,
        "state_names": system["state_names"],
        "action_names": system["action_names"],
        "dt": system["dt"],
        "angles": angles,
        "derivative": derivative,
        "kind": kind,
        "library": {"polynomial_degree": 2, "include_bias": True, "angle_identities": "keep"},
        "optimizer": opt,
        "ensemble": {"n_models": n_models, "bagging": True, "replace": replace,
                     "library_ensemble": drop > 0, "n_candidates_to_drop": max(drop, 1),
                     "aggregate": aggregate},
        "draws": {"rows": rows, "features": features},
        "transitions": transitions,
        "expected": {
            "members": [m.tolist() for m in members],
            "coefficients": center.tolist(),
            "coefficients_std": np.std(stacked, axis=0).tolist(),
            "inclusion_probability": np.mean(stacked != 0, axis=0).tolist(),
        },
    }


def library_names():
    out = []
    for inputs in (["x", "y", "z"], ["cos_th", "sin_th", "thdot", "u"]):
        for degree in (2, 3):
            for bias in (True, False):
                out.append({"inputs": inputs, "degree": degree, "include_bias": bias,
                            "names": ref.feature_names(inputs, degree, bias)})
    return out


# ---- output -----------------------------------------------------------------------------------


def dumps(obj, indent=0):
    """JSON with one line per transition / coefficient row (floats as repr: round-trip)."""
    pad = "  " * indent
    if isinstance(obj, dict):
        if all(not isinstance(v, (dict, list)) or _flat(v) for v in obj.values()) and len(obj) <= 3:
            return json.dumps(obj)
        items = [f'{pad}  {json.dumps(k)}: {dumps(v, indent + 1)}' for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(obj, list) and not _flat(obj):
        items = [pad + "  " + dumps(v, indent + 1) for v in obj]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return json.dumps(obj)


def _flat(v):
    if isinstance(v, list):
        return all(not isinstance(e, (dict, list)) for e in v)
    if isinstance(v, dict):
        return all(not isinstance(e, dict) and (not isinstance(e, list) or _flat(e))
                   for e in v.values())
    return True


def write(out_dir):
    cases = [build_case(*spec) for spec in case_specs()]
    with open(os.path.join(out_dir, CASES_FILE), "w") as f:
        f.write(dumps({"generator": "tests/reference/make_fixtures.py", "cases": cases}) + "\n")
    with open(os.path.join(out_dir, NAMES_FILE), "w") as f:
        f.write(dumps({"generator": "tests/reference/make_fixtures.py",
                       "libraries": library_names()}) + "\n")
    ensembles = [build_ensemble_case(*spec) for spec in ensemble_specs()]
    with open(os.path.join(out_dir, ENSEMBLE_FILE), "w") as f:
        f.write(dumps({"generator": "tests/reference/make_fixtures.py", "cases": ensembles}) + "\n")


# ---- drift check ------------------------------------------------------------------------------


def compare(a, b, path, tol, errors):
    """Strings, ints and bools exactly; floats to a relative tolerance (BLAS and libm may
    differ in the last bits between machines)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            errors.append(f"{path}: keys {sorted(a)} != {sorted(b)}")
            return
        for k in a:
            sub_tol = 1e-9 if k == "expected" else tol
            compare(a[k], b[k], f"{path}.{k}", sub_tol, errors)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            errors.append(f"{path}: length {len(a)} != {len(b)}")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            compare(x, y, f"{path}[{i}]", tol, errors)
    elif isinstance(a, float) or isinstance(b, float):
        if not (isinstance(a, (int, float)) and isinstance(b, (int, float))) or \
                abs(a - b) > tol * max(1.0, abs(a), abs(b)):
            errors.append(f"{path}: {a!r} != {b!r}")
    elif a != b or type(a) is not type(b):
        errors.append(f"{path}: {a!r} != {b!r}")


def check():
    errors = []
    with tempfile.TemporaryDirectory() as tmp:
        write(tmp)
        for name in (CASES_FILE, NAMES_FILE, ENSEMBLE_FILE):
            with open(os.path.join(tmp, name)) as f:
                fresh = json.load(f)
            with open(os.path.join(HERE, name)) as f:
                committed = json.load(f)
            compare(committed, fresh, name, 1e-12, errors)
    for e in errors[:20]:
        print("drift:", e)
    if errors:
        print(f"{len(errors)} differences: rerun make_fixtures.py and commit the fixtures")
        return 1
    print("fixtures match make_fixtures.py")
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=HERE, help="folder to write the fixtures into")
    parser.add_argument("--check", action="store_true", help="compare with the committed ones")
    args = parser.parse_args()
    if args.check:
        return check()
    write(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
