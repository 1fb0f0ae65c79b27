#!/usr/bin/python3
"""PySINDy's procedure, transcribed with NumPy only, as the reference for sindyrl's core.

Transcribed from PySINDy 1.7 / 2.x:
  - PolynomialLibrary: feature order, names and evaluation (no interaction_only);
  - BaseOptimizer.fit + STLSQ._reduce (+ sklearn's ridge_regression, solver "cholesky");
  - SINDyOptimizer._unbias (sklearn LinearRegression without intercept = minimum-norm lstsq);
  - SINDy.equations(precision) and print() (2.x text: "% .3f" terms, " 0.000" for an empty row);
  - forward-difference derivative targets, x_dot = (x_next - x) / dt, and sindyrl's midpoint
    rows (the library at (x + x_next)/2, angle pairs put back on the unit circle);
  - EnsembleOptimizer._reduce (PySINDy 2.x) with each member's rows and kept features given:
    the base optimizer on theta[rows][:, kept], the kept columns placed back, np.median or
    np.mean over the members.

Run `/usr/bin/python3 pysindy_reference.py --check-sklearn` to compare the ridge and
least-squares steps with scikit-learn, when it is installed (a local check, not a dependency).
"""

import itertools
import sys

import numpy as np

COEF_THRESHOLD = 1e-14  # PySINDy's support test after the loop: |c| > 1e-14


# ---- PolynomialLibrary --------------------------------------------------------------------


def polynomial_combinations(n_inputs, degree, include_bias=True):
    """Index tuples in PySINDy's order: bias (empty tuple), then by degree, then
    combinations_with_replacement of the input indices."""
    start = 0 if include_bias else 1
    return [
        combo
        for d in range(start, degree + 1)
        for combo in itertools.combinations_with_replacement(range(n_inputs), d)
    ]


def combination_powers(combo, n_inputs):
    powers = np.zeros(n_inputs, dtype=int)
    for index in combo:
        powers[index] += 1
    return powers


def feature_names(input_names, degree, include_bias=True):
    """PolynomialLibrary.get_feature_names: factors in index order joined by a space,
    "x^2" for powers above one, "1" for the bias."""
    names = []
    for combo in polynomial_combinations(len(input_names), degree, include_bias):
        powers = combination_powers(combo, len(input_names))
        factors = [
            input_names[i] if p == 1 else "%s^%d" % (input_names[i], p)
            for i, p in enumerate(powers)
            if p != 0
        ]
        names.append(" ".join(factors) if factors else "1")
    return names


def evaluate_library(z, degree, include_bias=True):
    """Theta(z), z: n_samples x n_inputs → n_samples x n_features (products of columns)."""
    z = np.asarray(z, dtype=float)
    combos = polynomial_combinations(z.shape[1], degree, include_bias)
    theta = np.empty((z.shape[0], len(combos)))
    for j, combo in enumerate(combos):
        powers = combination_powers(combo, z.shape[1])
        theta[:, j] = np.prod(z**powers, axis=1)
    return theta


# ---- STLSQ --------------------------------------------------------------------------------


def ridge_regression(x, y, alpha):
    """sklearn.linear_model.ridge_regression(x, y, alpha) for dense x, one target, no
    intercept: solver "auto" → "cholesky", i.e. (XᵀX + αI) w = Xᵀy, or the kernel form
    w = Xᵀ (XXᵀ + αI)⁻¹ y when there are more features than samples."""
    n_samples, n_features = x.shape
    if n_features > n_samples:
        kernel = x @ x.T
        kernel.flat[:: n_samples + 1] += alpha
        return x.T @ np.linalg.solve(kernel, y)
    a = x.T @ x
    a.flat[:: n_features + 1] += alpha
    return np.linalg.solve(a, x.T @ y)


def lstsq(x, y):
    """Minimum-norm least squares (np.linalg.lstsq, rcond=None; LinearRegression without
    intercept solves the same problem with scipy's gelsd)."""
    return np.linalg.lstsq(x, y, rcond=None)[0]


class StlsqTrace:
    """What a fit did, for the fixtures' robustness checks."""

    def __init__(self):
        self.iterations = 0  # loop passes that ran ridge (= len(history) - 1)
        self.history = []
        self.threshold_margin = np.inf  # min over passes of ||w| - threshold|


def stlsq(
    theta,
    y,
    threshold=0.1,
    alpha=0.05,
    max_iter=20,
    normalize_columns=False,
    unbias=True,
    trace=None,
):
    """STLSQ(threshold, alpha, max_iter, normalize_columns) wrapped in SINDyOptimizer(unbias).
    theta: n_samples x n_features, y: n_samples x n_targets. Returns n_targets x n_features."""
    x = np.asarray(theta, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y.reshape(-1, 1)
    n_samples, n_features = x.shape
    n_targets = y.shape[1]
    trace = trace if trace is not None else StlsqTrace()

    # BaseOptimizer.fit
    x_normed = np.copy(x)
    if normalize_columns:
        reg = 1 / np.linalg.norm(x, 2, axis=0)
        x_normed = x * reg
    coef = lstsq(x_normed, y).T
    ind = np.ones((n_targets, n_features), dtype=bool)
    history = [coef]

    # STLSQ._reduce
    n_features_selected = np.sum(ind)
    for _ in range(max_iter):
        if np.count_nonzero(ind) == 0:
            coef = np.zeros((n_targets, n_features))
            break
        coef = np.zeros((n_targets, n_features))
        for i in range(n_targets):
            if np.count_nonzero(ind[i]) == 0:
                continue
            w = ridge_regression(x_normed[:, ind[i]], y[:, i], alpha)
            c = np.zeros(n_features)
            c[ind[i]] = w
            trace.threshold_margin = min(
                trace.threshold_margin, float(np.min(np.abs(np.abs(w) - threshold)))
            )
            big = np.abs(c) >= threshold
            c[~big] = 0
            coef[i] = c
            ind[i] = big
        history.append(coef)
        trace.iterations += 1
        if np.sum(ind) == n_features_selected or _no_change(history):
            break

    ind = np.abs(coef) > COEF_THRESHOLD
    if normalize_columns:
        coef = np.multiply(reg, coef)
        history = [np.multiply(reg, h) for h in history]
    trace.history = history

    # SINDyOptimizer._unbias, on the unnormalised library
    if unbias:
        unbiased = np.zeros((n_targets, n_features))
        for i in range(n_targets):
            if np.any(ind[i]):
                unbiased[i, ind[i]] = lstsq(x[:, ind[i]], y[:, i])
        coef = unbiased
    return coef


def _no_change(history):
    """STLSQ._no_change: the bool pattern of the last two history entries is the same."""
    this_coef = history[-1].flatten()
    last_coef = history[-2].flatten() if len(history) > 1 else np.zeros_like(this_coef)
    return all(bool(i) == bool(j) for i, j in zip(this_coef, last_coef))


def ridge_fit(theta, y, alpha):
    """sindyrl's "ls" model: ridge on every column, no thresholding (targets x features)."""
    x = np.asarray(theta, dtype=float)
    y = np.asarray(y, dtype=float).reshape(x.shape[0], -1)
    return np.vstack([ridge_regression(x, y[:, i], alpha) for i in range(y.shape[1])])


def rmse(theta, y, coef):
    residual = np.asarray(y) - np.asarray(theta) @ np.asarray(coef).T
    return np.sqrt(np.mean(residual**2, axis=0))


# ---- equations / print ----------------------------------------------------------------------


def format_equation(coef_row, names, precision=3):
    """SINDy.equations for one target: a term is dropped when np.round(c, precision) == 0."""

    def term(c, name):
        if np.round(c, precision) == 0:
            return ""
        return f"{c: .{precision}f} {name}"

    eq = " + ".join(filter(bool, (term(c, n) for c, n in zip(coef_row, names))))
    return eq if eq else f"{0: .{precision}f}"


def format_equations(coef, names, target_names, precision=3):
    """SINDy.print lines: "(name)' = " + equation."""
    return [
        f"({target})' = {format_equation(row, names, precision)}"
        for row, target in zip(coef, target_names)
    ]


def rounding_margin(coef, precision=3):
    """Distance of c·10^p from the nearest rounding boundary (k + 0.5): small values mean the
    printed text could differ between implementations."""
    scaled = np.abs(np.asarray(coef, dtype=float)) * 10.0**precision
    return float(np.min(np.abs(scaled - np.floor(scaled) - 0.5)))


# ---- targets ---------------------------------------------------------------------------------


def forward_difference(x, x_next, dt):
    return (np.asarray(x_next, dtype=float) - np.asarray(x, dtype=float)) / dt


def midpoint_states(x, x_next, angle_pairs):
    """(x + x_next)/2 with each (cos, sin) pair divided by its norm."""
    mid = 0.5 * (np.asarray(x, dtype=float) + np.asarray(x_next, dtype=float))
    for c, s in angle_pairs:
        r = np.hypot(mid[:, c], mid[:, s])
        mid[:, c] /= r
        mid[:, s] /= r
    return mid


# ---- EnsembleOptimizer --------------------------------------------------------------------


def ensemble(theta, y, rows, features, aggregate, base, **base_options):
    """EnsembleOptimizer._reduce with the draws given: returns (members, aggregated)."""
    theta = np.asarray(theta, dtype=float)
    y = np.asarray(y, dtype=float)
    n_targets, n_features = y.shape[1], theta.shape[1]
    members = []
    for r, keep in zip(rows, features):
        keep = np.sort(np.asarray(keep, dtype=int))
        r = np.asarray(r, dtype=int)
        coef = base(theta[r][:, keep], y[r], **base_options)
        full = np.zeros((n_targets, n_features))
        full[:, keep] = coef
        members.append(full)
    center = np.median(members, axis=0) if aggregate == "median" else np.mean(members, axis=0)
    return members, center


# ---- check against scikit-learn --------------------------------------------------------------


def check_sklearn():
    """Our ridge and least-squares steps against scikit-learn's on random problems, then every
    fixture case refitted with scikit-learn's steps swapped in."""
    try:
        from sklearn.linear_model import LinearRegression
        from sklearn.linear_model import ridge_regression as sk_ridge
    except ImportError:
        print("scikit-learn not installed: nothing checked")
        return 0
    rng = np.random.default_rng(3)
    worst = 0.0
    for n, p in [(50, 6), (200, 15), (8, 15), (15, 15)]:
        x = rng.normal(size=(n, p))
        y = rng.normal(size=n)
        for alpha in [1e-4, 0.05, 1.0]:
            worst = max(worst, float(np.max(np.abs(ridge_regression(x, y, alpha) -
                                                   sk_ridge(x, y, alpha)))))
        sk_coef = LinearRegression(fit_intercept=False).fit(x, y).coef_
        worst = max(worst, float(np.max(np.abs(lstsq(x, y) - sk_coef))))
    print(f"ridge / lstsq steps: max |ours - sklearn| = {worst:.3e}")

    import make_fixtures

    g = globals()
    ours = {name: g[name] for name in ("ridge_regression", "lstsq")}
    worst_fit = 0.0
    for spec in make_fixtures.case_specs():
        case = make_fixtures.build_case(*spec)
        expected = np.array(case["expected"]["coefficients"])
        x = np.array([t["x"] for t in case["transitions"]])
        u = np.array([t["u"] for t in case["transitions"]])
        x_next = np.array([t["x_next"] for t in case["transitions"]])
        lib = case["library"]
        theta = evaluate_library(np.hstack([x, u]), lib["polynomial_degree"], lib["include_bias"])
        ydot = forward_difference(x, x_next, case["dt"])
        try:
            g["ridge_regression"] = sk_ridge
            # The initial guess is NumPy's lstsq in PySINDy too; only the unbias step uses
            # LinearRegression, called with a 1-D target.
            g["lstsq"] = lambda a, b: (
                np.linalg.lstsq(a, b, rcond=None)[0] if b.ndim == 2
                else LinearRegression(fit_intercept=False).fit(a, b).coef_)
            theirs = stlsq(theta, ydot, **case["optimizer"])
        finally:
            g.update(ours)
        worst_fit = max(worst_fit, float(np.max(np.abs(theirs - expected) /
                                                np.maximum(1.0, np.abs(expected)))))
    print(f"fixture cases with sklearn's steps: max relative difference = {worst_fit:.3e}")
    return 0 if worst < 1e-9 and worst_fit < 1e-9 else 1


if __name__ == "__main__":
    if "--check-sklearn" in sys.argv[1:]:
        sys.exit(check_sklearn())
    print(__doc__)
