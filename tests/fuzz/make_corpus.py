#!/usr/bin/env python3
"""Writes the fuzz seed corpus (tests/fuzz/corpus/): valid requests for every route and every
fixture session of harness.cpp, session creations of every kind (the contract's example from
api/examples/ and one of each model and agent), and a few classic bad bodies.
Run from anywhere: python3 tests/fuzz/make_corpus.py (it rewrites the directory)."""

import json
import math
import os
import shutil

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
OUT = os.path.join(HERE, "corpus")

# harness.cpp's fixtures: (state dim, action dim, kind).
FIXTURES = [(3, 1, "sindy"), (3, 1, "sindy-unfitted"), (2, 1, "ls"), (2, 1, "nn"), (3, 1, "dqn"),
            (2, 2, "sindy-terms"), (2, 1, "other-tenant")]


def d(obj):
    return json.dumps(obj, separators=(",", ":"))


def req(method, path, body=""):
    return f"{method} {path}\n{body}"


def seq(*requests):
    return "\n%%\n".join(requests)


def vec(n, base):
    return [round(base + 0.1 * i, 3) for i in range(n)]


def transition(nx, nu, k, with_t=True):
    t = {"x": vec(nx, 0.1 * k), "u": vec(nu, -0.2), "x_next": vec(nx, 0.1 * k + 0.01)}
    if with_t:
        t["t"] = round(0.05 * k, 3)
    return t


def main():
    shutil.rmtree(OUT, ignore_errors=True)
    os.makedirs(OUT)
    files = {}

    files["healthz"] = req("GET", "/healthz")
    files["version"] = req("HEAD", "/v1/version")
    files["metrics"] = seq(req("POST", "/v1/sessions/{0}/transitions",
                               d({"transitions": [transition(3, 1, 0)]})), req("GET", "/metrics"))
    files["list"] = req("GET", "/v1/sessions")
    files["list_other_tenant"] = req("GET", "/v1/sessions as=other")
    files["options"] = req("OPTIONS", "/v1/sessions/{0}/act")
    files["wrong_method"] = req("PUT", "/v1/sessions/{0}", "{}")
    files["unknown_session"] = req("GET", "/v1/sessions/fuzz-0123456789abcdef/model")
    # The dashboard's files and the event stream (answered, not run: the harness drops it).
    files["ui_page"] = seq(req("GET", "/ui"), req("GET", "/ui/sessions/{0}"),
                           req("GET", "/ui/assets/app.mjs"), req("HEAD", "/ui/assets/nothing"))
    files["events"] = seq(req("GET", "/v1/sessions/{0}/events"),
                          req("GET", "/v1/sessions/{0}/events as=other"),
                          req("GET", "/v1/sessions/{0}/events?x=1"),
                          req("DELETE", "/v1/sessions/{0}"), req("GET", "/v1/sessions/{0}/events"))

    for i, (nx, nu, kind) in enumerate(FIXTURES):
        sid = "{%d}" % i
        tenant = " as=other" if kind == "other-tenant" else ""
        p = f"/v1/sessions/{sid}"
        files[f"f{i}_get"] = req("GET", p + tenant)
        files[f"f{i}_get_wrong_tenant"] = req("GET", p + (" as=anonymous" if tenant else " as=other"))
        files[f"f{i}_delete_then_get"] = seq(req("DELETE", p + tenant), req("GET", p + tenant))
        files[f"f{i}_model"] = req("GET", p + "/model" + tenant)
        files[f"f{i}_history"] = req("GET", p + "/model/history" + tenant)
        for lang in ("c", "python", "latex"):
            files[f"f{i}_code_{lang}"] = req("GET", p + f"/model/code?lang={lang}" + tenant)
        point = {"x": vec(nx, 0.4), "u": vec(nu, 0.2), "t": 0.5}
        files[f"f{i}_linearize"] = req("POST", p + "/linearize" + tenant, d(point))
        files[f"f{i}_lqr"] = req("POST", p + "/lqr" + tenant, d(point))
        eye = [[1.0 if r == c else 0.0 for c in range(nx)] for r in range(nx)]
        files[f"f{i}_lqr_weights"] = req(
            "POST", p + "/lqr" + tenant,
            d(dict(point, Q=eye, R=[[0.1 if r == c else 0.0 for c in range(nu)]
                                     for r in range(nu)])))
        files[f"f{i}_transitions_page"] = req("GET", p + "/transitions?start=2&limit=5" + tenant)
        batch = {"transitions": [transition(nx, nu, k, k != 1) for k in range(3)]}
        files[f"f{i}_transitions"] = req("POST", p + "/transitions" + tenant, d(batch))
        files[f"f{i}_refit_empty"] = req("POST", p + "/refit" + tenant)
        files[f"f{i}_refit_window"] = req("POST", p + "/refit" + tenant, d({"window": 50}))
        act = {"x": vec(nx, 0.3), "t": 0.5, "return_plan": True}
        act["greedy" if kind == "dqn" else "explore"] = kind == "dqn"
        files[f"f{i}_act"] = req("POST", p + "/act" + tenant, d(act))
        files[f"f{i}_predict"] = req(
            "POST", p + "/predict" + tenant, d({"x": vec(nx, 0.2), "u": [vec(nu, 0.1)] * 4, "t": 1}))
        step = {"transition": transition(nx, nu, 7), "return_plan": kind != "dqn"}
        files[f"f{i}_step"] = req("POST", p + "/step" + tenant, d(step))
        files[f"f{i}_step_t"] = req(
            "POST", p + "/step" + tenant, d({"transition": transition(nx, nu, 8, False), "t": 2.0}))
        files[f"f{i}_bad_transition"] = req(
            "POST", p + "/transitions" + tenant,
            d({"transitions": [transition(nx, nu, 0), {"x": [1], "u": [], "x_next": [2]}]}))

    # Creations: the contract's example, then one session of each kind, each used after.
    with open(os.path.join(ROOT, "api/examples/pendulum_session.json")) as f:
        pendulum = json.load(f)
    with open(os.path.join(ROOT, "api/examples/pendulum_transitions.json")) as f:
        pendulum_tr = json.load(f)["transitions"][:30]
    pend_x = pendulum_tr[0]["x"]
    files["create_example"] = req("POST", "/v1/sessions", d(pendulum))
    files["create_example_used"] = seq(
        req("POST", "/v1/sessions", d(pendulum)),
        req("POST", "/v1/sessions/{new}/transitions", d({"transitions": pendulum_tr})),
        req("POST", "/v1/sessions/{new}/refit", d({"window": 0})),
        req("GET", "/v1/sessions/{new}/model"),
        req("POST", "/v1/sessions/{new}/act", d({"x": pend_x, "return_plan": True})),
        req("POST", "/v1/sessions/{new}/predict", d({"x": pend_x, "u": [[1], [0.5]]})),
        req("DELETE", "/v1/sessions/{new}"))

    osc = {"name": "osc", "state_names": ["p", "v"], "action_names": ["u"], "dt": 0.1,
           "action_bounds": {"low": [-1], "high": [1]},
           "refit": {"every": 4, "window": 0, "min_samples": 4},
           "planner": {"horizon": 5, "population": 10, "seed": 2},
           "cost": {"terms": [{"state": "p", "target": 0.5}, {"action": "u", "weight": 0.1}]}}
    kinds = {
        "sindy": {"model": {"kind": "sindy", "library": {"polynomial_degree": 1},
                            "optimizer": {"threshold": 0.1, "alpha": 0.05, "max_iter": 20,
                                          "normalize_columns": False, "unbias": True}}},
        "ls": {"model": {"kind": "ls", "library": {"polynomial_degree": 2, "include_bias": False},
                         "optimizer": {"alpha": 0.001}}},
        "terms": {"model": {"kind": "sindy",
                            "library": {"terms": ["1", "p", "v", "u", "sin(p)", "cos( v )",
                                                  "p^2 * u", "p*v"]}},
                  "buffer": {"capacity": 6}, "history_limit": 2},
        "cem": {"planner": {"kind": "cem", "horizon": 4, "population": 12, "iterations": 2,
                            "elites": 3, "alpha": 0.1, "init_std": 0.5, "min_std": 0.05,
                            "seed": 11}},
        "nn": {"model": {"kind": "nn", "nn": {"hidden": [4, 4], "lr": 0.01, "batch_size": 4,
                                              "steps": 3, "first_steps": 5,
                                              "init": "he_normal", "seed": 1}},
               "refit": {"every": 2, "window": 10, "min_samples": 2}},
        "dqn": {"agent": {"kind": "dqn", "hidden": [4], "actions": 3, "epsilon_start": 0.5,
                          "epsilon_decay": 0.9, "epsilon_min": 0.1, "buffer_capacity": 8,
                          "gamma": 0.9, "lr": 0.01, "batch_size": 2, "target_sync": 2,
                          "loss": "huber", "observation": "state", "init": "lecun_uniform",
                          "seed": 3}},
        "dyna": {"agent": {"kind": "dyna",
                           "policy": {"trainer": "gradient", "hidden": [4], "train": "sync",
                                      "steps_per_fit": 16, "rollout": {"length": 4},
                                      "gradient": {"horizon": 4, "batch": 2},
                                      "sparse": {"library": {"polynomial_degree": 1}}}}},
        "reference": {"cost": {"terms": [
            {"state": "p", "reference": {"sine": {"amplitude": 0.3, "period": 2.5, "phase": 0.1,
                                                  "offset": 0.2}}, "weight": 2},
            {"state": "v"}, {"action": "u", "weight": 0}]}},
    }
    tr = {"transitions": [transition(2, 1, k) for k in range(8)]}
    for name, extra in kinds.items():
        cfg = dict(osc)
        cfg.update(extra)
        files[f"create_{name}"] = seq(
            req("POST", "/v1/sessions", d(cfg)),
            req("POST", "/v1/sessions/{new}/transitions", d(tr)),
            req("POST", "/v1/sessions/{new}/refit"),
            req("GET", "/v1/sessions/{new}/model/history"),
            req("POST", "/v1/sessions/{new}/step",
                d({"transition": transition(2, 1, 9), "return_plan": True})),
            req("POST", "/v1/sessions/{new}/predict", d({"x": [0.1, 0.2], "u": [[0.3]]})),
            req("GET", "/v1/sessions"))
    dyna = dict(osc)
    dyna.update(kinds["dyna"])
    files["create_dyna_policy"] = seq(
        req("POST", "/v1/sessions", d(dyna)),
        req("GET", "/v1/sessions/{new}/policy"),
        req("POST", "/v1/sessions/{new}/transitions", d(tr)),
        req("POST", "/v1/sessions/{new}/refit"),
        req("GET", "/v1/sessions/{new}/policy?weights=true"),
        req("POST", "/v1/sessions/{new}/act", d({"x": [0.1, 0.2]})),
        req("GET", "/v1/sessions/{0}/policy"))
    multi = {"name": "arm", "state_names": ["c1", "s1", "w1", "c2", "s2", "w2"],
             "action_names": ["t1", "t2"], "dt": 0.02,
             "action_bounds": {"low": [-1, -1], "high": [1, 1]},
             "angles": [{"cos": "c1", "sin": "s1"}, {"cos": "c2", "sin": "s2"}],
             "model": {"library": {"polynomial_degree": 2}}, "buffer": {"capacity": 500},
             "planner": {"horizon": 3, "population": 4},
             "cost": {"terms": [{"angle": {"cos": "c1", "sin": "s1"}, "target": 1.0},
                                {"angle": {"cos": "c2", "sin": "s2"}, "weight": 0.5}]}}
    files["create_two_angles"] = seq(req("POST", "/v1/sessions", d(multi)),
                                     req("GET", "/v1/sessions/{new}"))
    cartpole = {"name": "cartpole-mm", "state_names": ["x", "x_dot", "cos_th", "sin_th", "thdot"],
                "action_names": ["u"], "dt": 0.05,
                "action_bounds": {"low": [-10], "high": [10]},
                "angles": [{"cos": "cos_th", "sin": "sin_th"}],
                "model": {"kind": "sindy", "form": "mass_matrix", "derivative": "midpoint",
                          "mechanics": {"coordinates": ["x", {"cos": "cos_th", "sin": "sin_th"}],
                                        "velocities": ["x_dot", "thdot"]},
                          "optimizer": {"threshold": 0.01, "alpha": 1e-5}},
                "refit": {"every": 0, "min_samples": 10},
                "planner": {"horizon": 3, "population": 4},
                "cost": {"terms": [{"angle": {"cos": "cos_th", "sin": "sin_th"},
                                    "target": 3.14159}]}}
    swings = []
    for k in range(45):
        th, w = 0.37 * k, 0.5 * ((k % 7) - 3)
        x = [0.01 * k, 0.1 * ((k % 5) - 2), round(math.cos(th), 6), round(math.sin(th), 6), w]
        xn = [x[0] + 0.05 * x[1], x[1] + 0.02 * k, round(math.cos(th + 0.05 * w), 6),
              round(math.sin(th + 0.05 * w), 6), w - 0.5 * math.sin(th)]
        swings.append({"x": x, "u": [round(3 * math.sin(k), 3)], "x_next": xn})
    files["create_mass_matrix"] = seq(
        req("POST", "/v1/sessions", d(cartpole)),
        req("POST", "/v1/sessions/{new}/transitions", d({"transitions": swings})),
        req("POST", "/v1/sessions/{new}/refit", "{}"),
        req("GET", "/v1/sessions/{new}/model"),
        req("POST", "/v1/sessions/{new}/predict", d({"x": swings[3]["x"], "u": [[1.0], [2.0]]})),
        req("POST", "/v1/sessions/{new}/linearize", d({"x": swings[5]["x"], "u": [0.5]})),
        req("GET", "/v1/sessions/{new}"))
    files["create_as_other"] = seq(req("POST", "/v1/sessions as=other", d(osc)),
                                   req("GET", "/v1/sessions/{new}"),
                                   req("GET", "/v1/sessions/{new} as=other"))

    # The derivative endpoints' refusals, on the fitted pendulum (0), the dqn (4), the
    # unfitted (1) and another tenant's (6).
    at = {"x": [-1, 0, 0], "u": [0]}
    eye3 = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    bad = {
        "linearize_members_no_ensemble": ("linearize", dict(at, members=True)),
        "linearize_members_not_bool": ("linearize", dict(at, members=1)),
        "linearize_short_x": ("linearize", {"x": [1, 0], "u": [0]}),
        "linearize_no_u": ("linearize", {"x": [1, 0, 0]}),
        "linearize_unknown_field": ("linearize", dict(at, dt=1)),
        "linearize_far": ("linearize", {"x": [1e300, -1e300, 1e300], "u": [1e300]}),
        "lqr_q_rows": ("lqr", dict(at, Q=[[1, 0], [0, 1]])),
        "lqr_q_ragged": ("lqr", dict(at, Q=[[1, 0, 0], [0, 1], [0, 0, 1]])),
        "lqr_q_asymmetric": ("lqr", dict(at, Q=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])),
        "lqr_q_negative": ("lqr", dict(at, Q=[[1, 0, 0], [0, -1, 0], [0, 0, 1]])),
        "lqr_q_zero": ("lqr", dict(at, Q=[[0, 0, 0], [0, 0, 0], [0, 0, 0]])),
        "lqr_q_huge": ("lqr", dict(at, Q=[[1e308, 0, 0], [0, 1e308, 0], [0, 0, 1e308]])),
        "lqr_q_not_matrix": ("lqr", dict(at, Q=[1, 0, 0])),
        "lqr_r_zero": ("lqr", dict(at, R=[[0]])),
        "lqr_r_wide": ("lqr", dict(at, R=[[1, 0]])),
        "lqr_r_tiny": ("lqr", dict(at, Q=eye3, R=[[5e-324]])),
        "lqr_r_scalar": ("lqr", dict(at, R=0.1)),
        "lqr_t": ("lqr", dict(at, t=-1e308)),
    }
    for name, (route, body) in bad.items():
        files[f"bad_{name}"] = req("POST", f"/v1/sessions/{{0}}/{route}", d(body))
    files["bad_lqr_nan_q"] = req("POST", "/v1/sessions/{0}/lqr",
                                 '{"x": [-1, 0, 0], "u": [0], "Q": [[1, 0, 0], [0, NaN, 0], '
                                 '[0, 0, 1]]}')
    files["bad_lqr_nan_r"] = req("POST", "/v1/sessions/{0}/lqr",
                                 '{"x": [-1, 0, 0], "u": [0], "R": [[NaN]]}')
    files["bad_linearize_inf"] = req("POST", "/v1/sessions/{0}/linearize",
                                     '{"x": [Infinity, 0, 0], "u": [0]}')
    files["bad_linearize_dqn"] = req("POST", "/v1/sessions/{4}/linearize", d(at))
    files["bad_lqr_unfitted"] = req("POST", "/v1/sessions/{1}/lqr", d(at))
    files["bad_lqr_other_tenant"] = req("POST", "/v1/sessions/{6}/lqr",
                                        d({"x": [0, 0], "u": [0]}))
    files["bad_code_lang"] = seq(req("GET", "/v1/sessions/{0}/model/code?lang=java"),
                                 req("GET", "/v1/sessions/{0}/model/code"),
                                 req("GET", "/v1/sessions/{0}/model/code?lang=c&lang=python"),
                                 req("GET", "/v1/sessions/{0}/model/code?lang=c&x=1"),
                                 req("GET", "/v1/sessions/{0}/model/code?lang="),
                                 req("POST", "/v1/sessions/{0}/model/code?lang=c", "{}"))

    # The iLQR planner: sessions of its options, planned with, differentiated, exported; the
    # unstable a' = a that the action cannot reach (lqr: 422 no_solution).
    # 12 transitions with varied actions: enough rows for the degree-2 library's 10 features.
    tr12 = {"transitions": [dict(transition(2, 1, k), u=[round(0.1 * (3 * k % 7) - 0.3, 3)])
                            for k in range(12)]}

    def ilqr_session(name, planner, extra=None):
        cfg = dict(osc, planner=planner)
        cfg.update(extra or {})
        files[f"create_ilqr_{name}"] = seq(
            req("POST", "/v1/sessions", d(cfg)),
            req("POST", "/v1/sessions/{new}/transitions", d(tr12)),
            req("POST", "/v1/sessions/{new}/refit"),
            req("POST", "/v1/sessions/{new}/act", d({"x": [0.1, -0.2], "t": 0.3,
                                                      "return_plan": True})),
            req("POST", "/v1/sessions/{new}/step",
                d({"transition": transition(2, 1, 9), "return_plan": True})),
            req("POST", "/v1/sessions/{new}/linearize", d({"x": [0.1, 0.2], "u": [0.3]})),
            req("POST", "/v1/sessions/{new}/lqr", d({"x": [0, 0], "u": [0]})),
            req("GET", "/v1/sessions/{new}/model/code?lang=python"))

    ilqr_session("defaults", {"kind": "ilqr", "horizon": 6, "seed": 4})
    ilqr_session("options", {"kind": "ilqr", "horizon": 5, "population": 8, "seed": 5,
                             "integrator": "rk4",
                             "ilqr": {"iterations": 3, "line_search_steps": 4, "min_step": 0.01,
                                      "regularization": {"initial": 0.5, "factor": 3,
                                                         "min": 1e-4, "max": 100},
                                      "init": "sampling"}})
    ilqr_session("policy", {"kind": "ilqr", "horizon": 5, "ilqr": {"warm_start": "policy"}})
    ilqr_session("discrete", {"kind": "ilqr", "horizon": 4, "ilqr": {"init": "zero"}},
                 {"model": {"kind": "sindy", "derivative": "discrete",
                            "library": {"polynomial_degree": 2}}})
    ilqr_session("ensemble", {"kind": "ilqr", "horizon": 4},
                 {"model": {"kind": "sindy", "library": {"polynomial_degree": 1},
                            "ensemble": {"n_models": 3, "seed": 1}}})
    ilqr_session("ls", {"kind": "ilqr", "horizon": 4},
                 {"model": {"kind": "ls", "library": {"polynomial_degree": 2}}})
    ilqr_session("nn", {"kind": "ilqr", "horizon": 3},
                 {"model": {"kind": "nn", "nn": {"hidden": [4], "batch_size": 4, "steps": 3,
                                                 "first_steps": 5, "seed": 1}},
                  "refit": {"every": 2, "window": 10, "min_samples": 2}})
    files["create_ilqr_members"] = seq(
        req("POST", "/v1/sessions", d(dict(osc, model={"kind": "sindy", "ensemble": {
            "n_models": 4, "seed": 2}}))),
        req("POST", "/v1/sessions/{new}/transitions", d(tr12)),
        req("POST", "/v1/sessions/{new}/refit"),
        req("POST", "/v1/sessions/{new}/linearize",
            d({"x": [0.1, 0.2], "u": [0.3], "members": True})),
        req("GET", "/v1/sessions/{new}/model/code?lang=latex"))
    for name, planner in {
        "cem_field": {"kind": "ilqr", "elites": 3},
        "under_cem": {"kind": "cem", "ilqr": {"iterations": 2}},
        "init_previous": {"kind": "ilqr", "ilqr": {"init": "previous"}},
        "warm_start": {"kind": "ilqr", "ilqr": {"warm_start": "nominal"}},
        "min_step_zero": {"kind": "ilqr", "ilqr": {"min_step": 0}},
        "regularization": {"kind": "ilqr", "ilqr": {"regularization": {"min": 2, "max": 1}}},
        "unknown": {"kind": "ilqr", "ilqr": {"iteration": 2}},
        "mode": {"kind": "ilqr", "uncertainty": {"mode": "tsinf"}},
        "iterations": {"kind": "ilqr", "ilqr": {"iterations": 101, "line_search_steps": 0}},
    }.items():
        files[f"bad_ilqr_{name}"] = req("POST", "/v1/sessions", d(dict(osc, planner=planner)))
    unreachable = {"transitions": [
        {"x": [a, b], "u": [u], "x_next": [a + 0.1 * a, b + 0.1 * u]}
        for a, b, u in ((0.1 * (i % 7) - 0.3, 0.05 * (i % 5) - 0.1, 0.1 * (i % 3) - 0.1)
                        for i in range(20))]}
    files["lqr_no_solution"] = seq(
        req("POST", "/v1/sessions", d(dict(osc, name="unreachable", state_names=["a", "b"],
                                           model={"kind": "sindy",
                                                  "library": {"polynomial_degree": 1}},
                                           cost={"terms": [{"state": "a"}, {"state": "b"},
                                                           {"action": "u", "weight": 0.01}]}))),
        req("POST", "/v1/sessions/{new}/transitions", d(unreachable)),
        req("POST", "/v1/sessions/{new}/refit"),
        req("POST", "/v1/sessions/{new}/linearize", d({"x": [0, 0], "u": [0]})),
        req("POST", "/v1/sessions/{new}/lqr", d({"x": [0, 0], "u": [0]})),
        req("POST", "/v1/sessions/{new}/lqr", d({"x": [0, 0], "u": [0], "Q": [[0, 0], [0, 1]]})),
        req("GET", "/v1/sessions/{new}"))

    # Classic bad bodies (each a 400, none may crash or change anything).
    files["bad_json"] = req("POST", "/v1/sessions/{0}/act", '{"x": [1, 2,')
    files["bad_nan"] = req("POST", "/v1/sessions/{0}/act", '{"x": [NaN, 0, 0]}')
    files["bad_overflow"] = req("POST", "/v1/sessions/{2}/act", '{"x": [1e400, 0]}')
    files["bad_deep"] = req("POST", "/v1/sessions", "[" * 70 + "]" * 70)
    files["bad_empty"] = req("POST", "/v1/sessions", "")
    files["bad_unknown_field"] = req("POST", "/v1/sessions", d(dict(osc, treshold=1)))

    for name, text in files.items():
        with open(os.path.join(OUT, name), "w") as f:
            f.write(text)
    print(f"make_corpus: {len(files)} files in {OUT}")


if __name__ == "__main__":
    main()
