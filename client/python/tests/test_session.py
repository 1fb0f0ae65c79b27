"""Every method of Client and Session against a real sindyrld (one embedded daemon here)."""

import io
import unittest

import support

import sindyrl
from sindyrl import _arrays


def as_lists(value):
    return value.tolist() if hasattr(value, "tolist") else value


class SessionTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.client = sindyrl.Client()
        cls.transitions = support.pendulum_transitions()

    @classmethod
    def tearDownClass(cls):
        cls.client.close()

    def new_session(self, **overrides):
        s = self.client.create_session(support.pendulum_config(**overrides))
        self.addCleanup(self.delete_quietly, s)
        return s

    @staticmethod
    def delete_quietly(session):
        try:
            session.delete()
        except sindyrl.ApiError:
            pass  # the test deleted it already

    def fitted_session(self, **overrides):
        s = self.new_session(**overrides)
        x, u, x_next, t = support.columns(self.transitions)
        s.push_many(x, u, x_next, t)
        return s

    # ---- client ----

    def test_health_and_version(self):
        self.assertEqual(self.client.health(), {"status": "ok"})
        v = self.client.version()
        self.assertEqual((v.name, v.api), ("sindyrld", "v1"))
        self.assertIn("embedded", repr(self.client))

    def test_create_fills_defaults_and_lists_and_attaches(self):
        s = self.new_session(name="listed")
        self.assertRegex(s.id, "^[0-9a-f]{16}$")
        self.assertEqual(s.name, "listed")
        self.assertEqual(s.state_names, ["cos_th", "sin_th", "thdot"])
        self.assertEqual(s.action_names, ["u"])
        self.assertEqual(s.dt, 0.05)
        self.assertEqual(s.config.history_limit, 50)  # a default the daemon filled in
        self.assertEqual(s.config.model_version, 0)
        ids = [summary.id for summary in self.client.sessions()]
        self.assertIn(s.id, ids)
        summary = [x for x in self.client.sessions() if x.id == s.id][0]
        self.assertEqual((summary.name, summary.kind, summary.agent, summary.buffer_size),
                         ("listed", "sindy", "mbrl", 0))
        attached = self.client.session(s.id)
        self.assertEqual((attached.id, attached.name, attached.dt), (s.id, "listed", 0.05))
        self.assertEqual(attached.info().buffer_size, 0)

    def test_create_accepts_numpy_values(self):
        if not _arrays.have_numpy():
            self.skipTest("NumPy is hidden or absent")
        import numpy as np
        config = support.pendulum_config()
        config["action_bounds"] = {"low": np.array([-2.0]), "high": np.array([2.0])}
        config["dt"] = np.float64(0.1)
        s = self.new_session(**config)
        self.assertEqual(s.config.action_bounds, {"low": [-2], "high": [2]})

    def test_delete(self):
        s = self.client.create_session(support.pendulum_config())
        s.delete()
        self.assertNotIn(s.id, [x.id for x in self.client.sessions()])
        with self.assertRaises(sindyrl.ApiError) as cm:
            s.info()
        self.assertEqual(cm.exception.status, 404)

    # ---- transitions ----

    def test_push_and_read_back(self):
        s = self.new_session()
        tr = self.transitions[0]
        r = s.push(tr["x"], tr["u"], tr["x_next"], t=1.5)
        self.assertEqual(r, {"accepted": 1, "buffer_size": 1, "model_version": 0,
                             "refit": False})
        r = s.push(tr["x_next"], [0.25], tr["x"])  # t defaults to the previous t + dt
        self.assertEqual(r.buffer_size, 2)
        page = s.transitions()
        self.assertEqual((page.start, page.buffer_size, page.total_pushed), (0, 2, 2))
        self.assertEqual(page.transitions[0], {"x": tr["x"], "u": tr["u"],
                                               "x_next": tr["x_next"], "t": 1.5})
        self.assertAlmostEqual(page.transitions[1]["t"], 1.55)
        self.assertEqual(page.transitions[1]["u"], [0.25])

    def test_push_many_pages_and_triggers_a_refit(self):
        s = self.new_session()
        x, u, x_next, t = support.columns(self.transitions)
        r = s.push_many(x, u, x_next, t)
        # refit.every 25 and min_samples 100: this batch fits the first model.
        self.assertEqual(r, {"accepted": 300, "buffer_size": 300, "model_version": 1,
                             "refit": True})
        page = s.transitions(start=295, limit=3)
        self.assertEqual(page.start, 295)
        self.assertEqual([p["x"] for p in page.transitions], x[295:298])
        self.assertEqual(s.transitions(start=300).transitions, [])
        self.assertEqual(len(s.transitions(limit=7).transitions), 7)

    def test_push_many_splits_a_batch_over_the_body_limit(self):
        # Under the client's limit, which the daemon's allows: requests of at most 4000 bytes,
        # in order, and no 413 on the way (the limit is not lowered).
        with sindyrl.Client(daemon_args=["--max-body-bytes", "4096"]) as small:
            small.max_body_bytes = 4000
            s = small.create_session(support.pendulum_config())
            x, u, x_next, t = support.columns(self.transitions)
            r = s.push_many(x, u, x_next, t)
            self.assertEqual((r.accepted, r.buffer_size, r.refit), (300, 300, True))
            self.assertEqual(small.max_body_bytes, 4000)
            page = s.transitions(limit=300).transitions
            self.assertEqual([p["t"] for p in page], t)
            self.assertEqual([p["x"] for p in page], x)

    def test_push_many_of_a_batch_over_the_daemons_limit_arrives_whole(self):
        # The 460,000 transitions against the default 16 MiB, scaled to a 1 MiB
        # daemon: 90,000 transitions are about 14 MB, over the drain and the socket buffers.
        # Each 413 halves the client's limit and the refused part goes again, smaller.
        with sindyrl.Client(daemon_args=["--max-body-bytes", "1048576"]) as small:
            s = small.create_session(support.pendulum_config(refit={"every": 0}))
            x, u, x_next, _ = support.columns(self.transitions * 300)
            r = s.push_many(x, u, x_next)
            self.assertEqual((r.accepted, r.buffer_size), (90000, 90000))
            self.assertLessEqual(small.max_body_bytes, 1048576)
            page = s.transitions(start=89999).transitions
            self.assertEqual(page[0]["x"], x[-1])
            self.assertAlmostEqual(page[0]["t"], 89999 * s.dt, places=6)

    def test_push_many_numpy_rows_without_times(self):
        if not _arrays.have_numpy():
            self.skipTest("NumPy is hidden or absent")
        import numpy as np
        s = self.new_session()
        x, u, x_next, _ = support.columns(self.transitions[:10])
        r = s.push_many(np.array(x), np.array(u), np.array(x_next))
        self.assertEqual(r.accepted, 10)
        self.assertEqual(s.transitions().transitions[9]["x"], x[9])

    def test_push_many_lengths_must_agree(self):
        s = self.new_session()
        with self.assertRaises(ValueError) as cm:
            s.push_many([[1, 0, 0]], [[0], [0]], [[1, 0, 0]])
        self.assertIn("x 1, u 2, x_next 1", str(cm.exception))
        self.assertEqual(s.info().buffer_size, 0)

    # ---- models ----

    def test_refit_model_and_print(self):
        s = self.fitted_session()
        m = s.refit()
        self.assertIsInstance(m, sindyrl.Model)
        self.assertEqual((m.version, m.kind), (2, "sindy"))
        self.assertEqual(m.fit["samples"], 300)
        self.assertEqual(len(m.features), 14)  # sin_th^2 left out: angle_identities reduce
        self.assertEqual(m.features[:5], ["1", "cos_th", "sin_th", "thdot", "u"])
        if _arrays.have_numpy():
            self.assertEqual(m.coefficients.shape, (3, 14))
        else:
            self.assertEqual([len(r) for r in m.coefficients], [14, 14, 14])
        # The physics of the walkthrough (api/examples/README.md).
        self.assertAlmostEqual(m.coefficient("thdot", "sin_th"), -9.794, places=3)
        self.assertAlmostEqual(m.coefficient("thdot", "u"), 0.994, places=3)

        current = s.model()
        self.assertEqual(current.version, 2)
        self.assertEqual(as_lists(current.coefficients), current.raw["coefficients"])
        self.assertEqual(current.equations[2][:len("(thdot)' = -9.794 sin_th")],
                         "(thdot)' = -9.794 sin_th")
        out = io.StringIO()
        current.print(file=out)
        self.assertEqual(out.getvalue(), "".join(e + "\n" for e in current.equations))
        self.assertEqual(str(current), "\n".join(current.equations))
        # Our own formatter, on the daemon's coefficients, writes the daemon's lines.
        ours = ["({})' = {}".format(n, current._rhs(i, 3))
                for i, n in enumerate(current.state_names)]
        self.assertEqual(ours, current.equations)
        self.assertIsNone(current.ensemble)  # this daemon serves no ensembles (yet)

    def test_refit_window(self):
        s = self.fitted_session()
        self.assertEqual(s.refit(window=200).fit["samples"], 200)
        self.assertEqual(s.refit(window=0).fit["samples"], 300)

    def test_model_members_on_a_session_without_an_ensemble(self):
        s = self.fitted_session()
        m = s.model(members=True)
        self.assertEqual(m.version, 1)
        self.assertIsNone(m.ensemble)

    def test_history(self):
        s = self.new_session()
        self.assertEqual(list(s.history()), [])
        x, u, x_next, t = support.columns(self.transitions)
        s.push_many(x, u, x_next, t)
        s.refit(window=150)
        h = s.history()
        self.assertIsInstance(h, sindyrl.ModelHistory)
        self.assertEqual(h.limit, 50)
        self.assertEqual([m.version for m in h], [1, 2])
        self.assertEqual(h[-1].fit["samples"], 150)
        self.assertEqual(h[-1].equations, s.model().equations)

    # ---- actions ----

    def test_act_explores_before_a_fit_and_plans_after(self):
        s = self.new_session()
        r = s.act([1.0, 0.0, 0.0], t=0.0)
        self.assertEqual((r.source, r.model_version, r.expected_cost), ("exploration", 0, None))
        self.assertTrue(-4.0 <= r.u[0] <= 4.0)
        x, u, x_next, t = support.columns(self.transitions)
        s.push_many(x, u, x_next, t)
        r = s.act([1.0, 0.0, 0.0])
        self.assertEqual((r.source, r.model_version), ("planner", 1))
        self.assertIsInstance(r.expected_cost, float)
        self.assertNotIn("plan", r)
        r = s.act([1.0, 0.0, 0.0], t=0.5, return_plan=True)
        self.assertEqual(len(r.plan), 30)  # the horizon
        self.assertEqual(r.plan[0], r.u)
        self.assertEqual(s.act([1.0, 0.0, 0.0], explore=True).source, "exploration")
        self.assertEqual(s.act([1.0, 0.0, 0.0], greedy=True).source, "planner")

    def test_predict(self):
        s = self.fitted_session()
        states = s.predict([1.0, 0.0, 0.0], [[4.0], [4.0], [4.0]], t=0.0)
        self.assertEqual(len(states), 4)
        self.assertEqual(as_lists(states[0]), [1.0, 0.0, 0.0])
        if _arrays.have_numpy():
            self.assertEqual(states.shape, (4, 3))
        else:
            self.assertIsInstance(states, list)
        # Euler steps of the walkthrough's model: thdot after one step of u = 4.
        self.assertAlmostEqual(float(states[1][2]), 0.1988, places=4)
        self.assertEqual(as_lists(s.predict([1.0, 0.0, 0.0], [[4.0]])), as_lists(states[:2]))

    def test_step_is_a_push_then_an_act(self):
        # Two identical sessions (same seeds): step on one, push + act on the other.
        a, b = self.fitted_session(), self.fitted_session()
        x, u, x_next = [1.0, 0.0, 0.0], [0.5], [0.9999, 0.01, 0.2]
        r = a.step(x, u, x_next, t=15.0, t_next=15.05, return_plan=True)
        p = b.push(x, u, x_next, t=15.0)
        q = b.act(x_next, t=15.05, return_plan=True)
        self.assertEqual((r.accepted, r.buffer_size, r.model_version, r.refit),
                         (p.accepted, p.buffer_size, p.model_version, p.refit))
        self.assertEqual((r.u, r.source, r.expected_cost, r.plan),
                         (q.u, q.source, q.expected_cost, q.plan))
        # Without t_next the action's time is t + dt; without t the transition's is the
        # previous t + dt, and t_next is then required.
        self.assertEqual(a.step(x_next, [0.0], x, t=15.05).buffer_size, 302)
        self.assertEqual(a.step(x, [0.0], x_next, t_next=15.15).buffer_size, 303)
        times = [tr["t"] for tr in a.transitions(start=301).transitions]
        self.assertEqual(len(times), 2)
        self.assertAlmostEqual(times[0], 15.05)
        self.assertAlmostEqual(times[1], 15.1)
        with self.assertRaises(sindyrl.ApiError) as cm:
            a.step(x, [0.0], x_next)
        self.assertEqual(cm.exception.message, "t is required when transition.t is not given")

    def test_a_dqn_session_reports_its_agent_as_its_model(self):
        s = self.new_session(agent={"kind": "dqn", "seed": 3})
        m = s.model()  # available from creation on: the Q-network, no equations
        self.assertEqual((m.kind, m.equations, m.coefficients), ("dqn", None, None))
        self.assertEqual(m.agent["kind"], "dqn")
        out = io.StringIO()
        m.print(file=out)
        self.assertEqual(out.getvalue(), "(no equations: {})\n".format(m.note))
        self.assertEqual(s.act([1.0, 0.0, 0.0], greedy=True).source, "policy")

    def test_a_dyna_session_reports_its_trained_policy(self):
        s = self.new_session(
            refit={"every": 0, "window": 0, "min_samples": 0},
            planner={"kind": "random_shooting", "horizon": 10, "population": 32, "seed": 1},
            agent={"kind": "dyna", "policy": {
                "trainer": "gradient", "hidden": [8], "train": "sync", "steps_per_fit": 2000,
                "rollout": {"length": 20}, "gradient": {"horizon": 10, "batch": 16},
                "sparse": {"library": {"polynomial_degree": 1}}}})
        with self.assertRaises(sindyrl.ApiError) as cm:
            s.policy()
        self.assertEqual((cm.exception.status, cm.exception.code), (409, "not_ready"))
        x, u, x_next, t = support.columns(self.transitions)
        s.push_many(x, u, x_next, t)
        s.refit()
        p = s.policy()
        self.assertIsInstance(p, dict)
        self.assertEqual((p.policy_version, p.model_version, p.trainer), (1, 1, "gradient"))
        self.assertEqual(p.architecture["hidden"], [8])
        self.assertEqual(len(p.training["history"]), 1)
        self.assertNotIn("weights", p)
        w = s.policy(weights=True)
        self.assertEqual([len(layer["b"]) for layer in w.weights["layers"]], [8, 1])
        r = s.act([1.0, 0.0, 0.0])
        self.assertEqual((r.source, r.policy_version), ("policy", 1))
        with self.assertRaises(sindyrl.ApiError) as cm:
            self.new_session().policy()
        self.assertEqual(cm.exception.status, 400)

    def test_step_explore(self):
        s = self.fitted_session()
        r = s.step([1.0, 0.0, 0.0], [0.0], [1.0, 0.0, 0.0], t=15.0, explore=True)
        self.assertEqual(r.source, "exploration")


if __name__ == "__main__":
    unittest.main()
