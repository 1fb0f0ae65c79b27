// model.form mass_matrix on a real daemon: a cart-pole session fitted on 400 random true
// transitions recovers the six terms of M(q)·ẇ = r with the physical constants; predict follows
// the simulator; linearize is the model's exact Jacobian; the model survives a restart; and
// the refusals: bad mechanics (400 naming the field), ensembles, and the det-M guard (409).

#include <catch2/catch.hpp>
#include <cmath>

#include "cartpole.hpp"
#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

struct DataDir {
  std::string path = MakeTempDir();
  ~DataDir() { RemoveDir(path); }
};

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

using cartpole::Observe;
using cartpole::RandomTransitions;
using cartpole::Step;

json Config() {
  return json::parse(R"({
    "name": "cartpole-mm",
    "state_names": ["x", "x_dot", "cos_th", "sin_th", "thdot"],
    "action_names": ["u"], "dt": 0.05,
    "action_bounds": {"low": [-10], "high": [10]},
    "angles": [{"cos": "cos_th", "sin": "sin_th"}],
    "model": {"kind": "sindy", "form": "mass_matrix", "derivative": "midpoint",
              "mechanics": {"coordinates": ["x", {"cos": "cos_th", "sin": "sin_th"}],
                            "velocities": ["x_dot", "thdot"]},
              "optimizer": {"threshold": 0.05, "alpha": 1e-5}},
    "refit": {"every": 0, "window": 0, "min_samples": 10},
    "planner": {"kind": "random_shooting", "horizon": 10, "population": 50, "seed": 1,
                "integrator": "rk4"},
    "cost": {"terms": [{"angle": {"cos": "cos_th", "sin": "sin_th"}, "target": 3.14159,
                        "weight": 1.0}, {"action": "u", "weight": 0.001}]}
  })");
}

// The coefficient of `name` in `names`/`values`, or NaN when absent.
double Coefficient(const json& names, const json& values, const std::string& name) {
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return values[i].get<double>();
  }
  return NAN;
}

void CheckError(const Reply& r, int status, const std::string& code, const std::string& words) {
  INFO(r.text);
  CHECK(r.status == status);
  CHECK(r.Code() == code);
  CHECK(r.Message().find(words) != std::string::npos);
}

}  // namespace

TEST_CASE("a mass-matrix cart-pole session recovers its physics and plans with it",
          "[integration][mass_matrix]") {
  DataDir dir;
  json model_before, ensemble_before;
  std::string id, ensemble_id;
  {
    Daemon d({"--data-dir", dir.path});
    id = d.CreateSession(Config());
    const Reply session = d.Get(S(id));
    CHECK(session.body["model"]["form"] == "mass_matrix");
    CHECK(session.body["model"]["mechanics"]["coordinates"][1]["sin"] == "sin_th");
    CHECK(session.body["model"]["mechanics"]["velocities"] == json({"x_dot", "thdot"}));
    CHECK_FALSE(session.body["model"].contains("library"));
    // Posting the session object back creates the same session.
    json again = session.body;
    for (const char* k : {"id", "buffer_size", "model_version", "created_at"}) again.erase(k);
    CHECK(d.Post("/v1/sessions", again).status == 201);

    CheckError(d.Get(S(id, "/model")), 409, "not_ready", "");
    REQUIRE(d.Post(S(id, "/transitions"), RandomTransitions(400, 0)).status == 200);
    const Reply refit = d.Post(S(id, "/refit"), json::object());
    INFO(refit.text);
    REQUIRE(refit.status == 200);
    const json m = d.Get(S(id, "/model")).body;
    INFO(m.dump(1));
    CHECK(m["form"] == "mass_matrix");
    CHECK(m["fit"]["nonzero"] == 6);
    const json& rows = m["mass_matrix"];
    REQUIRE(rows.size() == 2);
    CHECK(rows[0]["state"] == "x_dot");
    CHECK(rows[0]["terms"][0] == "(x_dot)'");
    CHECK(rows[0]["coefficients"][0] == 1.0);
    const double a01 = Coefficient(rows[0]["terms"], rows[0]["coefficients"], "cos_th (thdot)'");
    const double a10 = Coefficient(rows[1]["terms"], rows[1]["coefficients"], "cos_th (x_dot)'");
    CHECK(a01 == Approx(0.125).epsilon(0.03));
    CHECK(a10 == Approx(3.0).epsilon(0.01));
    const json& f = m["features"];
    CHECK(Coefficient(f, m["coefficients"][1], "u") == Approx(1.0).epsilon(0.03));
    CHECK(Coefficient(f, m["coefficients"][1], "x_dot") == Approx(-0.1).epsilon(0.05));
    CHECK(Coefficient(f, m["coefficients"][1], "sin_th thdot^2") == Approx(0.125).epsilon(0.03));
    CHECK(Coefficient(f, m["coefficients"][4], "sin_th") == Approx(-29.46).epsilon(0.01));
    CHECK(Coefficient(f, m["coefficients"][0], "x_dot") == 1.0);
    const std::string eq = m["equations"][1];
    CHECK(eq.rfind("(x_dot)' + 0.12", 0) == 0);
    CHECK(eq.find(" cos_th (thdot)' = ") != std::string::npos);
    CHECK(m["equations"][4].get<std::string>().find("(thdot)' + 3.0") == 0);
    CHECK(m["equations"][2] == "(cos_th)' = -1.000 sin_th thdot");

    // predict follows the simulator for 10 steps (0.5 s) from a swinging state.
    std::array<double, 4> y{0.0, 0.5, 2.0, -1.0};
    json us = json::array();
    for (int k = 0; k < 10; ++k) us.push_back({3.0 * std::sin(k * 0.7)});
    const Reply p = d.Post(S(id, "/predict"), {{"x", Observe(y)}, {"u", us}});
    REQUIRE(p.status == 200);
    for (int k = 0; k < 10; ++k) y = Step(y, us[k][0].get<double>(), 0.05);
    const json& last = p.body["states"][10];
    const double angle = std::atan2(last[3].get<double>(), last[2].get<double>());
    CHECK(std::abs(std::remainder(angle - y[2], 2 * M_PI)) < 0.05);
    CHECK(std::abs(last[4].get<double>() - y[3]) < 0.2);

    // linearize: the kinematic rows exactly, ∂ẍ/∂u near the truth 1/(1 − 0.375 cos²θ).
    const Reply lin = d.Post(S(id, "/linearize"), {{"x", Observe({0, 0, 0.3, 0})}, {"u", {0.0}}});
    INFO(lin.text);
    REQUIRE(lin.status == 200);
    CHECK(lin.body["A"][0][1] == 1.0);
    CHECK(lin.body["A"][2][4].get<double>() == Approx(-std::sin(0.3)));
    const double c = std::cos(0.3);
    CHECK(lin.body["B"][1][0].get<double>() == Approx(1.0 / (1.0 - 0.375 * c * c)).epsilon(0.03));
    CHECK(lin.body["B"][4][0].get<double>() ==
          Approx(-3.0 * c / (1.0 - 0.375 * c * c)).epsilon(0.03));
    json eye = json::array();
    for (int i = 0; i < 5; ++i) {
      eye.push_back(json::array());
      for (int j = 0; j < 5; ++j) eye[i].push_back(i == j ? 1.0 : 0.0);
    }
    const Reply lqr =
        d.Post(S(id, "/lqr"),
               {{"x", Observe({0, 0, M_PI, 0})}, {"u", {0.0}}, {"Q", eye}, {"R", {{0.01}}}});
    INFO(lqr.text);
    CHECK(lqr.status == 200);
    const Reply act = d.Post(S(id, "/act"), {{"x", Observe({0, 0, 0.1, 0})}});
    CHECK(act.status == 200);
    CHECK(act.body["source"] == "planner");
    // iLQR plans through the model's Jacobian.
    json ilqr = Config();
    ilqr["planner"] = {{"kind", "ilqr"}, {"horizon", 15}, {"ilqr", {{"iterations", 3}}}};
    const std::string planned = d.CreateSession(ilqr);
    REQUIRE(d.Post(S(planned, "/transitions"), RandomTransitions(400, 0)).status == 200);
    REQUIRE(d.Post(S(planned, "/refit"), json::object()).status == 200);
    const Reply step =
        d.Post(S(planned, "/act"), {{"x", Observe({0, 0, 0.1, 0})}, {"return_plan", true}});
    INFO(step.text);
    REQUIRE(step.status == 200);
    CHECK(step.body["source"] == "planner");
    CHECK(step.body["gains"].size() == 15);
    CHECK(std::isfinite(step.body["expected_cost"].get<double>()));
    // An ensemble of this form: bagged members, tsinf planning, each member's derivatives.
    json bagged = Config();
    bagged["model"]["ensemble"] = {{"n_models", 5}, {"seed", 2}};
    bagged["planner"]["uncertainty"] = {{"mode", "tsinf"}, {"particles", 5}};
    ensemble_id = d.CreateSession(bagged);
    REQUIRE(d.Post(S(ensemble_id, "/transitions"), RandomTransitions(400, 0)).status == 200);
    const Reply fitted = d.Post(S(ensemble_id, "/refit"), json::object());
    INFO(fitted.text);
    REQUIRE(fitted.status == 200);
    const json e = d.Get(S(ensemble_id, "/model?members=true")).body;
    CHECK(e["ensemble"]["n_models"] == 5);
    CHECK(e["members"].size() == 5);
    CHECK(e["mass_matrix_members"].size() == 5);
    CHECK(Coefficient(e["mass_matrix"][1]["terms"], e["mass_matrix"][1]["coefficients"],
                      "cos_th (x_dot)'") == Approx(3.0).epsilon(0.01));
    const Reply members = d.Post(S(ensemble_id, "/linearize"),
                                 {{"x", Observe({0, 0, 0.3, 0})}, {"u", {0.0}}, {"members", true}});
    CHECK(members.status == 200);
    CHECK(members.body["members"].size() == 5);
    CHECK(d.Post(S(ensemble_id, "/act"), {{"x", Observe({0, 0, 0.1, 0})}}).status == 200);
    ensemble_before = e;
    model_before = m;
  }
  Daemon d({"--data-dir", dir.path});
  const json m = d.Get(S(id, "/model")).body;
  CHECK(m == model_before);
  CHECK(d.Get(S(ensemble_id, "/model?members=true")).body == ensemble_before);
}

TEST_CASE("mass-matrix configurations are refused with the field named",
          "[integration][mass_matrix]") {
  Daemon d;
  json c = Config();
  c["model"]["mechanics"]["velocities"][1] = "omega";
  CheckError(d.Post("/v1/sessions", c), 400, "invalid_argument", "model.mechanics.velocities[1]");
  c = Config();
  c["model"]["mechanics"]["velocities"] = {"x_dot"};
  CheckError(d.Post("/v1/sessions", c), 400, "invalid_argument", "model.mechanics.velocities");
  c = Config();
  c["model"]["mechanics"]["coordinates"][0] = "thdot";
  CheckError(d.Post("/v1/sessions", c), 400, "invalid_argument", "model.mechanics");
  c = Config();
  c["model"]["mechanics"]["coordinates"][0] = 3;
  CheckError(d.Post("/v1/sessions", c), 400, "invalid_argument", "model.mechanics.coordinates[0]");
  c = Config();
  c["model"]["ensemble"] = {{"n_models", 5}, {"library_ensemble", true}};
  CheckError(d.Post("/v1/sessions", c), 400, "invalid_argument",
             "model.ensemble.library_ensemble does not apply to model.form mass_matrix");
  c = Config();
  c["model"]["library"] = {{"polynomial_degree", 2}};
  CheckError(d.Post("/v1/sessions", c), 400, "invalid_argument", "model.library");
  c = Config();
  c["model"]["form"] = "implicit";
  CheckError(d.Post("/v1/sessions", c), 400, "invalid_argument", "model.form");
  c = Config();
  c["model"].erase("mechanics");
  CheckError(d.Post("/v1/sessions", c), 400, "invalid_argument", "model.mechanics");
  c = Config();
  c["model"]["form"] = "explicit";
  CheckError(d.Post("/v1/sessions", c), 400, "invalid_argument", "model.mechanics");
  c = Config();
  c["model"]["derivative"] = "discrete";
  CheckError(d.Post("/v1/sessions", c), 400, "invalid_argument", "model.derivative");
  c = Config();
  c["angles"] = json::array();
  c["cost"] = {{"terms", {{{"action", "u"}, {"weight", 1.0}}}}};
  CheckError(d.Post("/v1/sessions", c), 400, "invalid_argument", "model.mechanics.coordinates[1]");
}

TEST_CASE("the det-M guard refuses a singular fit and keeps the previous model",
          "[integration][mass_matrix]") {
  Daemon d;
  json c = Config();
  c["model"]["derivative"] = "forward";
  c["model"]["optimizer"] = {{"threshold", 0.01}, {"alpha", 1e-8}};
  const std::string id = d.CreateSession(c);
  // Exact Euler steps of M = [[1, a·cos θ], [a·cos θ, 1]] ẇ = (u, −9 sin θ), forward targets
  // exact. a = 0.5 first (det ≥ 0.75), then a = 1 (det = sin²θ, zero at θ = 0) on other data.
  auto batch = [](double a, unsigned seed) {
    std::mt19937_64 gen(seed);
    std::uniform_real_distribution<double> th(-M_PI, M_PI), v(-2, 2), u(-5, 5);
    json out = json::array();
    while (out.size() < 300) {
      const double t = th(gen), cs = std::cos(t), sn = std::sin(t);
      if (std::abs(cs) > 0.9) continue;
      const double xd = v(gen), w = v(gen), f = u(gen), det = 1 - a * a * cs * cs;
      const double xdd = (f - a * cs * (-9 * sn)) / det, tdd = (-9 * sn - a * cs * f) / det;
      const json x = {0.0, xd, cs, sn, w};
      const json xn = {0.05 * xd, xd + 0.05 * xdd, cs - 0.05 * sn * w, sn + 0.05 * cs * w,
                       w + 0.05 * tdd};
      out.push_back({{"x", x}, {"u", {f}}, {"x_next", xn}});
    }
    return json{{"transitions", out}};
  };
  REQUIRE(d.Post(S(id, "/transitions"), batch(0.5, 1)).status == 200);
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  const Reply good = d.Post(S(id, "/refit"), {{"window", 300}});
  REQUIRE(good.status == 200);
  REQUIRE(d.Post(S(id, "/transitions"), batch(1.0, 2)).status == 200);
  CheckError(d.Post(S(id, "/refit"), {{"window", 300}}), 409, "not_ready", "near singular");
  const Reply m = d.Get(S(id, "/model"));
  CHECK(m.body["version"] == 2);  // the previous model is served
}
