"""The parts that need no daemon: model documents, PySINDy's print(), input encoding, URLs,
and the package's Python 3.9 syntax."""

import ast
import io
import json
import math
import os
import unittest

import support  # noqa: F401  (puts the package on sys.path)

import sindyrl
from sindyrl import _arrays, _http

# A GET .../model?members=true answer of an ensemble session, shaped as the contract's
# "Additions" section describes it (model.ensemble; the daemon does not serve ensembles yet):
# "ensemble" holds n_models, aggregate, coefficients_std and inclusion_probability in the
# layout of "coefficients"; "members" lists every member's coefficients.
CONTRACT_ENSEMBLE_MODEL = {
    "version": 7,
    "kind": "sindy",
    "state_names": ["p", "v"],
    "action_names": ["u"],
    "features": ["1", "p", "v", "u"],
    "coefficients": [[0.0, 0.0, 1.0, 0.0], [0.0, -2.0, -0.3, 1.0]],
    "equations": ["(p)' =  1.000 v", "(v)' = -2.000 p + -0.300 v +  1.000 u"],
    "fit": {"samples": 400, "at_transition": 525, "rmse": [0.01, 0.02], "nonzero": 4,
            "iterations": 2, "seconds": 0.001},
    "ensemble": {
        "n_models": 3,
        "aggregate": "median",
        "coefficients_std": [[0.0, 0.0, 0.01, 0.0], [0.0, 0.05, 0.02, 0.01]],
        "inclusion_probability": [[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 2.0 / 3.0, 1.0]],
    },
    "members": [
        [[0.0, 0.0, 0.99, 0.0], [0.0, -2.05, -0.3, 1.0]],
        [[0.0, 0.0, 1.0, 0.0], [0.0, -2.0, 0.0, 0.99]],
        [[0.0, 0.0, 1.01, 0.0], [0.0, -1.95, -0.32, 1.01]],
    ],
}


def as_lists(value):
    return value.tolist() if hasattr(value, "tolist") else value


class NumpyModeTest(unittest.TestCase):
    def test_the_runner_got_the_numpy_mode_it_asked_for(self):
        expected = support.expect_numpy()
        if expected is None:
            self.skipTest("not run through run.py --numpy/--no-numpy")
        self.assertEqual(_arrays.have_numpy(), expected == "present")


class EnsembleDocumentTest(unittest.TestCase):
    """Parsing of the contract-shaped ensemble document above (no daemon serves one yet)."""

    def setUp(self):
        self.model = sindyrl.Model(json.loads(json.dumps(CONTRACT_ENSEMBLE_MODEL)))

    def test_uncertainty_fields(self):
        e = self.model.ensemble
        self.assertIsInstance(e, sindyrl.Ensemble)
        self.assertEqual(e.n_models, 3)
        self.assertEqual(e.aggregate, "median")
        self.assertEqual(as_lists(e.coefficients_std),
                         CONTRACT_ENSEMBLE_MODEL["ensemble"]["coefficients_std"])
        self.assertEqual(as_lists(e.inclusion_probability),
                         CONTRACT_ENSEMBLE_MODEL["ensemble"]["inclusion_probability"])
        self.assertAlmostEqual(float(e.inclusion_probability[1][2]), 2.0 / 3.0)

    def test_members(self):
        members = self.model.ensemble.members
        self.assertEqual(len(members), 3)
        self.assertEqual([as_lists(m) for m in members], CONTRACT_ENSEMBLE_MODEL["members"])

    def test_array_types_follow_numpy(self):
        e = self.model.ensemble
        for value in (self.model.coefficients, e.coefficients_std, e.inclusion_probability,
                      e.members[0]):
            if _arrays.have_numpy():
                self.assertEqual(type(value).__name__, "ndarray")
                self.assertEqual(value.shape, (2, 4))
                self.assertEqual(value.dtype.kind, "f")
            else:
                self.assertIsInstance(value, list)
                self.assertIsInstance(value[0], list)

    def test_members_inside_the_ensemble_object_are_read_too(self):
        doc = json.loads(json.dumps(CONTRACT_ENSEMBLE_MODEL))
        doc["ensemble"]["members"] = doc.pop("members")
        self.assertEqual(len(sindyrl.Model(doc).ensemble.members), 3)

    def test_without_members_or_ensemble(self):
        doc = json.loads(json.dumps(CONTRACT_ENSEMBLE_MODEL))
        del doc["members"]
        self.assertIsNone(sindyrl.Model(doc).ensemble.members)
        del doc["ensemble"]
        self.assertIsNone(sindyrl.Model(doc).ensemble)

    def test_print_and_coefficient(self):
        out = io.StringIO()
        self.model.print(file=out)
        self.assertEqual(out.getvalue().splitlines(), CONTRACT_ENSEMBLE_MODEL["equations"])
        self.assertEqual(self.model.coefficient("v", "p"), -2.0)
        self.assertIn("ensemble", repr(self.model))


def model_doc(rows, features, states=("x", "y"), equations=None):
    return {"version": 1, "kind": "sindy", "state_names": list(states), "action_names": ["u"],
            "features": features, "coefficients": rows, "equations": equations, "fit": {}}


class PrintTest(unittest.TestCase):
    """PySINDy's equations()/print() rule, as the daemon applies it."""

    def lines(self, rows, features, precision, **kw):
        doc = model_doc(rows, features, equations=["?"] * len(rows))
        return sindyrl.Model(doc).lines(precision=precision, **kw)

    def test_rounding_is_half_to_even_and_zero_rows_print_zero(self):
        # 0.0005 * 1000 = 0.5 rounds to 0 (dropped); 0.0015 -> 2 (kept); -0.0004 -> 0.
        got = self.lines([[0.0005, 0.0015, -0.0004], [0.0, 0.0, 0.0]], ["1", "x", "y"], 3)
        self.assertEqual(got, ["(x)' =  0.002 x", "(y)' =  0.000"])

    def test_sign_slot_and_join(self):
        got = self.lines([[1.0, -2.5, 10.25]], ["1", "x", "x y^2"], 2)
        self.assertEqual(got, ["(x)' =  1.00 1 + -2.50 x +  10.25 x y^2"])

    def test_lhs(self):
        doc = model_doc([[0.0, 1.0], [2.0, 0.0]], ["1", "y"],
                        equations=["(x)' =  1.000 y", "(y)' =  2.000 1"])
        out = io.StringIO()
        sindyrl.Model(doc).print(lhs=["dx/dt", "dy/dt"], file=out)
        self.assertEqual(out.getvalue(), "dx/dt =  1.000 y\ndy/dt =  2.000 1\n")
        with self.assertRaises(ValueError):
            sindyrl.Model(doc).print(lhs=["only one"])

    def test_non_finite_coefficient_is_printed_not_dropped(self):
        got = self.lines([[None, 1.0]], ["1", "x"], 3)
        self.assertEqual(got, ["(x)' =  nan 1 +  1.000 x"])

    def test_discrete_lines(self):
        doc = model_doc([[0.0, 0.999, 0.05, 0.0]], ["1", "x", "x^2", "x u"], states=("x",),
                        equations=["(x)[k+1] =  0.999 x[k] +  0.050 x[k]^2"])
        m = sindyrl.Model(doc)
        self.assertTrue(m.discrete)
        self.assertEqual(m.lines(), doc["equations"])
        self.assertEqual(m.lines(precision=1), ["(x)[k+1] =  1.0 x[k]"])
        self.assertEqual(m.lines(precision=2), ["(x)[k+1] =  1.00 x[k] +  0.05 x[k]^2"])

    def test_bad_precision(self):
        with self.assertRaises(ValueError):
            self.lines([[1.0]], ["1"], -1)

    def test_nn_model_has_no_equations(self):
        doc = {"version": 3, "kind": "nn", "state_names": ["p"], "action_names": ["u"],
               "features": None, "coefficients": None, "equations": None,
               "note": "model.kind nn is a neural network", "fit": {}}
        m = sindyrl.Model(doc)
        self.assertIsNone(m.coefficients)
        self.assertEqual(m.lines(), [])
        out = io.StringIO()
        m.print(file=out)
        self.assertEqual(out.getvalue(), "(no equations: model.kind nn is a neural network)\n")
        with self.assertRaises(ValueError):
            m.coefficient("p", "1")


class EncodingTest(unittest.TestCase):
    def test_non_finite_numbers_are_refused_with_their_path(self):
        with self.assertRaises(ValueError) as cm:
            _http.encode({"transitions": [{"x": [1.0, 2.0]}, {"x": [0.0, math.nan]}]})
        self.assertIn("transitions[1].x[1] is not a finite number", str(cm.exception))
        with self.assertRaises(ValueError) as cm:
            _http.encode({"t": math.inf})
        self.assertIn("t is not a finite number", str(cm.exception))

    def test_vectors(self):
        self.assertEqual(_arrays.vector((1, 2.5), "x"), [1, 2.5])
        with self.assertRaises(TypeError) as cm:
            _arrays.vector(3.0, "x")
        self.assertIn("write [3.0]", str(cm.exception))
        with self.assertRaises(TypeError):
            _arrays.rows([[1.0], 2.0], "u")

    def test_numpy_inputs_become_plain_json(self):
        if not _arrays.have_numpy():
            self.skipTest("NumPy is hidden or absent")
        import numpy as np
        body = _arrays.plain({"x": np.array([1.0, 2.0], dtype=np.float32),
                              "t": np.float64(0.5), "n": np.int64(3)})
        self.assertEqual(json.loads(_http.encode(body)), {"x": [1.0, 2.0], "t": 0.5, "n": 3})

    def test_reply_attributes(self):
        r = sindyrl.Reply({"u": [1.0], "source": "planner"})
        self.assertEqual(r.u, [1.0])
        self.assertEqual(r["source"], "planner")
        with self.assertRaises(AttributeError) as cm:
            r.plan
        self.assertIn("has: u, source", str(cm.exception))


class UrlTest(unittest.TestCase):
    def test_accepted(self):
        self.assertEqual(_http.parse_url("http://127.0.0.1:8080"), ("127.0.0.1", 8080, ""))
        self.assertEqual(_http.parse_url("http://proxy:80/sindyrl/"), ("proxy", 80, "/sindyrl"))
        self.assertEqual(_http.parse_url("http://[::1]:9"), ("::1", 9, ""))

    def test_refused(self):
        for url, words in (("https://h:1", "http://"), ("127.0.0.1:8080", "http://"),
                           ("http://:80", "no host"), ("http://h:99999", "invalid port"),
                           ("http://h:1/?a=1", "query")):
            with self.assertRaises(ValueError, msg=url) as cm:
                _http.parse_url(url)
            self.assertIn(words, str(cm.exception))
        with self.assertRaises(TypeError):
            sindyrl.Client(8080)


class SyntaxTest(unittest.TestCase):
    def test_every_file_parses_as_python_3_9(self):
        files = []
        for sub in ("sindyrl", "tests", "examples"):
            folder = os.path.join(support.PACKAGE_ROOT, sub)
            if os.path.isdir(folder):
                files += [os.path.join(folder, n) for n in sorted(os.listdir(folder))
                          if n.endswith(".py")]
        self.assertGreater(len(files), 6)
        for path in files:
            with open(path) as f:
                ast.parse(f.read(), path, feature_version=(3, 9))


if __name__ == "__main__":
    unittest.main()
