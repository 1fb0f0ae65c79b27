// planner.kind ilqr through the API: the session's echo with the defaults, act's plan, states
// and gains, predict's states, and the refusals that name the field.

#include <catch2/catch.hpp>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

json IlqrConfig() {
  json config = LinearConfig();
  config["planner"] = {{"kind", "ilqr"}, {"horizon", 12}, {"seed", 3}};
  return config;
}

void CheckInvalid(const Reply& r, const std::string& message) {
  INFO(r.text);
  CHECK(r.status == 400);
  CHECK(r.Code() == "invalid_argument");
  CHECK(r.Message().find(message) != std::string::npos);
}

}  // namespace

TEST_CASE("ilqr: the session echoes the defaults; act returns plan, states and gains", "[ilqr]") {
  const std::string integrator = GENERATE("euler", "rk4");
  CAPTURE(integrator);
  Daemon d;
  json config = IlqrConfig();
  config["planner"]["integrator"] = integrator;
  const std::string id = d.CreateSession(config);
  const Reply session = d.Get(S(id));
  INFO(session.text);
  REQUIRE(session.status == 200);
  const json planner = session.body["planner"];
  CHECK(planner["kind"] == "ilqr");
  CHECK(planner["ilqr"] == json::parse(R"({"iterations": 2, "line_search_steps": 10,
      "min_step": 1e-3, "regularization": {"initial": 1.0, "factor": 2.0, "min": 1e-6,
      "max": 1e6}, "init": "zero", "warm_start": "actions"})"));

  REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(50, 0.1, 5)).status == 200);
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  const Reply plain = d.Post(S(id, "/act"), {{"x", {0.0, 0.0}}, {"t", 1.0}});
  REQUIRE(plain.status == 200);
  CHECK(plain.body["source"] == "planner");
  CHECK_FALSE(plain.body.contains("plan"));
  CHECK_FALSE(plain.body.contains("states"));
  CHECK_FALSE(plain.body.contains("gains"));

  const Reply r = d.Post(S(id, "/act"), {{"x", {0.1, -0.2}}, {"t", 1.1}, {"return_plan", true}});
  INFO(r.text);
  REQUIRE(r.status == 200);
  CHECK(r.body["expected_cost"].is_number());
  REQUIRE(r.body["plan"].size() == 12);
  for (const auto& step : r.body["plan"]) {
    REQUIRE(step.size() == 1);
    CHECK(step[0].get<double>() >= -1.0);
    CHECK(step[0].get<double>() <= 1.0);
  }
  CHECK(r.body["plan"][0] == r.body["u"]);
  REQUIRE(r.body["states"].size() == 13);
  for (const auto& x : r.body["states"]) CHECK(x.size() == 2);
  CHECK(r.body["states"][0] == json({0.1, -0.2}));
  REQUIRE(r.body["gains"].size() == 12);
  for (const auto& k : r.body["gains"]) {
    REQUIRE(k.size() == 1);   // nu rows
    CHECK(k[0].size() == 2);  // of nx
  }
  // The target p = 0.5 lies ahead: push towards it.
  CHECK(r.body["u"][0].get<double>() > 0.0);
  // The states are predict's rollout of the plan.
  const Reply p =
      d.Post(S(id, "/predict"), {{"x", {0.1, -0.2}}, {"u", r.body["plan"]}, {"t", 1.1}});
  REQUIRE(p.status == 200);
  CHECK(p.body["states"] == r.body["states"]);
}

TEST_CASE("ilqr: options and the uncertainty mode are refused naming the field", "[ilqr]") {
  Daemon d;
  json config = IlqrConfig();
  config["planner"]["ilqr"] = {{"line_search_steps", 0}};
  CheckInvalid(d.Post("/v1/sessions", config), "planner.ilqr.line_search_steps");
  config["planner"]["ilqr"] = {{"regularization", {{"factor", 0.5}}}};
  CheckInvalid(d.Post("/v1/sessions", config), "planner.ilqr.regularization.factor");
  config["planner"]["ilqr"] = {{"init", "previous"}};
  CheckInvalid(d.Post("/v1/sessions", config), "planner.ilqr.init must be zero or sampling");
  config["planner"]["ilqr"] = {{"warm_start", "nominal"}};
  CheckInvalid(d.Post("/v1/sessions", config), "planner.ilqr.warm_start must be actions or policy");
  config["planner"]["ilqr"] = {{"steps", 3}};
  CheckInvalid(d.Post("/v1/sessions", config), "planner.ilqr.steps is not a known field");
  config = IlqrConfig();
  config["planner"]["iterations"] = 3;  // CEM's, not iLQR's
  CheckInvalid(d.Post("/v1/sessions", config), "planner.iterations is not a known field");

  // An ensemble with any mode but aggregate.
  config = IlqrConfig();
  config["model"]["ensemble"] = {{"n_models", 3}};
  config["planner"]["uncertainty"] = {{"mode", "tsinf"}};
  const Reply r = d.Post("/v1/sessions", config);
  CheckInvalid(r, "planner.uncertainty.mode");
  CHECK(r.Message().find("aggregate") != std::string::npos);
  // Nothing was created by the refusals.
  CHECK(d.Get("/v1/sessions").body["sessions"].empty());
  config["planner"]["uncertainty"] = {{"mode", "aggregate"}};
  CHECK(d.Post("/v1/sessions", config).status == 201);
}

TEST_CASE("ilqr: the plan budget counts iterations, line search, Jacobians and sampling",
          "[ilqr]") {
  // Horizon 12, nx + nu = 3: per iteration 12 × (2·10 + 3) = 276 row-steps, plus 2 × 12 for the
  // nominal; sampling adds population × horizon = 500 × 12.
  Daemon d({"--max-plan-budget", "1000"});
  json config = IlqrConfig();
  CHECK(d.Post("/v1/sessions", config).status == 201);  // 2 × 276 + 24 = 576
  config["planner"]["ilqr"] = {{"iterations", 4}};      // 4 × 276 + 24 = 1128
  Reply r = d.Post("/v1/sessions", config);
  INFO(r.text);
  CHECK(r.status == 429);
  CHECK(r.Code() == "resource_exhausted");
  CHECK(r.Message().find("the ilqr planner's work per act") != std::string::npos);
  CHECK(r.Message().find("is 1128") != std::string::npos);
  config["planner"]["ilqr"] = {{"init", "sampling"}};  // 576 + 6000
  r = d.Post("/v1/sessions", config);
  CHECK(r.status == 429);
  CHECK(r.Message().find("is 6576") != std::string::npos);
  // The policy warm start rolls the previous plan once more: 576 + 12.
  Daemon tight({"--max-plan-budget", "587"});
  config["planner"]["ilqr"] = {{"warm_start", "policy"}};
  r = tight.Post("/v1/sessions", config);
  CHECK(r.status == 429);
  CHECK(r.Message().find("is 588") != std::string::npos);
  config["planner"]["ilqr"] = {{"warm_start", "actions"}};
  CHECK(tight.Post("/v1/sessions", config).status == 201);
}
