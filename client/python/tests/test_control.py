"""linearize, lqr, model_code and the ilqr planner's plan against a real sindyrld, on a model
fitted exactly from a known linear system x' = A x + B u: the answers are checked against the
truth and a plain-Python Riccati iteration, not against the daemon's own numbers. model_code of
a mass-matrix model fitted exactly from a known M(q) w' = r against the truth, predict and
linearize."""

import math
import random
import unittest

import support

import sindyrl
from sindyrl import _arrays

DT = 0.1
# An unstable saddle (eigenvalues 1.19 and -1.69) that the action reaches through v.
A_TRUE = [[0.0, 1.0], [2.0, -0.5]]
B_TRUE = [[0.0], [1.0]]
# a' = a: unstable, and the action reaches only b: no stabilizing LQR.
A_UNREACHABLE = [[1.0, 0.0], [0.0, 0.0]]
B_UNREACHABLE = [[0.0], [1.0]]


def as_lists(value):
    return value.tolist() if hasattr(value, "tolist") else value


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))]
            for i in range(len(a))]


def transpose(a):
    return [list(r) for r in zip(*a)]


def add(a, b, scale=1.0):
    return [[x + scale * y for x, y in zip(ra, rb)] for ra, rb in zip(a, b)]


def eye(n):
    return [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]


def worst(a, b):
    """Largest |a - b| / max(1, |b|) over two matrices of the same shape."""
    a, b = as_lists(a), as_lists(b)
    assert len(a) == len(b) and all(len(x) == len(y) for x, y in zip(a, b)), (a, b)
    return max(abs(x - y) / max(1.0, abs(y)) for ra, rb in zip(a, b) for x, y in zip(ra, rb))


def discrete(a, b):
    """The Euler step of x' = A x + B u: (I + dt A, dt B)."""
    return add(eye(len(a)), a, DT), [[DT * v for v in row] for row in b]


def riccati_gain(a, b, q, r):
    """K and P of the discrete LQR (one action) by the plain Riccati iteration
    P <- Q + A'PA - A'PB (R + B'PB)^-1 B'PA from P = Q, until it stops moving."""
    at, bt = transpose(a), transpose(b)
    p = q
    for _ in range(100000):
        pa, pb = matmul(p, a), matmul(p, b)
        s = r[0][0] + matmul(bt, pb)[0][0]
        k = [[v / s for v in matmul(bt, pa)[0]]]
        nxt = add(add(q, matmul(at, pa)), matmul(matmul(at, pb), k), -1.0)
        if worst(nxt, p) < 1e-15:
            return k, nxt
        p = nxt
    raise AssertionError("the Riccati iteration did not converge")


def linear_config(**overrides):
    config = {
        "name": "linear",
        "state_names": ["p", "v"],
        "action_names": ["u"],
        "dt": DT,
        "action_bounds": {"low": [-5], "high": [5]},
        "model": {"kind": "sindy", "library": {"polynomial_degree": 1}},
        "refit": {"every": 0, "window": 0, "min_samples": 0},
        "planner": {"horizon": 10, "population": 64, "seed": 3},
        "cost": {"terms": [{"state": "p", "weight": 1.0}, {"state": "v", "weight": 0.5},
                           {"action": "u", "weight": 0.05}]},
    }
    config.update(overrides)
    return config


def mass_matrix_config():
    """A cart-pole-like session in model.form mass_matrix (Euler planner steps)."""
    return {
        "name": "mass-matrix",
        "state_names": ["x", "x_dot", "cos_th", "sin_th", "thdot"],
        "action_names": ["u"],
        "dt": DT,
        "action_bounds": {"low": [-5], "high": [5]},
        "angles": [{"cos": "cos_th", "sin": "sin_th"}],
        "model": {"kind": "sindy", "form": "mass_matrix", "derivative": "forward",
                  "mechanics": {"coordinates": ["x", {"cos": "cos_th", "sin": "sin_th"}],
                                "velocities": ["x_dot", "thdot"]},
                  "optimizer": {"threshold": 0.01, "alpha": 1e-8}},
        "refit": {"every": 0, "window": 0, "min_samples": 0},
        "planner": {"horizon": 5, "population": 16, "seed": 3},
        "cost": {"terms": [{"action": "u", "weight": 1.0}]},
    }


def mass_matrix_f(state, u):
    """The true x' of [[1, a c], [a c, 1]] (x_dot', thdot') = (u, -9 s), a = 0.5."""
    x, v, c, s, w = state
    a, det = 0.5, 1.0 - 0.25 * c * c
    rx, rt = u[0], -9.0 * s
    return [v, (rx - a * c * rt) / det, -s * w, c * w, (rt - a * c * rx) / det]


class ControlTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.client = sindyrl.Client()

    @classmethod
    def tearDownClass(cls):
        cls.client.close()

    def fitted(self, a, b, **overrides):
        """A session fitted on 60 exact Euler transitions of x' = a x + b u."""
        s = self.client.create_session(linear_config(**overrides))
        self.addCleanup(s.delete)
        rng = random.Random(5)
        xs, us, nexts = [], [], []
        for _ in range(60):
            x = [rng.uniform(-1, 1), rng.uniform(-1, 1)]
            u = [rng.uniform(-2, 2)]
            f = [sum(a[i][j] * x[j] for j in range(2)) + b[i][0] * u[0] for i in range(2)]
            xs.append(x)
            us.append(u)
            nexts.append([x[i] + DT * f[i] for i in range(2)])
        s.push_many(xs, us, nexts)
        self.model = s.refit()
        return s

    def assertMatrix(self, value, rows, cols):
        if _arrays.have_numpy():
            self.assertEqual(value.shape, (rows, cols))
            self.assertEqual(value.dtype.kind, "f")
        else:
            self.assertIsInstance(value, list)
            self.assertEqual([len(r) for r in value], [cols] * rows)

    def test_linearize_recovers_the_true_system(self):
        s = self.fitted(A_TRUE, B_TRUE)
        a_d, b_d = discrete(A_TRUE, B_TRUE)
        for x, u, t in (([0.0, 0.0], [0.0], None), ([0.7, -1.3], [2.5], 4.0)):
            r = s.linearize(x, u, t=t)
            self.assertEqual(r.model_version, self.model.version)
            self.assertEqual(set(r), {"model_version", "A", "B", "A_d", "B_d"})
            for name, rows, cols in (("A", 2, 2), ("B", 2, 1), ("A_d", 2, 2), ("B_d", 2, 1)):
                self.assertMatrix(r[name], rows, cols)
            self.assertLess(worst(r.A, A_TRUE), 1e-9)
            self.assertLess(worst(r.B, B_TRUE), 1e-9)
            self.assertLess(worst(r.A_d, a_d), 1e-9)
            self.assertLess(worst(r.B_d, b_d), 1e-9)

    def test_linearize_members_of_an_ensemble(self):
        s = self.fitted(A_TRUE, B_TRUE, model={"kind": "sindy",
                                               "library": {"polynomial_degree": 1},
                                               "ensemble": {"n_models": 3, "seed": 2}})
        r = s.linearize([0.1, 0.2], [0.3], members=True)
        self.assertEqual(len(r.members), 3)
        for m in r.members:
            self.assertEqual(set(m), {"A", "B", "A_d", "B_d"})
            self.assertLess(worst(m.A, A_TRUE), 1e-9)  # exact data: every member is the truth
            self.assertMatrix(m.B_d, 2, 1)
        plain = self.fitted(A_TRUE, B_TRUE)
        self.assertNotIn("members", plain.linearize([0.1, 0.2], [0.3]))
        with self.assertRaises(sindyrl.ApiError) as cm:
            plain.linearize([0.1, 0.2], [0.3], members=True)
        self.assertEqual((cm.exception.status, cm.exception.code), (400, "invalid_argument"))
        self.assertIn("members applies to an ensemble", cm.exception.message)

    def test_lqr_matches_a_riccati_iteration(self):
        s = self.fitted(A_TRUE, B_TRUE)
        a_d, b_d = discrete(A_TRUE, B_TRUE)
        # The defaults: the stage cost's Gauss-Newton Hessian, 2 w per term.
        r = s.lqr([0.0, 0.0], [0.0])
        self.assertEqual(r.model_version, self.model.version)
        self.assertEqual(as_lists(r.Q), [[2.0, 0.0], [0.0, 1.0]])
        self.assertEqual(as_lists(r.R), [[0.1]])
        k, p = riccati_gain(a_d, b_d, [[2.0, 0.0], [0.0, 1.0]], [[0.1]])
        self.assertMatrix(r.K, 1, 2)
        self.assertMatrix(r.P, 2, 2)
        self.assertLess(worst(r.K, k), 1e-7)
        self.assertLess(worst(r.P, p), 1e-7)
        self.assertMatrix(r.closed_loop_eigenvalues, 2, 2)  # rows [re, im]
        self.assertLess(r.spectral_radius, 1.0)
        moduli = [abs(complex(re, im)) for re, im in as_lists(r.closed_loop_eigenvalues)]
        self.assertAlmostEqual(max(moduli), r.spectral_radius, places=12)

        # Given weights (NumPy arrays when NumPy is there) are used as given.
        q, rr = [[1.0, 0.0], [0.0, 3.0]], [[0.5]]
        if _arrays.have_numpy():
            import numpy as np
            q, rr = np.array(q), np.array(rr)
        given = s.lqr([0.0, 0.0], [0.0], t=1.0, Q=q, R=rr)
        self.assertEqual(as_lists(given.Q), [[1.0, 0.0], [0.0, 3.0]])
        self.assertEqual(as_lists(given.R), [[0.5]])
        k, _ = riccati_gain(a_d, b_d, [[1.0, 0.0], [0.0, 3.0]], [[0.5]])
        self.assertLess(worst(given.K, k), 1e-7)

    def test_lqr_without_a_stabilizing_solution_is_422(self):
        s = self.fitted(A_UNREACHABLE, B_UNREACHABLE)
        self.assertLess(worst(s.linearize([0.0, 0.0], [0.0]).A_d, [[1.1, 0.0], [0.0, 1.0]]),
                        1e-9)
        with self.assertRaises(sindyrl.ApiError) as cm:
            s.lqr([0.0, 0.0], [0.0])
        e = cm.exception
        self.assertEqual((e.status, e.code), (422, "no_solution"))
        self.assertIn("no stabilizing LQR solution", e.message)
        self.assertEqual((e.method, e.path), ("POST", "/v1/sessions/{}/lqr".format(s.id)))
        # Q not weighting a: P settles, the closed loop keeps a's eigenvalue 1.1.
        with self.assertRaises(sindyrl.ApiError) as cm:
            s.lqr([0.0, 0.0], [0.0], Q=[[0.0, 0.0], [0.0, 1.0]])
        self.assertEqual(cm.exception.status, 422)
        self.assertIn("spectral radius 1.1", cm.exception.message)

    def test_lqr_and_linearize_refusals(self):
        s = self.fitted(A_TRUE, B_TRUE)
        cases = [
            (lambda: s.lqr([0.0, 0.0], [0.0], Q=[[1.0]]), "Q has 1 rows"),
            (lambda: s.lqr([0.0, 0.0], [0.0], R=[[0.0]]), "R must be positive definite"),
            (lambda: s.linearize([0.0], [0.0]), "x has 1 values; this session's state has 2"),
            (lambda: s.linearize([0.0, 0.0], [0.0, 1.0]), "u has 2 values"),
        ]
        for call, words in cases:
            with self.assertRaises(sindyrl.ApiError) as cm:
                call()
            self.assertEqual((cm.exception.status, cm.exception.code), (400, "invalid_argument"))
            self.assertIn(words, cm.exception.message)
        # Non-finite numbers never leave the client; they are named by their path.
        with self.assertRaises(ValueError) as cm:
            s.lqr([0.0, 0.0], [0.0], Q=[[1.0, 0.0], [0.0, float("nan")]])
        self.assertIn("Q[1][1] is not a finite number", str(cm.exception))
        with self.assertRaises(TypeError):
            s.lqr([0.0, 0.0], [0.0], R=0.1)
        # Before a fit: 409 not_ready.
        empty = self.client.create_session(linear_config())
        self.addCleanup(empty.delete)
        for call in (lambda: empty.linearize([0.0, 0.0], [0.0]),
                     lambda: empty.lqr([0.0, 0.0], [0.0]),
                     lambda: empty.model_code("python")):
            with self.assertRaises(sindyrl.ApiError) as cm:
                call()
            self.assertEqual((cm.exception.status, cm.exception.code), (409, "not_ready"))

    def test_model_code_python_runs_as_predict(self):
        s = self.fitted(A_TRUE, B_TRUE)
        text = s.model_code("python")
        self.assertIsInstance(text, str)
        self.assertIn("sindyrld model version {}".format(self.model.version), text)
        if not _arrays.have_numpy():
            self.skipTest("the exported Python needs NumPy, which is hidden or absent")
        import numpy as np
        namespace = {}
        exec(compile(text, "<model_code>", "exec"), namespace)
        f, jacobian = namespace["f"], namespace["jacobian"]
        rng = random.Random(11)
        for _ in range(5):
            x = [rng.uniform(-2, 2), rng.uniform(-2, 2)]
            u = [rng.uniform(-4, 4)]
            # predict's first step is one Euler step of the same f.
            step = np.array(x) + DT * f(np.array(x), np.array(u), 0.0)
            predicted = s.predict(x, [u])
            self.assertLess(worst([step.tolist()], [as_lists(predicted[1])]), 1e-12)
            dfdx, dfdu = jacobian(np.array([x]), np.array([u]))
            lin = s.linearize(x, u)
            self.assertLess(worst(dfdx[0], lin.A), 1e-12)
            self.assertLess(worst(dfdu[0], lin.B), 1e-12)

    def test_model_code_of_a_mass_matrix_model(self):
        s = self.client.create_session(mass_matrix_config())
        self.addCleanup(s.delete)
        rng = random.Random(7)
        xs, us, nexts = [], [], []
        for _ in range(300):
            th = rng.uniform(-3.1, 3.1)
            x = [rng.uniform(-1, 1), rng.uniform(-2, 2), math.cos(th), math.sin(th),
                 rng.uniform(-2, 2)]
            u = [rng.uniform(-5, 5)]
            xs.append(x)
            us.append(u)
            nexts.append([a + DT * b for a, b in zip(x, mass_matrix_f(x, u))])
        s.push_many(xs, us, nexts)
        model = s.refit()
        self.assertEqual(model.raw["form"], "mass_matrix")
        text = s.model_code("python")
        self.assertIn("sindyrld model version {}".format(model.version), text)
        self.assertIn("form mass_matrix", text)
        self.assertIn("\\dot{\\mathrm{thdot}} + 0.5\\,\\mathrm{cos\\_th}\\,"
                      "\\dot{\\mathrm{x\\_dot}} &= -9\\,\\mathrm{sin\\_th}",
                      s.model_code("latex"))
        self.assertIn("sindyrl_lu_factor", s.model_code("c"))
        if not _arrays.have_numpy():
            self.skipTest("the exported Python needs NumPy, which is hidden or absent")
        import numpy as np
        namespace = {}
        exec(compile(text, "<model_code>", "exec"), namespace)
        f, jacobian = namespace["f"], namespace["jacobian"]
        for _ in range(5):
            th = rng.uniform(-3.1, 3.1)
            x = [rng.uniform(-1, 1), rng.uniform(-2, 2), math.cos(th), math.sin(th),
                 rng.uniform(-2, 2)]
            u = [rng.uniform(-5, 5)]
            xdot = f(np.array(x), np.array(u))
            self.assertLess(worst([xdot.tolist()], [mass_matrix_f(x, u)]), 1e-6)
            # predict's first step is one Euler step of the same f (the angle rows are put
            # back on the circle after it, so only x, x_dot and thdot compare).
            predicted = as_lists(s.predict(x, [u])[1])
            for i in (0, 1, 4):
                self.assertLess(abs(x[i] + DT * xdot[i] - predicted[i]), 1e-12)
            dfdx, dfdu = jacobian(np.array([x]), np.array([u]))
            lin = s.linearize(x, u)
            self.assertLess(worst(dfdx[0], lin.A), 1e-9)
            self.assertLess(worst(dfdu[0], lin.B), 1e-9)
            # The truth's dx_dot'/du = 1 / det M.
            self.assertLess(abs(dfdu[0][1][0] - 1.0 / (1.0 - 0.25 * x[2] ** 2)), 1e-6)

    def test_model_code_each_language_and_a_bad_one(self):
        s = self.fitted(A_TRUE, B_TRUE)
        c = s.model_code("c")
        self.assertIn("void f(const double* x, const double* u, double t, double* xdot)", c)
        self.assertIn("jacobian(", c)
        latex = s.model_code("latex")
        self.assertIn("aligned", latex)
        self.assertIn("sindyrld model version {}".format(self.model.version), latex)
        with self.assertRaises(sindyrl.ApiError) as cm:
            s.model_code("java")
        e = cm.exception
        self.assertEqual((e.status, e.code), (400, "invalid_argument"))
        self.assertIn("lang must be one of c, python, latex, not 'java'", e.message)
        with self.assertRaises(TypeError):
            s.model_code(None)

    def test_ilqr_act_exposes_states_and_gains(self):
        s = self.fitted(A_TRUE, B_TRUE, planner={"kind": "ilqr", "horizon": 12, "seed": 3})
        self.assertEqual(s.config.planner["ilqr"]["iterations"], 2)  # the default filled in
        x = [0.3, -0.2]
        plain = s.act(x, t=0.0)
        self.assertEqual(plain.source, "planner")
        for name in ("plan", "states", "gains"):
            self.assertNotIn(name, plain)
        r = s.act(x, t=0.0, return_plan=True)
        self.assertEqual(len(r.plan), 12)
        self.assertEqual(r.plan[0], r.u)
        self.assertEqual(len(r.states), 13)
        self.assertEqual(r.states[0], x)
        self.assertEqual(len(r.gains), 12)
        for k in r.gains:
            self.assertEqual([len(row) for row in k], [2])  # nu x nx
        # The nominal states are predict's rollout of the plan.
        self.assertEqual(as_lists(s.predict(x, r.plan)), r.states)
        # step returns them too.
        st = s.step(x, r.u, r.states[1], t=0.0, return_plan=True)
        self.assertEqual((len(st.plan), len(st.states), len(st.gains)), (12, 13, 12))


if __name__ == "__main__":
    unittest.main()
